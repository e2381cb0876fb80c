"""Every command and the Python example of README.md run as written.

The commands are taken from README.md's ``bash`` blocks.  What a test cannot
repeat inside itself is checked instead of run: creating the virtual
environment and installing into it (``.ci/run`` does exactly that on every
CI run; here the extras named must exist), and the test command itself (it is
this run).  The documentation build runs in ``test_docs.py``.  A closed loop
runs on a short duration (``--t-end 3``), as the issue allows.
"""

from __future__ import annotations

import csv
import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BIN = Path(sys.executable).parent


def blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def commands() -> list[str]:
    found = []
    for block in blocks("bash"):
        for line in block.splitlines():
            line = line.strip()
            if line:
                found.extend(step.strip() for step in line.split("&&"))
    return found


def test_the_readme_is_a_short_front_door():
    assert len(README.splitlines()) < 150
    for words in ("before this", "re-measured", "the issue"):  # no development history
        assert words not in README


def test_the_test_command_is_the_one_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    tests = [c for c in commands() if "pytest" in c]
    assert tests, "README names no test command"
    for command in tests:
        assert command in ci, f"README's {command!r} is not what .ci/run runs"


def test_every_extra_the_readme_installs_exists():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for command in commands():
        match = re.match(r"\.venv/bin/pip install -e (\S+)$", command)
        if match:
            asked = re.findall(r"\[(.*)\]", match.group(1))
            for extra in asked[0].split(",") if asked else []:
                assert extra in extras, f"README installs the extra {extra!r}, pyproject lacks it"


#: Steps a test cannot repeat inside itself, each checked by its own test instead.
NOT_RUN_HERE = ("python3 -m venv", "pip install", "pytest", "mkdocs build", "jupyter lab")


def _runnable() -> list[str]:
    return [c for c in commands() if not any(step in c for step in NOT_RUN_HERE)]


def test_the_docs_command_is_the_build_the_suite_runs():
    (command,) = [c for c in commands() if "mkdocs build" in c]
    assert command == ".venv/bin/python -m mkdocs build --strict"  # test_docs.py: + -d DIR


@pytest.mark.slow
@pytest.mark.parametrize("command", _runnable())
def test_a_readme_command_runs_as_written(command, tmp_path):
    argv = shlex.split(command)
    assert argv[0].startswith(".venv/bin/"), command
    argv[0] = str(BIN / argv[0].removeprefix(".venv/bin/"))
    if argv[1:2] == ["compare"]:
        argv += ["--t-end", "3"]
    done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip(), f"{command} printed nothing"
    if argv[1:2] == ["compare"]:
        out = argv[argv.index("--out") + 1] if "--out" in argv else "report"
        assert (tmp_path / out / "scorecard.md").exists()


@pytest.mark.slow
def test_the_notebook_command_starts_jupyterlab_on_the_notebooks():
    command = next(c for c in commands() if c.startswith(".venv/bin/jupyter"))
    argv = shlex.split(command)
    argv[0] = str(BIN / argv[0].removeprefix(".venv/bin/"))
    env = {**os.environ, "BROWSER": "true", "JUPYTER_CONFIG_DIR": "/nonexistent"}
    # a test server: no browser, a free port; CI runs as root, which Jupyter refuses
    # unless told (a user's own account needs nothing)
    extra = ["--no-browser", "--port=0", "--IdentityProvider.token=t"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        extra.append("--allow-root")
    server = subprocess.Popen([*argv, *extra], cwd=ROOT, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline, seen = time.monotonic() + 120, []
        while time.monotonic() < deadline:
            line = server.stderr.readline()
            seen.append(line)
            if "http://" in line and "lab" in line:
                break
            assert server.poll() is None, "".join(seen)
        else:
            pytest.fail("jupyter lab did not start:\n" + "".join(seen))
        assert any("notebooks" in line for line in seen), "".join(seen)
    finally:
        server.terminate()
        server.wait(timeout=30)


@pytest.mark.slow
def test_the_python_example_runs(tmp_path):
    (example,) = blocks("python")
    assert len(example.strip().splitlines()) <= 12
    done = subprocess.run(
        [sys.executable, "-c", example], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    printed = done.stdout.split()
    assert abs(float(printed[0]) + 68000.7009) < 1e-3  # λ at rest, the reference page's


def test_the_results_table_is_the_result_file_it_names():
    table = README.split("<!-- results:")[1].split("\n\n")[0]
    rows = [line for line in table.splitlines() if line.startswith("|")][2:]
    with open(ROOT / "docs/results/data/comparison/scorecard.csv") as fh:
        record = {row["controller"]: row for row in csv.DictReader(fh)}
    assert len(rows) == len(record)
    for line in rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        written = record[cells[0]]
        a_w, passive = float(written["a_w_m_s2"]), float(record["passive"]["a_w_m_s2"])
        assert abs(float(cells[1]) - a_w) < 6e-5, cells
        change = float(cells[2].replace("%", "").replace("−", "-"))
        assert abs(change - 100 * (a_w / passive - 1)) < 0.51, cells


def test_the_worst_cases_are_the_robustness_studys_own():
    block = README.split("<!-- robustness:")[1].split("\n\n")[0]
    rows = [line for line in block.splitlines() if line.startswith("|")][2:]
    with open(ROOT / "docs/results/data/robustness/summary.csv") as fh:
        records = list(csv.DictReader(fh))
    controllers = {r["controller"] for r in records} - {"passive"}
    assert sorted(c.strip("| ").split(" |")[0] for c in rows) == sorted(controllers)
    for line in rows:
        name, a_w, a_w_case, tyre, tyre_case = (c.strip() for c in line.strip("|").split("|"))
        mine = [r for r in records if r["controller"] == name]
        worst = max(mine, key=lambda r: float(r["a_w_change_pct"]))
        assert worst["case"] == a_w_case, line
        assert abs(float(a_w.rstrip(" %")) - float(worst["a_w_change_pct"])) < 0.051, line
        worst = max(mine, key=lambda r: float(r["tyre_change_pct"]))
        assert worst["case"] == tyre_case, line
        assert abs(float(tyre.rstrip(" %")) - float(worst["tyre_change_pct"])) < 0.051, line
    # the sentence above the table
    assert sum(int(r["infeasible_runs"]) for r in records) == 0
    most = max(float(r["saturated_pct"]) for r in records)
    assert f"none past {most:.1f} % at the" in " ".join(README.split())
