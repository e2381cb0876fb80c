"""The shape of the code: layers, sizes and lint, checked from the source."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("suspension", "controllers", "scenarios")  # each may use only those before it
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
#: Functions allowed to be longer, and why.
LONG_FUNCTIONS = {
    "scenarios/cli/parser.py:build_parser": "one argparse declaration per option of every command",
    "tests/oracle.py:__call__": "the independent NumPy transcription, one line per "
    "equation of the reference page",
}


def _modules():
    for layer in LAYERS:
        yield from sorted((ROOT / layer).rglob("*.py"))


def _imported_packages(path: Path) -> set[str]:
    """Top-level packages a module imports, anywhere in it (lazy imports too)."""
    tree = ast.parse(path.read_text())
    package = path.relative_to(ROOT).parts[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            found.add(package if node.level else (node.module or "").split(".")[0])
    return found


@pytest.mark.parametrize("path", list(_modules()), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_run_one_way(path):
    layer = LAYERS.index(path.relative_to(ROOT).parts[0])
    upward = _imported_packages(path) & set(LAYERS[layer + 1 :])
    assert not upward, f"{path.relative_to(ROOT)} imports {sorted(upward)} from a layer above"


def test_the_import_check_sees_a_violation(tmp_path):
    # the check itself must be able to fail: a lazy upward import inside a function
    fake = ROOT / "suspension" / "_probe_for_test.py"
    try:
        fake.write_text("def f():\n    from scenarios.cli import main\n    return main\n")
        assert "scenarios" in _imported_packages(fake)
    finally:
        fake.unlink()


def _code_lines(node: ast.AST) -> int:
    """Lines of a function without its docstring."""
    lines = node.end_lineno - node.lineno + 1
    body = node.body
    if (
        body
        and isinstance(body[0], ast.Expr)
        and isinstance(body[0].value, ast.Constant)
        and isinstance(body[0].value.value, str)
    ):
        lines -= body[0].end_lineno - body[0].lineno + 1
    return lines


def test_modules_and_functions_stay_small():
    too_long = []
    for path in _modules():
        rel = str(path.relative_to(ROOT))
        n = len(path.read_text().splitlines())
        if n > MAX_MODULE_LINES:
            too_long.append(f"{rel}: {n} lines")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                key = f"{rel}:{node.name}"
                if _code_lines(node) > MAX_FUNCTION_LINES and key not in LONG_FUNCTIONS:
                    too_long.append(f"{key}: {_code_lines(node)} lines")
    assert not too_long, "\n".join(too_long)


@pytest.mark.parametrize(
    "command", [["check"], ["format", "--check"]], ids=["ruff check", "ruff format"]
)
def test_ruff_is_clean_on_the_whole_tree(command):
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", *command, str(ROOT)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
