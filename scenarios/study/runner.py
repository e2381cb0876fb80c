"""Running a study: serially or on Dask, resumable, every finished run kept.

Each finished run is written at once as its own small Parquet file under
``<out>/runs/`` (named by the run's key), so a study interrupted or crashed
loses nothing that finished, and running it again skips what is there.  At
the end the runs of the study are gathered into ``<out>/results.parquet``.

By default the study starts an embedded Dask ``LocalCluster`` (one worker
process per core, one thread each) and stops it at the end; ``scheduler``
runs the same study on an existing cluster, ``executor="serial"`` in this
process (for debugging).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from scenarios.loop.interrupts import InterruptGuard
from scenarios.study.spec import StudySpec
from scenarios.study.worker import run_task
from suspension.output_files import check_output_folder

EXECUTORS = ("dask", "serial")


class SchedulerError(ValueError):
    """The Dask scheduler given cannot be reached."""


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study; the finished runs are on disk (``done`` of ``total``)."""

    def __init__(self, done: int, total: int, out: Path) -> None:
        super().__init__(f"interrupted after {done} of {total} runs")
        self.done, self.total, self.out = done, total, out


@dataclass
class StudyRun:
    """What a study run did: its rows, where they are, how long it took."""

    spec: StudySpec
    results: pd.DataFrame
    out: Path
    wall_s: float
    workers: int
    skipped: int

    @property
    def failed(self) -> int:
        """Runs that ended in an error."""
        return int((self.results["error"] != "").sum())

    @property
    def results_path(self) -> Path:
        return self.out / "results.parquet"

    def write_report(self, title: str | None = None) -> dict[str, Path]:
        """summary.csv, summary.md and the pictures in the study folder (as ``study`` does)."""
        from scenarios.study.report import write_study_report

        return write_study_report(
            self.results, self.out, title or self.spec.description or self.spec.name
        )


#: The file naming the study a folder holds.
OWNER_FILE = "study.json"


class Study:
    """A study to run (see :mod:`scenarios.study.spec` for what it is).

    Parameters
    ----------
    spec : StudySpec
        The study.
    out : str or Path
        Its folder: per-run Parquet files, the gathered results, the report.
    """

    def __init__(self, spec: StudySpec, out: str | Path) -> None:
        self.spec = spec
        self.out = check_output_folder(out, "study folder")
        self.parts = self.out / "runs"

    def pending(self) -> tuple[list[dict], int]:
        """The tasks still to run, and how many already have a result."""
        tasks = list({t["key"]: t for t in reversed(self.spec.tasks())}.values())[::-1]
        done = {p.stem for p in self.parts.glob("*.parquet")} if self.parts.exists() else set()
        todo = [t for t in tasks if t["key"] not in done]
        return todo, len(tasks) - len(todo)

    def run(
        self,
        *,
        executor: str = "dask",
        workers: int | None = None,
        scheduler: str | None = None,
        client=None,
        progress: bool = True,
        force_workers: bool = False,
    ) -> StudyRun:
        """Run every task that has no result yet; returns the gathered results.

        ``workers`` (processes of the embedded cluster, default one per core)
        may be at most the machine's core count: more only slow the study
        down and cost memory, unless ``force_workers``.

        Raises
        ------
        StudyInterrupted
            On Ctrl-C, after keeping every finished run.
        """
        if executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
        if workers is not None and not (isinstance(workers, int) and workers >= 1):
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        cores = os.cpu_count() or 1
        if workers is not None and workers > cores and not force_workers:
            raise ValueError(
                f"workers = {workers} is more than the {cores} cores of this machine "
                f"(allowed: 1 to {cores}); more worker processes only cost memory — "
                "force_workers=True (--force-workers) starts them anyway"
            )
        self._claim_folder()
        todo, skipped = self.pending()
        tic = time.perf_counter()
        bar = tqdm(
            total=len(todo) + skipped,
            initial=skipped,
            desc=f"study {self.spec.name}",
            unit="run",
            disable=not progress,
        )
        n_workers = 1
        try:
            with InterruptGuard() as guard:
                if executor == "serial" or not todo:
                    for task in todo:
                        guard.check()
                        self._keep(run_task(task), bar)
                else:
                    with _dask_client(client, scheduler, workers) as dask_client:
                        n_workers = max(len(dask_client.scheduler_info()["workers"]), 1)
                        self._run_on_dask(dask_client, todo, bar, guard)
        except KeyboardInterrupt:
            keys = {t["key"] for t in self.spec.tasks()}
            done = sum((self.parts / f"{k}.parquet").exists() for k in keys)
            raise StudyInterrupted(done, len(todo) + skipped, self.out) from None
        finally:
            bar.close()
        results = self.gather()
        return StudyRun(self.spec, results, self.out, time.perf_counter() - tic, n_workers, skipped)

    def _run_on_dask(self, client, todo: list[dict], bar, guard: InterruptGuard) -> None:
        from distributed import wait

        futures = client.map(run_task, todo, pure=False)
        pending = set(futures)
        try:
            while pending:
                guard.check()  # Ctrl-C is looked at twice a second, not only between runs
                try:
                    done, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                for future in done:
                    self._keep(future.result(), bar)
        finally:
            client.cancel(list(pending))

    def _claim_folder(self) -> None:
        """The folder belongs to one study (``study.json`` names it): another one's folder
        is refused before anything runs; this study's is resumed."""
        marker = self.out / OWNER_FILE
        if marker.exists():
            try:
                owner = json.loads(marker.read_text(encoding="utf-8")).get("study")
            except (ValueError, AttributeError, OSError):
                owner = None
            if owner != self.spec.name:
                raise ValueError(
                    f"study folder {str(self.out)!r} holds the study {owner!r}, not "
                    f"{self.spec.name!r}: give this study a folder of its own (--out DIR), "
                    "or delete that one to run it there"
                )
            return
        self.out.mkdir(parents=True, exist_ok=True)
        marker.write_text(json.dumps({"study": self.spec.name}) + "\n", encoding="utf-8")

    def _keep(self, row: dict, bar) -> None:
        """Write one finished run at once (atomically), and count it."""
        self.parts.mkdir(parents=True, exist_ok=True)
        path = self.parts / f"{row['key']}.parquet"
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        pd.DataFrame([row]).to_parquet(tmp, index=False)
        os.replace(tmp, path)
        bar.update()

    def gather(self) -> pd.DataFrame:
        """The study's rows (in task order) from the per-run files; writes results.parquet.

        A run shared by several tasks (see :meth:`StudySpec.tasks`) gives each
        of them a row, with that task's own point.
        """
        frames = []
        for task in self.spec.tasks():
            path = self.parts / f"{task['key']}.parquet"
            if path.exists():
                frame = pd.read_parquet(path)
                for axis, value in task["point"].items():
                    frame[axis] = value
                frames.append(frame)
        results = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        self.out.mkdir(parents=True, exist_ok=True)
        tmp = self.out / f".results.{os.getpid()}.tmp"
        results.to_parquet(tmp, index=False)
        os.replace(tmp, self.out / "results.parquet")
        return results


@contextlib.contextmanager
def _dask_client(client, scheduler: str | None, workers: int | None):
    """The given client, one for ``scheduler``, or an embedded LocalCluster."""
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            c = Client(scheduler)
        except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
            raise SchedulerError(f"cannot connect: {exc}") from None
        with c:
            yield c
        return
    n = workers or os.cpu_count() or 1
    # quiet: the progress bar says what happens; worker logs would drown it
    for name in (
        "distributed",
        "distributed.worker",
        "distributed.scheduler",
        "distributed.nanny",
        "distributed.core",
    ):
        logging.getLogger(name).setLevel(logging.ERROR)
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c
