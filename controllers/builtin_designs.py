"""The toolkit's own designs, registered under their names.

Each builder turns a :class:`~controllers.registry.DesignRequest` into a
controller of its family; the registrations below say, per name, the
default weights, the sample time, the road knowledge, what a tuner may vary
and which design a nominal variant is of.
"""

from __future__ import annotations

import dataclasses
from functools import partial

from controllers.baselines import Passive, Skyhook, SkyhookGains
from controllers.design.ride_cost import RideWeights
from controllers.estimation.ekf import ExtendedKalmanFilter
from controllers.estimation.kalman import DEFAULT_SENSORS
from controllers.hinf import HINF_WEIGHTS, HInfinity
from controllers.interface import Controller
from controllers.lq_preview import PREVIEW_SENSORS, PREVIEW_TIME, LQPreview, preview_samples
from controllers.lqg import LQG
from controllers.lqr import LQR
from controllers.mpc import MPC, MPC_WEIGHTS, MPCSettings
from controllers.mpc.settings import FACTORY_BACKEND
from controllers.payload_hinf import ROBUST_HINF_CONTROLLERS, robust_hinf_controller
from controllers.payload_lqg import PAYLOAD_CONTROLLERS, paper_truck, payload_controller
from controllers.registry import DESIGNS, DesignRequest, register_design
from suspension import defaults

#: Sensors of the road under each wheel: what "lqr-road" knows of the road.
ROAD_SENSORS = ("u_rear", "u_front")
#: Sensors of the MPC's extended Kalman filter in realistic mode.
EKF_SENSORS = (*DEFAULT_SENSORS, "cabin_acc", "a1", "a2")
#: Skyhook's gains (N s/m), from ``truck-suspension tune skyhook-iso-c`` (realistic, ISO C
#: at 20 m/s, the constraints also held on large-bump, iso-c-10 and iso-c-30).
SKYHOOK_GAINS = SkyhookGains(rear=127.9e3, front=43.59e3)
#: The LQ preview's: the MPC's cost with the weights of ``tune lq-preview-iso-c`` (the same
#: rules and scenarios as skyhook's), tuned again for the road held beyond the preview
#: (issue 21: with the realistic body-mounted preview sensor).
LQ_PREVIEW_WEIGHTS = MPC_WEIGHTS.replace(
    effort=0.8115, road_holding=8.303, travel=0.3090, cabin=2.446
)


def _passive(r: DesignRequest) -> Controller:
    return Passive(r.model, r.sample_time)


def _skyhook(r: DesignRequest) -> Controller:
    return Skyhook(r.model, r.weights.for_actuators(r.model.actuators), r.sample_time)


def _lqr(r: DesignRequest, *, road_inputs: bool = False) -> Controller:
    """The LQR on the exact state (ideal), or its gain on a Kalman estimate (sensors)."""
    if not r.sensed:
        road = r.disturbance if road_inputs else None
        return LQR(r.model, r.weights, sample_time=r.sample_time, road=road)
    return _lqg(r, road_inputs=road_inputs)


def _lqg(r: DesignRequest, *, road_inputs: bool = False) -> Controller:
    names = (*DEFAULT_SENSORS, *ROAD_SENSORS) if road_inputs else DEFAULT_SENSORS
    return LQG(
        r.model,
        r.weights,
        names,
        r.noise(names),
        r.disturbance,
        r.sample_time,
        r.latency,
        r.actuator_tau,
    )


def _payload_lqg(r: DesignRequest) -> Controller:
    """Nominal, multi-model or scheduled gain on the LQG."""
    return payload_controller(
        r.name,
        r.model,
        r.weights,
        noise=r.noise(DEFAULT_SENSORS),
        actuator_tau=r.actuator_tau,
        road=r.disturbance,
        sample_time=r.sample_time,
        latency=r.latency,
    )


def _hinf_options(r: DesignRequest) -> dict:
    actuation = r.conditions.actuation
    return dict(
        weights=r.weights,
        noise=r.noise(DEFAULT_SENSORS),
        road=r.disturbance,
        sample_time=r.sample_time,
        actuator_tau=r.actuator_tau,
        # designed for the sampled loop (ideal too), its latency in the plant
        sampled=True,
        latency=r.latency,
        rate_limit=None if actuation.ideal else actuation.actuator.rate_limit,
    )


def _hinf(r: DesignRequest) -> Controller:
    return HInfinity(r.model, **_hinf_options(r))


def _payload_hinf(r: DesignRequest) -> Controller:
    """The full truck's H-infinity design, or one robust to the payload."""
    return robust_hinf_controller(r.name, r.model, **_hinf_options(r))


def _lq_preview(r: DesignRequest) -> Controller:
    return LQPreview(
        r.model,
        r.weights,
        r.road_knowledge(),
        r.sample_time,
        estimator="kalman" if r.sensed else None,
        noise=r.noise(PREVIEW_SENSORS),
        latency=r.any_latency,  # predicted across, a sample or longer included
        actuator_tau=r.actuator_tau,
    )


def _mpc(r: DesignRequest, *, prediction: str = "nonlinear", look_ahead: bool = True):
    limit = {} if r.force_limit is None else {"force_limit": r.force_limit}
    actuation = r.conditions.actuation
    if not actuation.ideal and actuation.actuator.rate_limit is not None:
        # the hard rate bound of the actuator it is told of, as the H∞ design is told
        limit["rate_limit"] = actuation.actuator.rate_limit
    settings = MPCSettings(
        weights=r.weights,
        prediction=prediction,
        # the compiled RTI step where a C compiler exists (built once, cached on disk)
        backend=FACTORY_BACKEND,
        # realistic: a late update is not used; ideal: an ideal computer, misses only counted
        time_budget="auto" if r.sensed else None,
        # the prediction knows the actuators lag their commands
        actuator_tau=r.actuator_tau,
        **limit,
    )
    ekf = None
    if r.sensed:
        sigma = r.conditions.sensors.design_sigma(EKF_SENSORS, f"controller {r.name!r}")
        ekf = ExtendedKalmanFilter(r.model, EKF_SENSORS, sigma, r.sample_time, r.actuator_tau)
    # with a preview sensor even "no preview" has wheelbase preview (the rear meets
    # what the front met); the ideal one without look-ahead reads the road at the wheels
    previews = look_ahead or r.conditions.preview is not None
    return MPC(
        r.model,
        r.road_knowledge(look_ahead),
        settings,
        preview=previews,
        sample_time=r.sample_time,
        estimator=ekf,
        latency=r.any_latency,  # predicted across, a sample or longer included
    )


def _nominal(r: DesignRequest) -> Controller:
    """The design ``nominal_of`` names, made for the paper's full truck."""
    base = DESIGNS[r.name].nominal_of
    return DESIGNS[base].build(dataclasses.replace(r, model=paper_truck(r.model)))


def _whole_preview_samples(sample_time: float) -> None:
    try:
        preview_samples(PREVIEW_TIME, sample_time)
    except ValueError as exc:
        raise ValueError(f"previews whole samples: {exc}") from None


_MPC_RATE = defaults.MPC_SAMPLE_TIME
register_design("passive", _passive, description="no actuator force", covers="any")
register_design(
    "skyhook",
    _skyhook,
    description="skyhook damping on the chassis velocities",
    covers="any",
    weights=SKYHOOK_GAINS,
)
register_design(
    "lqr",
    _lqr,
    description="LQR on the exact state (ideal) or on a Kalman estimate (realistic)",
    # tuned as the LQG (lqr-iso-c): on a Kalman estimate it is the LQG, and the same
    # search under the same constraints finds the same weights; on the exact state
    # (ideal) those run the front travel past its limit: the ride cost's own defaults
    weights=LQG.DEFAULT_WEIGHTS,
    ideal_weights=RideWeights(),
    road_knowledge="statistics",
)
register_design(
    "lqr-road",
    partial(_lqr, road_inputs=True),
    description="LQR that also reads the road height under each wheel",
    weights=RideWeights(),
    road_knowledge="present",
)
register_design(
    "lqg",
    _lqg,
    description="LQG: the LQR gain on a Kalman estimate from the sensors",
    weights=LQG.DEFAULT_WEIGHTS,
    road_knowledge="statistics",
)
register_design(
    "hinf",
    _hinf,
    description="H-infinity output feedback (hinfsyn)",
    weights=HINF_WEIGHTS,
    road_knowledge="statistics",
)
register_design(
    "lq-preview",
    _lq_preview,
    description="LQ optimal preview control with the MPC's cost",
    # the MPC's cost, tuned for this design (the MPC's own weights saturate it on a bump)
    weights=LQ_PREVIEW_WEIGHTS,
    road_knowledge="preview",
    check_sample_time=_whole_preview_samples,
)
# the MPC is tuned like the others (its weights are compiled into its C step: some 10 s
# a trial more); only the weights the ride cost trades, not the scales
_NMPC_TUNING = ("comfort", "cabin", "road_holding", "travel", "effort", "rate")
register_design(
    "mpc",
    _mpc,
    description="nonlinear MPC (RTI) with road preview",
    weights=MPC_WEIGHTS,
    sample_time=_MPC_RATE,
    road_knowledge="preview",
    tunable=_NMPC_TUNING,
    reusable=False,
)
register_design(
    "mpc-no-preview",
    partial(_mpc, look_ahead=False),
    description="nonlinear MPC with wheelbase preview only",
    weights=MPC_WEIGHTS,
    sample_time=_MPC_RATE,
    road_knowledge="preview",
    tunable=_NMPC_TUNING,
    reusable=False,
)
register_design(
    "linear-mpc",
    partial(_mpc, prediction="linear"),
    description="MPC on the linearised truck with road preview",
    weights=MPC_WEIGHTS,
    sample_time=_MPC_RATE,
    road_knowledge="preview",
    reusable=False,
)
for _name in PAYLOAD_CONTROLLERS:
    # the payload designs are the LQG with other gains: its weights
    register_design(
        _name,
        _payload_lqg,
        description=f"payload design of the LQG ({_name.split('-')[1]})",
        weights=LQG.DEFAULT_WEIGHTS,
        road_knowledge="statistics",
        covers="paper" if _name.endswith("nominal") else "payload",
    )
for _name in ROBUST_HINF_CONTROLLERS:
    # the payload H-infinity designs are H-infinity on other plants: its weights
    register_design(
        _name,
        _payload_hinf,
        description=f"payload design of H-infinity ({_name.split('-')[1]})",
        weights=HINF_WEIGHTS,
        road_knowledge="statistics",
        covers="paper" if _name.endswith("nominal") else "payload",
    )
register_design(
    "mpc-nominal",
    _nominal,
    description="the MPC designed for the paper's full truck whatever it carries",
    weights=MPC_WEIGHTS,
    sample_time=_MPC_RATE,
    road_knowledge="preview",
    tunable=_NMPC_TUNING,
    nominal_of="mpc",
    reusable=False,
    covers="paper",
)
register_design(
    "lq-preview-nominal",
    _nominal,
    description="the LQ preview designed for the paper's full truck whatever it carries",
    weights=LQ_PREVIEW_WEIGHTS,
    road_knowledge="preview",
    nominal_of="lq-preview",
    check_sample_time=_whole_preview_samples,
    covers="paper",
)

#: The designs whose controller is a linear law (of its measurements and preview readings).
LINEAR_DESIGNS = frozenset(n for n in DESIGNS if not n.startswith(("mpc", "linear-mpc")))
# every design above is the toolkit's own: a design table, file or import never replaces one
for _name, _design in list(DESIGNS.items()):
    DESIGNS[_name] = dataclasses.replace(_design, origin="builtin", linear=_name in LINEAR_DESIGNS)
