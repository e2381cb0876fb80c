"""Finding the C compiler (suspension/codegen/compiler.py): a missing one is one clear line."""

import os

import pytest

from scenarios.cli import main
from suspension.codegen import CompilerNotFound, find_compiler
from suspension.codegen.compiler import compile_c


def test_a_missing_compiler_is_one_clear_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(CompilerNotFound, match=r"\$CC=.*no-such-cc is not an executable"):
        find_compiler()
    out = tmp_path / "c"
    assert main(["codegen", str(out), "--compile"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("truck-suspension: error: CompilerNotFound: ")
    assert "cc, gcc, clang" in err[0] and not out.exists()  # nothing written


@pytest.mark.skipif(os.name != "posix", reason="signals are POSIX")
def test_ctrl_c_of_the_compiler_is_an_interrupt_not_a_failed_build(tmp_path, monkeypatch):
    """The compiler gets the terminal's SIGINT too and dies of it: that is the user's
    interrupt (the MPC must not fall back to its Python path saying the build failed)."""
    from controllers import MPC, MPCSettings
    from controllers.mpc import c_library
    from suspension import TruckModel

    cc = tmp_path / "interrupted-cc"
    cc.write_text("#!/bin/sh\nkill -INT $$\n")
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    with pytest.raises(KeyboardInterrupt, match=r"interrupted while compiling main\.c"):
        compile_c([tmp_path / "main.c"], tmp_path / "main")
    monkeypatch.setenv(c_library.CACHE_ENV, str(tmp_path / "cache"))
    with pytest.raises(KeyboardInterrupt):
        MPC(TruckModel(), None, MPCSettings(horizon=3, degree=1, backend="compiled"))
