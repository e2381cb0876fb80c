"""Running the command line inside a test, as the bad-input suites do."""

from __future__ import annotations

import time

from scenarios.cli import main


def run_cli(argv) -> tuple[object, str, float]:
    """(exit code, what it raised if not SystemExit, seconds)."""
    start = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    except Exception as exc:  # a traceback: the case fails with what was raised
        return None, f"{type(exc).__name__}: {exc}", time.perf_counter() - start
    return code, "", time.perf_counter() - start


def error_lines(err: str) -> list[str]:
    """The lines of stderr besides argparse's usage block and progress bars."""
    lines, in_usage = [], False
    for line in err.splitlines():
        if line.startswith("usage:"):
            in_usage = True
            continue
        if in_usage and line.startswith(" "):
            continue
        in_usage = False
        line = line.rsplit("\r", 1)[-1]  # what a terminal shows after the progress bar
        if line.strip() and "closed-loop runs" not in line:
            lines.append(line)
    return lines
