"""The small C driver of the generated truck: RK4 over the road, printing p9.

The driver (``templates/main.c``) holds no model: it calls ``truck_road``
and ``truck_rhs`` of the generated ``truck_model.h`` and takes every size
from its macros, so it fits any truck :func:`~suspension.codegen.generate_c`
writes.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

from suspension.codegen.compiler import compile_c
from suspension.codegen.layout import COMPILE_HINT

TEMPLATES = Path(__file__).resolve().parent / "templates"
#: How to build the driver in the generated folder.
DRIVER_COMMAND = COMPILE_HINT


def write_driver(directory: Path) -> Path:
    """Copy the driver ``main.c`` into ``directory``."""
    target = Path(directory) / "main.c"
    shutil.copyfile(TEMPLATES / "main.c", target)
    return target


def build_driver(directory: str | Path, executable: str = "truck_driver") -> Path:
    """Compile ``main.c`` and ``truck_model.c`` in ``directory`` into ``executable`` there.

    Raises
    ------
    CompilerNotFound, CompilationFailed
        See :mod:`suspension.codegen.compiler`.
    """
    directory = Path(directory)
    missing = [
        f for f in ("main.c", "truck_model.c", "truck_model.h") if not (directory / f).is_file()
    ]
    if missing:
        raise ValueError(
            f"directory {str(directory)!r} lacks {', '.join(missing)}: run generate_c there first"
        )
    output = directory / executable
    compile_c([directory / "main.c", directory / "truck_model.c"], output)
    return output


def run_driver(
    executable: str | Path, step: float = 0.005, t_end: float = 20.0, every: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Run the compiled driver; its times t (s) and seat displacements p9 (m)."""
    proc = subprocess.run(
        [str(executable), repr(float(step)), repr(float(t_end)), str(int(every))],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{Path(executable).name} failed: {proc.stderr.strip()}")
    data = np.loadtxt(proc.stdout.splitlines(), ndmin=2)
    return data[:, 0], data[:, 1]
