"""The shape of the code: layers, no import circles and lint, checked from the source."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("suspension", "controllers", "scenarios")  # each may use only those before it
#: A module longer than this gets a warning (a look, not a failure).
LONG_MODULE_LINES = 400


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


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the toolkit's modules it imports, anywhere in it (lazy imports too).

    ``from package import name`` counts as an import of ``package.name`` where
    that is a module, else of ``package``.
    """
    modules = {_module_name(p): p for p in _modules()}
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                for alias in node.names:
                    target = f"{source}.{alias.name}"
                    edges.add(target if target in modules else source)
        graph[name] = {e for e in edges if e in modules and e != name}
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                cycles.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def test_no_module_imports_itself_in_a_circle():
    cycles = import_cycles(import_graph())
    assert not cycles, "import circles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_check_sees_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(graph) == [["a", "b", "c"]]


def long_modules() -> list[str]:
    """Modules over :data:`LONG_MODULE_LINES` lines: worth a look (split by concept?),
    never a failure; the suite's summary lists them (tests/conftest.py)."""
    return [
        f"{p.relative_to(ROOT)}: {n} lines"
        for p in _modules()
        if (n := len(p.read_text().splitlines())) > LONG_MODULE_LINES
    ]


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
