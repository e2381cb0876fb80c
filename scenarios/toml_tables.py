"""Reading the toolkit's TOML files: scenario, study and tune files, checked key by key.

:func:`load_table_file` finds a shipped file by name (in its library folder)
or reads one by path; :func:`check_keys` refuses a table with unknown keys;
the typed readers (:func:`number`, :func:`positive`, :func:`integer`,
:func:`boolean`, :func:`string`, :func:`one_of`, :func:`distinct_names`,
:func:`distinct_integers`) return a value or refuse it.  Every error is of
the class the caller gives (``ScenarioError``, ``StudyError``,
``TuneError``) and names the file and the key:
``<file>: <key> must be …, got …``.  The number rules are those of
:mod:`suspension.validation`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Collection
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from suspension.validation import (
    InvalidValue,
    check_integer,
    check_number,
    check_positive,
    is_integer,
)

#: An error class of a file kind: a ValueError made from one message.
Error = type[ValueError]


def shipped(library: Path) -> list[str]:
    """Names of the TOML files shipped in ``library``."""
    return sorted(p.stem for p in library.glob("*.toml"))


def load_table_file(name_or_path, library: Path, kind: str, error: Error) -> tuple[dict, Path]:
    """The tables of a shipped ``kind`` file by name, or of any TOML file by path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A shipped file's name (``"iso-c-20"``), or a path; a path ending in
        ``.toml`` or naming an existing file is read as a path.
    library : Path
        The folder of the shipped files of this kind.
    kind : str
        ``"scenario"``, ``"study"`` or ``"tune"``: named in the errors.
    error : type
        The ValueError subclass to raise.

    Returns
    -------
    (dict, Path)
        The file's tables and its path.

    Raises
    ------
    error
        For an unknown name, a missing file, a folder, text that is not
        UTF-8 or not TOML.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise error(
            f"a {kind} is a shipped {kind}'s name or a path to a .toml file, got {name_or_path!r}"
        )
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        path = library / f"{name_or_path}.toml"
        if not path.exists():
            raise error(
                f"unknown {kind} {str(name_or_path)!r}; shipped are "
                f"{', '.join(shipped(library))}, or give a path to a .toml file"
            )
    return read_toml(path, kind, error), path


def read_toml(path: Path, kind: str, error: Error) -> dict:
    """The tables of the TOML file at ``path``; ``error`` naming it if it cannot be read."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{kind} file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise error(f"{kind} file {str(path)!r} is a folder") from None
    except UnicodeDecodeError as exc:
        raise error(
            f"{path.name}: not UTF-8 text (byte {exc.start}); {kind} files are UTF-8 TOML"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path.name}: not valid TOML: {exc}") from None


def check_keys(table, allowed: Collection[str], where: str, what: str, error: Error) -> None:
    """Refuse a non-table or unknown keys, naming ``where`` (the file) and ``what``.

    ``what`` is the table as the file spells it: ``"top level"``, ``"[run]"``.
    """
    if not isinstance(table, dict):
        raise error(f"{where}: {what} must be a table, got {table!r}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise error(f"{where}: unknown key(s) {unknown} in {what}; allowed are {sorted(allowed)}")


def number(
    value, key: str, where: str, error: Error, *, low: float | None = None, open_low: bool = False
) -> float:
    """``value`` as a float if a finite number (>= ``low``, > with ``open_low``).

    Raises ``error``: ``<where>: <key> must be a finite number >= 0, got -1``.
    """
    try:
        return check_number(key, value, low=low, open_low=open_low)
    except InvalidValue as exc:
        raise error(f"{where}: {exc}") from None


def positive(value, key: str, where: str, error: Error, *, allow_zero: bool = False) -> float:
    """``value`` as a float if a finite number > 0 (>= 0 with ``allow_zero``)."""
    try:
        return check_positive(key, value, allow_zero=allow_zero)
    except InvalidValue as exc:
        raise error(f"{where}: {exc}") from None


def integer(
    value, key: str, where: str, error: Error, *, low: int | None = None, high: int | None = None
) -> int:
    """``value`` if an integer (not a boolean) in ``[low, high]`` (None: no bound)."""
    try:
        return check_integer(key, value, low=low, high=high)
    except InvalidValue as exc:
        raise error(f"{where}: {exc}") from None


def boolean(value, key: str, where: str, error: Error) -> bool:
    """``value`` if ``true`` or ``false``."""
    if not isinstance(value, bool):
        raise error(f"{where}: {key} must be true or false, got {value!r}")
    return value


def string(value, key: str, where: str, error: Error) -> str:
    """``value`` if a string."""
    if not isinstance(value, str):
        raise error(f"{where}: {key} must be a string, got {value!r}")
    return value


def one_of(value, key: str, allowed: Collection[str], where: str, error: Error) -> str:
    """``value`` if it is one of the strings ``allowed`` (spelled exactly)."""
    if not (isinstance(value, str) and value in allowed):
        raise error(f"{where}: {key} must be one of {list(allowed)}, got {value!r}")
    return value


def distinct_names(
    value, key: str, allowed: Collection[str], where: str, error: Error
) -> tuple[str, ...]:
    """``value`` as a tuple if a non-empty list of strings from ``allowed``, none twice."""
    allowed = list(allowed)
    if not isinstance(value, (list, tuple)) or not all(isinstance(n, str) for n in value):
        raise error(
            f"{where}: {key} must be a list of strings, e.g. "
            f"[{', '.join(repr(a) for a in allowed[:2])}], got {value!r}"
        )
    if not value or any(n not in allowed for n in value):
        raise error(f"{where}: {key} must be some of {allowed}, got {list(value)}")
    repeated = sorted({n for n in value if list(value).count(n) > 1})
    if repeated:
        raise error(f"{where}: {key} names {repeated} more than once")
    return tuple(value)


def distinct_integers(
    value, key: str, where: str, error: Error, *, low: int = 0
) -> tuple[int, ...]:
    """``value`` as a tuple if a non-empty list of distinct integers >= ``low``."""
    ok = isinstance(value, list) and value and all(is_integer(n) and n >= low for n in value)
    if not ok or len(set(value)) != len(value):
        raise error(f"{where}: {key} must be a list of distinct integers >= {low}, got {value!r}")
    return tuple(value)
