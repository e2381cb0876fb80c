"""Building and caching the MPC's C libraries (controllers/mpc/c_library.py): HPIPM's
defaults, no compiler, an unwritable cache, a damaged library.
"""

import warnings

import casadi as ca
import numpy as np
import pytest
from mpc_cases import BUMP, COMPILED, HAS_CC, MIXED

from controllers import MPC, ExactRoad
from controllers.mpc import c_library, compiled_step
from controllers.mpc.c_library import with_hpipm_defaults
from suspension.codegen.compiler import CompilationFailed
from suspension.file_digests import DamagedFileWarning, record_path


def test_hpipm_defaults_are_set_before_casadis_options():
    block = "  p.hpipm_options.mu0 = 100.;\n  p.hpipm_options.mode = 3;\n"
    source = f"void f() {{\n{block}}}\nd_ocp_qp_ipm_solve(&qp, &sol, &arg, &ws);\n"
    fixed = with_hpipm_defaults(source)
    call = "d_ocp_qp_ipm_arg_set_default((enum hpipm_mode) 3, &p.hpipm_options);\n"
    # the defaults of the block's own mode, then CasADi's assignments unchanged
    assert fixed.index(call) < fixed.index(block) and fixed.count("set_default") == 1
    assert (
        "".join(
            line
            for line in fixed.splitlines(True)
            if "set_default" not in line and "defaults first" not in line
        )
        == source
    )
    assert with_hpipm_defaults("no solver here") == "no solver here"
    with pytest.raises(CompilationFailed, match="HPIPM"):
        with_hpipm_defaults("d_ocp_qp_ipm_solve(&qp); /* options elsewhere */")


def test_no_compiler_falls_back_with_one_line(model, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.setenv(c_library.CACHE_ENV, str(tmp_path / "cache"))
    with pytest.warns(UserWarning) as record:
        c = MPC(model, ExactRoad(BUMP, model.wheelbase), COMPILED)
    assert c.backend == "python" and c.build_info is None
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and "no C compiler found" in message
    assert message.endswith("using the Python path")
    with pytest.warns(UserWarning, match="no C compiler found"):
        assert MPC(model, None, MIXED).backend == "python"


def test_an_unwritable_cache_falls_back_with_one_line_naming_it(model, tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(c_library.CACHE_ENV, str(blocker / "mpc"))
    with pytest.warns(UserWarning) as record:
        c = MPC(model, None, COMPILED.replace(horizon=3))
    assert c.backend == "python"
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and c_library.CACHE_ENV in message and str(blocker) in message


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_a_damaged_cached_library_is_built_again(model, cache):
    settings = COMPILED.replace(horizon=3, degree=1)  # small: a quick build
    sqp = MPC(model, None, settings.replace(backend="python")).sqp
    # built, not loaded (a loaded library must not be truncated under the process)
    flags = c_library.link_flags(settings.qp_solver, compiled_step.COMPILED_FLAG)
    info = c_library.build_library([compiled_step.step_function(sqp)], "mpc_step", flags)
    info.path.write_bytes(b"")  # truncated, as an interrupted copy leaves it
    builds = c_library.BUILDS["count"]
    with pytest.warns(DamagedFileWarning, match="building it again"):
        again = MPC(model, None, settings)
    assert again.backend == "compiled" and c_library.BUILDS["count"] == builds + 1
    assert again.build_info.path == info.path and info.path.stat().st_size > 0


def _tiny_functions() -> list[ca.Function]:
    x = ca.SX.sym("x", 2)
    return [ca.Function("tiny_square", [x], [x * x])]


def _one_byte_changed(path, rng):
    data = bytearray(path.read_bytes())
    data[int(rng.integers(len(data)))] ^= 0xFF
    path.write_bytes(bytes(data))


LIBRARY_DAMAGES = {
    "emptied": lambda path, rng: path.write_bytes(b""),
    "cut to its ELF header": lambda path, rng: path.write_bytes(path.read_bytes()[:64]),
    "cut in half": lambda path, rng: path.write_bytes(
        path.read_bytes()[: path.stat().st_size // 2]
    ),
    **{f"one byte changed (seed {k})": _one_byte_changed for k in range(4)},
    "its record removed": lambda path, rng: record_path(path).unlink(),
    "its record garbled": lambda path, rng: record_path(path).write_text("{"),
}


@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
@pytest.mark.parametrize("damage", LIBRARY_DAMAGES)
def test_a_damaged_library_is_built_again_never_loaded(tmp_path, damage):
    """A damaged cache entry — cut short (which dlopen turns into a bus error), any byte
    changed, its record lost — is never loaded: one warning line, a rebuild, a library
    that computes, reused afterwards without a word."""
    flags = c_library.link_flags(None)
    # built, not loaded: a library mapped by this process must not be cut under it
    built = c_library.build_library(_tiny_functions(), "tiny", flags, tmp_path)
    rng = np.random.default_rng(list(LIBRARY_DAMAGES).index(damage))
    LIBRARY_DAMAGES[damage](built.path, rng)
    with pytest.warns(DamagedFileWarning) as record:
        again, (square,) = c_library.build_and_load(_tiny_functions(), "tiny", flags, tmp_path)
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and str(built.path) in message and "building it again" in message
    assert not again.cached and again.path == built.path
    assert np.array_equal(np.asarray(square([3.0, -4.0])).ravel(), [9.0, 16.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert c_library.build_library(_tiny_functions(), "tiny", flags, tmp_path).cached
