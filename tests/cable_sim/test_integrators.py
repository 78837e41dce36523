"""Integrators (ode3 / rk4 on the manifold) and the Plant stepping API."""
import numpy as np
import pytest

from cable_sim.disturbances import DisturbanceModel
from cable_sim.dynamics import energy
from cable_sim.integrators import integrate, reproject_kernel, stage_times
from cable_sim.params import PlantParams
from cable_sim.plant import Plant
from cable_sim.state import PlantState
from sanm_common.errors import ConfigError, InputRejected
from sanm_common.so3 import expm_so3, project_so3


def paper_params(n=3, dt=1e-3, integrator="ode3", radius=1.0):
    """Paper Sec. 5 reference values: m0 = m_i = 1 kg, J0 = diag(1/8,1/8,1/6),
    J_i = 1e-2 diag(4,4,8), unit cables, attachments on a circle."""
    a = 2 * np.pi * np.arange(n) / n
    return PlantParams(n=n, g=9.81, m0=1.0, J0=np.diag([1 / 8, 1 / 8, 1 / 6]),
                       rho=(radius * np.c_[np.cos(a), np.sin(a), np.zeros(n)]).ravel(),
                       l=np.ones(n), m=np.ones(n), J=np.tile(np.diag([0.04, 0.04, 0.08]), (n, 1, 1)),
                       physics_dt=dt, integrator=integrator)


def tumbling_state(n, rate, seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w = np.cross(q, rng.normal(size=(n, 3))) * rate
    return PlantState(np.zeros(3), rng.normal(size=3), expm_so3(rng.normal(size=3)),
                      rng.normal(size=3) * rate, q, w,
                      np.array([expm_so3(rng.normal(size=3)) for _ in range(n)]),
                      rng.normal(size=(n, 3)) * rate)


def spinning_state(n, spin, seed, radius=1.0, wobble=0.3):
    """A system spinning about the vertical at ``spin`` [rad/s], cables radial and
    horizontal (the vehicles outside the payload), with a random wobble of every
    rate: in free fall the spin's centripetal load keeps every cable taut (the
    tests assert that no cable event happened), so these runs have no events."""
    rng = np.random.default_rng(seed)
    a = 2 * np.pi * np.arange(n) / n
    q = -np.c_[np.cos(a), np.sin(a), np.zeros(n)]          # from the vehicle inwards to C_i
    w = np.tile([0.0, 0.0, spin], (n, 1)) + np.cross(q, rng.normal(size=(n, 3))) * wobble
    return PlantState(np.zeros(3), rng.normal(size=3) * wobble, expm_so3(rng.normal(size=3) * 0.1),
                      np.array([0.0, 0.0, spin]) + rng.normal(size=3) * wobble, q, w,
                      np.array([expm_so3(rng.normal(size=3)) for _ in range(n)]),
                      rng.normal(size=(n, 3)) * wobble)


def manifold_errors(st):
    eq = np.max(np.abs(np.linalg.norm(st.q, axis=1) - 1.0))
    eR = max(np.max(np.abs(st.R0.T @ st.R0 - np.eye(3))),
             max(np.max(np.abs(Ri.T @ Ri - np.eye(3))) for Ri in st.R))
    ew = np.max(np.abs(np.sum(st.w * st.q, axis=1)))
    return eq, eR, ew


def test_free_fall_energy_and_manifold_rk4():
    """Zero thrust, no disturbance, 5 s of free fall while spinning and wobbling (RK4,
    1 ms; every cable stays taut, so no event splits a step)."""
    p = paper_params(integrator="rk4")
    plant = Plant(p, spinning_state(3, spin=4.0, seed=6))
    E0 = energy(plant.state, p)
    assert abs(E0) > 10.0          # the relative measure is meaningful
    drift = 0.0
    for k in range(50):
        plant.step(0.1 * k, np.zeros(3), np.zeros((3, 3)), period=0.1)
        st = plant.state
        drift = max(drift, abs(energy(st, p) - E0) / abs(E0))
        assert max(manifold_errors(st)) < 1e-12
    assert plant.t == pytest.approx(5.0)
    assert plant.state.x0[2] < -100.0                       # it really fell
    assert plant.n_events == 0 and plant.outputs()["min_tension_run"] > 1.0
    assert drift < 1e-6


def test_energy_drift_shrinks_with_order_four():
    """Same run at 2 ms and 1 ms: drift ratio ~ 2^4 (it is truncation, not a bug)."""
    drifts = []
    for dt in (2e-3, 1e-3):
        p = paper_params(dt=dt, integrator="rk4")
        plant = Plant(p, spinning_state(3, spin=4.0, seed=5, wobble=1.0))
        E0 = energy(plant.state, p)
        plant.step(0.0, np.zeros(3), np.zeros((3, 3)), period=2.0)
        assert plant.n_events == 0
        drifts.append(abs(energy(plant.state, p) - E0))
    assert 8.0 < drifts[0] / drifts[1] < 32.0


def _order(method, hs, seed=11):
    """Log-log slope of the final-state error vs step size on a smooth
    tumbling trajectory with thrust, through Plant.step (so the stage-time
    disturbance evaluation is exercised with a smooth sinusoidal force)."""
    dist_cfg = {"payload_force": {"type": "sinusoid", "amplitude": [2.0, -1.0, 3.0],
                                  "frequency_hz": [1.0, 0.7, 1.3], "phase": [0.1, 0.2, 0.3]},
                "quad_moment": {"type": "sinusoid", "amplitude": [0.01, 0.02, 0.0],
                                "frequency_hz": [2.0, 1.0, 1.0]}}
    s0 = spinning_state(3, spin=4.0, seed=seed, wobble=1.0)
    Tend = 1.0

    def run(h, m):
        p = paper_params(dt=h, integrator=m)
        plant = Plant(p, s0, DisturbanceModel.from_dict(dist_cfg, 3))
        f = np.array([7.0, 8.0, 9.0])
        M = np.array([[0.01, 0.0, 0.0], [0.0, -0.01, 0.0], [0.0, 0.0, 0.02]])
        plant.step(0.0, f, M, period=Tend)
        assert plant.n_events == 0          # a run without events
        return plant.state_vector

    ref = run(Tend / 6400, "rk4")
    errs = [np.max(np.abs(run(h, method) - ref)) for h in hs]
    return np.polyfit(np.log(hs), np.log(errs), 1)[0], errs


def test_convergence_order_ode3():
    slope, errs = _order("ode3", [1 / 100, 1 / 200, 1 / 400, 1 / 800])
    assert 2.7 < slope < 3.3, (slope, errs)


def test_convergence_order_rk4():
    slope, errs = _order("rk4", [1 / 100, 1 / 200, 1 / 400, 1 / 800])
    assert 3.7 < slope < 4.3, (slope, errs)


def test_stage_times():
    t = stage_times(2.0, 0.1, 2, "ode3")
    np.testing.assert_allclose(t, [2.0, 2.05, 2.075, 2.1, 2.15, 2.175])
    np.testing.assert_allclose(stage_times(0.0, 1.0, 1, "rk4"), [0.0, 0.5, 0.5, 1.0])


def test_reprojection_matches_svd_polar_factor():
    rng = np.random.default_rng(3)
    p = paper_params(n=2)
    st = tumbling_state(2, 1.0, seed=1)
    st.R0 = st.R0 + rng.normal(size=(3, 3)) * 1e-4
    st.R = st.R + rng.normal(size=(2, 3, 3)) * 1e-4
    st.q = st.q * 1.001
    st.w = st.w + 0.1 * st.q
    y = st.pack()
    reproject_kernel(y, 2)
    got = PlantState.unpack(y, 2)
    np.testing.assert_allclose(got.R0, project_so3(st.R0), atol=1e-14)
    np.testing.assert_allclose(got.R, project_so3(st.R), atol=1e-14)
    ref = st.copy().reproject()
    np.testing.assert_allclose(got.q, ref.q, atol=1e-15)
    np.testing.assert_allclose(got.w, ref.w, atol=1e-15)
    assert max(manifold_errors(got)) < 1e-15
    del p


def test_period_is_many_physics_steps():
    p = paper_params()
    s0 = tumbling_state(3, 1.0, seed=2)
    f, M = np.full(3, 6.0), np.zeros((3, 3))
    a, b = Plant(p, s0), Plant(p, s0)
    a.step(0.0, f, M, period=0.01)
    for k in range(10):
        b.step(k * 1e-3, f, M)
    np.testing.assert_allclose(a.state_vector, b.state_vector, rtol=0, atol=1e-13)
    assert a.t == pytest.approx(0.01)


def test_integrate_function_equals_plant():
    p = paper_params()
    s0 = spinning_state(3, 4.0, seed=2)
    f, M = np.full(3, 6.0), np.zeros((3, 3))
    y = Plant(p, s0).state_vector
    integrate(y, p.physics_dt, 5, f, M, None, p)
    plant = Plant(p, s0)
    plant.step(0.0, f, M, period=5e-3)
    np.testing.assert_array_equal(y, plant.state_vector)


@pytest.mark.parametrize("f,M", [
    (np.array([1.0, np.nan, 1.0]), np.zeros((3, 3))),
    (np.ones(3), np.array([[0, 0, np.inf], [0, 0, 0], [0, 0, 0]], float)),
    (np.ones(2), np.zeros((3, 3))),
    (np.ones(3), np.zeros(9)),
    ("abc", np.zeros((3, 3))),
])
def test_bad_commands_are_rejected_and_leave_plant_untouched(f, M):
    plant = Plant(paper_params())
    y0, t0 = plant.state_vector, plant.t
    with pytest.raises(InputRejected):
        plant.step(0.0, f, M)
    np.testing.assert_array_equal(plant.state_vector, y0)
    assert plant.t == t0


def test_bad_periods():
    plant = Plant(paper_params(dt=1e-3))
    for period in (0.0, -1e-3, 1.5e-3, float("nan"), "x"):
        with pytest.raises(InputRejected):
            plant.step(0.0, np.zeros(3), np.zeros((3, 3)), period=period)
    plant.step(0.0, np.zeros(3), np.zeros((3, 3)), period=0.01)
    with pytest.raises(ConfigError):
        Plant(paper_params(dt=1e-3), control_period=2.5e-3)


def test_slack_flag_when_payload_is_pushed_up():
    """A payload pushed upward harder than gravity unloads the cables: they go slack
    (tension 0, never negative), slack flagged, the flag stays set."""
    p = paper_params()
    dist = DisturbanceModel.from_dict(
        {"payload_force": {"type": "step", "value": [0.0, 0.0, 30.0], "t_start": 0.005}}, 3)
    plant = Plant(p, None, dist)
    f = np.full(3, p.total_mass * p.g / 3)
    plant.step(0.0, f, np.zeros((3, 3)), period=0.004)
    out = plant.outputs()
    assert not out["slack"] and out["min_tension"] > 0 and out["taut"].all()
    np.testing.assert_allclose(out["tensions"], p.m0 * p.g / 3, rtol=1e-9)
    np.testing.assert_array_equal(out["lengths"], p.l)
    plant.step(plant.t, f, np.zeros((3, 3)), period=0.004)
    out = plant.outputs()
    assert out["slack"] and not out["taut"].any() and out["slack_ever"]
    assert out["min_tension"] == 0.0 and np.all(out["tensions"] == 0.0)
    assert out["min_tension_run"] == out["min_tension_step"] == 0.0
    assert out["slack_episodes"] == 3 and 0.0 < out["slack_time"] < 3 * 0.004
    assert np.all(out["lengths"] < p.l)
    np.testing.assert_allclose(out["disturbances"].payload_force, [0, 0, 30.0])
    assert out["quad_positions"].shape == (3, 3) and out["x_ddot"].shape == (3, 3)


def test_reset_rejects_bad_state():
    plant = Plant(paper_params())
    st = plant.state
    st.q = st.q[:2]
    with pytest.raises(InputRejected):
        plant.reset(st)
    st = plant.state
    st.v0[0] = np.nan
    with pytest.raises(InputRejected):
        plant.reset(st)
    st = plant.state
    st.q[1] = 0.0
    with pytest.raises(InputRejected):
        plant.reset(st)


def test_reset_reprojects_and_state_round_trips():
    p = paper_params()
    st = tumbling_state(3, 1.0, seed=8)
    st.q = st.q * 1.01
    plant = Plant(p, st, t=2.5)
    assert plant.t == 2.5
    assert max(manifold_errors(plant.state)) < 1e-14
    y = plant.state_vector
    np.testing.assert_array_equal(PlantState.unpack(y, 3).pack(), y)


# --------------------------------------------------------------------------- readable reference
def reference_period(p, s0, f, M, h, nsteps, dist):
    """The plant step written from the model and the method, independent of the
    kernels: the constrained Newton-Euler accelerations of test_dynamics, the
    Bogacki-Shampine tableau in vector form on PlantState fields, then the
    projection onto SO(3) x S^2 by SVD (sanm_common.so3.project_so3)."""
    from cable_sim.disturbances import Disturbances
    from sanm_common.so3 import hat
    from tests.cable_sim.test_dynamics import newton_euler

    def rate(s):
        a = newton_euler(p, s, f, M, dist)
        return PlantState(s.v0, a["x0_ddot"], s.R0 @ hat(s.W0), a["W0_dot"], np.cross(s.w, s.q),
                          a["w_dot"], np.array([R @ hat(W) for R, W in zip(s.R, s.W)]), a["W_dot"])

    def plus(s, *terms):
        y = s.pack().copy()
        for c, k in terms:
            y += c * k.pack()
        return PlantState.unpack(y, p.n)

    A, b = (np.array([[0, 0, 0], [1 / 2, 0, 0], [0, 3 / 4, 0]]), np.array([2 / 9, 1 / 3, 4 / 9]))
    assert isinstance(dist, Disturbances)
    s = s0
    for _ in range(nsteps):
        k = []
        for j in range(3):
            k.append(rate(plus(s, *[(h * A[j, i], k[i]) for i in range(j)])))
        s = plus(s, *[(h * b[j], k[j]) for j in range(3)])
        q = s.q / np.linalg.norm(s.q, axis=1)[:, None]
        w = s.w - np.einsum("ij,ij->i", s.w, q)[:, None] * q
        s = PlantState(s.x0, s.v0, project_so3(s.R0), s.W0, q, w,
                       np.array([project_so3(R) for R in s.R]), s.W)
    return s


def test_plant_step_equals_the_readable_reference():
    """One control period (5 physics steps of 0.5 ms) of the paper's geometry, cables
    swinging and vehicles tumbling, with constant disturbances."""
    from cable_sim.disturbances import Disturbances
    rng = np.random.default_rng(4)
    p = paper_params(dt=5e-4)
    for seed in range(5):
        s0 = tumbling_state(3, 1.0, seed=seed)
        f, M = rng.uniform(5.0, 25.0, 3), rng.normal(scale=0.05, size=(3, 3))
        d = Disturbances(rng.normal(size=3), rng.normal(size=3) * 0.2, rng.normal(size=(3, 3)),
                         rng.normal(size=(3, 3)) * 0.01, rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1)
        # one row per stage evaluation (5 steps x 3 stages), all equal: constant disturbances
        tables = tuple(np.tile(v, (15,) + (1,) * v.ndim) for v in
                       (d.payload_force, d.payload_moment, d.quad_force, d.quad_moment, d.phi_x, d.phi_r))
        y = s0.pack().copy()
        integrate(y, 5e-4, 5, f, M, tables, p)
        want = reference_period(p, s0, f, M, 5e-4, 5, d).pack()
        np.testing.assert_allclose(y, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
