"""What the MPC tests share: the bump they drive over and the compiled backends' settings."""

from __future__ import annotations

import shutil

from controllers import MPCSettings
from suspension.roads import CosineBump

BUMP = CosineBump(height=0.08, length=3.0, start=0.3, speed=20.0)
HAS_CC = any(shutil.which(c) for c in ("cc", "gcc", "clang"))
# the whole step in C, HPIPM included (what make_controller uses)
COMPILED = MPCSettings(backend="compiled", time_budget=None)
# compiled QP assembly, the interpreted HPIPM of the default path
MIXED = MPCSettings(backend="mixed", time_budget=None)
