"""The ``truck-suspension study`` command: run a study file and write its report."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from scenarios.cli.argument_types import integer_at_least
from scenarios.study.report import case_tables, summary_table, write_study_report
from scenarios.study.runner import EXECUTORS, SchedulerError, Study, StudyInterrupted
from scenarios.study.spec import CASE_COLUMN
from scenarios.study.study_file import available_studies, load_study
from scenarios.study.summary import case_summary, headline, summarize
from suspension.output_files import OutputPathError, cannot_write


def add_parser(sub) -> None:
    """Add the ``study`` command to the command line's sub-parsers."""
    st = sub.add_parser("study", help="run a design study (many closed loops, on Dask)")
    st.add_argument(
        "study", help="a shipped study (" + ", ".join(available_studies()) + ") or a .toml file"
    )
    st.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="study folder: per-run Parquet files, results.parquet, summary.csv, "
        "summary.md, PNGs (default study-<name>); running again resumes",
    )
    st.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="dask",
        help="dask (default: an embedded LocalCluster) or serial (this process)",
    )
    st.add_argument(
        "--workers",
        type=integer_at_least(1),
        default=None,
        help="worker processes of the embedded cluster, at most the core count "
        "(default: one per core)",
    )
    st.add_argument(
        "--force-workers", action="store_true", help="allow --workers beyond the core count"
    )
    st.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on an existing Dask cluster, e.g. tcp://host:8786",
    )
    st.add_argument(
        "--keep-histories",
        action="store_true",
        help="keep every run's time histories too: runs/<key>.histories.parquet (the "
        "table of compare --save-runs; the run's key is in results.parquet)",
    )
    st.add_argument(
        "--retry-failed",
        action="store_true",
        help="run again the runs from before that failed (once their cause is mended); "
        "without it a failed run is kept with its error",
    )
    st.add_argument("--json", action="store_true", help="print one JSON object")
    st.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    spec, study = _study(args)
    try:
        done = study.run(
            executor=args.executor,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.json,
            force_workers=args.force_workers,
        )
    except SchedulerError as exc:
        raise ValueError(f"--scheduler {args.scheduler}: {exc}") from None
    except StudyInterrupted as stop:
        print(
            f"interrupted: {stop.done} of {stop.total} runs kept in {stop.out}; run the "
            "same command again to resume",
            file=sys.stderr,
        )
        return 130
    except OSError as exc:  # a full disk: what finished is on disk, the rest resumes
        return _not_written(exc, study)
    try:
        files = write_study_report(done.results, done.out, spec.description or spec.name)
    except OSError as exc:
        return _not_written(exc, study)
    summary = summarize(done.results)
    # a failed run fails the command (the command-line guide's exit codes)
    status = 1 if done.failed else 0
    if len(done.results) and done.failed == len(done.results):
        print(
            f"every one of the {done.failed} runs failed; the errors are in "
            f"{done.results_path} and {files['summary_md']}",
            file=sys.stderr,
        )
    elif done.failed:  # each controller's first error, not only a count
        failed = done.results[done.results["error"] != ""]
        for name, rows in failed.groupby("controller", sort=False):
            print(
                f"truck-suspension: warning: {len(rows)} run(s) of {name} failed, e.g. "
                f"{rows['error'].iloc[0].splitlines()[0]} (every error: {done.results_path})",
                file=sys.stderr,
            )
    if args.json:
        print(
            json.dumps(
                {
                    "study": spec.name,
                    "runs": len(done.results),
                    "failed": done.failed,
                    "skipped": done.skipped,
                    "wall_s": done.wall_s,
                    "workers": done.workers,
                    "results": str(done.results_path),
                    "files": {k: str(v) for k, v in files.items()},
                    "summary": _json_safe(headline(summary)),
                    "cases": _json_safe(case_summary(done.results).to_dict("records"))
                    if CASE_COLUMN in done.results
                    else None,
                },
                indent=2,
            )
        )
        return status
    print(
        f"study {spec.name}: {len(done.results)} runs ({done.skipped} from before, "
        f"{done.failed} failed) in {done.wall_s:.1f} s on {done.workers} worker(s)"
    )
    if CASE_COLUMN in done.results:
        for heading, table in case_tables(case_summary(done.results)):
            print(f"\n{heading}:\n{table.text()}")
    else:
        print(summary_table(summary).text())
    print("report: " + ", ".join(str(p) for p in files.values()))
    return status


def _not_written(exc: OSError, study: Study) -> int:
    """One line for a study stopped by a file it could not write; exit status 1."""
    todo, kept = study.pending()
    print(
        f"truck-suspension: error: {cannot_write(exc, fallback=study.out)}; "
        f"{kept} of {kept + len(todo)} runs are kept in {study.out}: "
        "make room and run the same command again to resume",
        file=sys.stderr,
    )
    return 1


def _json_safe(value):
    """NaN (no interval from one run) as null: strict JSON has no NaN."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _study(args: argparse.Namespace):
    """The study file's spec and the :class:`Study` the arguments ask for (checked)."""
    if args.workers and args.executor == "serial":
        raise ValueError("--workers sizes the Dask cluster; it cannot go with --executor serial")
    if args.scheduler and args.executor == "serial":
        raise ValueError("--scheduler runs on Dask; it cannot go with --executor serial")
    cores = os.cpu_count() or 1
    if args.workers and args.workers > cores and not args.force_workers:
        raise ValueError(
            f"--workers {args.workers} is more than the {cores} cores of this machine "
            f"(allowed: 1 to {cores}); add --force-workers to start that many"
        )
    if args.scheduler and args.workers:
        raise ValueError(
            "--workers sizes the embedded cluster; an existing cluster (--scheduler) has its own"
        )
    spec = load_study(args.study)
    try:
        study = Study(
            spec,
            args.out if args.out is not None else f"study-{spec.name}",
            keep_histories=args.keep_histories,
            retry_failed=args.retry_failed,
        )
    except OutputPathError as exc:
        raise ValueError(f"--out: {exc}") from None
    return spec, study
