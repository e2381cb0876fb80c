"""Bad and edge inputs for design studies and the closed-loop engines, and what must happen.

Tables, each a list of ``pytest.param`` rows with a readable id:

* ``SPEC_CASES``: ``(study file contents, fragments)``.  ``load_study`` must raise
  ``StudyError`` naming the file and the key (and the value where it helps), within
  ``FAST`` seconds; ``truck-suspension study bad.toml`` must exit with status 2 and one
  error line saying the same, without a traceback and without having run anything
  (no ``runs/`` folder).  Values a run would only trip over later (``road.speed = [-1]``,
  ``truck.m7 = [0]``, ``road.class = ["Z"]``, strings for numbers, a duration beyond the
  output-point limit …) are in this table on purpose: every one of them can be checked
  when the study is loaded, in microseconds, by the same validators the runs use, and a
  user who starts a study of thousands of runs on a cluster should hear about a typo
  at once, not find a results table of failed rows.
* ``HUGE_CASES``: studies whose size must be refused from arithmetic (the product of the
  axis lengths), not by first building every point.  They run under a cap on the
  address space so that a toolkit that does build them fails with ``MemoryError``
  instead of swapping the machine.
* ``CLI_CASES``: ``(argv, fragments)`` for ``study`` and ``compare --engine`` options.
* ``ENGINE_CASES``: ``(keyword arguments, exception type, fragments)`` for
  ``run_closed_loop`` with the fixed-step and adaptive engines.

The tests at the end pin down what happens to failures that *can* only show when a run
executes (a truck so heavy the integration diverges): one failed row with a clear error,
the study goes on; a study in which every run failed must say so and exit non-zero, not
crash in its summary.  They also pin down the fallback for bad values that slip past
the load checks (a ``StudySpec`` built in Python): a failed row naming the parameter.
Every study that actually runs is tiny: one controller, one or two points, 1 s, serial.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import sys
import time

import pytest
from cli_run import error_lines, run_cli

import controllers
from scenarios import run_closed_loop
from scenarios.study import Study, StudyError, StudySpec, load_study
from scenarios.study.spec import Axis
from suspension import FlatRoad, Simulator, TruckModel
from suspension.simulation.fixed_step import FixedStepEngine

#: Every bad input must be refused within this many seconds.
FAST = 3.0
MAX_OUTPUT_S = 10_000  # 5e6 output points at 2 ms: the longest run

_HEAD = 'scenario = "iso-c-20"\ncontrollers = ["passive"]\n'


def _study(
    axes: str = '"road.seed" = [0]',
    run: str | None = "duration = 1.0",
    sampling: str | None = None,
    head: str = _HEAD,
) -> str:
    """A tiny study file: ``head``, then [run], [axes] and [sampling] with these lines."""
    text = head
    if run is not None:
        text += f"[run]\n{run}\n"
    if axes is not None:
        text += f"[axes]\n{axes}\n"
    if sampling is not None:
        text += f"[sampling]\n{sampling}\n"
    return text


def _lhs(axes: str, sampling: str = 'method = "lhs"\nsamples = 4') -> str:
    return _study(axes=axes, sampling=sampling)


def _fragments(fragments) -> tuple[str, ...]:
    return (fragments,) if isinstance(fragments, str) else tuple(fragments)


def _assert_refused(code, raised, seconds, err, fragments, tmp_path) -> None:
    """Exit 2, one error line naming every fragment, no traceback, quickly."""
    assert not raised, f"traceback instead of exit 2: {raised}\nstderr: {err!r}"
    assert code == 2, f"exit status {code!r}, stderr: {err!r}"
    assert "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 1, f"expected one error line on stderr, got {lines!r}"
    for fragment in _fragments(fragments):
        fragment = fragment.replace("{tmp}", str(tmp_path))
        assert fragment in lines[0], f"{fragment!r} not named in {lines[0]!r}"
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


# --------------------------------------------------------------------------------------
# Study files
# --------------------------------------------------------------------------------------

SPEC_CASES = [
    # the file itself
    pytest.param(b'scenario = "iso-c-20"\ndescription = "\xff\xfe"\n', "UTF-8", id="not-utf8"),
    pytest.param('scenario = "iso-c-20\n[axes]\n', "TOML", id="invalid-toml"),
    pytest.param(
        _study(axes='"road.seed" = [0]\n"road.seed" = [1]'), "TOML", id="axis-given-twice"
    ),
    pytest.param("", "[axes]", id="empty-file"),
    pytest.param('[road]\ntype = "iso"\nclass = "C"\nspeed = 20.0\n', "road", id="a-scenario-file"),
    # top level
    pytest.param(
        _study(head=_HEAD + 'axis = { "road.seed" = [1] }\n'), "axis", id="unknown-top-key-axis"
    ),
    pytest.param("Controllers = ['lqr']\n" + _study(), "Controllers", id="unknown-top-key-case"),
    pytest.param(
        _study(head='scenario = "iso-x-99"\ncontrollers = ["passive"]\n'),
        ("scenario", "iso-x-99"),
        id="scenario-unknown-name",
    ),
    pytest.param(
        _study(head='scenario = "{tmp}/missing.toml"\ncontrollers = ["passive"]\n'),
        ("scenario", "{tmp}/missing.toml"),
        id="scenario-file-missing",
    ),
    pytest.param(
        _study(head='scenario = 5\ncontrollers = ["passive"]\n'),
        ("scenario", "5"),
        id="scenario-not-a-string",
    ),
    pytest.param(
        _study(head='scenario = "iso-c-20"\ncontrollers = "lqr"\n'),
        ("controllers", "'lqr'"),
        id="controllers-not-a-list",
    ),
    pytest.param(
        _study(head='scenario = "iso-c-20"\ncontrollers = []\n'),
        "controllers",
        id="controllers-empty",
    ),
    pytest.param(
        _study(head='scenario = "iso-c-20"\ncontrollers = ["lqr", "passive", "lqr"]\n'),
        ("controllers", "lqr"),
        id="controllers-duplicated",
    ),
    pytest.param(
        _study(head='scenario = "iso-c-20"\ncontrollers = ["pid"]\n'),
        ("controllers", "pid"),
        id="controllers-unknown-name",
    ),
    pytest.param(
        _study(head='scenario = "iso-c-20"\ncontrollers = ["passive"]\ndescription = 5\n'),
        "description",
        id="description-not-a-string",
    ),
    # [run]
    pytest.param(
        _study(run='engine = "fixed_step"'), ("run.engine", "fixed_step"), id="engine-typo"
    ),
    pytest.param(_study(run='engine = "Adaptive"'), ("run.engine", "Adaptive"), id="engine-case"),
    pytest.param(_study(run="engine = 4"), "run.engine", id="engine-not-a-string"),
    pytest.param(_study(run="duration = 0"), "run.duration", id="duration-0"),
    pytest.param(_study(run="duration = -1.0"), "run.duration", id="duration-negative"),
    pytest.param(_study(run="duration = nan"), "run.duration", id="duration-nan"),
    pytest.param(_study(run='duration = "20"'), "run.duration", id="duration-string"),
    pytest.param(
        _study(run="duration = 1e9"), ("run.duration", str(MAX_OUTPUT_S)), id="duration-1e9"
    ),
    pytest.param(
        _study(run=f"duration = {MAX_OUTPUT_S + 1}.0"),
        ("run.duration", str(MAX_OUTPUT_S)),
        id="duration-just-over-output-limit",
    ),
    pytest.param(_study(run="duration = 1.0\nskip = -1.0"), "run.skip", id="skip-negative"),
    pytest.param(_study(run='duration = 1.0\nskip = "two"'), "run.skip", id="skip-string"),
    pytest.param(
        _study(run="duration = 1.0\nsample_time = 0.003"),
        "run.sample_time",
        id="sample-time-not-multiple-of-output-interval",
    ),
    pytest.param(
        _study(run="duration = 1.0\nsample_time = 2.0"),
        "run.sample_time",
        id="sample-time-longer-than-run",
    ),
    pytest.param(_study(run="duration = 1.0\nforce_limit = 0"), "run.force_limit", id="force-0"),
    pytest.param(
        _study(run='duration = 1.0\nformulation = "ggl"'), "formulation", id="run-unknown-key"
    ),
    pytest.param(_study(run=None, head=_HEAD + "run = 5\n"), "[run]", id="run-not-a-table"),
    # [axes]: paths
    pytest.param(_study(axes=""), "[axes]", id="axes-empty"),
    pytest.param(_study(axes='"road.colour" = [1]'), "road.colour", id="axis-unknown-road-key"),
    pytest.param(_study(axes='"road.type" = ["bump"]'), "road.type", id="axis-road-type"),
    pytest.param(_study(axes='"truck.m99" = [1.0]'), "truck.m99", id="axis-unknown-truck-param"),
    pytest.param(_study(axes='"roads.seed" = [0]'), "roads.seed", id="axis-unknown-head"),
    pytest.param(_study(axes='"Road.Seed" = [0]'), "Road.Seed", id="axis-wrong-case"),
    pytest.param(
        _study(axes='"hinf.comfort" = [1.0]'), "hinf.comfort", id="axis-controller-not-in-study"
    ),
    pytest.param(
        _study(head='scenario = "iso-c-20"\ncontrollers = ["lqr"]\n', axes='"lqr.comfrt" = [1.0]'),
        "lqr.comfrt",
        id="axis-unknown-weight",
    ),
    pytest.param(
        _study(axes="road.seed = [0, 1]"),  # unquoted: TOML makes it a table "road"
        "road.seed",
        id="axis-path-not-quoted",
    ),
    # [axes]: value specifications
    pytest.param(_study(axes='"road.seed" = []'), "road.seed", id="axis-empty-list"),
    pytest.param(_study(axes='"road.seed" = 3'), "road.seed", id="axis-scalar"),
    pytest.param(
        _study(axes='"road.seed" = { from = 0.0, to = 3.0 }'), "road.seed", id="from-to-floats"
    ),
    pytest.param(
        _study(axes='"road.seed" = { from = 3, to = 1 }'), "road.seed", id="from-to-reversed"
    ),
    pytest.param(
        _study(axes='"road.seed" = { from = 0, upto = 3 }'), "road.seed", id="from-upto-typo"
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = 30.0, high = 10.0, n = 3 }'),
        "road.speed",
        id="low-high-reversed",
    ),
    pytest.param(
        _lhs('"road.speed" = { low = nan, high = 10.0 }'), "road.speed", id="low-high-nan"
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = inf }'), "road.speed", id="low-high-inf"
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = 10.0, high = 30.0, n = 1 }'),
        ("road.speed", "n"),
        id="n-1",
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = 10.0, high = 30.0, n = 2.5 }'),
        ("road.speed", "n"),
        id="n-float",
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = 10.0, high = 30.0 }'),
        ("road.speed", "grid"),
        id="range-on-a-grid",
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = 0.0, high = 30.0, n = 3, log = true }'),
        ("road.speed", "log"),
        id="log-low-0",
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = -10.0, high = 30.0, n = 3, log = true }'),
        ("road.speed", "log"),
        id="log-low-negative",
    ),
    pytest.param(
        _study(axes='"road.speed" = { low = 10.0, high = 30.0, n = 3, log = "yes" }'),
        ("road.speed", "log"),
        id="log-not-a-boolean",
    ),
    # [axes]: values of the wrong type or out of range, checkable before any run
    pytest.param(_study(axes='"road.speed" = ["20"]'), "road.speed", id="speed-string"),
    pytest.param(
        _study(axes='"road.speed" = [10.0, "fast"]'), ("road.speed", "fast"), id="speed-mixed"
    ),
    pytest.param(_study(axes='"road.seed" = [1.5]'), ("road.seed", "1.5"), id="seed-float"),
    pytest.param(_study(axes='"road.seed" = [[0, 1]]'), "road.seed", id="seed-nested-list"),
    pytest.param(_study(axes='"road.speed" = [-1.0]'), ("road.speed", "-1"), id="speed-negative"),
    pytest.param(_study(axes='"road.speed" = [inf]'), "road.speed", id="speed-inf"),
    pytest.param(_study(axes='"road.class" = ["Z"]'), ("road.class", "Z"), id="class-Z"),
    pytest.param(_study(axes='"road.n_waves" = [0]'), "road.n_waves", id="n-waves-0"),
    pytest.param(_study(axes='"truck.m7" = [0]'), ("truck.m7", "0"), id="m7-0"),
    pytest.param(_study(axes='"truck.m7" = ["heavy"]'), ("truck.m7", "heavy"), id="m7-string"),
    pytest.param(
        _study(axes='"truck.load_mass" = [-5.0]'), ("truck.load_mass", "-5"), id="load-mass-neg"
    ),
    pytest.param(
        _study(
            head='scenario = "iso-c-20"\ncontrollers = ["lqr"]\n', axes='"lqr.comfort" = [-1.0]'
        ),
        ("lqr.comfort", "-1"),
        id="weight-negative",
    ),
    pytest.param(
        _study(axes='"run.force_limit" = [0.0]'), "run.force_limit", id="force-limit-axis-0"
    ),
    # [sampling]
    pytest.param(
        _study(sampling='method = "sobol"'), ("sampling.method", "sobol"), id="method-sobol"
    ),
    pytest.param(_study(sampling='method = "LHS"'), ("sampling.method", "LHS"), id="method-case"),
    pytest.param(
        _study(sampling='metod = "lhs"'), ("metod", "[sampling]"), id="sampling-unknown-key"
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = 30.0 }', 'method = "lhs"\nsamples = 0'),
        "sampling.samples",
        id="lhs-samples-0",
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = 30.0 }', 'method = "random"\nsamples = -3'),
        "sampling.samples",
        id="random-samples-negative",
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = 30.0 }', 'method = "lhs"\nsamples = true'),
        "sampling.samples",
        id="lhs-samples-true",
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = 30.0 }', 'method = "lhs"'),
        "sampling.samples",
        id="lhs-samples-missing",
    ),
    pytest.param(
        _lhs(
            '"road.speed" = { low = 10.0, high = 30.0 }', 'method = "lhs"\nsamples = 4\nseed = -1'
        ),
        "sampling.seed",
        id="seed-negative",
    ),
    pytest.param(
        _study(sampling="samples = 50"), ("sampling.samples", "grid"), id="samples-on-a-grid"
    ),
    pytest.param(
        _study(head=_HEAD + 'sampling = "lhs"\n'), "[sampling]", id="sampling-not-a-table"
    ),
    # size
    pytest.param(
        _study(axes='"road.seed" = { from = 0, to = 200000 }'),
        ("200001", "100000"),
        id="more-runs-than-the-limit",
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = 30.0 }', 'method = "lhs"\nsamples = 10000000000'),
        "100000",
        id="lhs-more-samples-than-the-limit",
    ),
]


def _write(tmp_path, contents) -> object:
    path = tmp_path / "bad.toml"
    if isinstance(contents, bytes):
        path.write_bytes(contents)
    else:
        path.write_text(contents.replace("{tmp}", str(tmp_path)), encoding="utf-8")
    return path


@pytest.mark.parametrize("contents, fragments", SPEC_CASES)
def test_study_file_refused(contents, fragments, tmp_path):
    path = _write(tmp_path, contents)
    start = time.perf_counter()
    with pytest.raises(StudyError) as exc:
        load_study(path)
    seconds = time.perf_counter() - start
    message = str(exc.value)
    assert "bad.toml" in message, f"the file is not named in {message!r}"
    for fragment in _fragments(fragments):
        fragment = fragment.replace("{tmp}", str(tmp_path))
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


@pytest.mark.parametrize("contents, fragments", SPEC_CASES)
def test_study_file_refused_by_the_command(contents, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, contents)
    out = tmp_path / "out"
    argv = ["study", str(path), "--executor", "serial", "--out", str(out), "--json"]
    code, raised, seconds = run_cli(argv)
    err = capsys.readouterr().err
    _assert_refused(code, raised, seconds, err, (*_fragments(fragments), "bad.toml"), tmp_path)
    assert not (out / "runs").exists(), "runs were started before the study was refused"


# --------------------------------------------------------------------------------------
# Studies too large to build: refused from their size, not by building them
# --------------------------------------------------------------------------------------


@contextlib.contextmanager
def _address_space_cap(extra: int = 512 << 20):
    """Allow this process only ``extra`` more bytes of address space (Linux)."""
    import resource

    with open("/proc/self/status") as status:
        vm = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = vm + extra if hard == resource.RLIM_INFINITY else min(vm + extra, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


_N1000 = "{ low = 1.0, high = 2.0, n = 1000 }"
HUGE_CASES = [
    pytest.param(
        _study(axes='"road.speed" = { low = 10.0, high = 30.0, n = 1000000000 }'), id="n-1e9"
    ),
    pytest.param(_study(axes='"road.seed" = { from = 0, to = 1000000000000 }'), id="from-to-1e12"),
    pytest.param(
        _study(
            axes='"road.seed" = { from = 0, to = 999 }\n"road.n_waves" = { from = 1, to = 1000 }\n'
            f'"road.speed" = {_N1000}\n"road.length" = {{ low = 500.0, high = 600.0, n = 1000 }}'
        ),
        id="grid-of-four-1000-value-axes",
    ),
]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="address-space cap is Linux's")
@pytest.mark.parametrize("contents", HUGE_CASES)
def test_huge_study_refused_from_its_size(contents, tmp_path):
    path = _write(tmp_path, contents)
    start = time.perf_counter()
    with _address_space_cap(), pytest.raises(StudyError) as exc:
        load_study(path)
    seconds = time.perf_counter() - start
    assert "100000" in str(exc.value), str(exc.value)  # the run limit
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


# --------------------------------------------------------------------------------------
# Command-line options of study and compare --engine
# --------------------------------------------------------------------------------------

_OK = "{tmp}/ok.toml"
_SERIAL = ["--executor", "serial", "--json"]

CLI_CASES = [
    pytest.param(["study", _OK, "--workers", "0"], ("--workers", "0"), id="workers-0"),
    pytest.param(["study", _OK, "--workers", "-3"], ("--workers", "-3"), id="workers-negative"),
    pytest.param(["study", _OK, "--workers", "abc"], ("--workers", "abc"), id="workers-abc"),
    pytest.param(["study", _OK, "--workers", "1.5"], ("--workers", "1.5"), id="workers-float"),
    pytest.param(["study", _OK, "--workers"], "--workers", id="workers-no-value"),
    pytest.param(["study", _OK, "--executor", "thread"], ("--executor", "thread"), id="executor"),
    pytest.param(
        ["study", _OK, "--executor", "serial", "--scheduler", "tcp://127.0.0.1:8786"],
        ("--scheduler", "--executor serial"),
        id="scheduler-with-serial",
    ),
    pytest.param(
        ["study", _OK, "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"],
        ("--scheduler", "--workers"),
        id="scheduler-with-workers",
    ),
    pytest.param(
        ["study", _OK, "--scheduler", "not-an-address", "--out", "{tmp}/out", "--json"],
        ("--scheduler", "not-an-address"),
        id="scheduler-malformed",
    ),
    pytest.param(
        ["study", _OK, *_SERIAL, "--out", "{tmp}/a_file"], "{tmp}/a_file", id="out-is-a-file"
    ),
    pytest.param(
        ["study", _OK, *_SERIAL, "--out", "{tmp}/a_file/study"],
        "{tmp}/a_file",
        id="out-under-a-file",
    ),
    pytest.param(["study", _OK, *_SERIAL, "--out", ""], "--out", id="out-empty"),
    pytest.param(["study", _OK, *_SERIAL, "--engine", "adaptive"], "--engine", id="study-engine"),
    pytest.param(["study", "no-such-study", *_SERIAL], "no-such-study", id="study-unknown"),
    pytest.param(
        ["study", "{tmp}/missing.toml", *_SERIAL], "{tmp}/missing.toml", id="study-file-missing"
    ),
    pytest.param(["study", "{tmp}/a_folder", *_SERIAL], "{tmp}/a_folder", id="study-is-a-folder"),
    pytest.param(["study"], "study", id="study-missing"),
    # compare --engine
    pytest.param(["compare", "--out", "", "--engine", "warp"], ("--engine", "warp"), id="warp"),
    pytest.param(
        ["compare", "--out", "", "--engine", "Fixed-Step"], ("--engine", "Fixed-Step"), id="case"
    ),
    pytest.param(["compare", "--out", "", "--engine"], "--engine", id="engine-no-value"),
    pytest.param(
        ["compare", "--out", "", "--engine", "fixed-step", "--formulation", "ggl"],
        "--formulation",
        id="compare-has-no-formulation",
    ),
    pytest.param(
        [
            *("compare", "--out", "", "--engine", "fixed-step", "--controllers", "passive"),
            *("--t-end", "1", "--sample-time", "0.003"),
        ],
        "--sample-time",
        id="fixed-step-sample-time-not-multiple",
    ),
    pytest.param(
        [
            *("compare", "--out", "", "--engine", "fixed-step", "--controllers", "passive"),
            *("--t-end", "1e9"),
        ],
        "--t-end",
        id="fixed-step-t-end-1e9",
    ),
]


def _make_paths(tmp_path) -> None:
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "ok.toml").write_text(_study(), encoding="utf-8")


@pytest.mark.parametrize("argv, fragments", CLI_CASES)
def test_cli_refuses_bad_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _make_paths(tmp_path)
    code, raised, seconds = run_cli([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    _assert_refused(code, raised, seconds, err, fragments, tmp_path)
    assert not list(tmp_path.glob("**/runs")), "runs were started before the refusal"


def test_unreachable_scheduler_is_one_clear_line(tmp_path, monkeypatch, capsys):
    """A scheduler nobody listens on: exit 2 naming --scheduler and the address."""
    dask = pytest.importorskip("dask")
    monkeypatch.chdir(tmp_path)
    _make_paths(tmp_path)
    argv = ["study", str(tmp_path / "ok.toml"), "--scheduler", "tcp://127.0.0.1:1", "--json"]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code, raised, seconds = run_cli(argv)
    err = capsys.readouterr().err
    _assert_refused(code, raised, seconds, err, ("--scheduler", "tcp://127.0.0.1:1"), tmp_path)


def test_out_under_missing_folders_is_created(tmp_path, monkeypatch, capsys):
    """A missing parent of --out is created (like mkdir -p): sensible for a results folder."""
    monkeypatch.chdir(tmp_path)
    _make_paths(tmp_path)
    out = tmp_path / "not" / "yet" / "there"
    code, raised, _ = run_cli(["study", str(tmp_path / "ok.toml"), *_SERIAL, "--out", str(out)])
    assert not raised and code == 0, (raised, capsys.readouterr().err)
    assert (out / "results.parquet").is_file()


def test_json_of_a_one_point_study_is_strict_json(tmp_path, monkeypatch, capsys):
    """One point has no confidence interval: --json must still be valid JSON (no NaN)."""
    monkeypatch.chdir(tmp_path)
    _make_paths(tmp_path)
    code, raised, _ = run_cli(["study", "ok.toml", *_SERIAL, "--out", "out"])
    text = capsys.readouterr().out
    assert not raised and code == 0, raised

    def _reject(constant):
        raise ValueError(f"{constant} is not JSON")

    data = json.loads(text, parse_constant=_reject)
    assert data["runs"] == 1 and data["failed"] == 0


# --------------------------------------------------------------------------------------
# Closed-loop engines
# --------------------------------------------------------------------------------------


@functools.cache
def _model() -> TruckModel:
    return TruckModel()


def _passive(sample_time=0.01):
    return lambda: controllers.Passive(_model(), sample_time=sample_time)


ENGINE_CASES = [
    pytest.param(
        dict(engine="fixed-step", formulation="ggl"),
        ValueError,
        ("formulation", "ggl", "state-space"),
        id="fixed-step-with-ggl",
    ),
    pytest.param(
        dict(engine="fixed-step", formulation="index3"),
        ValueError,
        ("formulation", "index3"),
        id="fixed-step-with-index3",
    ),
    pytest.param(dict(engine="warp"), ValueError, ("engine", "warp"), id="engine-warp"),
    pytest.param(dict(engine="Fixed-Step"), ValueError, ("engine", "Fixed-Step"), id="case"),
    pytest.param(dict(engine=None), ValueError, "engine", id="engine-none"),
    pytest.param(
        dict(engine="fixed-step", dt_out=0.003),
        ValueError,
        ("dt_out", "sample_time"),
        id="fixed-step-dt-out-does-not-divide-sample-time",
    ),
    pytest.param(
        dict(engine="fixed-step", dt_out=0.02),
        ValueError,
        ("dt_out", "sample_time"),
        id="fixed-step-dt-out-longer-than-sample-time",
    ),
    pytest.param(
        dict(engine="fixed-step", controller=_passive(0.003)),
        ValueError,
        ("sample_time", "0.003"),
        id="fixed-step-sample-time-not-multiple",
    ),
    pytest.param(
        dict(engine="fixed-step", t_end=1e9),
        ValueError,
        ("t_end", str(MAX_OUTPUT_S)),
        id="fixed-step-t-end-over-output-limit",
    ),
    pytest.param(dict(engine="fixed-step", t_end=-1.0), ValueError, "t_end", id="t-end-negative"),
    pytest.param(
        dict(engine="fixed-step", force_limit=math.inf), ValueError, "force_limit", id="force-inf"
    ),
    pytest.param(dict(engine="fixed-step", skip=-1.0), ValueError, "skip", id="skip-negative"),
    pytest.param(
        dict(engine="fixed-step", substeps=0), TypeError, "substeps", id="substeps-not-an-option"
    ),
    pytest.param(dict(engine="adaptive", rtol=0.0), ValueError, "rtol", id="adaptive-rtol-0"),
]


@pytest.mark.parametrize("kwargs, error, fragments", ENGINE_CASES)
def test_closed_loop_engine_refuses_bad_settings(kwargs, error, fragments):
    args = {"model": _model(), "road": FlatRoad(), "controller": _passive(), "t_end": 0.2}
    args.update(kwargs)
    args["controller"] = args["controller"]()
    start = time.perf_counter()
    with pytest.raises(error) as exc:
        run_closed_loop(**args)
    message = str(exc.value)
    for fragment in _fragments(fragments):
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert time.perf_counter() - start < FAST


@pytest.mark.parametrize("substeps", [0, -1, 1.5], ids=["0", "-1", "1.5"])
def test_fixed_step_engine_refuses_bad_substeps(substeps):
    plant = Simulator(_model(), FlatRoad(), "state-space", engine="fixed-step").plant
    with pytest.raises(ValueError, match="substeps"):
        FixedStepEngine(plant, substeps=substeps)


# --------------------------------------------------------------------------------------
# Failures only a run can find, and bad values that slip past the load checks
# --------------------------------------------------------------------------------------

_HEAVY = _study(axes='"truck.load_mass" = [11515.0, 1e9]')  # 1e9 kg: the integration diverges


def test_a_run_that_diverges_is_a_failed_row_and_the_study_goes_on(tmp_path):
    spec = load_study(_write(tmp_path, _HEAVY))
    done = Study(spec, tmp_path / "out").run(executor="serial", progress=False)
    assert len(done.results) == 2 and done.failed == 1
    bad = done.results[done.results["error"] != ""].iloc[0]
    assert bad["truck.load_mass"] == 1e9
    assert "SimulationError" in bad["error"] and "not finite" in bad["error"], bad["error"]
    assert math.isnan(bad["a_w"])
    good = done.results[done.results["error"] == ""].iloc[0]
    assert math.isfinite(good["a_w"])


def test_the_command_reports_a_partly_failed_study(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, _HEAVY)
    code, raised, _ = run_cli(["study", str(path), "--executor", "serial", "--out", "out"])
    captured = capsys.readouterr()
    assert not raised and code == 0, (raised, captured.err)
    assert "1 failed" in captured.out, captured.out


def test_a_study_whose_every_run_failed_says_so_and_exits_non_zero(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, _study(axes='"truck.load_mass" = [1e9]'))
    code, raised, _ = run_cli(["study", str(path), "--executor", "serial", "--out", "out"])
    captured = capsys.readouterr()
    assert not raised, f"traceback instead of a message: {raised}"
    assert code not in (0, None), f"exit status {code!r} though every run failed"
    assert "Traceback" not in captured.err
    assert "failed" in captured.out + captured.err
    assert (tmp_path / "out" / "results.parquet").is_file(), "the failed rows were not kept"


_SLIPPED = [
    pytest.param("passive", "road.speed", -1.0, "speed", id="speed-negative"),
    pytest.param("passive", "road.class", "Z", "road_class", id="class-Z"),
    pytest.param("passive", "truck.m7", 0.0, "m7", id="m7-0"),
    pytest.param("passive", "truck.load_mass", -5.0, "m7", id="load-mass-negative"),
    pytest.param("lqr", "lqr.comfort", -1.0, "comfort", id="weight-negative"),
    pytest.param("passive", "run.force_limit", -1.0, "force_limit", id="force-limit-negative"),
]


@pytest.mark.parametrize("controller, path, value, fragment", _SLIPPED)
def test_a_bad_value_that_slips_past_the_checks_is_a_failed_row(
    controller, path, value, fragment, tmp_path
):
    """A StudySpec built in Python is not checked: its bad point must fail alone, clearly."""
    spec = StudySpec(
        name="slipped",
        scenario="iso-c-20",
        controllers=(controller,),
        axes=(Axis(path, (value,)),),
        run={"engine": "fixed-step", "duration": 1.0},
    )
    start = time.perf_counter()
    done = Study(spec, tmp_path / "out").run(executor="serial", progress=False)
    assert done.failed == 1, done.results.to_dict("records")
    error = done.results["error"].iloc[0]
    assert fragment in error, error
    assert time.perf_counter() - start < FAST
