"""Controllers by name: the toolkit's default design of each, ideal or realistic."""

from __future__ import annotations

from suspension import TruckModel, defaults
from suspension.actuator import Actuation
from suspension.checks import check_number
from suspension.roads import Road
from suspension.sensors import SensorSet

from .base import Controller, Passive, Skyhook
from .cost import RideWeights
from .ekf import ExtendedKalmanFilter
from .estimation import DEFAULT_SENSORS
from .hinf import HINF_WEIGHTS, HInfinity
from .lqg import LQG
from .lqr import LQR
from .mpc import MPC, MPC_WEIGHTS, MPCSettings
from .mpc.settings import FACTORY_BACKEND
from .preview_lq import PREVIEW_SENSORS, LQPreview
from .road_knowledge import ExactRoad, MeasuredRoad, RoadKnowledge
from .road_model import RoadDisturbance
from .robust import PAYLOAD_CONTROLLERS, paper_truck, payload_controller
from .robust_hinf import ROBUST_HINF_CONTROLLERS, robust_hinf_controller

CONTROLLERS = (
    "passive",
    "skyhook",
    "lqr",
    "lqr-road",
    "lqg",
    "hinf",
    "lq-preview",
    "mpc",
    "mpc-no-preview",
    "linear-mpc",
    *PAYLOAD_CONTROLLERS,
    *ROBUST_HINF_CONTROLLERS,
    "mpc-nominal",
    "lq-preview-nominal",
)
#: Designs for the paper's full truck whatever the truck carries, by the design they are.
NOMINAL_DESIGNS = {"mpc-nominal": "mpc", "lq-preview-nominal": "lq-preview"}
#: Sensors of the road under each wheel: what "lqr-road" knows of the road.
ROAD_SENSORS = ("u_rear", "u_front")
#: Sample times of the default designs (s): the MPCs at 50 Hz, the others at 100 Hz.
DEFAULT_SAMPLE_TIMES = {
    "mpc": defaults.MPC_SAMPLE_TIME,
    "mpc-no-preview": defaults.MPC_SAMPLE_TIME,
    "linear-mpc": defaults.MPC_SAMPLE_TIME,
    "mpc-nominal": defaults.MPC_SAMPLE_TIME,
}


#: The ride-cost weights of each design by default (designs without weights are absent).
DEFAULT_WEIGHTS = {
    "lqr": RideWeights(),
    "lqr-road": RideWeights(),
    "lqg": LQG.DEFAULT_WEIGHTS,
    "hinf": HINF_WEIGHTS,
    "mpc": MPC_WEIGHTS,
    "mpc-no-preview": MPC_WEIGHTS,
    # the baselines of the MPC get its cost: what differs is only how they decide
    "lq-preview": MPC_WEIGHTS,
    "linear-mpc": MPC_WEIGHTS,
    "mpc-nominal": MPC_WEIGHTS,
    "lq-preview-nominal": MPC_WEIGHTS,
    # the payload designs are the LQG with other gains: its weights
    **{name: LQG.DEFAULT_WEIGHTS for name in PAYLOAD_CONTROLLERS},
    # the payload H-infinity designs are H-infinity on other plants: its weights
    **{name: HINF_WEIGHTS for name in ROBUST_HINF_CONTROLLERS},
}


#: Sensors of the MPC's extended Kalman filter in realistic mode.
EKF_SENSORS = (*DEFAULT_SENSORS, "cabin_acc", "a1", "a2")


def make_controller(
    name: str,
    model: TruckModel,
    sample_time: float | None = None,
    road: Road | None = None,
    force_limit: float | None = None,
    weights: RideWeights | None = None,
    disturbance: RoadDisturbance | None = None,
    *,
    sensors: SensorSet | None = None,
    preview_m: float | None = None,
    actuation: Actuation | None = None,
) -> Controller:
    """A controller by name, with the toolkit's default design for ``road``.

    ``road`` is the road the run drives on: the LQG and H-infinity designs
    take their road disturbance model from it (its ISO class and speed).
    ``force_limit`` is the MPC's hard force bound (the runner saturates
    every controller at its own limit).  Without ``sample_time`` each design
    uses its default (MPC 0.02 s, others 0.01 s); without ``weights`` its
    default ride cost (:data:`DEFAULT_WEIGHTS`).  ``disturbance`` overrides
    the road model of LQG and H-infinity (default
    :meth:`RoadDisturbance.for_road` of ``road``).

    Without ``sensors`` the state-feedback designs read the exact state
    (ideal); with a :class:`~suspension.sensors.SensorSet` every controller
    reads only sensors — the LQR's gain acts on a Kalman estimate, the MPC
    on an extended Kalman filter's.  Without ``preview_m`` the MPC previews
    ``road`` itself (ideal); with it, it knows the road only from the
    preview-sensor readings the runner feeds it, ``preview_m`` metres ahead
    of the front wheel (``mpc-no-preview``: wheelbase preview only).  With
    an ``actuation`` (the actuator and latency the loop will have) the MPC
    and the Kalman-based designs (realistic ``lqr``, ``lqr-road``, ``lqg``)
    predict across its latency, and the linear designs include the
    actuator lag.  With ``sensors`` H-infinity is designed for the sampled
    loop (in the w-plane), without them for the continuous one.

    The payload designs: ``lqg-nominal``, ``-robust``, ``-scheduled``
    (:mod:`controllers.robust`); ``hinf-nominal``, the H-infinity design for
    the paper's full truck whatever ``model`` carries (plain ``hinf`` designs
    for ``model`` itself), and ``hinf-robust``, robustly stable over the
    payload range (:mod:`controllers.robust_hinf`); ``mpc-nominal`` and
    ``lq-preview-nominal``, those designs for the paper's full truck
    whatever ``model`` carries (plain ``mpc`` and ``lq-preview`` design for
    ``model``: the payload taken as known).

    The MPC enforces its deadline (the sample time less a margin: a late
    update gets the fallback's force) when it reads sensors; without them
    (ideal) it only counts the misses, so ideal scores do not depend on the
    machine's load.
    """
    key = str(name).strip().lower()
    if key not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    if weights is not None and key not in DEFAULT_WEIGHTS:
        raise ValueError(f"controller {key!r} has no ride-cost weights to set")
    if sensors is not None and not isinstance(sensors, SensorSet):
        raise TypeError(f"sensors must be a SensorSet or None, got {type(sensors).__name__}")
    if actuation is not None and not isinstance(actuation, Actuation):
        raise TypeError(f"actuation must be an Actuation or None, got {type(actuation).__name__}")
    check_number("preview_m", preview_m, "m", low=0.0, allow_none=True)
    realism = dict(sensors=sensors, preview_m=preview_m, actuation=actuation)
    if key in NOMINAL_DESIGNS:  # the same design, made for the full truck
        args = (sample_time, road, force_limit, weights, disturbance)
        c = make_controller(NOMINAL_DESIGNS[key], paper_truck(model), *args, **realism)
        c.name = key
        return c
    weights = DEFAULT_WEIGHTS.get(key) if weights is None else weights
    if sample_time is None:
        sample_time = DEFAULT_SAMPLE_TIMES.get(key, defaults.SAMPLE_TIME)
    latency = 0.0 if actuation is None else actuation.latency
    tau = 0.0 if actuation is None else actuation.actuator.time_constant
    if key == "lq-preview":
        knowledge = _road_knowledge(key, model, road, preview_m)[0]
        noise = None if sensors is None else _noise(sensors, PREVIEW_SENSORS, key)
        estimator = None if sensors is None else "kalman"
        return LQPreview(
            model,
            weights,
            knowledge,
            sample_time,
            estimator=estimator,
            noise=noise,
            latency=latency,
        )
    if key in ("mpc", "mpc-no-preview", "linear-mpc"):
        return _make_mpc(
            key, model, sample_time, road, force_limit, weights, sensors, preview_m, latency
        )
    if key == "passive":
        return Passive(model, sample_time)
    if key == "skyhook":
        return Skyhook(model, sample_time=sample_time)
    return _make_linear(key, model, weights, sample_time, road, disturbance, sensors, latency, tau)


def _noise(sensors: SensorSet, names, key: str) -> dict[str, float]:
    """The σ an estimator of controller ``key`` is designed with, by sensor."""
    return dict(zip(names, sensors.design_sigma(names, f"controller {key!r}")))


def _make_linear(key, model, weights, sample_time, road, disturbance, sensors, latency, tau):
    """LQR, LQR with the road, LQG, H-infinity and their payload designs."""
    if key == "lqr" and sensors is None:
        return LQR(model, weights, sample_time=sample_time)
    if disturbance is None:
        disturbance = RoadDisturbance.for_road(road)
    if key == "lqr-road" and sensors is None:  # the exact state and the road under the wheels
        c = LQR(model, weights, sample_time=sample_time, road=disturbance)
        c.name = key
        return c
    names = (*DEFAULT_SENSORS, *ROAD_SENSORS) if key == "lqr-road" else DEFAULT_SENSORS
    noise = None if sensors is None else _noise(sensors, names, key)
    if key in PAYLOAD_CONTROLLERS:  # nominal, multi-model or scheduled gain on the LQG
        options = dict(road=disturbance, sample_time=sample_time, latency=latency)
        return payload_controller(key, model, weights, noise=noise, actuator_tau=tau, **options)
    if key in ("lqr", "lqr-road", "lqg"):
        # realistic LQR: its own gain on a Kalman estimate from the sensors
        c = LQG(model, weights, names, noise, disturbance, sample_time, latency, tau)
        c.name = key
        return c
    options = dict(
        weights=weights,
        noise=noise,
        road=disturbance,
        sample_time=sample_time,
        actuator_tau=tau,
        sampled=sensors is not None,  # realistic: designed for the sampled loop
    )
    if key in ROBUST_HINF_CONTROLLERS:  # the full truck's design, or robust to the payload
        return robust_hinf_controller(key, model, **options)
    return HInfinity(model, **options)


def _road_knowledge(key, model, road, preview_m) -> tuple[RoadKnowledge | None, bool]:
    """(what ``key`` knows of the road, whether it previews it)."""
    look_ahead = key != "mpc-no-preview"
    if preview_m is None:  # the road itself (ideal)
        knowledge = None if road is None else ExactRoad(road, model.wheelbase)
        return knowledge, look_ahead
    # from the preview sensor; wheelbase preview at least: the rear meets what the front met
    return MeasuredRoad(model.wheelbase, float(preview_m) if look_ahead else 0.0), True


def _make_mpc(key, model, sample_time, road, force_limit, weights, sensors, preview_m, latency):
    limit = {} if force_limit is None else {"force_limit": force_limit}
    prediction = "linear" if key == "linear-mpc" else "nonlinear"
    # the compiled RTI step where a C compiler exists (built once, cached on disk)
    settings = MPCSettings(
        weights=weights,
        prediction=prediction,
        backend=FACTORY_BACKEND,
        # realistic: a late update is not used; ideal: an ideal computer, misses only counted
        time_budget="auto" if sensors is not None else None,
        **limit,
    )
    ekf = None
    if sensors is not None:
        sigma = sensors.design_sigma(EKF_SENSORS, f"controller {key!r}")
        ekf = ExtendedKalmanFilter(model, EKF_SENSORS, sigma, sample_time)
    knowledge, preview = _road_knowledge(key, model, road, preview_m)
    mpc = MPC(
        model,
        knowledge,
        settings,
        preview=preview,
        sample_time=sample_time,
        estimator=ekf,
        latency=latency,
    )
    mpc.name = key
    return mpc
