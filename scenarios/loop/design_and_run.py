"""Design a controller under conditions, then run it under the same ones.

:func:`design_and_run` is what every experiment does for each controller —
comparisons, equal effort, the decomposition, the tuner and a study's
workers: :func:`controllers.make_controller` for the truck, the road and
the conditions, then :func:`~scenarios.loop.runner.run_closed_loop` under
those conditions.  A :class:`DesignCache` lets many runs share one build
where the design allows it (:attr:`controllers.Design.reusable`) and its
inputs are the same — a design that reads the road itself (the ideal loop's
previewing designs) is built again for every road.
"""

from __future__ import annotations

from controllers import Controller, RideWeights, RoadDisturbance, get_design, make_controller
from scenarios.loop.runner import ClosedLoopResult, check_road, run_closed_loop
from suspension import TruckModel, defaults
from suspension.hardware.conditions import REALISTIC, Conditions
from suspension.lru import LeastRecentlyUsed
from suspension.roads import Road


class DesignCache:
    """Controllers built once and reused by runs that ask for the same design.

    Parameters
    ----------
    max_size : int
        Builds kept at most; when it is full, the one used least recently goes.
    """

    def __init__(self, max_size: int = 64) -> None:
        self.max_size = int(max_size)
        self._builds: LeastRecentlyUsed[tuple[Controller, tuple]] = LeastRecentlyUsed(max_size)

    def __len__(self) -> int:
        return len(self._builds)

    def controller(
        self,
        name: str,
        model: TruckModel,
        road: Road | None,
        conditions: Conditions,
        **design_options,
    ) -> Controller:
        """:func:`~controllers.make_controller` of these inputs, built once where allowed."""
        design = get_design(name)
        if not design.reusable:
            return make_controller(name, model, road, conditions=conditions, **design_options)
        # the road enters a reusable build only through its statistics, unless it reads it
        road_key = id(road) if design.needs_road(conditions) else RoadDisturbance.for_road(road)
        options = tuple(sorted(design_options.items()))
        # what the design is told, not the plant's variation: one build serves every plant
        key = (design.name, id(model), conditions.told(), road_key, options)
        # least recently used out: a study cycling through more designs than it keeps
        # (clearing them all) built a payload-scheduled design again for nearly every run.
        # The objects behind the ids are kept alive while their key is here, so no key
        # can meet another object with a reused id.
        return self._builds.get_or_make(
            key,
            lambda: (
                make_controller(name, model, road, conditions=conditions, **design_options),
                (model, conditions, road),
            ),
        )[0]


def design_and_run(
    name: str,
    model: TruckModel,
    road: Road,
    t_end: float,
    conditions: Conditions = REALISTIC,
    *,
    seed: int = 0,
    weights: RideWeights | None = None,
    sample_time: float | None = None,
    force_limit: float | None = None,
    designs: DesignCache | None = None,
    **run_options,
) -> ClosedLoopResult:
    """Design ``name`` for ``model`` and ``road`` under ``conditions``, then run it.

    Parameters
    ----------
    name : str
        A registered design (:func:`controllers.design_names`).
    model : TruckModel
        The truck the design is made for; the plant is that truck with the
        conditions' tyre law.
    road : Road
        The road of the run (and, as far as the design may know it, of the design).
    t_end : float
        Duration (s).
    conditions : Conditions
        :data:`~suspension.hardware.REALISTIC` by default.
    seed : int
        Seed of the sensor and preview noise.
    weights, sample_time : optional
        The design's ride-cost weights and sample time (default its own).
    force_limit : float, optional
        The actuator limit (N) of the run and of the designs that bound it.
    designs : DesignCache, optional
        Builds to reuse between runs.
    run_options
        Further keywords of :func:`~scenarios.loop.runner.run_closed_loop`.
    """
    check_road(road)  # before the design, which may take a while
    options = {"sample_time": sample_time, "weights": weights, "force_limit": force_limit}
    if designs is None:
        controller = make_controller(name, model, road, conditions=conditions, **options)
    else:
        controller = designs.controller(name, model, road, conditions, **options)
    limit = defaults.FORCE_LIMIT if force_limit is None else force_limit
    return run_closed_loop(
        model,
        road,
        controller,
        t_end,
        conditions=conditions,
        seed=seed,
        force_limit=limit,
        **run_options,
    )
