"""The design model apart from the plant: designs told the nominal truck, the plant off it.

A closed loop's conditions declare how the plant differs from the truck its
designs are made for (``Conditions.plant``) and what the designs assume of
the loop (``Conditions.assumed``); no design reads the plant's variation.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from controllers import make_controller
from controllers.design_range import PAYLOAD_BAND, OutsideDesignRangeWarning
from scenarios.loop import REALISTIC, design_and_run
from scenarios.loop.runner import plant_for, run_closed_loop
from suspension import ISO8608Road, TruckModel, TruckParameters
from suspension.hardware.design_assumptions import DesignAssumptions
from suspension.truck.variation import PlantVariation

T_END = 3.0
OFF_NOMINAL = PlantVariation({"d13": 0.3, "d23": -0.2, "k10": 0.1}, payload=10_000.0)


@pytest.fixture(scope="module")
def road():
    return ISO8608Road("C", speed=20.0, length=200.0, seed=3)


@pytest.fixture(scope="module")
def nominal():
    return TruckModel()


def _forces(result) -> np.ndarray:
    return result.result.signals(["actuator13", "actuator23"])


def _told_and_exact(nominal, road, variation):
    """The LQG told the nominal truck and one told the plant's exact parameters, both run
    on the same plant: the nominal truck with ``variation``."""
    conditions = REALISTIC.replace(plant=variation)
    told_nominal = make_controller("lqg", nominal, road, conditions=conditions)
    run_nominal = run_closed_loop(
        nominal, road, told_nominal, T_END, conditions=conditions, engine="fixed-step"
    )
    exact = TruckModel(variation.apply(nominal.parameters))
    told_exact = make_controller("lqg", exact, road)
    run_exact = run_closed_loop(exact, road, told_exact, T_END, engine="fixed-step")
    return run_nominal, run_exact


def test_a_design_told_the_nominal_truck_acts_otherwise_than_one_told_the_plant(nominal, road):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutsideDesignRangeWarning)  # d13 +30 % is outside
        run_nominal, run_exact = _told_and_exact(nominal, road, OFF_NOMINAL)
    # the same plant under both: the same parameters
    assert run_nominal.conditions["plant_payload_kg"] == run_exact.conditions["plant_payload_kg"]
    assert run_nominal.conditions["parameters_differ"]
    assert not run_exact.conditions["parameters_differ"]
    assert run_nominal.conditions["design_payload_kg"] == TruckParameters().m7
    f_nominal, f_exact = _forces(run_nominal), _forces(run_exact)
    assert np.sqrt(np.mean((f_nominal - f_exact) ** 2)) > 0.05 * np.sqrt(np.mean(f_exact**2))


def test_on_a_nominal_plant_both_designs_are_one(nominal, road):
    run_nominal, run_exact = _told_and_exact(nominal, road, PlantVariation())
    np.testing.assert_allclose(_forces(run_nominal), _forces(run_exact), rtol=0, atol=1e-6)


def test_the_plant_is_the_designed_truck_with_the_declared_variation(nominal):
    plant = plant_for(nominal, REALISTIC.replace(plant=OFF_NOMINAL))
    p, base = plant.parameters, nominal.parameters
    assert p.d13 == pytest.approx(1.3 * base.d13) and p.d23 == pytest.approx(0.8 * base.d23)
    assert p.k10 == pytest.approx(1.1 * base.k10) and p.m7 == 10_000.0
    # the pitch inertia follows the payload at the load's radius of gyration
    assert p.I7 / p.m7 == pytest.approx(base.I7 / base.m7)
    assert plant.tyre_contact == "lift-off"
    assert np.max(np.abs(plant.equilibrium.residual)) < 1e-6  # it rests, levelled
    assert plant_for(nominal, REALISTIC.replace(plant=OFF_NOMINAL)) is plant  # built once


def test_a_plant_outside_the_declared_range_is_warned_about_and_recorded(nominal, road):
    light = 11_515.0 * (1 - PAYLOAD_BAND) - 500.0
    conditions = REALISTIC.replace(plant=PlantVariation(payload=light))
    with pytest.warns(OutsideDesignRangeWarning, match=r"the plant carries \d+ kg, outside"):
        run = design_and_run("lqg", nominal, road, T_END, conditions, engine="fixed-step")
    assert "outside the design's" in run.conditions["outside_design_range"][0]
    # passive uses no model of the truck: nothing to warn about
    with warnings.catch_warnings():
        warnings.simplefilter("error", OutsideDesignRangeWarning)
        design_and_run("passive", nominal, road, T_END, conditions, engine="fixed-step")
    # inside the band: no warning either
    inside = REALISTIC.replace(plant=PlantVariation({"d13": 0.15}, payload=11_000.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", OutsideDesignRangeWarning)
        run = design_and_run("lqg", nominal, road, T_END, inside, engine="fixed-step")
    assert run.conditions["outside_design_range"] is None


def test_a_payload_variant_declares_the_whole_range(nominal, road):
    conditions = REALISTIC.replace(plant=PlantVariation(payload=2500.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", OutsideDesignRangeWarning)
        controller = make_controller("lqg-scheduled", nominal, road, conditions=conditions)
    assert controller.design_range.payload == (2500.0, 11515.0)
    assert make_controller("lqg-nominal", TruckModel(TruckParameters(m7=5000.0, I7=14329.0)), road)
    nominal_variant = make_controller("mpc-nominal", TruckModel(TruckParameters(m7=5000.0)), road)
    assert nominal_variant.design_range.payload[1] == pytest.approx(11515.0 * 1.2)


def test_the_assumed_latency_and_road_are_what_the_design_is_told(nominal, road):
    assumed = DesignAssumptions(latency=0.0, road_class="E", speed=10.0)
    conditions = REALISTIC.replace(assumed=assumed)
    told = make_controller("lqg", nominal, road, conditions=conditions)
    truth = make_controller("lqg", nominal, road)
    assert told.design_conditions.actuation.latency == 0.0
    assert told.design_conditions.plant == PlantVariation()
    assert not np.allclose(told.estimator.L, truth.estimator.L)  # another road model
    run = run_closed_loop(nominal, road, told, T_END, engine="fixed-step")
    assert run.conditions["designed_for"] == {
        "mode": "realistic",
        "latency_s": 0.0,
        "actuator_bandwidth_hz": 10.0,
        "road_class": "E",
        "speed_m_s": 10.0,
    }
    assert run.conditions["latency_s"] == REALISTIC.actuation.latency  # the plant's truth


def test_one_build_serves_every_plant_variation(nominal, road):
    from scenarios.loop import DesignCache

    cache = DesignCache()
    a = cache.controller("lqg", nominal, road, REALISTIC.replace(plant=OFF_NOMINAL))
    b = cache.controller("lqg", nominal, road, REALISTIC)
    assert a is b and len(cache) == 1
    # and it runs under either: the plant's variation is no part of what it was told
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutsideDesignRangeWarning)
        run_closed_loop(nominal, road, a, 1.0, conditions=REALISTIC, engine="fixed-step")


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"errors": {"dd13": 0.1}}, "'dd13' is no truck parameter"),
        ({"errors": {"d13": -1.0}}, "relative error of d13 must be a finite number in [-0.9, 1]"),
        ({"errors": {"gravity": 0.1}}, "'gravity' is no truck parameter"),
        ({"payload": 20_000.0}, "payload must be None or a payload in [2500, 11515] kg"),
        ({"errors": 3}, "errors must be a mapping"),
    ],
)
def test_a_bad_variation_is_refused_naming_it(kwargs, fragment):
    with pytest.raises((ValueError, TypeError)) as info:
        PlantVariation(**kwargs)
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"latency": -0.01}, "latency must be a finite number >= 0 s"),
        ({"actuator_bandwidth": 0}, "actuator_bandwidth must be a finite number > 0 Hz"),
        ({"road_class": "Z"}, "road_class must be None or an ISO 8608 class"),
        ({"speed": float("nan")}, "speed must be a finite number > 0 m/s"),
    ],
)
def test_a_bad_assumption_is_refused_naming_it(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment.replace("[", r"\[")):
        DesignAssumptions(**kwargs)


def test_the_realistic_designs_are_made_for_class_c_whatever_the_road(nominal):
    rough = ISO8608Road("D", speed=20.0, length=200.0)
    smooth = ISO8608Road("C", speed=20.0, length=200.0)
    on_rough = make_controller("lqg", nominal, rough)
    on_smooth = make_controller("lqg", nominal, smooth)
    np.testing.assert_array_equal(on_rough.estimator.L, on_smooth.estimator.L)
    # told the road's own class (the ideal loop's knowledge), the design changes
    told = REALISTIC.replace(assumed=DesignAssumptions())
    assert not np.allclose(
        make_controller("lqg", nominal, rough, conditions=told).estimator.L, on_rough.estimator.L
    )
    run = run_closed_loop(nominal, rough, on_rough, 1.0, engine="fixed-step")
    assert run.conditions["design_road_class"] == "C"


def test_a_full_design_cache_lets_the_least_recently_used_build_go(nominal, road, monkeypatch):
    import importlib

    from scenarios.loop import DesignCache

    module = importlib.import_module("scenarios.loop.design_and_run")
    built, original = [], module.make_controller

    def counting(name, *args, **kwargs):
        built.append(name)
        return original(name, *args, **kwargs)

    monkeypatch.setattr(module, "make_controller", counting)
    cache = DesignCache(max_size=2)
    lqr = cache.controller("lqr", nominal, road, REALISTIC)
    cache.controller("skyhook", nominal, road, REALISTIC)
    assert cache.controller("lqr", nominal, road, REALISTIC) is lqr  # used again: kept
    cache.controller("lqg", nominal, road, REALISTIC)  # skyhook, the oldest, goes
    assert cache.controller("lqr", nominal, road, REALISTIC) is lqr
    cache.controller("skyhook", nominal, road, REALISTIC)
    assert built == ["lqr", "skyhook", "lqg", "skyhook"] and len(cache) == 2
