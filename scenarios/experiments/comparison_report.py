"""The comparison report: the scorecard as CSV and Markdown, and its plots."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scenarios.experiments.compare import scorecard_table, to_records, warnings_for
from scenarios.loop.interrupts import InterruptGuard
from scenarios.loop.runner import ClosedLoopResult
from suspension.metrics import weighted_seat_acceleration, weighted_spectrum
from suspension.output_files import check_output_folder
from suspension.plot_style import finish, new_figure, style_axes
from suspension.tables import write_records_csv

#: Scorecard entries in the bar chart, relative to the reference controller.
BAR_METRICS = (
    ("a_w", "a_w"),
    ("vdv", "VDV"),
    ("tyre_load_rms_rear", "tyre load R"),
    ("tyre_load_rms_front", "tyre load F"),
    ("travel_peak_rear", "travel R"),
    ("travel_peak_front", "travel F"),
)


def markdown_table(runs: dict[str, ClosedLoopResult], reference: str | None = "passive") -> str:
    """The scorecard as a Markdown table."""
    return scorecard_table(runs, reference).markdown()


def plot_comparison(
    runs: dict[str, ClosedLoopResult],
    path: str | Path | None = None,
    window: tuple[float, float] | None = None,
):
    """Seat acceleration, tyre load, deflection, actuator force and the W_k spectrum."""
    fig, _ = new_figure(path, figsize=(13, 10))
    gs = fig.add_gridspec(3, 2)
    axes = [
        fig.add_subplot(gs[0, 0]),
        fig.add_subplot(gs[0, 1]),
        fig.add_subplot(gs[1, 0]),
        fig.add_subplot(gs[1, 1]),
        fig.add_subplot(gs[2, :]),
    ]
    first = next(iter(runs.values())).result
    t0, t1 = window or (first.t[0], first.t[-1])
    for name, run in runs.items():
        res = run.result
        k = (res.t >= t0) & (res.t <= t1)
        axes[0].plot(res.t[k], weighted_seat_acceleration(res)[k], lw=0.8, label=name)
        axes[1].plot(res.t[k], 1e-3 * res["tyre_force_rear"][k], lw=0.8, label=name)
        axes[2].plot(res.t[k], 1e3 * res["x13"][k], lw=0.8, label=name)
        if res.actuator_forces.shape[1]:
            axes[3].plot(res.t[k], 1e-3 * res.actuator_forces[k, 0], lw=0.8, label=name)
        f, P = weighted_spectrum(res, skip=run.skip)
        axes[4].loglog(f[1:], P[1:], lw=1.0, label=f"{name}  a_w = {run.scorecard.a_w:.3f}")
    titles = [
        ("W_k-weighted seat acceleration", "m/s²"),
        ("dynamic rear tyre load", "kN"),
        ("rear suspension deflection x13", "mm"),
        ("rear actuator force", "kN"),
    ]
    for ax, (title, unit) in zip(axes[:4], titles):
        ax.set_title(title)
        ax.set_ylabel(unit)
        ax.set_xlabel("time [s]")
    axes[4].set_title("spectrum of the W_k-weighted seat acceleration")
    axes[4].set_xlabel("frequency [Hz]")
    axes[4].set_ylabel("PSD [(m/s²)²/Hz]")
    axes[4].set_xlim(0.2, 50)
    top = max(line.get_ydata().max() for line in axes[4].get_lines())
    if top > 0:
        axes[4].set_ylim(top * 1e-6, top * 3)
    style_axes(*axes)
    fig.suptitle(first.road_description)
    return finish(fig, path)


def plot_scorecard_bars(
    runs: dict[str, ClosedLoopResult], path: str | Path | None = None, reference: str = "passive"
):
    """Bar chart of the main scores of every controller, relative to ``reference``."""
    ref = runs.get(reference)
    fig, ax = new_figure(path, nrows=1, ncols=1, figsize=(11, 4.5))
    width = 0.8 / len(runs)
    x = np.arange(len(BAR_METRICS))
    for i, (name, run) in enumerate(runs.items()):
        sc = run.scorecard.as_dict()
        base = ref.scorecard.as_dict() if ref else {}
        values = [sc[k] / base[k] if base.get(k) else sc[k] for k, _ in BAR_METRICS]
        # an infeasible run is drawn hatched and says so: its bars are no performance figure
        label, hatch = (f"{name} (infeasible)", "//") if run.infeasible else (name, None)
        ax.bar(x + (i - (len(runs) - 1) / 2) * width, values, width, label=label, hatch=hatch)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x, [label for _, label in BAR_METRICS])
    ax.set_ylabel(f"relative to {reference}" if ref else "value")
    ax.set_title("ride scorecard")
    ax.legend(ncol=len(runs), fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    return finish(fig, path)


class ReportInterrupted(KeyboardInterrupt):
    """Ctrl-C while a report was written: ``written`` files are in place, ``cut`` are not
    (the report says so, in ``scorecard.md`` and ``INCOMPLETE``)."""

    def __init__(self, written: Sequence[str], cut: Sequence[str]) -> None:
        super().__init__(f"report cut short: {', '.join(cut)} not written")
        self.written, self.cut = list(written), list(cut)


class ReportNotWritten(OSError):
    """A report only partly written (a full disk, a folder made read-only): ``written``
    files are in place, ``cut`` are not, and the report says so where it could."""

    def __init__(self, written: Sequence[str], cut: Sequence[str], why: str, out: Path) -> None:
        kept = ", ".join(written) or "nothing"
        super().__init__(
            f"cannot write the report in {out} ({why}): {kept} written, {', '.join(cut)} not"
        )
        self.written, self.cut = list(written), list(cut)


def write_report(
    runs: dict[str, ClosedLoopResult],
    out_dir: str | Path,
    title: str = "",
    reference: str = "passive",
    missing: Sequence[str] = (),
    interrupt: InterruptGuard | None = None,
) -> dict[str, Path]:
    """Write scorecard.csv, scorecard.md, comparison.png and scorecard.png to ``out_dir``.

    The tables go first, then each plot: every piece is written into a fresh
    folder inside ``out_dir`` and moved into place by an atomic rename as it
    is done, under a lock on ``out_dir`` (once two runs writing there at once
    are done, it holds one run's whole report).  Nothing else in ``out_dir``
    is touched.  ``missing`` names controllers that did not finish (an
    interrupted run): the report then says it is incomplete, in
    ``scorecard.md`` and in a file ``INCOMPLETE``.

    Ctrl-C (through ``interrupt``, or a guard of its own) is looked at between
    the pieces: the pieces written stay, the report is marked incomplete with
    the ones cut, and :class:`ReportInterrupted` is raised; an OSError (a full
    disk) does the same with :class:`ReportNotWritten`.  The plots of an older
    report are removed with its tables, never left beside new ones.
    """
    out = check_output_folder(out_dir, "report folder")
    out.mkdir(parents=True, exist_ok=True)
    plots = list(PLOT_FILES) if runs else []
    owned = contextlib.nullcontext(interrupt) if interrupt is not None else InterruptGuard()
    with owned as guard, _folder_lock(out):
        staging = Path(tempfile.mkdtemp(prefix=".report.", dir=out))
        written: list[str] = []
        try:
            _write_tables(runs, staging, title, reference, missing)
            _swap_in(staging, out, TABLE_FILES + tuple(PLOT_FILES))  # old plots go too
            written += [name for name in TABLE_FILES if (out / name).exists()]
            for name in plots:
                guard.check()
                PLOT_FILES[name](runs, staging / name, reference)
                _swap_in(staging, out, (name,))
                written.append(name)
        except (KeyboardInterrupt, OSError) as exc:
            stopped = isinstance(exc, KeyboardInterrupt)
            why = "interrupted" if stopped else f"{exc.strerror or exc}"
            cut = [name for name in plots if name not in written]
            if not written:
                cut = [*TABLE_FILES[:2], *cut]
            with contextlib.suppress(OSError):  # on a full disk even the mark may not fit
                if not written:  # what is there is an older report's
                    (out / INCOMPLETE).write_text(
                        f"{why} before this comparison's report was written: any other "
                        "file here is from an earlier one\n"
                    )
                else:  # the tables are in: they say what is missing
                    _write_tables(runs, staging, title, reference, missing, cut, why)
                    _swap_in(staging, out, TABLE_FILES)
            if stopped:
                raise ReportInterrupted(written, cut) from None
            raise ReportNotWritten(written, cut, why, out) from None
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return {k: out / name for k, name in REPORT_FILES.items() if (out / name).exists()}


#: The files of a report folder, by role.
REPORT_FILES = {
    "csv": "scorecard.csv",
    "markdown": "scorecard.md",
    "comparison": "comparison.png",
    "bars": "scorecard.png",
}
#: The marker of a report that does not hold everything planned.
INCOMPLETE = "INCOMPLETE"
#: The tables of a report (written first, together), with its marker.
TABLE_FILES = (REPORT_FILES["csv"], REPORT_FILES["markdown"], INCOMPLETE)
#: The plots of a report, each drawn by its function of (runs, path, reference).
PLOT_FILES = {
    REPORT_FILES["comparison"]: lambda runs, path, reference: plot_comparison(runs, path),
    REPORT_FILES["bars"]: plot_scorecard_bars,
}


def _write_tables(
    runs, folder: Path, title: str, reference: str, missing, cut=(), why="interrupted"
) -> None:
    write_records_csv(to_records(runs), folder / REPORT_FILES["csv"])
    notes = []
    if missing:
        notes.append(
            f"**Incomplete**: interrupted before {', '.join(missing)} finished; "
            f"{len(runs)} controller(s) below."
        )
    if cut:
        notes.append(f"**Incomplete**: {why} while writing; {', '.join(cut)} not written.")
    if notes:
        lines = [f"not run: {', '.join(missing)}"] if missing else []
        lines += [f"not written ({why}): {', '.join(cut)}"] if cut else []
        (folder / INCOMPLETE).write_text("incomplete; " + "; ".join(lines) + "\n")
    warn = "".join(f"\n- warning: {line}" for line in warnings_for(runs))
    md = (
        (f"# {title}\n\n" if title else "")
        + "".join(note + "\n\n" for note in notes)
        + markdown_table(runs, reference)
        + "\n"
        + (warn + "\n" if warn else "")
    )
    (folder / REPORT_FILES["markdown"]).write_text(md)


@contextlib.contextmanager
def _folder_lock(out: Path):
    """An exclusive lock on the report folder itself: no lock file is left behind.

    A POSIX advisory lock on the folder (Linux and macOS lock directories
    too); no lock elsewhere.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _swap_in(staging: Path, out: Path, names: Sequence[str]) -> None:
    """Move the files ``names`` of ``staging`` into ``out``; drop those it lacks."""
    for name in names:
        new = staging / name
        if new.exists():
            new.chmod(0o666 & ~_umask())
            os.replace(new, out / name)
        elif (out / name).exists():  # e.g. an old INCOMPLETE, or plots of an empty run
            (out / name).unlink()
