"""The realism settings by name: conditions as data, for files, studies and the command line.

A closed loop's :class:`~suspension.hardware.Conditions` are objects; a
scenario file's ``[conditions]`` table, a study's ``conditions.*`` and
``plant.*`` axes and the options of ``truck-suspension compare`` name the
same settings as plain values, and :func:`apply_settings` turns them into
conditions.  Every setting is checked by the validator of the object it
sets, and an error names the setting.

=========================  ======  ==============================================
setting                    unit    what it sets
=========================  ======  ==============================================
latency                    s       the loop's latency (sample to force)
actuator_bandwidth         Hz      the actuators' force bandwidth
rate_limit                 N/s     the actuators' force-rate limit
noise_scale                —       every sensor's noise σ, scaled
accelerometer_bias         m/s²    a constant bias on every accelerometer
preview_range              m       the preview sensor's look-ahead
preview_noise              m       its height noise σ
preview_latency            s       the age of its readings
preview_mounting           —       "body" (on the chassis, compensated) or
                                   "absolute" (idealised: absolute heights)
preview_drift              m       RMS of its slow range drift
preview_dropout            —       the share of its readings lost
preview_compensation       —       whether it compensates the body's motion
design_latency             s       the latency the designs assume
design_actuator_bandwidth  Hz      the actuator bandwidth the designs assume
design_road_class          —       the ISO 8608 class the road models assume
                                   (realistic: C; "road": the run road's)
design_speed               m/s     the speed the road models assume
end_stops                  —       bump and rebound stops in the plant (true/false)
plant.payload              kg      the load the plant carries, unknown to designs
plant.<parameter>          —       relative error of a truck parameter of the
                                   plant (``plant.d13 = 0.2``: 20 % above what
                                   the designs are told)
=========================  ======  ==============================================
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from suspension.hardware.conditions import ABSOLUTE_PREVIEW, Conditions
from suspension.hardware.preview_sensor import BODY_MOUNTED_PREVIEW
from suspension.hardware.sensors import ACCELEROMETERS, Sensor, SensorSet
from suspension.truck.end_stops import EndStops
from suspension.truck.variation import VARIED_PARAMETERS, PlantVariation
from suspension.validation import is_number

#: The prefix of the plant's settings: ``plant.payload`` and ``plant.<parameter>``.
PLANT = "plant."


@dataclass(frozen=True)
class Setting:
    """One named setting: its unit, what it sets, and how."""

    name: str
    unit: str
    help: str
    apply: Callable[[Conditions, object], Conditions]
    kind: type = float


def _number(name: str, value) -> float:
    if not is_number(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _actuation(c: Conditions, **changes) -> Conditions:
    if c.actuation.ideal:
        raise ValueError("needs the realistic loop's actuators (the ideal loop has none)")
    return c.replace(actuation=dataclasses.replace(c.actuation, **changes))


def _actuator(c: Conditions, **changes) -> Conditions:
    actuator = c.actuation.actuator
    return _actuation(c, actuator=dataclasses.replace(actuator, **changes))


def _sensors(c: Conditions) -> SensorSet:
    if c.sensors is None:
        raise ValueError("needs the realistic loop's sensors (the ideal loop reads the state)")
    return c.sensors


def _noise_scale(c: Conditions, value) -> Conditions:
    sensors = _sensors(c)
    return c.replace(sensors=SensorSet(tuple(sensors.sensors.values()), noise_scale=value))


def _bias(c: Conditions, value) -> Conditions:
    sensors = _sensors(c)
    biased = tuple(
        Sensor(s.signal, s.noise, value if s.signal in ACCELEROMETERS else s.bias)
        for s in sensors.sensors.values()
    )
    return c.replace(sensors=SensorSet(biased, noise_scale=sensors.noise_scale))


def _preview(field: str) -> Callable[[Conditions, object], Conditions]:
    def apply(c: Conditions, value) -> Conditions:
        if c.preview is None:
            raise ValueError("needs the realistic loop's preview sensor (the ideal loop has none)")
        return c.replace(preview=dataclasses.replace(c.preview, **{field: value}))

    return apply


def _mounting(c: Conditions, value) -> Conditions:
    """The named sensor of that mounting (its drift, dropouts, compensation), keeping the
    range, noise, latency, odometry and resolution of the present one."""
    if c.preview is None:
        raise ValueError("needs the realistic loop's preview sensor (the ideal loop has none)")
    named = {"body": BODY_MOUNTED_PREVIEW, "absolute": ABSOLUTE_PREVIEW}
    if value not in named:
        raise ValueError(f"must be one of {sorted(named)}")
    kept = ("look_ahead", "height_noise", "latency", "speed_error", "resolution")
    return c.replace(
        preview=dataclasses.replace(named[value], **{k: getattr(c.preview, k) for k in kept})
    )


def _assumed(field: str) -> Callable[[Conditions, object], Conditions]:
    def apply(c: Conditions, value) -> Conditions:
        if field == "road_class" and isinstance(value, str) and value.lower() == "road":
            value = None  # the run road's own class
        return c.replace(assumed=dataclasses.replace(c.assumed, **{field: value}))

    return apply


def _plant_payload(c: Conditions, value) -> Conditions:
    return c.replace(plant=dataclasses.replace(c.plant, payload=value))


def _plant_error(parameter: str) -> Callable[[Conditions, object], Conditions]:
    def apply(c: Conditions, value) -> Conditions:
        errors = {**dict(c.plant.errors), parameter: value}
        return c.replace(plant=PlantVariation(errors, c.plant.payload))

    return apply


_SETTINGS = (
    Setting("latency", "s", "the loop's latency", lambda c, v: _actuation(c, latency=v)),
    Setting(
        "actuator_bandwidth",
        "Hz",
        "the actuators' force bandwidth",
        lambda c, v: _actuator(c, bandwidth_hz=v),
    ),
    Setting(
        "rate_limit",
        "N/s",
        "the actuators' force-rate limit",
        lambda c, v: _actuator(c, rate_limit=v),
    ),
    Setting("noise_scale", "", "every sensor's noise σ, scaled", _noise_scale),
    Setting("accelerometer_bias", "m/s^2", "a constant bias on every accelerometer", _bias),
    Setting("preview_range", "m", "the preview sensor's look-ahead", _preview("look_ahead")),
    Setting("preview_noise", "m", "the preview sensor's height noise σ", _preview("height_noise")),
    Setting("preview_latency", "s", "the age of the preview readings", _preview("latency")),
    Setting(
        "preview_mounting",
        "",
        "'body' (on the chassis, compensated by its IMU) or 'absolute' (idealised heights)",
        _mounting,
        str,
    ),
    Setting("preview_drift", "m", "RMS of the preview sensor's slow drift", _preview("drift_rms")),
    Setting(
        "preview_dropout", "", "the share of preview readings lost, in [0, 1)", _preview("dropout")
    ),
    Setting(
        "preview_compensation",
        "",
        "whether the body-mounted sensor compensates the body's motion (true/false)",
        _preview("compensation"),
        bool,
    ),
    Setting("design_latency", "s", "the latency the designs assume", _assumed("latency")),
    Setting(
        "design_actuator_bandwidth",
        "Hz",
        "the actuator bandwidth the designs assume",
        _assumed("actuator_bandwidth"),
    ),
    Setting(
        "design_road_class",
        "",
        "the ISO 8608 class the road models assume (realistic: C; 'road': the run road's)",
        _assumed("road_class"),
        str,
    ),
    Setting("design_speed", "m/s", "the speed the road models assume", _assumed("speed")),
    Setting(
        "end_stops",
        "",
        "bump and rebound stops in the plant at the travel limit (true/false)",
        lambda c, v: c.replace(end_stops=EndStops() if v else None),
        bool,
    ),
    Setting(
        PLANT + "payload", "kg", "the load the plant carries, unknown to designs", _plant_payload
    ),
)
#: Every setting by name (``plant.<parameter>`` besides: :func:`setting`).
SETTINGS: dict[str, Setting] = {s.name: s for s in _SETTINGS}


def setting(name: str) -> Setting:
    """The setting ``name`` (a ``plant.<parameter>`` error included), or a clear ValueError."""
    if name in SETTINGS:
        return SETTINGS[name]
    if name.startswith(PLANT) and name[len(PLANT) :] in VARIED_PARAMETERS:
        parameter = name[len(PLANT) :]
        return Setting(
            name, "", f"relative error of the plant's {parameter}", _plant_error(parameter)
        )
    raise ValueError(
        f"unknown setting {name!r}; choose from {', '.join(SETTINGS)} or "
        f"{PLANT}<parameter> (a truck parameter: {', '.join(VARIED_PARAMETERS[:4])}, …)"
    )


def apply_settings(conditions: Conditions, settings: Mapping[str, object]) -> Conditions:
    """``conditions`` with every named setting applied (in the order given).

    A ValueError names the setting and what it must be.  A preview mounting is
    applied first: it chooses the sensor the other preview settings then change.
    """
    first = {k: v for k, v in settings.items() if k == "preview_mounting"}
    for name, value in {**first, **settings}.items():
        s = setting(name)
        if s.kind is float:
            value = _number(name, value)
        elif not isinstance(value, s.kind):
            raise ValueError(f"{name} must be a {s.kind.__name__}, got {value!r}")
        try:
            conditions = s.apply(conditions, value)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{name} = {value!r}: {exc}") from None
    return conditions
