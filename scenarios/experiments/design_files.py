"""Design files and the controller lists of scenario and study files.

A **design file** is what ``truck-suspension tune`` writes (``tuned.toml``):
the toolkit version that wrote it and one ``[[controllers.design]]`` table per
design (:func:`controllers.design_sources.design_from_table`)::

    toolkit_version = "0.1.0"          # the version that wrote it (truck-suspension --version)
    description = "lqr tuned on iso-c-20 (tune lqr-iso-c)"
    [[controllers.design]]
    name = "lqr-tuned"
    design = "lqr"
    weights = { comfort = 12.3, effort = 0.41 }

``compare --controllers passive,tune-lqr/tuned.toml``, a scenario's
``[controllers] names`` and a study's ``controllers`` take it as it is: an
item ending in ``.toml`` stands for every design in that file.  A scenario or
study file may also hold ``[[controllers.design]]`` tables of its own.
"""

from __future__ import annotations

import sys
from pathlib import Path

from controllers.design_sources import DesignSourceError, design_from_table, find_design
from scenarios import toml_tables as tables

#: Top-level keys of a design file.
DESIGN_FILE_KEYS = ("toolkit_version", "description", "controllers")


class DesignFileError(ValueError):
    """A design file that cannot be used, and why."""


def is_design_file(item) -> bool:
    """Whether a controller-list item names a design file (a path ending in .toml)."""
    return isinstance(item, str) and item.strip().lower().endswith(".toml")


def load_design_file(path: str | Path, folder: Path | None = None) -> tuple[str, ...]:
    """Register the designs of a design file; their names, in the file's order.

    A relative ``path`` is taken from ``folder`` (the file that names it) when
    given, else the working directory.  A file written by another version of
    the toolkit is refused: its weights may not mean the same designs here.
    """
    from suspension import __version__

    path = Path(str(path).strip())
    if folder is not None and not path.is_absolute():
        path = folder / path
    data = tables.read_toml(path, "design", DesignFileError)
    where = path.name
    tables.check_keys(data, DESIGN_FILE_KEYS, where, "top level", DesignFileError)
    version = data.get("toolkit_version")
    if version is None:
        raise DesignFileError(
            f"{where}: a design file says which toolkit version wrote it "
            f'(toolkit_version = "{__version__}")'
        )
    if version != __version__:
        raise DesignFileError(
            f"{where}: written by toolkit version {version!r}, this is {__version__!r}: "
            "tune it again with this version (or, if its designs still mean the same, "
            f'set toolkit_version = "{__version__}")'
        )
    entries = design_tables(data.get("controllers", {}), where, DesignFileError)
    if not entries:
        raise DesignFileError(f"{where}: a design file needs [[controllers.design]] tables")
    # a design of the user's named by module:attribute is looked for beside the file too
    beside = str(path.resolve().parent)
    if beside not in sys.path and any(":" in str(t.get("design", "")) for t in entries):
        sys.path.append(beside)
    return tuple(_table_design(t, where, DesignFileError) for t in entries)


def design_tables(table, where: str, error: type[ValueError]) -> list:
    """The ``[[controllers.design]]`` entries of a ``[controllers]`` table (may be none)."""
    if not isinstance(table, dict):
        raise error(f"{where}: [controllers] must be a table, got {table!r}")
    entries = table.get("design", [])
    if not isinstance(entries, list):
        raise error(f"{where}: controllers.design must be [[controllers.design]] tables")
    return entries


def _table_design(table, where: str, error: type[ValueError]) -> str:
    try:
        return design_from_table(table, where).name
    except DesignSourceError as exc:
        raise error(str(exc)) from None


def controller_names(
    items, entries, key: str, where: str, error: type[ValueError], folder: Path | None = None
) -> tuple[str, ...]:
    """A file's controllers as registered names, each design made ready to run.

    ``items`` is the file's list (names, ``module:attribute`` paths, design
    files); ``entries`` its ``[[controllers.design]]`` tables, whose designs run
    after the listed ones unless listed.  ``key`` names the list in errors.
    """
    if not isinstance(items, (list, tuple)) or not all(isinstance(n, str) for n in items):
        raise error(f"{where}: {key} must be a list of strings, got {items!r}")
    # the tables first: the list may name their designs
    defined = [_table_design(t, where, error) for t in entries]
    names: list[str] = []
    for item in items:
        try:
            if is_design_file(item):
                names += load_design_file(item, folder)
            else:
                names.append(find_design(item).name)
        except (DesignSourceError, DesignFileError) as exc:
            raise error(f"{where}: {key}: {exc}") from None
    repeated = sorted({n for n in defined if defined.count(n) > 1})
    if repeated:
        raise error(f"{where}: [[controllers.design]] defines {repeated} more than once")
    names += [n for n in defined if n not in names]
    if not names:
        raise error(f"{where}: {key} names no controller")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise error(f"{where}: {key} names {repeated} more than once")
    return tuple(names)


def command_line_names(items: list[str]) -> list[str]:
    """``--controllers`` items, design files expanded into their designs' names."""
    out: list[str] = []
    for item in items:
        out += list(load_design_file(item)) if is_design_file(item) else [item]
    return out
