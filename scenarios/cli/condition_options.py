"""The realism settings as command-line options (``--latency 0.02``, ``--plant-error d13=0.2``).

One option per setting of :mod:`scenarios.loop.settings`, named after it
(``design_road_class`` is ``--design-road-class``, ``plant.payload`` is
``--plant-payload``), and ``--plant-error NAME=REL`` (repeatable) for the
plant's parameter errors.  They change the conditions after the scenario's
own ``[conditions]`` table.
"""

from __future__ import annotations

import argparse

from scenarios.loop.settings import PLANT, SETTINGS, setting
from suspension.truck.variation import VARIED_PARAMETERS


def _flag(name: str) -> str:
    return "--" + name.replace(PLANT, "plant-").replace("_", "-")


def _dest(name: str) -> str:
    return "setting_" + name.replace(".", "_")


def _parameter_error(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"must be NAME=REL (e.g. d13=0.2), got {text!r}")
    name = name.strip()
    if name not in VARIED_PARAMETERS:  # a truck parameter, not one of the loop's settings
        raise argparse.ArgumentTypeError(
            f"{name!r} is not a truck parameter the plant may get wrong; choose from "
            f"{', '.join(VARIED_PARAMETERS)}"
        )
    try:
        error = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{name}={value.strip()}: the relative error must be a number (0.2: 20 % more)"
        ) from None
    try:
        setting(PLANT + name)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace(PLANT, "")) from None
    return name, error


def add_condition_options(parser: argparse.ArgumentParser) -> None:
    """Add one option per realism setting to ``parser`` (a group of its own)."""
    group = parser.add_argument_group(
        "realism settings",
        "change the realistic loop (after the scenario's [conditions]); "
        "the designs are told the loop as it is unless a --design-* option says otherwise, "
        "and never the plant's errors",
    )
    for s in SETTINGS.values():
        unit = f" ({s.unit})" if s.unit else ""
        if s.kind is bool:
            group.add_argument(
                _flag(s.name),
                dest=_dest(s.name),
                choices=("on", "off"),
                default=None,
                help=s.help.replace("(true/false)", "(on/off)"),
            )
            continue
        kind = str if s.kind is str else float
        group.add_argument(
            _flag(s.name), dest=_dest(s.name), type=kind, default=None, help=f"{s.help}{unit}"
        )
    group.add_argument(
        "--plant-error",
        metavar="NAME=REL",
        type=_parameter_error,
        action="append",
        default=[],
        help="relative error of a truck parameter of the plant, unknown to the designs "
        "(d13=0.2: the rear damper 20 %% harder); repeat for more",
    )


def condition_settings(args: argparse.Namespace) -> dict:
    """The settings the options of ``args`` give, by name (empty when none)."""
    chosen = {}
    for name in SETTINGS:
        value = getattr(args, _dest(name), None)
        if value is not None:
            chosen[name] = {"on": True, "off": False}.get(value, value)
    for parameter, error in getattr(args, "plant_error", []):
        chosen[PLANT + parameter] = error
    return chosen
