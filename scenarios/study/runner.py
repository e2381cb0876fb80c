"""Running a study: serially or on Dask, resumable, every finished run kept.

Each finished run is written at once as its own small Parquet file under
``<out>/runs/`` (named by the run's key), so a study interrupted or crashed
loses nothing that finished, and running it again skips what is there.  Its
size and SHA-256 go to ``runs/digests.jsonl`` as it is written: a run file
that does not match (truncated, corrupted, never finished) is run again, with
one warning, never read as a result.  At the end the runs of the study are
gathered into ``<out>/results.parquet``.

By default the study starts an embedded Dask ``LocalCluster`` (one worker
process per core, one thread each) and stops it at the end; ``scheduler``
runs the same study on an existing cluster, ``executor="serial"`` in this
process (for debugging).
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from scenarios.loop.interrupts import InterruptGuard
from scenarios.study.spec import StudySpec
from scenarios.study.worker import run_task
from suspension.file_digests import NO_RECORD, DamagedFileWarning, Digest
from suspension.output_files import check_output_folder, whole_file

EXECUTORS = ("dask", "serial")


class SchedulerError(ValueError):
    """The Dask scheduler given cannot be reached."""


class StudyRunWarning(UserWarning):
    """A warning one of the study's runs raised (in a worker), relayed once per study;
    or what a study found in its folder."""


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


#: Seconds to wait for a Dask scheduler given by address.
SCHEDULER_TIMEOUT = 10.0
#: The file naming the study a folder holds.
OWNER_FILE = "study.json"
#: The size and checksum of every run file, one JSON line per file written.
DIGESTS_FILE = "digests.jsonl"


def histories_path(out: str | Path, key: str) -> Path:
    """Where a study in ``out`` keeps the time histories of run ``key``."""
    return Path(out) / "runs" / f"{key}.histories.parquet"


class Study:
    """A study to run (see :mod:`scenarios.study.spec` for what it is).

    Parameters
    ----------
    spec : StudySpec
        The study.
    out : str or Path
        Its folder: per-run Parquet files, the gathered results, the report.
    keep_histories : bool
        Keep every run's time histories too, one Parquet file per run in
        ``runs/`` (:func:`histories_path`; the table of ``compare --save-runs``).
        A run from before without its histories is run again.
    retry_failed : bool
        Run again the runs from before that failed (their row holds an error):
        once their cause is mended (a compiler installed, a design fixed).
    """

    def __init__(
        self,
        spec: StudySpec,
        out: str | Path,
        *,
        keep_histories: bool = False,
        retry_failed: bool = False,
    ) -> None:
        self.spec = spec
        self.out = check_output_folder(out, "study folder")
        self.parts = self.out / "runs"
        self.keep_histories = bool(keep_histories)
        self.retry_failed = bool(retry_failed)
        self._tasks: list[dict] | None = None
        self._relayed: set[str] = set()

    def tasks(self) -> list[dict]:
        """The study's tasks (:meth:`StudySpec.tasks`), made once: 100 000 keys take seconds."""
        if self._tasks is None:
            self._tasks = self.spec.tasks()
            if self.keep_histories:  # the worker writes them (same machine, or shared disk)
                for task in self._tasks:
                    task["histories"] = str(histories_path(self.out, task["key"]))
        return self._tasks

    def pending(self) -> tuple[list[dict], int]:
        """The tasks still to run, and how many already have a result.

        A run file counts as a result when its size is the one recorded as it
        was written (the checksum is checked when it is read, :meth:`gather`).
        """
        return self._pending(self._scan()[0])

    def _pending(self, done: set[str]) -> tuple[list[dict], int]:
        """:meth:`pending` given the keys with a result."""
        tasks = list({t["key"]: t for t in reversed(self.tasks())}.values())[::-1]
        if self.keep_histories:  # a run kept without its histories is run again
            done = {k for k in done if histories_path(self.out, k).exists()}
        if self.retry_failed:
            done = {k for k in done if not self._failed(k)}
        todo = [t for t in tasks if t["key"] not in done]
        return todo, len(tasks) - len(todo)

    def _failed(self, key: str) -> bool:
        """Whether the kept run ``key`` failed (its row holds an error)."""
        try:
            error = pd.read_parquet(self.parts / f"{key}.parquet", columns=["error"])["error"]
        except Exception:  # unreadable: gather() finds it damaged and it runs again
            return False
        return bool(error.fillna("").astype(str).str.len().gt(0).any())

    def _scan(self) -> tuple[set[str], dict[str, str]]:
        """The keys of the run files that match their record, and why the others do not."""
        recorded = self._digests()
        done, damaged = set(), {}
        if not self.parts.exists():
            return done, damaged
        with os.scandir(self.parts) as entries:
            for entry in entries:
                key, _, suffix = entry.name.partition(".")
                if suffix != "parquet":
                    continue
                digest, size = recorded.get(key), entry.stat().st_size
                if digest is None:
                    damaged[key] = NO_RECORD
                elif size != digest.size:
                    damaged[key] = f"{size} bytes where {digest.size} were written"
                else:
                    done.add(key)
        return done, damaged

    def _digests(self) -> dict[str, Digest]:
        """The recorded digest of each run file (the last one written for a key)."""
        path = self.parts / DIGESTS_FILE
        out: dict[str, Digest] = {}
        if not path.exists():
            return out
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            try:  # a line cut short by a crash is no record
                entry = json.loads(line)
                out[entry["key"]] = Digest(int(entry["size"]), str(entry["sha256"]))
            except (ValueError, KeyError, TypeError):
                continue
        return out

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
        if self.keep_histories:  # the workers write there
            self.parts.mkdir(parents=True, exist_ok=True)
        tic = time.perf_counter()
        # the bar first: a large study's keys and files take seconds to go through
        bar = tqdm(
            total=len(self.spec.points()) * len(self.spec.controllers),
            desc=f"study {self.spec.name}",
            unit="run",
            disable=not progress,
        )
        done, damaged = self._scan()  # the folder gone through once
        _warn_damaged(self.parts, damaged)
        todo, skipped = self._pending(done)
        bar.reset(total=len(todo) + skipped)
        bar.update(skipped)
        n_workers = 1
        try:
            with InterruptGuard() as guard:
                for attempt in range(2):  # a second time for files found damaged
                    n_workers = self._run_tasks(
                        todo, executor, workers, scheduler, client, bar, guard
                    )
                    results, damaged = self._gather()
                    if not damaged or attempt:
                        break
                    todo = [t for t in self.pending()[0] if t["key"] in damaged]
                    skipped -= len(damaged)
                    bar.total += len(todo)
        except KeyboardInterrupt:
            total = len({t["key"] for t in self.tasks()})
            raise StudyInterrupted(total - len(self.pending()[0]), total, self.out) from None
        finally:
            bar.close()
        return StudyRun(self.spec, results, self.out, time.perf_counter() - tic, n_workers, skipped)

    def _run_tasks(self, todo, executor, workers, scheduler, client, bar, guard) -> int:
        """Run ``todo``, keeping each run as it finishes; the number of workers used."""
        if executor == "serial" or not todo:
            for task in todo:
                guard.check()
                self._keep(run_task(task), bar)
            return 1
        with _dask_client(client, scheduler, workers) as dask_client:
            n_workers = max(len(dask_client.scheduler_info()["workers"]), 1)
            self._run_on_dask(dask_client, todo, bar, guard)
        return n_workers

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
        settings = self.spec.base_hash()
        if marker.exists():
            try:
                held = json.loads(marker.read_text(encoding="utf-8"))
                owner = held.get("study")
            except (ValueError, AttributeError, OSError):
                owner = None
            if not isinstance(owner, str):
                raise ValueError(
                    f"study folder {str(self.out)!r} has a {OWNER_FILE} that names no study "
                    "(damaged or not this toolkit's): give this study a folder of its own "
                    f"(--out DIR), or delete {OWNER_FILE} there to run it in that folder"
                )
            if owner != self.spec.name:
                raise ValueError(
                    f"study folder {str(self.out)!r} holds the study {owner!r}, not "
                    f"{self.spec.name!r}: give this study a folder of its own (--out DIR), "
                    "or delete that one to run it there"
                )
            if held.get("settings", settings) == settings:
                return
            # the same name, another base scenario or [run] table: its runs have other
            # keys, so none is mixed in; said, as the report will be this study's alone
            warnings.warn(
                f"study folder {str(self.out)!r} held the study {owner!r} with another "
                "scenario or [run] table: its runs stay in runs/ but are no part of this "
                "study's results, and its report is replaced",
                StudyRunWarning,
                stacklevel=3,
            )
        self.out.mkdir(parents=True, exist_ok=True)
        marker.write_text(
            json.dumps({"study": self.spec.name, "settings": settings}) + "\n", encoding="utf-8"
        )

    def _keep(self, row: dict, bar) -> None:
        """Write one finished run at once (atomically), record its digest, and count it."""
        self.parts.mkdir(parents=True, exist_ok=True)
        path = self.parts / f"{row['key']}.parquet"
        buffer = io.BytesIO()
        pd.DataFrame([row]).to_parquet(buffer, index=False)
        data = buffer.getvalue()
        with whole_file(path) as partial:
            partial.write_bytes(data)
        digest = Digest.of_bytes(data)
        entry = {"key": row["key"], "size": digest.size, "sha256": digest.sha256}
        line = (json.dumps(entry) + "\n").encode()
        # one short line per append: another process appending at once cannot cut into it
        with open(self.parts / DIGESTS_FILE, "a+b") as f:
            if f.tell() and (f.seek(-1, os.SEEK_END), f.read(1))[1] != b"\n":
                line = b"\n" + line  # after a line a crash cut short, not onto it
            f.write(line)
        bar.update()
        self._relay(row)

    def _relay(self, row: dict) -> None:
        """Each warning a run raised, once per study, as one line naming the run."""
        for line in filter(None, str(row.get("warnings") or "").split("\n")):
            if line not in self._relayed:
                self._relayed.add(line)
                category, _, message = line.partition(": ")
                warnings.warn(
                    f"{row['controller']} run ({category}): {message} — said once per study; "
                    "each run's warnings are in the results' warnings column",
                    StudyRunWarning,
                    stacklevel=2,
                )

    def gather(self) -> pd.DataFrame:
        """The study's rows (in task order) from the per-run files; writes results.parquet.

        A run shared by several tasks (see :meth:`StudySpec.tasks`) gives each
        of them a row, with that task's own point.  A run file that fails its
        checksum is left out (:meth:`run` runs it again).
        """
        return self._gather()[0]

    def _gather(self) -> tuple[pd.DataFrame, set[str]]:
        """:meth:`gather`, and the keys of the damaged run files it removed."""
        frames, damaged, read = [], {}, {}
        recorded = self._digests()
        for task in self.tasks():
            key = task["key"]
            if key not in read:
                read[key], why = self._read_run(key, recorded.get(key))
                if why is not None:
                    damaged[key] = why
            if read[key] is not None:
                frame = read[key].copy()
                for axis, value in task["point"].items():
                    frame[axis] = value
                frames.append(frame)
        results = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        self.out.mkdir(parents=True, exist_ok=True)
        tmp = self.out / f".results.{os.getpid()}.tmp"
        results.to_parquet(tmp, index=False)
        os.replace(tmp, self.out / "results.parquet")
        _warn_damaged(self.parts, damaged)
        return results, set(damaged)

    def _read_run(self, key: str, digest: Digest | None) -> tuple[pd.DataFrame | None, str | None]:
        """One run's row from its file (None if there is none or it is damaged), and
        why it is damaged (then it is removed), or None."""
        path = self.parts / f"{key}.parquet"
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return None, None
        why = NO_RECORD if digest is None else digest.problem_with(data)
        if why is None:
            try:
                return pd.read_parquet(io.BytesIO(data)), None
            except Exception as exc:  # recorded as written, yet unreadable: run it again too
                why = f"it cannot be read ({type(exc).__name__})"
        path.unlink(missing_ok=True)
        return None, why


def _warn_damaged(folder: Path, damaged: dict[str, str]) -> None:
    """One warning line for the damaged run files found, which are run again."""
    if not damaged:
        return
    key, why = next(iter(damaged.items()))
    more = f" and {len(damaged) - 1} more" if len(damaged) > 1 else ""
    warnings.warn(
        f"{len(damaged)} study run file(s) in {folder} failed their check "
        f"({key}.parquet: {why}{more}): running them again",
        DamagedFileWarning,
        stacklevel=3,
    )


#: The variable Dask's nanny sets in its workers before they start.
_TRIM = "MALLOC_TRIM_THRESHOLD_"


@contextlib.contextmanager
def _glibcs_adaptive_allocator():
    """Worker processes started in here keep glibc's adaptive mmap threshold.

    Dask's nanny sets MALLOC_TRIM_THRESHOLD_ in its workers, which turns that
    threshold off: every large NumPy array is then mapped and faulted in anew,
    and a 10 s run took 1.5 times as long in a worker as in this process.  The
    nanny also leaves it in this process's environment (where the workers
    would inherit it): Dask's own value found there is taken out while the
    cluster runs, and put back; a value of the user's is left alone.
    """
    import dask

    default = dask.config.get(f"distributed.nanny.pre-spawn-environ.{_TRIM}", None)
    leaked = default is not None and os.environ.get(_TRIM) == str(default)
    saved = os.environ.pop(_TRIM) if leaked else None
    try:
        with dask.config.set({f"distributed.nanny.pre-spawn-environ.{_TRIM}": None}):
            yield
    finally:
        if saved is not None:
            os.environ[_TRIM] = saved


@contextlib.contextmanager
def _dask_client(client, scheduler: str | None, workers: int | None):
    """The given client, one for ``scheduler``, or an embedded LocalCluster."""
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        import dask

        # a refused or silent address is said in seconds, not after Dask's 30 s (a
        # shorter connect timeout in Dask's own configuration is kept)
        configured = dask.utils.parse_timedelta(
            dask.config.get("distributed.comm.timeouts.connect", "30s")
        )
        try:
            c = Client(scheduler, timeout=min(SCHEDULER_TIMEOUT, configured))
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
        _glibcs_adaptive_allocator(),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            # a free port: None still asks for 8787 and warns when another cluster has it
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c
