"""The realism settings by name (scenarios.loop.settings): conditions as data."""

from __future__ import annotations

import pytest

from scenarios.experiments.scenario_file import Scenario, ScenarioError
from scenarios.loop import IDEAL, REALISTIC
from scenarios.loop.settings import apply_settings
from suspension.hardware.sensors import ACCELEROMETERS


def test_each_setting_changes_what_it_names():
    c = apply_settings(
        REALISTIC,
        {
            "latency": 0.02,
            "actuator_bandwidth": 5.0,
            "rate_limit": 1e6,
            "noise_scale": 2.0,
            "accelerometer_bias": 0.05,
            "preview_range": 8.0,
            "preview_noise": 2e-3,
            "preview_latency": 0.05,
            "design_latency": 0.01,
            "design_actuator_bandwidth": 10.0,
            "design_road_class": "d",
            "design_speed": 15.0,
            "plant.payload": 7000.0,
            "plant.d13": 0.2,
        },
    )
    assert c.actuation.latency == 0.02
    assert c.actuation.actuator.bandwidth_hz == 5.0 and c.actuation.actuator.rate_limit == 1e6
    assert c.sensors.noise_scale == 2.0
    biases = {n: s.bias for n, s in c.sensors.sensors.items()}
    assert all(biases[n] == 0.05 for n in ACCELEROMETERS if n in biases)
    assert biases["x13"] == 0.0  # not an accelerometer
    assert (c.preview.look_ahead, c.preview.height_noise, c.preview.latency) == (8.0, 2e-3, 0.05)
    assert (c.assumed.latency, c.assumed.actuator_bandwidth) == (0.01, 10.0)
    assert (c.assumed.road_class, c.assumed.speed) == ("D", 15.0)
    assert c.plant.payload == 7000.0 and dict(c.plant.errors) == {"d13": 0.2}
    # the designs are told the assumed latency and bandwidth, not the plant's errors
    told = c.told()
    assert told.actuation.latency == 0.01 and told.actuation.actuator.bandwidth_hz == 10.0
    assert told.plant.none


def test_the_preview_and_plant_switches():
    body = apply_settings(REALISTIC, {"preview_drift": 0.02, "preview_dropout": 0.1})
    assert body.preview.mounting == "body"
    assert (body.preview.drift_rms, body.preview.dropout) == (0.02, 0.1)
    # a mounting chooses the named sensor first, whatever the order given
    absolute = apply_settings(
        REALISTIC, {"preview_drift": 0.02, "preview_mounting": "absolute", "preview_range": 9.0}
    )
    assert absolute.preview.mounting == "absolute" and absolute.preview.drift_rms == 0.02
    assert absolute.preview.dropout == 0.0 and absolute.preview.look_ahead == 9.0
    raw = apply_settings(REALISTIC, {"preview_compensation": False})
    assert raw.preview.compensation is False
    assert apply_settings(REALISTIC, {"end_stops": False}).end_stops is None
    assert apply_settings(IDEAL, {"end_stops": True}).end_stops is not None
    assert REALISTIC.end_stops is not None and IDEAL.end_stops is None


@pytest.mark.parametrize(
    ("base", "settings", "fragment"),
    [
        (REALISTIC, {"latency": -1}, "latency = -1.0: latency must be a finite number >= 0 s"),
        (REALISTIC, {"latncy": 0.01}, "unknown setting 'latncy'"),
        (REALISTIC, {"plant.dd13": 0.1}, "unknown setting 'plant.dd13'"),
        (REALISTIC, {"noise_scale": "high"}, "noise_scale must be a finite number"),
        (REALISTIC, {"design_road_class": 3}, "design_road_class must be a str"),
        (REALISTIC, {"plant.payload": 1000.0}, "payload in [2500, 11515] kg"),
        (IDEAL, {"latency": 0.01}, "needs the realistic loop's actuators"),
        (IDEAL, {"accelerometer_bias": 0.1}, "needs the realistic loop's sensors"),
        (IDEAL, {"preview_range": 5.0}, "needs the realistic loop's preview sensor"),
        (REALISTIC, {"preview_mounting": "roof"}, "preview_mounting = 'roof': must be one of"),
        (REALISTIC, {"end_stops": 1}, "end_stops must be a bool"),
    ],
)
def test_a_bad_setting_is_refused_naming_it(base, settings, fragment):
    with pytest.raises(ValueError) as info:
        apply_settings(base, settings)
    assert fragment in str(info.value)


def _scenario(conditions) -> dict:
    return {"road": {"type": "flat"}, "run": {"duration": 5.0}, "conditions": conditions}


def test_a_scenario_carries_its_conditions():
    sc = Scenario.from_dict(
        _scenario(
            {"latency": 0.02, "design_latency": 0.01, "plant": {"payload": 9000.0, "d13": 0.1}}
        )
    )
    c = sc.conditions_for(REALISTIC)
    assert c.actuation.latency == 0.02 and c.assumed.latency == 0.01
    assert c.plant.payload == 9000.0 and dict(c.plant.errors) == {"d13": 0.1}
    assert Scenario.from_dict(_scenario({"plant.d23": -0.1})).conditions == {"plant.d23": -0.1}


@pytest.mark.parametrize(
    ("conditions", "fragment"),
    [
        ({"latency": "soon"}, "[conditions]: latency must be a finite number"),
        ({"plant": {"mass": 1.0}}, "unknown setting 'plant.mass'"),
        (3, "[conditions] must be a table of settings"),
    ],
)
def test_a_bad_conditions_table_names_the_file_and_the_key(conditions, fragment):
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(_scenario(conditions), name="mine")
    assert fragment in str(info.value) and "mine" in str(info.value)
