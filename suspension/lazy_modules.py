"""Libraries that take seconds to import, loaded when first used, not with the toolkit.

python-control alone takes over a second to import (it loads SciPy's signal
package and matplotlib's pyplot): every command, the study's main process and a
notebook's first cell paid for it before doing anything, though most of them
never design a controller.  ``from suspension.lazy_modules import control``
gives a module that imports itself on its first attribute access
(:class:`importlib.util.LazyLoader`, the standard library's way).
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType


def lazy_module(name: str) -> ModuleType:
    """The module ``name``, imported on first use (at once if it already is)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module


#: python-control (with slycot for H-infinity), imported on first use.
control = lazy_module("control")
