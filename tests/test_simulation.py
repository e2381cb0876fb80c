import casadi as ca
import numpy as np
import pytest
from scipy.optimize import fsolve

from suspension import ELEMENTS, SimulationError, Simulator, TruckModel, TruckParameters, simulate
from suspension.roads import CosineBump, FlatRoad
from suspension.truck.model import LINEAR_ELEMENTS

VERTICAL = (0, 1, 2, 4, 6, 8, 9)  # coordinates that are heights (gravity acts on them)


def energy(model, p, v):
    """Kinetic + elastic + gravitational energy, from the force laws' integrals."""
    P = model.parameters
    x = np.array(model.relative_displacement.map(p.shape[0])(p.T, np.zeros((4, p.shape[0])))).T
    V = np.zeros(p.shape[0])
    for i, e in enumerate(ELEMENTS):
        Feq = model.Feq[e]
        if e in LINEAR_ELEMENTS:
            V += 0.5 * getattr(P, "k" + e) * x[:, i] ** 2 - Feq * x[:, i]
        else:
            l, s, k, paA = getattr(P, "l" + e), P.s, P.kappa, P.pa * P.A
            c = (Feq + paA) * (1 + s * l) ** k / (s * (1 - k))
            V += c * ((1 + s * (x[:, i] + l)) ** (1 - k) - (1 + s * l) ** (1 - k)) - paA * x[:, i]
    m = np.array(P.masses)
    V += P.gravity * (p[:, VERTICAL] @ m[list(VERTICAL)])
    return 0.5 * (v**2) @ m + V


@pytest.fixture(scope="module")
def undamped():
    zero = {f"d{e}": 0.0 for e in ELEMENTS}
    return TruckParameters(**zero)


# (the GGL form is left out: IDAS's index-2 Newton iteration does not converge
# at rtol 1e-10 from a displaced start, see Simulator)
@pytest.mark.parametrize("formulation", ["state-space", "index1"])
def test_undamped_truck_conserves_energy_with_the_consistent_arm(undamped, formulation):
    model = TruckModel(undamped, f11_arm="consistent")
    p0 = np.zeros(11)
    p0[[2, 3, 8, 10]] = [0.02, 0.01, 0.03, -0.01]
    res = simulate(
        model, FlatRoad(), 2.0, formulation, p0=p0, rtol=1e-10, atol=1e-12, atol_lambda=1e-10
    )
    E = energy(model, res.p, res.v)
    swing = np.ptp(0.5 * (res.v**2) @ np.array(undamped.masses))  # kinetic energy range
    assert swing > 10.0  # the truck really moves
    assert np.ptp(E) < 1e-6 * swing


def test_published_arm_is_not_conservative(undamped):
    # the paper's f11 keeps only e37 cos p11: energy is then not exactly conserved
    p0 = np.zeros(11)
    p0[[2, 3, 8, 10]] = [0.02, 0.01, 0.03, -0.01]
    drift = {}
    for arm in ("published", "consistent"):
        model = TruckModel(undamped, f11_arm=arm)
        res = simulate(model, FlatRoad(), 2.0, "state-space", p0=p0, rtol=1e-10, atol=1e-12)
        drift[arm] = np.ptp(energy(model, res.p, res.v))
    assert drift["published"] > 100 * drift["consistent"]


def test_truck_stays_at_rest_on_a_flat_road(model):
    for name in ("ggl", "index1", "state-space"):
        res = simulate(model, FlatRoad(), 1.0, name)
        assert np.max(np.abs(res.p)) < 1e-12
        assert np.max(np.abs(res.dynamic_tyre_loads)) < 1e-6
        assert res.lam == pytest.approx(np.full(res.t.size, model.equilibrium.lam))


def test_constant_actuator_force_settles_at_the_static_solution(model):
    # pull axles and chassis together with 5 kN at both springs; the run must
    # settle where the static equations with that force hold (solved separately)
    a = np.array([5e3, 5e3])

    def static_residual(q):
        return np.array(model.state_space_rhs(q, np.zeros(10), np.zeros(4), a)).ravel()[10:]

    q_static = fsolve(static_residual, np.zeros(10), xtol=1e-12)
    assert np.max(np.abs(static_residual(q_static))) < 1e-8
    # 60 s: the engine pitch mode (ζ ≈ 0.005) rings for tens of seconds
    res = simulate(model, FlatRoad(), 60.0, "state-space", forces=a, rtol=1e-8, atol=1e-10)
    q_end = res.p[-1, list(model.state_space_indices)]
    assert np.max(np.abs(q_end - q_static)) < 1e-6
    assert np.max(np.abs(q_static)) > 1e-3  # it did move
    # to first order the element forces take the actuator force over exactly
    rest = model.equilibrium.rest_forces
    assert res.force("13")[-1] - rest["13"] == pytest.approx(-5e3, rel=1e-2)
    assert res.force("23")[-1] - rest["23"] == pytest.approx(-5e3, rel=1e-2)
    assert res.tyre_loads[-1].sum() == pytest.approx(-(rest["10"] + rest["20"]), rel=1e-6)
    assert np.all(res.actuator_forces == a)


def test_three_ways_of_giving_the_same_force_agree(model):
    road = CosineBump(height=0.02, length=1.0, start=2.0, speed=10.0)
    t_end, dt = 1.5, 0.01
    n = int(round(t_end / dt))
    opts = {"rtol": 1e-8, "atol": 1e-10, "atol_lambda": 1e-8, "dt_out": dt}
    const = simulate(model, road, t_end, "index1", forces=[800.0, -400.0], **opts)
    held = simulate(model, road, t_end, "index1", forces=np.tile([800.0, -400.0], (n, 1)), **opts)
    func = simulate(
        model, road, t_end, "index1", forces=lambda t: ca.vertcat(800.0 + 0 * t, -400.0), **opts
    )
    assert np.max(np.abs(const.p - held.p)) < 1e-8
    assert np.max(np.abs(const.p - func.p)) < 1e-8
    assert held.stats.steps > const.stats.steps  # the held form restarts every interval


def test_time_varying_force_is_recorded(model):
    res = simulate(
        model,
        FlatRoad(),
        1.0,
        "state-space",
        forces=lambda t: ca.vertcat(1e3 * ca.sin(2 * ca.pi * t), 0),
    )
    assert np.allclose(res.actuator_forces[:, 0], 1e3 * np.sin(2 * np.pi * res.t))
    assert np.max(np.abs(res.p[:, 2])) > 1e-5  # and it moved the chassis


def test_inconsistent_initial_values_are_projected(model):
    p0 = np.zeros(11)
    p0[3] = 0.01  # chassis pitch, with p10 left at 0: violates g = 0
    res = simulate(model, FlatRoad(), 0.5, "ggl", p0=p0)
    assert abs(res.g[0]) < 1e-14 and res.p[0, 9] != 0.0


def test_index3_failure_says_when_and_why(model, paper_road):
    with pytest.raises(SimulationError) as err:
        simulate(
            model,
            paper_road,
            2.0,
            "index3",
            rtol=1e-3,
            atol=1e-4,
            atol_lambda=1.0,
            lambda_scale=1.0,
        )
    e = err.value
    assert e.t_fail is not None and 0 <= e.t_fail < 0.5
    assert "index3 integration failed at t =" in str(e) and e.reason


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"t_end": -1.0}, "t_end must be"),
        ({"t_end": 1.0, "dt_out": 0.0}, "dt_out must be"),
        ({"t_end": 1.0, "forces": np.zeros((3, 2))}, "forces must be"),
        ({"t_end": 1.0, "forces": lambda t: t}, "must give 2 values"),
        ({"t_end": 1.0, "p0": np.zeros(3)}, "p0 and v0"),
    ],
)
def test_bad_run_arguments_are_refused(model, kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        Simulator(model, FlatRoad(), "ggl").run(**kwargs)


def test_bad_simulator_options_are_refused(model):
    with pytest.raises(ValueError, match="rtol"):
        Simulator(model, None, "ggl", rtol=-1.0)
    with pytest.raises(ValueError, match="unknown formulation"):
        Simulator(model, None, "index7")
    with pytest.raises(ValueError, match="CVODES integrates ODEs only"):
        Simulator(model, None, "ggl", solver="cvodes")
    with pytest.raises(ValueError, match="lambda_scale"):
        Simulator(model, None, "ggl", lambda_scale=0.0)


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
    assert header[:2] == ["t", "p1"] and "lambda" in header and "F37" in header
    assert data.shape == (n, len(header))
    assert np.allclose(data[:, header.index("p9")], res.p[:, 8])
    assert np.allclose(data[:, header.index("F13")], res.force("13"))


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
