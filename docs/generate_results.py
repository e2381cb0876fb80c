"""Run the toolkit's own commands and keep what they wrote for the documentation site.

The site's results and benchmarks pages are made at build time (``docs/hooks.py``)
from the folders this script fills under ``docs/results/data/``: each holds the
files a command wrote (``scorecard.md``, ``summary.md``, the PNGs) or printed
(``stdout.txt``), and ``run.json``: the command, the date, the machine, the
toolkit's version and commit, and the wall time.  No number on those pages is
typed by hand.

Usage (from the repository root, in the project's environment)::

    python docs/generate_results.py            # everything (about 40 minutes on 2 cores)
    python docs/generate_results.py comparison seeds
    python docs/generate_results.py --list

The commands write into ``--work`` (default ``.results-work/``, not kept in
git): a study run again there resumes from the runs it finished.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "results" / "data"
CLI = [sys.executable, "-m", "scenarios.cli"]
SCENARIO_CONTROLLERS = "passive,skyhook,lqr,hinf,lq-preview,mpc,linear-mpc"
OTHER_SCENARIOS = ("iso-c-10", "iso-c-30", "iso-d-20", "iso-e-20", "large-bump", "pothole-15")
# what the site keeps of a command's output folder (per-run files stay out)
KEPT = (".md", ".png", ".csv", ".html")


def _study(name: str) -> list[tuple[str, list[str], str | None]]:
    return [(name, [*CLI, "study", name, "--out", "{work}/" + name], "{work}/" + name)]


def _compare(folder: str, *options: str) -> list[tuple[str, list[str], str | None]]:
    return [(folder, [*CLI, "compare", *options, "--out", "{work}/" + folder], "{work}/" + folder)]


def _benchmark(script: str, *options: str) -> list[tuple[str, list[str], str | None]]:
    return [(script, [sys.executable, f"benchmarks/{script}.py", *options], None)]


#: result name -> the commands that make it: (sub-folder, argv, folder the command wrote)
RESULTS: dict[str, list[tuple[str, list[str], str | None]]] = {
    "comparison": _compare("comparison"),
    "scenarios": [
        step
        for name in OTHER_SCENARIOS
        for step in _compare(
            name,
            "--scenario",
            name,
            "--engine",
            "fixed-step",
            "--controllers",
            SCENARIO_CONTROLLERS,
        )
    ],
    "robustness": _study("robustness"),
    "seeds": _study("seeds-iso-c"),
    "benchmarks": [
        *_benchmark("closed_loop"),
        *_benchmark("realistic_loop"),
        *_benchmark("mpc", "--no-do-mpc"),
        *_benchmark("linear"),
        *_benchmark("simulate"),
        *_benchmark("study"),
        *_benchmark("work_precision", "--plot", "{out}/work_precision.png"),
    ],
}


def machine() -> dict:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
    }


def commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_step(sub: str, argv: list[str], wrote: str | None, out: Path, work: Path) -> dict:
    """Run one command; keep its printed output and the files it wrote in ``out/sub``."""
    target = out / sub if sub != out.name else out
    target.mkdir(parents=True, exist_ok=True)
    argv = [a.format(work=work, out=target) for a in argv]
    print("$", " ".join(argv[1:] if argv[0] == sys.executable else argv), flush=True)
    tic = time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - tic
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        raise SystemExit(f"{sub}: the command failed (exit {done.returncode})")
    (target / "stdout.txt").write_text(done.stdout)
    if wrote is not None:
        for path in Path(wrote.format(work=work)).iterdir():
            if path.is_file() and path.suffix in KEPT:
                shutil.copy2(path, target / path.name)
    shown = [a for a in argv if a != sys.executable]
    if shown[:2] == ["-m", "scenarios.cli"]:
        shown = ["truck-suspension", *shown[2:]]
    shown = [a.replace(str(work) + "/", "").replace(str(target) + "/", "") for a in shown]
    return {"folder": sub, "command": " ".join(shown), "wall_s": round(wall, 1)}


def generate(name: str, work: Path) -> None:
    from suspension import __version__

    out = DATA / name
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    work.mkdir(parents=True, exist_ok=True)
    runs = [run_step(sub, argv, wrote, out, work) for sub, argv, wrote in RESULTS[name]]
    record = {
        "result": name,
        "date": datetime.datetime.now().astimezone().isoformat(timespec="minutes"),
        "machine": machine(),
        "toolkit_version": __version__,
        "commit": commit(),
        "runs": runs,
    }
    (out / "run.json").write_text(json.dumps(record, indent=2) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="*", help=f"some of {', '.join(RESULTS)} (default all)")
    parser.add_argument("--list", action="store_true", help="name the results and stop")
    parser.add_argument(
        "--work",
        type=Path,
        default=ROOT / ".results-work",
        help="folder the commands write into (default .results-work/; studies resume there)",
    )
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(RESULTS))
        return 0
    unknown = sorted(set(args.results) - set(RESULTS))
    if unknown:
        parser.error(f"results: unknown {', '.join(unknown)}; choose from {', '.join(RESULTS)}")
    for name in args.results or list(RESULTS):
        generate(name, args.work.resolve())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
