"""The registry of designs: every controller the toolkit can make, by name.

One :class:`Design` per name says how to build it from a
:class:`DesignRequest` (the truck, the conditions, the road, the sample
time, the weights), its default ride-cost weights and sample time, what it
must know of the road, which weights a tuner may vary, and which design it
is the nominal variant of.  Everything that runs designs by name — the
command line, scenario files, comparisons, studies, the tuner — reads this
table, and nothing else (SciPy's ``solve_ivp`` ``METHODS`` is the model).
The toolkit's own designs are registered by :mod:`controllers.builtin_designs`.

A design of your own goes in with :func:`register_design`::

    def build(request):
        return MySkyhook(request.model, gain=request.weights.comfort,
                         sample_time=request.sample_time)

    register_design("my-skyhook", build, weights=RideWeights(), road_knowledge="none")
    make_controller("my-skyhook", TruckModel())

:func:`make_controller` designs one under :class:`~suspension.hardware.Conditions`
(:data:`~suspension.hardware.REALISTIC` by default) and stamps it with
its name and those conditions, which the closed-loop runner checks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.design_range import COVERS, DesignRange
from controllers.interface import Controller
from controllers.road_knowledge import ExactRoad, MeasuredRoad, RoadKnowledge
from suspension import TruckModel, defaults
from suspension.codegen.compiler import CompilationFailed, CompilerNotFound
from suspension.hardware.conditions import REALISTIC, Conditions, check_conditions
from suspension.roads import Road, iso8608_gd0
from suspension.simulation.engine import LinearFeedback, one_blas_thread
from suspension.validation import check_number, check_sample_time

#: What a design must know of the road: nothing; its statistics (class and speed,
#: for the disturbance model); the road under the wheels now (measured); the road
#: ahead (the preview sensor's readings, or in the ideal loop the road itself).
ROAD_KNOWLEDGE = ("none", "statistics", "present", "preview")
#: The ride-cost weights a tuner may vary (every RideWeights field but the shaping switch).
WEIGHT_FIELDS = tuple(f.name for f in dataclasses.fields(RideWeights) if f.name != "wk_shaping")


def weight_fields(weights) -> tuple[str, ...]:
    """What a tuner or a study may vary in ``weights``: the ride cost's
    :data:`WEIGHT_FIELDS`, or every field of a design's own gains."""
    if isinstance(weights, RideWeights):
        return WEIGHT_FIELDS
    return tuple(f.name for f in dataclasses.fields(weights))


@dataclass(frozen=True)
class DesignRequest:
    """What a design is told: everything it may use to build its controller.

    Attributes
    ----------
    name : str
        The registered name asked for.
    model : TruckModel
        The truck to design for (its actuators are the controller's).
    conditions : Conditions
        What the loop will be: sensors, preview sensor, actuation, tyre law.
    sample_time : float
        The controller's sample time (s).
    road : Road or None
        The road the run drives on; designs use what their ``road_knowledge``
        allows (the statistics, or in the ideal loop the road ahead).
    weights : RideWeights, a design's own gains, or None
        The ride-cost weights (the design's default unless asked otherwise).
    force_limit : float or None
        The actuator force limit (N) of the run, for designs that bound it.
    disturbance : RoadDisturbance
        The road as a random disturbance (class and speed of ``road``).
    """

    name: str
    model: TruckModel
    conditions: Conditions
    sample_time: float
    road: Road | None
    weights: RideWeights | None
    force_limit: float | None
    disturbance: RoadDisturbance

    @property
    def sensed(self) -> bool:
        """Whether the controller reads noisy sensors (else the exact state)."""
        return self.conditions.sensors is not None

    @property
    def latency(self) -> float:
        """The latency (s) from the sample to the force that the design accounts for.

        A ValueError naming ``sample_time`` when it is a sample or more: the
        designs that read it predict across it to the next sample (those that
        do not, passive and skyhook, run with any).
        """
        self.conditions.check_latency_fits(self.sample_time, "sample_time")
        return self.any_latency

    @property
    def any_latency(self) -> float:
        """The latency (s) for designs that model one of any length (the MPC)."""
        actuation = self.conditions.actuation
        return 0.0 if actuation.ideal else actuation.latency

    @property
    def actuator_tau(self) -> float:
        """The actuator's time constant (s), 0 for an instant actuator."""
        actuation = self.conditions.actuation
        return 0.0 if actuation.ideal else actuation.actuator.time_constant

    def noise(self, sensors) -> dict[str, float] | None:
        """The σ an estimator on ``sensors`` is designed with (None: exact state)."""
        if self.conditions.sensors is None:
            return None
        who = f"controller {self.name!r}"
        return dict(zip(sensors, self.conditions.sensors.design_sigma(sensors, who)))

    def road_knowledge(self, look_ahead: bool = True) -> RoadKnowledge | None:
        """What a previewing design knows of the road under these conditions.

        In the ideal loop (no preview sensor) the road itself; else the
        preview sensor's readings, ``look_ahead`` its range (without:
        wheelbase preview only — the rear meets what the front met).
        """
        preview = self.conditions.preview
        if preview is None:
            return None if self.road is None else ExactRoad(self.road, self.model.wheelbase)
        return MeasuredRoad(self.model.wheelbase, preview.look_ahead if look_ahead else 0.0)


@dataclass(frozen=True)
class Design:
    """One registered design.

    Attributes
    ----------
    name : str
        The name it is asked for by (lower case).
    build : callable
        ``build(request: DesignRequest) -> Controller``.
    description : str
        One line for listings.
    weights : RideWeights, a design's own gains (a frozen dataclass with replace()), or None
        Default ride-cost weights; None for designs that take none.
    sample_time : float
        Its own sample time (s), used where the conditions set none (ideal).
    road_knowledge : str
        One of :data:`ROAD_KNOWLEDGE`.
    tunable : tuple of str
        The weights a tuner may vary (fields of ``weights``).
    nominal_of : str or None
        The design this one is, made for the paper's full truck whatever
        the truck carries.
    reusable : bool
        Whether one build serves many runs (``reset`` returns it to its
        designed state) as long as its inputs are the same.
    check_sample_time : callable or None
        ``check(sample_time)`` raising ValueError for a rate it cannot run at
        (its message follows the design's name, :meth:`check_rate`).
    ideal_weights : same type as ``weights``, or None
        Its defaults in the ideal loop, where those of the realistic loop
        (``weights``, tuned there) are not its best (None: ``weights``).
    covers : str
        The trucks it declares it is made for (:data:`~controllers.design_range.COVERS`):
        ``"model"`` (the truck it is designed on, its payload ±20 %, every
        other parameter ±20 %), ``"paper"`` (the same about the paper's full
        truck), ``"payload"`` (the whole payload range) or ``"any"`` (it uses
        no model of the truck).  A closed loop on a plant outside warns.
    origin : str
        Where it comes from: ``"builtin"``, ``"python"`` (:func:`register_design`),
        ``"module:attribute"`` (imported), or the design table or file that
        made it (:mod:`controllers.design_sources`).
    builds_as : str or None
        The design whose builder it shares, told as ``request.name`` (a variant
        made by a design table: another name, other default weights or rate).
    own_rate : bool
        Whether it runs at :attr:`sample_time` whatever the conditions' rate
        (a design table that asks for its own); else the conditions' rate
        applies where they set one.
    linear : bool
        Whether its controller is a linear law of its measurements and
        readings (then its frequency responses on the linearised truck mean
        something: :mod:`scenarios.experiments.frequency`).
    """

    name: str
    build: Callable[[DesignRequest], Controller]
    description: str = ""
    weights: RideWeights | None = None
    sample_time: float = defaults.SAMPLE_TIME
    road_knowledge: str = "none"
    tunable: tuple[str, ...] = ()
    nominal_of: str | None = None
    reusable: bool = True
    check_sample_time: Callable[[float], None] | None = None
    ideal_weights: object | None = None
    covers: str = "model"
    origin: str = "python"
    builds_as: str | None = None
    own_rate: bool = False
    linear: bool = False

    def __post_init__(self) -> None:
        if not callable(self.build):
            raise TypeError(f"design {self.name!r}: build must be callable")
        if self.road_knowledge not in ROAD_KNOWLEDGE:
            raise ValueError(
                f"design {self.name!r}: road_knowledge must be one of {ROAD_KNOWLEDGE}, "
                f"got {self.road_knowledge!r}"
            )
        w = self.weights
        if w is not None and not (dataclasses.is_dataclass(w) and hasattr(w, "replace")):
            raise TypeError(
                f"design {self.name!r}: weights must be RideWeights, a frozen dataclass of "
                "its own gains with a replace() method, or None"
            )
        fields = () if w is None else weight_fields(w)
        bad = [k for k in self.tunable if k not in fields]
        if bad:
            raise ValueError(
                f"design {self.name!r}: tunable {bad} are not weights it takes "
                f"({type(w).__name__} fields: {list(fields)})"
            )
        check_sample_time(self.sample_time)
        if self.ideal_weights is not None and type(self.ideal_weights) is not type(w):
            raise TypeError(f"design {self.name!r}: ideal_weights must be a {type(w).__name__}")
        if self.covers not in COVERS:
            raise ValueError(
                f"design {self.name!r}: covers must be one of {COVERS}, got {self.covers!r}"
            )

    def range_of(self, model: TruckModel) -> DesignRange | None:
        """The trucks its build for ``model`` declares it is made for (None: any)."""
        return DesignRange.declared(self.covers, model.parameters)

    def default_weights(self, conditions: Conditions):
        """Its default weights under ``conditions``: :attr:`ideal_weights` in the ideal loop
        (no sensors: the exact state), else :attr:`weights`."""
        if conditions.sensors is None and self.ideal_weights is not None:
            return self.ideal_weights
        return self.weights

    def check_rate(self, sample_time: float) -> None:
        """A ValueError naming the design when it cannot run at ``sample_time``."""
        if self.check_sample_time is not None:
            try:
                self.check_sample_time(sample_time)
            except ValueError as exc:
                raise ValueError(f"{self.name} {exc}") from None

    @property
    def has_effort_weight(self) -> bool:
        """Whether its weights have the ride cost's effort weight (equal-effort runs scale it)."""
        return isinstance(self.weights, RideWeights)

    def needs_road(self, conditions: Conditions) -> bool:
        """Whether a build depends on the road's realisation, not only its statistics."""
        return self.road_knowledge == "preview" and conditions.preview is None


#: Every design by name, in the order listings show them.
DESIGNS: dict[str, Design] = {}
#: Where :func:`get_design` looks for a name not registered: ``find(name)`` registers
#: and returns a design, or None (:mod:`controllers.design_sources` adds the
#: installed packages' entry points and import paths, ``module:attribute``).
FINDERS: list[Callable[[str], Design | None]] = []


def register_design(
    name: str,
    build: Callable[[DesignRequest], Controller],
    *,
    description: str = "",
    weights: RideWeights | None = None,
    sample_time: float = defaults.SAMPLE_TIME,
    road_knowledge: str = "none",
    tunable: tuple[str, ...] | None = None,
    nominal_of: str | None = None,
    reusable: bool = True,
    check_sample_time: Callable[[float], None] | None = None,
    replace: bool = False,
    ideal_weights=None,
    covers: str = "model",
    origin: str = "python",
    linear: bool = False,
) -> Design:
    """Add a design to the registry under ``name`` (case-insensitive); return it.

    ``tunable`` defaults to every weight when ``weights`` are given.  A name
    already taken is refused unless ``replace``.  ``covers`` declares the
    trucks it is made for (:class:`Design`); a design of your own that uses no
    model of the truck says ``covers="any"``; one whose controller is a linear
    law says ``linear=True``.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"a design's name must be a non-empty string, got {name!r}")
    key = name.strip().lower()
    if key in DESIGNS and not replace:
        raise ValueError(f"design {key!r} is registered already; pass replace=True to replace it")
    if nominal_of is not None and nominal_of not in DESIGNS:
        raise ValueError(f"design {key!r}: nominal_of {nominal_of!r} is not a design")
    if tunable is None:
        tunable = weight_fields(weights) if weights is not None else ()
    design = Design(
        key,
        build,
        description,
        weights,
        sample_time,
        road_knowledge,
        tuple(tunable),
        nominal_of,
        reusable,
        check_sample_time,
        ideal_weights,
        covers,
        origin,
        linear=bool(linear),
    )
    DESIGNS[key] = design
    return design


def add_design(design: Design, *, replace: bool = False) -> Design:
    """Put a made :class:`Design` into the registry under its own name; return it.

    A name already taken by another design is refused unless ``replace``;
    the same design again is a no-op.  A built-in design is never replaced
    this way.
    """
    if not isinstance(design, Design):
        raise TypeError(f"design must be a Design, got {type(design).__name__}")
    old = DESIGNS.get(design.name)
    if old is not None and old != design:
        if old.origin == "builtin":
            raise ValueError(
                f"design {design.name!r} is a built-in design; give yours another name"
            )
        if not replace:
            raise ValueError(
                f"design {design.name!r} is registered already (from {old.origin}); "
                "give yours another name"
            )
    DESIGNS[design.name] = design
    return design


def unregister_design(name: str) -> None:
    """Remove a design from the registry (a KeyError naming it if there is none)."""
    key = str(name).strip().lower()
    if key not in DESIGNS:
        raise KeyError(f"no design {key!r} is registered")
    del DESIGNS[key]


def design_names() -> tuple[str, ...]:
    """The registered names, in order."""
    return tuple(DESIGNS)


def name_list(names) -> list:
    """``names`` as a list: one string is a comma-separated list, as on the command line
    (iterating ``"lqr"`` gave l, q, r)."""
    if isinstance(names, str):
        return [n.strip() for n in names.split(",") if n.strip()]
    return list(names)


def get_design(name: str) -> Design:
    """The design registered as ``name`` (any case, blanks ignored), declared by an
    installed package's entry point, or at the import path ``module:attribute``
    (:func:`~controllers.design_sources.import_design`), or a clear ValueError."""
    if isinstance(name, str) and ":" in name:  # module:attribute, as on the command line
        for find in FINDERS:  # case kept: a module's path is case-sensitive
            design = find(name.strip())
            if design is not None:
                return design
    key = str(name).strip().lower()
    if key not in DESIGNS:
        if not any(find(key) is not None for find in FINDERS):
            raise ValueError(
                f"unknown controller {name!r}; choose from {', '.join(DESIGNS)}, or name "
                "your own by its import path, module:attribute"
            )
    return DESIGNS[key]


def default_sample_time(name: str, conditions: Conditions = REALISTIC) -> float:
    """The sample time ``name`` runs at under ``conditions``: theirs, else its own
    (its own always for a design that asks for its own rate, :attr:`Design.own_rate`)."""
    design = get_design(name)
    if conditions.sample_time is not None and not design.own_rate:
        return conditions.sample_time
    return design.sample_time


def make_controller(
    name: str,
    model: TruckModel,
    road: Road | None = None,
    *,
    conditions: Conditions = REALISTIC,
    sample_time: float | None = None,
    weights: RideWeights | None = None,
    force_limit: float | None = None,
    disturbance: RoadDisturbance | None = None,
    design_conditions: Conditions | None = None,
) -> Controller:
    """Design ``name`` for ``model`` and ``road`` under ``conditions``.

    Parameters
    ----------
    name : str
        A registered design (:func:`design_names`), in any case.
    model : TruckModel
        The truck the design is made for.
    road : Road, optional
        The road the run drives on: the linear designs take their road
        disturbance model from it (its ISO class and speed); in the ideal
        loop the previewing designs read it ahead.
    conditions : Conditions
        :data:`~suspension.hardware.REALISTIC` by default (noisy sensors and
        estimators, a 15 m preview sensor, 10 ms latency, 10 Hz actuators,
        every controller at 50 Hz); :data:`~suspension.hardware.IDEAL` for
        the exact state, the road itself, instant forces.
    sample_time : float, optional
        Default: the conditions' (realistic: 0.02 s), else the design's own.
    weights : RideWeights or the design's own gains, optional
        Default: the design's (:attr:`Design.weights`).
    force_limit : float, optional
        The run's actuator force limit (N), for the designs that bound it (MPC).
    disturbance : RoadDisturbance, optional
        Overrides the road model of the linear designs.
    design_conditions : Conditions, optional
        What the design is told of the loop, when that is not the truth
        (default ``conditions``): a latency or an actuator it does not know,
        sensors noisier or more biased than it assumes.  It must read the
        same kinds of signal (sensors, preview sensor, or neither) as
        ``conditions`` give.

    Notes
    -----
    The controller comes back named ``name`` and stamped with
    ``conditions``; :func:`scenarios.loop.run_closed_loop` runs it under
    those conditions only.  ``controller.design_conditions`` keeps what it
    was designed for.
    """
    design = get_design(name)
    if not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    check_conditions(conditions)
    told = conditions if design_conditions is None else check_conditions(design_conditions)
    _check_same_signals(told, conditions)
    assumed = told.assumed
    told = told.told()
    if road is not None and not isinstance(road, Road):
        raise TypeError(f"road must be a Road or None, got {type(road).__name__}")
    if weights is not None:
        if design.weights is None:
            raise ValueError(f"controller {design.name!r} has no ride-cost weights to set")
        kind = type(design.weights)
        if not isinstance(weights, kind):
            raise TypeError(
                f"weights of controller {design.name!r} must be {kind.__name__}, "
                f"got {type(weights).__name__}"
            )
    if disturbance is not None and not isinstance(disturbance, RoadDisturbance):
        raise TypeError(f"disturbance must be a RoadDisturbance, got {type(disturbance).__name__}")
    check_number("force_limit", force_limit, "N", low=0.0, open_low=True, allow_none=True)
    if sample_time is None:
        sample_time = default_sample_time(design.name, conditions)
    else:
        check_sample_time(sample_time)
    design.check_rate(sample_time)
    if road is None and design.needs_road(told):
        raise ValueError(
            f"controller {design.name!r} previews the road, and these conditions have no "
            "preview sensor: give make_controller the road it will drive (road=...), or "
            "conditions with a preview sensor"
        )
    request = DesignRequest(
        design.builds_as or design.name,
        model,
        told,
        float(sample_time),
        road,
        design.default_weights(told) if weights is None else weights,
        force_limit,
        _disturbance(road, assumed) if disturbance is None else disturbance,
    )
    # one BLAS thread: a design's numbers must not depend on how many threads the
    # process gives BLAS (a Dask worker gets one, a notebook all the cores)
    with one_blas_thread():
        controller = _build(design, request)
    _check_built(design, controller, request)
    controller.design_conditions = told
    controller.design_range = design.range_of(model)
    return controller.designed_as(design.name, conditions)


class DesignBuildError(ValueError):
    """A design of the user's that raised while building its controller."""


class DesignFailed(ValueError):
    """A built-in design whose synthesis failed for the conditions asked for (a Riccati
    or H∞ solver that reports no accurate solution, a design that does not stabilise)."""


def _build(design: Design, request: DesignRequest) -> Controller:
    """``design.build(request)``; a user's design that raises is named in the error."""
    if design.origin == "builtin":  # the toolkit's own errors say what went wrong already
        try:
            return design.build(request)
        except (RuntimeError, Warning, ArithmeticError, np.linalg.LinAlgError) as exc:
            if isinstance(exc, (CompilerNotFound, CompilationFailed)):  # not the conditions
                raise
            why = " ".join(str(exc).split()) or type(exc).__name__
            raise DesignFailed(
                f"design {design.name!r} could not be made for these conditions: {why}"
            ) from exc
    try:
        return design.build(request)
    except Exception as exc:
        raise DesignBuildError(
            f"design {design.name!r} ({design.origin}) raised while building its "
            f"controller: {type(exc).__name__}: {exc}"
        ) from exc


def _check_built(design: Design, controller, request: DesignRequest) -> None:
    """A clear error when a build is not a Controller, samples at another rate than it
    was asked for, or reads a signal the conditions' sensors do not give."""
    if not isinstance(controller, Controller):
        kind = TypeError if design.origin == "builtin" else DesignBuildError
        raise kind(f"design {design.name!r} built a {type(controller).__name__}, not a Controller")
    missing = [a for a in ("model", "measurements", "sample_time") if not hasattr(controller, a)]
    if missing:  # a subclass whose __init__ did not call Controller.__init__
        raise DesignBuildError(
            f"design {design.name!r} built a {type(controller).__name__} without "
            f"{', '.join(missing)}: its __init__ must call "
            "super().__init__(model, measurements, sample_time)"
        )
    if abs(controller.sample_time - request.sample_time) > 1e-12 * request.sample_time:
        raise ValueError(
            f"design {design.name!r} built a controller sampling every "
            f"{controller.sample_time:g} s; it was asked for {request.sample_time:g} s "
            "(request.sample_time: the conditions' rate, or the rate the run asks for)"
        )
    sensors = request.conditions.sensors
    if sensors is not None:
        sensors.check(controller.measurements, f"controller {design.name!r}")
    if design.origin != "builtin":  # the toolkit's own are held to it by their tests
        _check_linear_form(design, controller)


def _check_linear_form(design: Design, controller: Controller, samples: int = 12) -> None:
    """A ValueError when a user's controller says it is a linear law (``linear_form()``)
    that is not its ``update()``: engines and exports would use the one it is not."""
    try:
        law = controller.linear_form()
    except ValueError as exc:  # a LinearFeedback it could not make (shapes, NaN)
        raise ValueError(f"design {design.name!r}: its linear_form(): {exc}") from None
    if law is None:
        return
    if not isinstance(law, LinearFeedback):
        raise ValueError(
            f"design {design.name!r}: its linear_form() must return a LinearFeedback or "
            f"None, got {type(law).__name__}"
        )
    if law.C.shape[0] != controller.model.n_a:
        raise ValueError(
            f"design {design.name!r}: its linear_form() commands {law.C.shape[0]} forces; "
            f"the truck has {controller.model.n_a} actuators"
        )
    unknown = [s for s in law.measurements if s not in controller.measurements]
    if unknown:
        raise ValueError(
            f"design {design.name!r}: its linear_form() reads {', '.join(unknown)}, which its "
            f"controller does not measure ({', '.join(controller.measurements) or 'nothing'})"
        )
    # the law takes its signals in its own order, as the engines measure them
    order = [controller.measurements.index(s) for s in law.measurements]
    rng = np.random.default_rng(0)
    n_y, n_a = len(controller.measurements), controller.model.n_a
    x, a_prev, worst, scale = np.zeros(law.A.shape[0]), np.zeros(n_a), 0.0, 0.0
    controller.reset()
    try:
        for k in range(samples):
            y = rng.normal(0.0, 0.1, n_y)
            a = np.asarray(controller.update(k * controller.sample_time, y), dtype=float)
            controller.applied(a)
            y_law = y[order]
            a_law = law.C @ x + law.D @ y_law
            x = law.A @ x + law.B @ y_law + law.E @ a_law + law.F @ a_prev
            a_prev = a_law
            worst = max(worst, float(np.max(np.abs(a_law - a))) if a.size else 0.0)
            scale = max(scale, float(np.max(np.abs(a))) if a.size else 0.0)
    finally:
        controller.reset()
    if worst > 1e-6 * max(scale, 1.0):
        raise ValueError(
            f"design {design.name!r}: its controller's linear_form() is not its update() "
            f"(forces differ by up to {worst:.3g} N on random measurements); fix "
            "linear_form() or return None from it"
        )


def _disturbance(road: Road | None, assumed) -> RoadDisturbance:
    """The road model of ``road``, with the class and speed the designs assume where set."""
    base = RoadDisturbance.for_road(road)
    changes = {}
    if assumed.road_class is not None:
        changes["gd0"] = iso8608_gd0(assumed.road_class)
    if assumed.speed is not None:
        changes["speed"] = assumed.speed
    return dataclasses.replace(base, **changes) if changes else base


def _check_same_signals(told: Conditions, conditions: Conditions) -> None:
    """A ValueError when a design would be told of other kinds of signal than it gets."""
    for field, what in (("sensors", "sensors"), ("preview", "a preview sensor")):
        if (getattr(told, field) is None) != (getattr(conditions, field) is None):
            has = "has" if getattr(conditions, field) is not None else "has no"
            raise ValueError(
                f"design_conditions must agree with conditions on whether there are "
                f"{what}: the loop {has} {what}, the design would be told otherwise"
            )
