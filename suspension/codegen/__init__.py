"""The truck for other tools: generated C code and an FMI 2.0 Model-Exchange FMU.

* :func:`generate_c` — the state-space right-hand side, the stabilised (GGL)
  DAE residual, their exact Jacobians and named outputs as self-contained C
  (CasADi's code generator on the one symbolic model), with a documented
  header and a fixed-step driver.
* :func:`build_fmu` — the state-space truck as an FMU with the truck's
  parameters as FMU parameters (the model built on symbolic parameters, the
  static equilibrium solved symbolically), its sources inside and a linux64
  binary compiled with the system C compiler.
"""

from suspension.codegen.c_model import OUTPUTS, GeneratedC, generate_c
from suspension.codegen.compiler import (
    CompilationFailed,
    CompilerNotFound,
    compile_c,
    find_compiler,
)
from suspension.codegen.driver import build_driver, run_driver
from suspension.codegen.fmu import BuiltFMU, build_fmu

__all__ = [
    "OUTPUTS",
    "BuiltFMU",
    "CompilationFailed",
    "CompilerNotFound",
    "GeneratedC",
    "build_driver",
    "build_fmu",
    "compile_c",
    "find_compiler",
    "generate_c",
    "run_driver",
]
