"""Study files (scenarios/study/study_file.py): the shipped ones, and every bad file
refused at load, naming the file and the key, by the loader and by the command.
"""

from __future__ import annotations

import contextlib
import sys

import pytest
from refusals import FAST_STUDY, assert_cli_refuses, assert_refuses, fragments_of
from study_files import STUDY_HEAD, study_text, write_study

from scenarios.study import StudyError, available_studies, load_study, study_from_dict

TINY = {
    "scenario": "iso-c-20",
    "controllers": ["passive", "lqr"],
    "run": {"duration": 2.0},
    "axes": {"road.seed": {"from": 0, "to": 2}},
}


MAX_OUTPUT_S = 10_000  # 5e6 output points at 2 ms: the longest run


def _lhs(axes: str, sampling: str = 'method = "lhs"\nsamples = 4') -> str:
    return study_text(axes=axes, sampling=sampling)


SPEC_CASES = [
    # the file itself
    pytest.param(b'scenario = "iso-c-20"\ndescription = "\xff\xfe"\n', "UTF-8", id="not-utf8"),
    pytest.param('scenario = "iso-c-20\n[axes]\n', "TOML", id="invalid-toml"),
    pytest.param(
        study_text(axes='"road.seed" = [0]\n"road.seed" = [1]'), "TOML", id="axis-given-twice"
    ),
    pytest.param("", "[axes]", id="empty-file"),
    pytest.param('[road]\ntype = "iso"\nclass = "C"\nspeed = 20.0\n', "road", id="a-scenario-file"),
    # top level
    pytest.param(
        study_text(head=STUDY_HEAD + 'axis = { "road.seed" = [1] }\n'),
        "axis",
        id="unknown-top-key-axis",
    ),
    pytest.param(
        "Controllers = ['lqr']\n" + study_text(), "Controllers", id="unknown-top-key-case"
    ),
    pytest.param(
        study_text(head='scenario = "iso-x-99"\ncontrollers = ["passive"]\n'),
        ("scenario", "iso-x-99"),
        id="scenario-unknown-name",
    ),
    pytest.param(
        study_text(head='scenario = "{tmp}/missing.toml"\ncontrollers = ["passive"]\n'),
        ("scenario", "{tmp}/missing.toml"),
        id="scenario-file-missing",
    ),
    pytest.param(
        study_text(head='scenario = 5\ncontrollers = ["passive"]\n'),
        ("scenario", "5"),
        id="scenario-not-a-string",
    ),
    pytest.param(
        study_text(head='scenario = "iso-c-20"\ncontrollers = "lqr"\n'),
        ("controllers", "'lqr'"),
        id="controllers-not-a-list",
    ),
    pytest.param(
        study_text(head='scenario = "iso-c-20"\ncontrollers = []\n'),
        "controllers",
        id="controllers-empty",
    ),
    pytest.param(
        study_text(head='scenario = "iso-c-20"\ncontrollers = ["lqr", "passive", "lqr"]\n'),
        ("controllers", "lqr"),
        id="controllers-duplicated",
    ),
    pytest.param(
        study_text(head='scenario = "iso-c-20"\ncontrollers = ["pid"]\n'),
        ("controllers", "pid"),
        id="controllers-unknown-name",
    ),
    pytest.param(
        study_text(head='scenario = "iso-c-20"\ncontrollers = ["passive"]\ndescription = 5\n'),
        "description",
        id="description-not-a-string",
    ),
    # [run]
    pytest.param(
        study_text(run='engine = "fixed_step"'), ("run.engine", "fixed_step"), id="engine-typo"
    ),
    pytest.param(
        study_text(run='engine = "Adaptive"'), ("run.engine", "Adaptive"), id="engine-case"
    ),
    pytest.param(study_text(run="engine = 4"), "run.engine", id="engine-not-a-string"),
    pytest.param(study_text(run="duration = 0"), "run.duration", id="duration-0"),
    pytest.param(study_text(run="duration = -1.0"), "run.duration", id="duration-negative"),
    pytest.param(study_text(run="duration = nan"), "run.duration", id="duration-nan"),
    pytest.param(study_text(run='duration = "20"'), "run.duration", id="duration-string"),
    pytest.param(
        study_text(run="duration = 1e9"), ("run.duration", str(MAX_OUTPUT_S)), id="duration-1e9"
    ),
    pytest.param(
        study_text(run=f"duration = {MAX_OUTPUT_S + 1}.0"),
        ("run.duration", str(MAX_OUTPUT_S)),
        id="duration-just-over-output-limit",
    ),
    pytest.param(study_text(run="duration = 1.0\nskip = -1.0"), "run.skip", id="skip-negative"),
    pytest.param(study_text(run='duration = 1.0\nskip = "two"'), "run.skip", id="skip-string"),
    pytest.param(
        study_text(run="duration = 1.0\nsample_time = 0.003"),
        "run.sample_time",
        id="sample-time-not-multiple-of-output-interval",
    ),
    pytest.param(
        study_text(run="duration = 1.0\nsample_time = 2.0"),
        ("run.sample_time", "sample time of passive (2 s)"),
        id="sample-time-longer-than-run",
    ),
    pytest.param(
        study_text(run="duration = 1.0\nforce_limit = 0"), "run.force_limit", id="force-0"
    ),
    pytest.param(
        study_text(run='duration = 1.0\nformulation = "ggl"'), "formulation", id="run-unknown-key"
    ),
    pytest.param(
        study_text(run=None, head=STUDY_HEAD + "run = 5\n"), "[run]", id="run-not-a-table"
    ),
    # [axes]: paths
    pytest.param(study_text(axes=""), "[axes]", id="axes-empty"),
    pytest.param(study_text(axes='"road.colour" = [1]'), "road.colour", id="axis-unknown-road-key"),
    pytest.param(study_text(axes='"road.type" = ["bump"]'), "road.type", id="axis-road-type"),
    pytest.param(
        study_text(axes='"truck.m99" = [1.0]'), "truck.m99", id="axis-unknown-truck-param"
    ),
    pytest.param(study_text(axes='"roads.seed" = [0]'), "roads.seed", id="axis-unknown-head"),
    pytest.param(study_text(axes='"Road.Seed" = [0]'), "Road.Seed", id="axis-wrong-case"),
    pytest.param(
        study_text(axes='"hinf.comfort" = [1.0]'), "hinf.comfort", id="axis-controller-not-in-study"
    ),
    pytest.param(
        study_text(
            head='scenario = "iso-c-20"\ncontrollers = ["lqr"]\n', axes='"lqr.comfrt" = [1.0]'
        ),
        "lqr.comfrt",
        id="axis-unknown-weight",
    ),
    pytest.param(
        study_text(axes="road.seed = [0, 1]"),  # unquoted: TOML makes it a table "road"
        "road.seed",
        id="axis-path-not-quoted",
    ),
    # [axes]: value specifications
    pytest.param(study_text(axes='"road.seed" = []'), "road.seed", id="axis-empty-list"),
    pytest.param(study_text(axes='"road.seed" = 3'), "road.seed", id="axis-scalar"),
    pytest.param(
        study_text(axes='"road.seed" = { from = 0.0, to = 3.0 }'), "road.seed", id="from-to-floats"
    ),
    pytest.param(
        study_text(axes='"road.seed" = { from = 3, to = 1 }'), "road.seed", id="from-to-reversed"
    ),
    pytest.param(
        study_text(axes='"road.seed" = { from = 0, upto = 3 }'), "road.seed", id="from-upto-typo"
    ),
    pytest.param(
        study_text(axes='"road.speed" = { low = 30.0, high = 10.0, n = 3 }'),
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
        study_text(axes='"road.speed" = { low = 10.0, high = 30.0, n = 1 }'),
        ("road.speed", "n"),
        id="n-1",
    ),
    pytest.param(
        study_text(axes='"road.speed" = { low = 10.0, high = 30.0, n = 2.5 }'),
        ("road.speed", "n"),
        id="n-float",
    ),
    pytest.param(
        study_text(axes='"road.speed" = { low = 10.0, high = 30.0 }'),
        ("road.speed", "grid"),
        id="range-on-a-grid",
    ),
    pytest.param(
        study_text(axes='"road.speed" = { low = 0.0, high = 30.0, n = 3, log = true }'),
        ("road.speed", "log"),
        id="log-low-0",
    ),
    pytest.param(
        study_text(axes='"road.speed" = { low = -10.0, high = 30.0, n = 3, log = true }'),
        ("road.speed", "log"),
        id="log-low-negative",
    ),
    pytest.param(
        study_text(axes='"road.speed" = { low = 10.0, high = 30.0, n = 3, log = "yes" }'),
        ("road.speed", "log"),
        id="log-not-a-boolean",
    ),
    # [axes]: values of the wrong type or out of range, checkable before any run
    pytest.param(study_text(axes='"road.speed" = ["20"]'), "road.speed", id="speed-string"),
    pytest.param(
        study_text(axes='"road.speed" = [10.0, "fast"]'), ("road.speed", "fast"), id="speed-mixed"
    ),
    pytest.param(study_text(axes='"road.seed" = [1.5]'), ("road.seed", "1.5"), id="seed-float"),
    # was Python's own "could not convert string to float: 'heavy'"
    pytest.param(
        study_text(axes='"truck.load_mass" = ["heavy"]'),
        ("truck.load_mass", "'heavy'", "a finite number > 0 kg"),
        id="load-mass-word",
    ),
    pytest.param(study_text(axes='"road.seed" = [[0, 1]]'), "road.seed", id="seed-nested-list"),
    pytest.param(
        study_text(axes='"road.speed" = [-1.0]'), ("road.speed", "-1"), id="speed-negative"
    ),
    pytest.param(study_text(axes='"road.speed" = [inf]'), "road.speed", id="speed-inf"),
    pytest.param(study_text(axes='"road.class" = ["Z"]'), ("road.class", "Z"), id="class-Z"),
    pytest.param(study_text(axes='"road.n_waves" = [0]'), "road.n_waves", id="n-waves-0"),
    pytest.param(study_text(axes='"truck.m7" = [0]'), ("truck.m7", "0"), id="m7-0"),
    pytest.param(study_text(axes='"truck.m7" = ["heavy"]'), ("truck.m7", "heavy"), id="m7-string"),
    pytest.param(
        study_text(axes='"truck.load_mass" = [-5.0]'), ("truck.load_mass", "-5"), id="load-mass-neg"
    ),
    pytest.param(
        study_text(
            head='scenario = "iso-c-20"\ncontrollers = ["lqr"]\n', axes='"lqr.comfort" = [-1.0]'
        ),
        ("lqr.comfort", "-1"),
        id="weight-negative",
    ),
    pytest.param(
        study_text(axes='"run.force_limit" = [0.0]'), "run.force_limit", id="force-limit-axis-0"
    ),
    # [sampling]
    pytest.param(
        study_text(sampling='method = "sobol"'), ("sampling.method", "sobol"), id="method-sobol"
    ),
    pytest.param(
        study_text(sampling='method = "LHS"'), ("sampling.method", "LHS"), id="method-case"
    ),
    pytest.param(
        study_text(sampling='metod = "lhs"'), ("metod", "[sampling]"), id="sampling-unknown-key"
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
        study_text(sampling="samples = 50"), ("sampling.samples", "grid"), id="samples-on-a-grid"
    ),
    pytest.param(
        study_text(head=STUDY_HEAD + 'sampling = "lhs"\n'), "[sampling]", id="sampling-not-a-table"
    ),
    # size
    pytest.param(
        study_text(axes='"road.seed" = { from = 0, to = 200000 }'),
        ("200001", "100000"),
        id="more-runs-than-the-limit",
    ),
    pytest.param(
        _lhs('"road.speed" = { low = 10.0, high = 30.0 }', 'method = "lhs"\nsamples = 10000000000'),
        "100000",
        id="lhs-more-samples-than-the-limit",
    ),
]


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
        study_text(axes='"road.speed" = { low = 10.0, high = 30.0, n = 1000000000 }'), id="n-1e9"
    ),
    pytest.param(
        study_text(axes='"road.seed" = { from = 0, to = 1000000000000 }'), id="from-to-1e12"
    ),
    pytest.param(
        study_text(
            axes='"road.seed" = { from = 0, to = 999 }\n"road.n_waves" = { from = 1, to = 1000 }\n'
            f'"road.speed" = {_N1000}\n"road.length" = {{ low = 500.0, high = 600.0, n = 1000 }}'
        ),
        id="grid-of-four-1000-value-axes",
    ),
]


def test_shipped_studies_load_and_are_the_size_the_issue_asks():
    assert {"seeds-iso-c", "payload", "speed-class", "lqr-weights"} <= set(available_studies())
    seeds = load_study("seeds-iso-c")
    assert len(seeds.points()) >= 20 and len(seeds.controllers) >= 6
    assert len(load_study("payload").points()) >= 5 * 5


def test_bad_study_specifications_are_refused_naming_the_key():
    cases = [
        ({"axes": {"road.colour": [1]}}, "road.colour"),
        ({"axes": {"truck.mass_of_the_moon": [1.0]}}, "truck.mass_of_the_moon"),
        ({"axes": {"road.seed": {"from": 3, "to": 1}}}, "road.seed"),
        ({"axes": {"road.speed": {"low": 10, "high": 5}}}, "road.speed"),
        ({"axes": {"road.speed": {"low": 10, "high": 20}}}, "grid needs values"),
        ({"axes": {"road.seed": [0]}, "controllers": ["pid"]}, "controllers"),
        ({"axes": {"road.seed": [0]}, "run": {"engine": "warp"}}, "run.engine"),
        ({"axes": {"road.seed": [0]}, "sampling": {"method": "sobol"}}, "sampling.method"),
        ({"axes": {}}, "[axes]"),
        ({"axes": {"hinf.comfort": [1.0]}, "controllers": ["lqr"]}, "hinf.comfort"),
    ]
    for extra, fragment in cases:
        with pytest.raises(StudyError, match=None) as err:
            study_from_dict({**TINY, **extra})
        assert fragment in str(err.value), (extra, str(err.value))


def test_study_sampled_within_the_realistic_latency_is_refused_at_load(tmp_path):
    from scenarios.study import StudyError, load_study

    path = tmp_path / "bad.toml"
    path.write_text(
        'scenario = "iso-c-20"\ncontrollers = ["lqr"]\n[run]\nduration = 1.0\n'
        'sample_time = 0.01\nmode = "realistic"\n[axes]\n"road.seed" = [0]\n'
    )
    with pytest.raises(StudyError, match=r"run\.sample_time.*latency"):
        load_study(path)


@pytest.mark.parametrize("contents, fragments", SPEC_CASES)
def test_study_file_refused(contents, fragments, tmp_path):
    path = write_study(tmp_path, contents)
    named = ("bad.toml", *fragments_of(fragments))
    assert_refuses(lambda: load_study(path), StudyError, named, tmp=tmp_path, within=FAST_STUDY)


@pytest.mark.parametrize("contents, fragments", SPEC_CASES)
def test_study_file_refused_by_the_command(contents, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = write_study(tmp_path, contents)
    out = tmp_path / "out"
    argv = ["study", str(path), "--executor", "serial", "--out", str(out), "--json"]
    named = (*fragments_of(fragments), "bad.toml")
    assert_cli_refuses(argv, named, capsys, tmp_path, within=FAST_STUDY)
    assert not (out / "runs").exists(), "runs were started before the study was refused"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="address-space cap is Linux's")
@pytest.mark.parametrize("contents", HUGE_CASES)
def test_huge_study_refused_from_its_size(contents, tmp_path):
    path = write_study(tmp_path, contents)
    with _address_space_cap():  # the run limit, from arithmetic
        assert_refuses(lambda: load_study(path), StudyError, "100000", within=FAST_STUDY)


@pytest.mark.parametrize(
    "values, named",
    [
        ([*range(3000), -1], "-1"),
        ([*range(100), 2.5, *range(100, 3000)], "2.5"),
        ([*range(3000), 1.0], "1.0"),
    ],
    ids=["negative-last", "fraction-inside", "float-integer-last"],
)
def test_a_long_axis_of_numbers_is_still_refused_for_one_bad_value(tmp_path, values, named):
    """A long axis is checked through representatives (its extremes, its first
    non-integer), not value by value: one bad value among thousands is still named."""
    path = write_study(tmp_path, study_text(axes=f'"road.seed" = {values}'))
    with pytest.raises(StudyError, match=rf"road\.seed.*{named}"):
        load_study(path)
    good = write_study(tmp_path, study_text(axes=f'"road.seed" = {list(range(3000))}'))
    assert len(load_study(good).points()) == 3000


def test_a_design_weight_axis_takes_the_controller_in_any_case_and_names_its_weights(tmp_path):
    """Controllers are case-insensitive in a study file; so are their axes ("Skyhook.rear"
    was refused with the LQR weights listed), and a wrong weight lists the study's own."""
    head = 'scenario = "iso-c-20"\ncontrollers = ["passive", "Skyhook"]\n'
    spec = load_study(
        write_study(tmp_path, study_text(head=head, axes='"Skyhook.rear" = [1e4, 2e4]'))
    )
    assert [a.path for a in spec.axes] == ["skyhook.rear"]
    bad = write_study(tmp_path, study_text(head=head, axes='"skyhook.comfort" = [1.0]'))
    with pytest.raises(StudyError, match=r"skyhook\.\{rear, front\}") as refused:
        load_study(bad)
    assert "comfort', 'cabin'" not in str(refused.value)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_design_weight_axis_refuses_what_is_not_finite_before_any_run(tmp_path, value):
    """NaN as a design table's weight was refused up front, but as an axis value it ran
    and failed at run time."""
    head = 'scenario = "iso-c-20"\ncontrollers = ["passive", "skyhook"]\n'
    bad = write_study(tmp_path, study_text(head=head, axes=f'"skyhook.rear" = [1e4, {value}]'))
    with pytest.raises(StudyError, match=r"skyhook\.rear.*rear must be finite"):
        load_study(bad)


@pytest.mark.parametrize("values", ["[20.0, 20.0, 20.0]", "[10.0, 20, 20.0]"])
def test_an_axis_that_repeats_a_value_is_refused(tmp_path, values):
    """[20, 20, 20] printed "6 runs", ran 2 and summarised 1."""
    bad = write_study(tmp_path, study_text(axes=f'"road.speed" = {values}'))
    with pytest.raises(StudyError, match=r"road\.speed.*repeats 20"):
        load_study(bad)


@pytest.mark.parametrize(
    "axes, run, said",
    [
        ('"conditions.latency" = [0.003]', "", "whole multiple of the output interval"),
        ('"conditions.design_actuator_bandwidth" = [1e9]', "", "at most 1000 Hz"),
        ('"conditions.latency" = [0.01]', 'mode = "ideal"', "needs the realistic loop"),
    ],
    ids=["latency-off-grid", "design-bandwidth", "latency-in-ideal-mode"],
)
def test_a_loop_setting_every_run_would_refuse_is_refused_before_any_run(tmp_path, axes, run, said):
    """These passed the pre-check, and every run failed (its error kept in the results)."""
    text = study_text(axes=axes, run=f"duration = 1.0\n{run}")
    with pytest.raises(StudyError, match=said):
        load_study(write_study(tmp_path, text))
