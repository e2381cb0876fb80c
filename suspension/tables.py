"""Tables as people read them: aligned text, Markdown, HTML and CSV, from one description.

A :class:`Table` is a header row and rows of already formatted cells; every
table the toolkit prints or writes goes through it.

Units
-----
One rule for every number the toolkit hands out:

- **The Python API, its records and its Parquet files are in SI base units**
  (m, N, W, s, Hz, fractions of one), with the names of the scorecard
  (``travel_peak_rear`` in m, ``actuator_rms`` in N, ``saturated_fraction``).
- **What a person reads — console, Markdown and HTML tables, and every CSV
  file — is in display units**: a_w in m/s², travel in mm, force and tyre load
  in kN (tyre-load RMS as the ratio to the static load), power in kW, shares
  (saturation, lift-off) in %.
- **Every CSV header carries its unit** as a suffix: the quantity's name, an
  underscore, the unit with ``/`` spelled ``_`` and powers as digits, the
  unit's case kept: ``travel_peak_rear_mm``, ``actuator_rms_kN``,
  ``a_w_m_s2``, ``saturated_pct``, ``f_Hz``, ``wall_s``, ``design_payload_kg``.
  ``_ratio`` marks a ratio of like quantities (tyre load over static); a name
  with no unit is a count, a flag, a text or a pure number (``crest_factor``).

:data:`DISPLAY_UNITS` holds the renaming and scaling from an SI record key to
its CSV column; :func:`display_record` applies it.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from suspension.output_files import whole_file

#: SI record key -> (CSV column in display units, factor from the SI value).  Keys not
#: listed are written as they are (names that already carry their unit, counts, flags,
#: texts).
DISPLAY_UNITS: dict[str, tuple[str, float]] = {
    # ride comfort
    "a_w": ("a_w_m_s2", 1.0),
    "vdv": ("vdv_m_s1_75", 1.0),
    "mtvv": ("mtvv_m_s2", 1.0),
    "seat_acc_rms": ("seat_acc_rms_m_s2", 1.0),
    # road holding: RMS as the ratio to the static load, the minimum in kN
    "tyre_load_rms_rear": ("tyre_load_rms_rear_ratio", 1.0),
    "tyre_load_rms_front": ("tyre_load_rms_front_ratio", 1.0),
    "tyre_load_min_rear": ("tyre_load_min_rear_kN", 1e-3),
    "tyre_load_min_front": ("tyre_load_min_front_kN", 1e-3),
    "lift_off_fraction": ("lift_off_pct", 100.0),
    "lift_off_time": ("lift_off_time_s", 1.0),
    # working space
    "travel_rms_rear": ("travel_rms_rear_mm", 1e3),
    "travel_rms_front": ("travel_rms_front_mm", 1e3),
    "travel_peak_rear": ("travel_peak_rear_mm", 1e3),
    "travel_peak_front": ("travel_peak_front_mm", 1e3),
    "travel_limit": ("travel_limit_mm", 1e3),
    "stop_force_peak": ("stop_force_peak_kN", 1e-3),
    # actuator effort
    "actuator_rms": ("actuator_rms_kN", 1e-3),
    "actuator_peak": ("actuator_peak_kN", 1e-3),
    "actuator_power_mean": ("actuator_power_mean_kW", 1e-3),
    "actuator_power_positive_mean": ("actuator_power_positive_mean_kW", 1e-3),
    "saturated_fraction": ("saturated_pct", 100.0),
    # the loop's conditions, whose SI names carry a unit spelled another way
    "actuator_bandwidth_hz": ("actuator_bandwidth_Hz", 1.0),
    "effort_target_n": ("effort_target_kN", 1e-3),
    # frequency responses
    "f_hz": ("f_Hz", 1.0),
}

#: CSV unit suffix -> the unit as a table header spells it.
UNIT_LABELS = {
    "m_s2": "m/s²",
    "m_s1_75": "m/s^1.75",
    "mm": "mm",
    "kN": "kN",
    "kW": "kW",
    "pct": "%",
    "ratio": "of static",
    "s": "s",
    "Hz": "Hz",
    "kg": "kg",
}


#: SI unit (as :mod:`suspension.truck.signals` spells it) -> (CSV suffix, factor): how
#: a time history in that unit is written (lengths in mm, forces in kN, the rest in SI).
SI_TO_DISPLAY: dict[str, tuple[str, float]] = {
    "s": ("s", 1.0),
    "m": ("mm", 1e3),
    "rad": ("rad", 1.0),
    "m/s": ("m_s", 1.0),
    "rad/s": ("rad_s", 1.0),
    "m/s^2": ("m_s2", 1.0),
    "m/s²": ("m_s2", 1.0),
    "rad/s^2": ("rad_s2", 1.0),
    "N": ("kN", 1e-3),
    "W": ("kW", 1e-3),
    "Hz": ("Hz", 1.0),
    "kg": ("kg", 1.0),
}


def si_display(unit: str) -> tuple[str, float]:
    """(CSV suffix, factor from SI) of a signal in the SI ``unit``: ``"N"`` -> ``("kN", 1e-3)``.

    Raises
    ------
    KeyError
        For a unit with no display rule (no column is written in a unit it cannot name).
    """
    try:
        return SI_TO_DISPLAY[unit]
    except KeyError:
        raise KeyError(f"no display unit for {unit!r}: add it to SI_TO_DISPLAY") from None


def display_column(key: str) -> str:
    """The CSV column (display units, unit in the name) of an SI record key."""
    return DISPLAY_UNITS.get(key, (key, 1.0))[0]


def display_scale(key: str) -> float:
    """The factor from an SI value of ``key`` to its display unit (1 for unlisted keys)."""
    return DISPLAY_UNITS.get(key, (key, 1.0))[1]


def display_unit(key: str) -> str:
    """The display unit of an SI record key as a header spells it ("" for none known)."""
    column = display_column(key)
    for suffix in sorted(UNIT_LABELS, key=len, reverse=True):  # "m_s2" before "s"
        if column.endswith("_" + suffix):
            return UNIT_LABELS[suffix]
    return ""


def display_record(record: dict) -> dict:
    """``record`` (SI) with its keys renamed and its numbers scaled to display units.

    Only real numbers are scaled: flags, texts, None and NaN pass as they are.
    """
    out = {}
    for key, value in record.items():
        column, scale = DISPLAY_UNITS.get(key, (key, 1.0))
        is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
        out[column] = value * scale if (is_number and scale != 1.0) else value
    return out


@dataclass
class Table:
    """Headers and rows of cells (strings), rendered three ways."""

    headers: Sequence[str]
    rows: list[Sequence[str]] = field(default_factory=list)
    #: right-align every column but the first in text output
    align_first_left: bool = False

    def add(self, cells: Sequence[object]) -> None:
        """Append a row; cells are turned into strings."""
        if len(cells) != len(self.headers):
            raise ValueError(f"a row needs {len(self.headers)} cells, got {len(cells)}")
        self.rows.append([str(c) for c in cells])

    def text(self) -> str:
        """Aligned plain text with a rule under the headers."""
        widths = [
            max([len(h), *(len(r[i]) for r in self.rows)]) for i, h in enumerate(self.headers)
        ]

        def line(cells):
            out = []
            for i, (c, w) in enumerate(zip(cells, widths)):
                out.append(c.ljust(w) if (i == 0 and self.align_first_left) else c.rjust(w))
            return "  ".join(out).rstrip()

        return "\n".join(
            [line(self.headers), line(["-" * w for w in widths])] + [line(r) for r in self.rows]
        )

    def __str__(self) -> str:
        return self.text()

    def markdown(self) -> str:
        """A GitHub-flavoured Markdown table."""
        lines = ["| " + " | ".join(self.headers) + " |", "|" + "---|" * len(self.headers)]
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        return "\n".join(lines)

    def html(self) -> str:
        """An HTML ``<table>`` (headers in ``<thead>``, cells escaped); no styling."""
        from html import escape

        head = "".join(f"<th>{escape(h)}</th>" for h in self.headers)
        body = "".join(
            "<tr>" + "".join(f"<td>{escape(c)}</td>" for c in r) + "</tr>\n" for r in self.rows
        )
        return f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}</tbody>\n</table>"

    def csv(self) -> str:
        """CSV text with a header row."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.headers)
        writer.writerows(self.rows)
        return buf.getvalue()


def write_records_csv(records: list[dict], path: str | Path, display: bool = False) -> Path:
    """Write dicts as CSV, one column per key seen in any record (in first-seen order).

    With ``display``, SI records are written in display units, each column's unit in
    its name (:func:`display_record`).
    """
    path = Path(path)
    if display:
        records = [display_record(r) for r in records]
    fields = list(dict.fromkeys(k for r in records for k in r))
    with whole_file(path) as partial, partial.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(records)
    return path
