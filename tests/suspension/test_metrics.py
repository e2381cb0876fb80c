"""Ride metrics (suspension/metrics.py): the ISO 2631 weightings, running RMS and VDV,
and the scorecard of a run."""

import control
import numpy as np
import pytest

from suspension import ImplausibleResultWarning, TruckModel, simulate
from suspension.metrics import ISO2631Weighting, running_rms, scorecard, weighted_spectrum
from suspension.roads import CosineBump, FlatRoad

# ISO 2631-1:1997, Table 3: weighting factors (×1000) at the one-third-octave centres
ISO_TABLE = {
    # f: (Wk, Wd)
    0.1: (31.2, 62.4),
    0.125: (48.6, 97.3),
    0.16: (79.0, 158),
    0.2: (121, 243),
    0.25: (182, 365),
    0.315: (263, 530),
    0.4: (352, 713),
    0.5: (418, 853),
    0.63: (459, 944),
    0.8: (477, 992),
    1.0: (482, 1011),
    1.25: (484, 1008),
    1.6: (494, 968),
    2.0: (531, 890),
    2.5: (631, 776),
    3.15: (804, 642),
    4.0: (967, 512),
    5.0: (1039, 409),
    6.3: (1054, 323),
    8.0: (1036, 253),
    10.0: (988, 202),
    12.5: (902, 161),
    16.0: (768, 125),
    20.0: (636, 100),
    25.0: (513, 80.0),
    31.5: (405, 63.2),
    40.0: (314, 49.4),
    50.0: (246, 38.8),
    63.0: (186, 29.5),
    80.0: (132, 21.1),
}


@pytest.mark.parametrize("kind, column", [("k", 0), ("d", 1)])
def test_weightings_reproduce_the_standards_table(kind, column):
    f = np.array(sorted(ISO_TABLE))
    table = np.array([ISO_TABLE[x][column] for x in f]) / 1000
    gain = ISO2631Weighting(kind).gain(f)
    # the table rounds to 3 significant figures; the standard allows far more (±1 dB)
    assert np.max(np.abs(gain / table - 1)) < 0.02


def test_filter_state_space_and_gain_are_one_weighting():
    W = ISO2631Weighting("k")
    f = np.array([0.5, 2.0, 6.3, 20.0])
    ss = W.state_space()
    H = np.array([abs(complex(np.asarray(ss(2j * np.pi * x)).ravel()[0])) for x in f])
    assert np.allclose(H, W.gain(f), rtol=1e-9)
    tf = W.transfer_function()
    assert np.allclose(
        [abs(complex(np.asarray(tf(2j * np.pi * x)).ravel()[0])) for x in f], W.gain(f), rtol=1e-9
    )
    dt = 1e-3
    t = np.arange(0, 30, dt)
    for x in f:
        y = W.filter(np.sin(2 * np.pi * x * t), dt)
        tail = t > 10
        assert np.sqrt(2 * np.mean(y[tail] ** 2)) == pytest.approx(W.gain(x), rel=0.01)
    design = ISO2631Weighting("k", band_limiting=False)
    assert design.state_space().nstates == 4 and ss.nstates == 8
    assert isinstance(tf, control.TransferFunction)


def test_running_rms_and_vdv_of_a_sine():
    dt = 1e-3
    t = np.arange(0, 10, dt)
    x = 2.0 * np.sin(2 * np.pi * 5 * t)
    r = running_rms(x, dt, 1.0)
    assert r[-1] == pytest.approx(np.sqrt(2), rel=1e-3)
    vdv = (np.sum(x**4) * dt) ** 0.25
    assert vdv == pytest.approx(2.0 * (3 * 10 / 8) ** 0.25, rel=1e-3)  # ∫ sin⁴ = 3T/8


def test_scorecard_of_a_passive_bump_run(model):
    road = CosineBump(height=0.03, length=1.0, start=5.0, speed=15.0)
    # a short sharp bump: the linear tyres pull, and the run says so
    with pytest.warns(ImplausibleResultWarning, match="tyre load falls to"):
        res = simulate(model, road, 4.0, "state-space", dt_out=0.002)
    sc = scorecard(res, travel_limit=0.1)
    assert sc.lift_off and res.implausible
    assert sc.a_w > 0 and sc.mtvv >= sc.a_w and sc.crest_factor >= 1.0
    assert sc.vdv >= sc.a_w * 4.0**0.25 * 0.99  # VDV ≥ a_w T^(1/4) for any signal
    assert sc.tyre_load_min_rear == pytest.approx(res.tyre_loads[:, 0].min())
    assert sc.tyre_load_min_front == pytest.approx(res.tyre_loads[:, 1].min())
    assert sc.actuator_rms == 0.0 and sc.actuator_power_mean == 0.0
    assert sc.travel_within_limit and 0 < sc.travel_peak_rear < 0.1
    f, P = weighted_spectrum(res)
    assert f.size == P.size and np.all(P >= 0)


def test_flat_road_scores_zero(model):
    sc = scorecard(simulate(model, FlatRoad(), 2.0, "state-space", dt_out=0.002))
    assert sc.a_w < 1e-12 and sc.tyre_load_rms_rear < 1e-12 and sc.travel_peak_front < 1e-12


def test_bad_ride_input_is_refused(model):
    with pytest.raises(ValueError, match="kind must be one of"):
        ISO2631Weighting("x")
    with pytest.raises(ValueError, match="dt must be"):
        ISO2631Weighting().filter(np.zeros(10), 0.0)
    res = simulate(model, FlatRoad(), 0.5, "state-space")
    with pytest.raises(ValueError, match="travel_limit"):
        scorecard(res, travel_limit=-1.0)


def test_the_paper_trucks_static_tyre_loads_are_its_equilibriums():
    from suspension.metrics import _FULL_TRUCK_TYRE_LOADS

    eq = TruckModel().equilibrium.Feq
    assert _FULL_TRUCK_TYRE_LOADS == pytest.approx((eq["10"], eq["20"]), abs=1.0)


def test_a_truck_loaded_past_any_tyre_is_flagged_implausible_not_scored_as_normal():
    """A 1 000 t load ran with normal-looking scores (a_w 0.51, 2.3 mm travel) and no
    warning: the model is linear about any rest state."""
    from controllers import make_controller
    from scenarios import run_closed_loop
    from suspension.metrics import static_load_implausible
    from suspension.roads import ISO8608Road
    from suspension.truck.parameters import TruckParameters

    assert static_load_implausible(TruckModel()) == []
    assert static_load_implausible(TruckModel(TruckParameters(m7=20000.0))) == []
    heavy = TruckModel(TruckParameters(m7=1e6))
    road = ISO8608Road("C", speed=20.0, length=100.0)
    with pytest.warns(ImplausibleResultWarning, match="rear tyre carries 8505 kN at rest"):
        run = run_closed_loop(
            heavy, road, make_controller("passive", heavy, road), 1.0, engine="fixed-step"
        )
    assert any("no truck these parameters describe" in line for line in run.implausible)


def test_an_air_spring_loaded_below_pa_a_is_flagged_and_is_really_unstable():
    """Below pa·A at rest the pneumatic law's stiffness is negative: the linearisation
    has an eigenvalue in the right half-plane, and nothing said so."""
    from suspension import linearize
    from suspension.metrics import static_load_implausible
    from suspension.truck.parameters import TruckParameters

    light = TruckModel(TruckParameters(gravity=1.0))  # Feq23 = −4.9 kN, pa·A = 5.62 kN
    (line,) = static_load_implausible(light)
    assert "air spring 23" in line and "unstable at rest" in line
    assert np.linalg.eigvals(linearize(light).A).real.max() > 0
    assert np.linalg.eigvals(linearize(TruckModel()).A).real.max() < 0
