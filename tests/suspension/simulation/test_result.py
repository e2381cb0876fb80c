"""A run's result (suspension/simulation/result.py): what it carries, its signals by name,
and its CSV.
"""

import numpy as np
import pytest

from suspension import simulate


def test_result_carries_everything_and_writes_csv(model, paper_road, tmp_path):
    res = simulate(model, paper_road, 2.0, "ggl")
    n = res.t.size
    assert res.p.shape == res.v.shape == res.accelerations.shape == (n, 11)
    assert res.element_forces.shape == (n, 10) and res.road.shape == (n, 4)
    assert res.g.shape == res.Gv.shape == res.lam.shape == (n,)
    st = res.stats
    assert st.steps > 0 and st.rhs_evals >= st.steps and st.jac_evals > 0 and st.wall_s > 0
    assert set(res.ride_summary()) == {
        "seat_acc_peak",
        "seat_acc_rms",
        "tyre_load_dyn_peak_rear",
        "tyre_load_dyn_peak_front",
    }
    path = res.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    # display units with the unit in each header (suspension.tables): mm, kN
    assert header[:2] == ["t_s", "p1_mm"] and "lambda_kN" in header and "F37_kN" in header
    assert data.shape == (n, len(header))
    assert np.allclose(data[:, header.index("p9_mm")], 1e3 * res.p[:, 8])
    assert np.allclose(data[:, header.index("F13_kN")], 1e-3 * res.force("13"))


def test_seat_acceleration_is_the_derivative_of_the_seat_velocity(model, paper_road):
    res = simulate(model, paper_road, 5.0, "state-space", rtol=1e-9, atol=1e-11, dt_out=1e-3)
    fd = np.gradient(res.v[:, 8], res.t)
    assert np.max(np.abs(fd[5:-5] - res.seat_acceleration[5:-5])) < 1e-3 * np.max(
        np.abs(res.seat_acceleration)
    )


def test_results_by_name_match_their_definitions(model, paper_road):
    res = simulate(model, paper_road, 2.0, "ggl")
    P = model.parameters
    p = res.p
    # suspension deflection and tyre load recomputed here from the stored coordinates/forces
    x13 = p[:, 2] + P.a13 * np.sin(p[:, 3]) - p[:, 0]
    assert np.allclose(res["x13"], x13, atol=1e-15)
    rest = model.equilibrium.rest_forces
    assert np.allclose(res["tyre_force_rear"], -(res.element_forces[:, 0] - rest["10"]))
    assert np.allclose(res.dynamic_tyre_loads[:, 1], res["tyre_load_front"] + rest["20"])
    # the road under the rear wheel is the front wheel's, one wheelbase later
    lag = int(round(model.wheelbase / paper_road.speed / (res.t[1] - res.t[0])))
    assert np.allclose(res["u_rear"][lag:], res["u_front"][:-lag], atol=1e-12)
    # accelerations are the run's own (the DAE's algebraic unknowns)
    assert np.array_equal(res["seat_acc"], res.accelerations[:, 8])
    assert res["x13"] is res["x13"]  # computed once
    with pytest.raises(ValueError, match="unknown signal"):
        res["x99"]


def test_signals_with_similar_names_are_not_mixed_up(model, paper_road):
    # two name lists that share a long prefix, on two results of the same length
    a = simulate(model, paper_road, 1.0, "state-space")
    b = simulate(model, paper_road, 1.0, "state-space", rtol=1e-6)
    first = ["chassis_pitch_acc", "chassis_vel_front", "tyre_force_rear"]
    second = ["chassis_pitch_acc", "chassis_vel_front", "tyre_force_front"]
    a.signals(first)
    got = b.signals(second)[:, 2]
    rest = model.equilibrium.rest_forces["20"]
    assert np.allclose(got, -(b.element_forces[:, 1] - rest))
