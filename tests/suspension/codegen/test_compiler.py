"""Finding the C compiler (suspension/codegen/compiler.py): a missing one is one clear line."""

import pytest

from scenarios.cli import main
from suspension.codegen import CompilerNotFound, find_compiler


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
