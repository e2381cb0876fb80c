"""Designs from outside the toolkit: imported by ``module:attribute``, from entry points,
or made from a design table.

Three ways a design of yours reaches every place a built-in one goes:

- **By import path**, ``"mypkg.mymodule:MyDesign"`` (``--controllers``, a
  scenario's or study's controller list, a tune file's ``controller``),
  optionally renamed, ``"mine=mypkg.mymodule:MyDesign"``.  The attribute is a
  :class:`~controllers.registry.Design` (what :func:`register_design` returns),
  a :class:`~controllers.interface.Controller` subclass, or a build function
  ``build(request) -> Controller``.
- **By entry point**: an installed package declares
  ``[project.entry-points."truck_suspension.designs"] my-design = "mypkg.mymodule:MyDesign"``
  and ``my-design`` is then a name like any built-in one.
- **By design table** (:func:`design_from_table`): a named variant of any
  design, with its own default weights and, if it asks for one, its own rate::

      [[controllers.design]]
      name = "soft-lqr"
      design = "lqr"                # a name, an entry point or module:attribute
      weights = { comfort = 2.0 }   # fields of the design's weights
      sample_time = 0.02            # optional: the rate it always runs at

A Controller subclass registered directly is built as
``cls.from_request(request)`` if it has that class method, else
``cls(model, sample_time, weights)`` (``cls(model, sample_time)`` when it
declares no ``default_weights``).  It may declare ``design_name``,
``default_weights`` (a frozen dataclass with ``replace()``),
``tunable_weights``, ``covers``, ``knows_road`` (one of
:data:`~controllers.registry.ROAD_KNOWLEDGE`) and ``linear_law`` (True for a
linear law: its frequency responses on the linearised truck are computed) as
class attributes.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import math
import os
import sys
from importlib import metadata

from controllers.interface import Controller
from controllers.registry import DESIGNS, FINDERS, Design, DesignRequest, add_design, weight_fields
from suspension.validation import check_sample_time

#: The entry-point group installed packages declare their designs in.
ENTRY_POINT_GROUP = "truck_suspension.designs"
#: Keys of a design table.
DESIGN_TABLE_KEYS = ("name", "design", "weights", "sample_time", "description")


class DesignSourceError(ValueError):
    """A design that cannot be imported, found or made from its table, and why."""


def is_import_path(text: str) -> bool:
    """Whether ``text`` names a design by ``module:attribute`` (optionally ``name=``)."""
    return isinstance(text, str) and ":" in text


def import_design(spec: str) -> Design:
    """The design at ``"module:attribute"`` (or ``"name=module:attribute"``), registered.

    Importing the same path again gives the same design; a name taken by
    another design (a built-in one, or one from elsewhere) is refused.
    """
    name, _, path = spec.strip().rpartition("=") if "=" in spec else ("", "", spec.strip())
    module_name, _, attribute = path.partition(":")
    if not module_name or not attribute or ":" in attribute:
        raise DesignSourceError(
            f"{spec!r} is not a design's import path: write module:attribute, e.g. "
            "mypkg.mymodule:MyDesign (or name=mypkg.mymodule:MyDesign)"
        )
    if os.getcwd() not in sys.path:  # a module beside the user, as uvicorn or pytest find it
        sys.path.append(os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # an import error, or the module's own code failing
        raise DesignSourceError(
            f"cannot import module {module_name!r} of {spec!r}: {type(exc).__name__}: {exc}"
        ) from None
    try:
        obj = functools.reduce(getattr, attribute.split("."), module)
    except AttributeError:
        raise DesignSourceError(f"module {module_name!r} has no attribute {attribute!r}") from None
    design = design_from_object(obj, origin=path, name=name.strip() or None)
    return _registered(design, spec)


def design_from_object(obj, *, origin: str, name: str | None = None) -> Design:
    """A :class:`Design` made from a Design, a Controller subclass or a build function."""
    if isinstance(obj, Design):
        design = obj
        if design.origin == "python":
            design = dataclasses.replace(design, origin=origin)
    elif inspect.isclass(obj) and issubclass(obj, Controller):
        design = _class_design(obj, origin)
    elif inspect.isclass(obj):
        raise DesignSourceError(
            f"{origin} is the class {obj.__name__}, not a controllers.Controller subclass"
        )
    elif callable(obj):
        label = getattr(obj, "__name__", "design").replace("_", "-").lower()
        doc = _first_line(obj)
        design = Design(label, obj, doc, origin=origin, covers="model")
    else:
        raise DesignSourceError(
            f"{origin} is a {type(obj).__name__}: a design is a controllers.Design, a "
            "Controller subclass or a function build(request) -> Controller"
        )
    if name is not None:
        design = dataclasses.replace(design, name=_checked_name(name, origin))
    return design


def _class_design(cls: type, origin: str) -> Design:
    """The design of a Controller subclass, from the class attributes it declares."""
    weights = getattr(cls, "default_weights", None)
    tunable = getattr(cls, "tunable_weights", None)
    try:
        return Design(
            _checked_name(getattr(cls, "design_name", cls.__name__), origin),
            functools.partial(_build_from_class, cls),
            _first_line(cls),
            weights,
            road_knowledge=getattr(cls, "knows_road", "none"),
            tunable=tuple(tunable) if tunable is not None else _all_fields(weights),
            covers=getattr(cls, "covers", "model"),
            origin=origin,
            linear=bool(getattr(cls, "linear_law", False)),
        )
    except (TypeError, ValueError) as exc:
        raise DesignSourceError(f"{origin}: {exc}") from None


def _build_from_class(cls: type, request: DesignRequest) -> Controller:
    if hasattr(cls, "from_request"):
        return cls.from_request(request)
    if request.weights is None:
        return cls(request.model, request.sample_time)
    return cls(request.model, request.sample_time, request.weights)


def _all_fields(weights) -> tuple[str, ...]:
    if weights is None:
        return ()
    return weight_fields(weights)


def _first_line(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def _checked_name(name, where: str) -> str:
    if not isinstance(name, str) or not name.strip() or any(c in name for c in ",:=."):
        raise DesignSourceError(
            f"{where}: a design's name must be a non-empty string without ',', ':', '=' "
            f"or '.', got {name!r}"
        )
    return name.strip().lower()


def _registered(design: Design, where: str) -> Design:
    """``design`` in the registry; a clash with another design named in one line."""
    old = DESIGNS.get(design.name)
    if old is not None and old.origin != "builtin":
        same_source = old.origin == design.origin  # a file read twice
        # a Design the module registered as it was imported, now named by its path
        same_design = dataclasses.replace(old, origin=design.origin) == design
        if same_source or same_design:
            return add_design(design, replace=True)
    try:
        return add_design(design)
    except ValueError as exc:
        raise DesignSourceError(f"{where}: {exc}") from None


def entry_point_design(name: str) -> Design | None:
    """The design an installed package declares under ``name``, registered (None: none)."""
    key = str(name).strip().lower()
    for point in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if point.name.strip().lower() != key:
            continue
        try:
            obj = point.load()
        except Exception as exc:
            raise DesignSourceError(
                f"design {key!r} of entry point {point.value!r} cannot be loaded: "
                f"{type(exc).__name__}: {exc}"
            ) from None
        design = design_from_object(obj, origin=f"entry point {point.value}", name=key)
        return _registered(design, f"entry point {key!r}")
    return None


def import_path_design(name: str) -> Design | None:
    """The design at ``name`` if it is an import path (:func:`import_design`), else None."""
    return import_design(name) if is_import_path(name) else None


FINDERS.extend([import_path_design, entry_point_design])


def entry_point_names() -> tuple[str, ...]:
    """The names installed packages declare designs under (not loaded)."""
    return tuple(p.name.lower() for p in metadata.entry_points(group=ENTRY_POINT_GROUP))


def find_design(text: str) -> Design:
    """The design ``text`` names: registered, an entry point, or ``module:attribute``."""
    if not isinstance(text, str):
        raise DesignSourceError(f"a design is named by a string, got {text!r}")
    if is_import_path(text):
        return import_design(text)
    key = text.strip().lower()
    if key in DESIGNS:
        return DESIGNS[key]
    found = entry_point_design(key)
    if found is None:
        known = [*DESIGNS, *(n for n in entry_point_names() if n not in DESIGNS)]
        raise DesignSourceError(
            f"{text!r} is not a design: choose from {', '.join(known)}, or name one of "
            "yours by module:attribute"
        )
    return found


def design_from_table(table, where: str) -> Design:
    """The design of one ``[[controllers.design]]`` table, registered (see the module doc).

    ``where`` names the file in errors.  The same table read again gives the
    same design; a name another design has is refused.
    """
    if not isinstance(table, dict):
        raise DesignSourceError(f"{where}: a [[controllers.design]] entry must be a table")
    unknown = sorted(set(table) - set(DESIGN_TABLE_KEYS))
    if unknown:
        named = f" of design {table['name']!r}" if isinstance(table.get("name"), str) else ""
        raise DesignSourceError(
            f"{where}: [[controllers.design]] keys {unknown}{named} are not allowed; allowed "
            f"are {list(DESIGN_TABLE_KEYS)}"
        )
    if "name" not in table or "design" not in table:
        raise DesignSourceError(
            f"{where}: a [[controllers.design]] table needs 'name' and 'design' "
            f"(the design it is a variant of), got {sorted(table)}"
        )
    name = _checked_name(table["name"], f"{where}: [[controllers.design]] name")
    label = f"{where}: design {name!r}"
    try:
        base = find_design(table["design"])
    except DesignSourceError as exc:
        raise DesignSourceError(f"{label}: design: {exc}") from None
    if base.name == name:
        raise DesignSourceError(f"{label}: a variant needs a name of its own, not its design's")
    changes: dict = {"name": name, "builds_as": base.builds_as or base.name}
    changes["origin"] = f"{where} ({base.origin})" if base.origin != "builtin" else where
    if "description" in table:
        if not isinstance(table["description"], str):
            raise DesignSourceError(f"{label}: description must be a string")
        changes["description"] = table["description"]
    else:
        changes["description"] = f"{base.name} with its own settings"
    if "weights" in table:
        changes["weights"] = _weights(base, table["weights"], label)
        changes["ideal_weights"] = None  # the weights asked for, in every loop
    if "sample_time" in table:
        value = table["sample_time"]
        try:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"sample_time must be a number of seconds, got {value!r}")
            check_sample_time(float(value))
            base.check_rate(float(value))
        except ValueError as exc:
            raise DesignSourceError(f"{label}: {exc}") from None
        changes.update(sample_time=float(value), own_rate=True)
    return _registered(dataclasses.replace(base, **changes), label)


def _weights(base: Design, table, label: str):
    """The base design's default weights with ``table``'s values, every key checked."""
    if base.weights is None:
        raise DesignSourceError(f"{label}: design {base.name!r} takes no weights")
    if not isinstance(table, dict):
        raise DesignSourceError(f"{label}: weights must be a table of numbers, got {table!r}")
    fields = weight_fields(base.weights)
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise DesignSourceError(
            f"{label}: weights {unknown} are not weights design {base.name!r} takes; it "
            f"takes {list(fields)}"
        )
    for key, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignSourceError(f"{label}: weights.{key} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise DesignSourceError(f"{label}: weights.{key} must be finite, got {value!r}")
    try:
        return base.weights.replace(**{k: float(v) for k, v in table.items()})
    except (TypeError, ValueError) as exc:
        raise DesignSourceError(f"{label}: weights: {exc}") from None
