"""Unilateral cables: the taut/slack hybrid plant (docs/equations.md §P).

The readable twins here are written from the equations, independent of the kernels:
a Newton-Euler model in which only the taut cables are constraints (the slack
vehicles fly freely), the impact as a dense mass-matrix computation whose
complementarity problem is solved by enumerating every active set, and an ODE3
step on the hybrid state. The closed-form tests (drop, momentum, energy) would
fail on a wrong model: a slack cable that still pulls, a missing gravity term, an
impulse off the cable's line, a wrongly located event."""
import itertools

import numpy as np
import pytest
from scipy.optimize import brentq

from cable_sim import hybrid
from cable_sim.disturbances import Disturbances
from cable_sim.dynamics import accelerations, energy
from cable_sim.initial import _attitude_b3
from cable_sim.integrators import integrate
from cable_sim.params import PlantParams
from cable_sim.plant import EVENT_TIME_TOL, Plant
from cable_sim.state import PlantState
from sanm_common.so3 import expm_so3, hat, project_so3
from tests.cable_sim.test_dynamics import random_dist, random_params, rel_err
from tests.cable_sim.test_integrators import paper_params

E3 = np.array([0.0, 0.0, 1.0])


# --------------------------------------------------------------------------- helpers
def random_hybrid_state(rng, p, slack, rate=1.0, spread=(0.5, 0.95)):
    """A random state with the cables ``slack`` (n,) bool slack: a slack vehicle at a
    random point d_i in ``spread`` x l_i from C_i, with its own random velocity."""
    n = p.n
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w = np.cross(q, rng.normal(size=(n, 3))) * rate
    st = PlantState(rng.normal(size=3), rng.normal(size=3) * rate, expm_so3(rng.normal(size=3) * 2),
                    rng.normal(size=3) * rate, q, w,
                    np.array([expm_so3(rng.normal(size=3) * 2) for _ in range(n)]),
                    rng.normal(size=(n, 3)) * rate, taut=~np.asarray(slack),
                    d=np.where(slack, rng.uniform(*spread, n) * p.l, p.l),
                    d_dot=np.where(slack, rng.normal(size=n) * rate, 0.0))
    return st


def twin_accelerations(p, s, f, M, d):
    """Newton-Euler of the payload and the n point-mass vehicles in which only the
    taut cables are constraints |x_i - C_i| = l_i (Eq. (H1)); a slack vehicle flies
    under thrust, its disturbance and gravity (H2); its cable carries nothing."""
    n = p.n
    taut = np.flatnonzero(s.taut)
    R0, W0 = s.R0, s.W0
    C = s.x0 + (R0 @ p.rho.T).T
    x = s.quad_positions(p)
    v = s.quad_velocities(p)
    N = 6 + 3 * n + taut.size
    A = np.zeros((N, N))
    b = np.zeros(N)
    A[0:3, 0:3] = p.m0 * np.eye(3)
    b[0:3] = d.payload_force + p.m0 * d.phi_x - p.m0 * p.g * E3
    A[3:6, 3:6] = p.J0
    b[3:6] = d.payload_moment + p.J0 @ d.phi_r - np.cross(W0, p.J0 @ W0)
    for i in range(n):
        r = slice(6 + 3 * i, 9 + 3 * i)
        A[r, r] = p.m[i] * np.eye(3)
        b[r] = f[i] * s.R[i][:, 2] + d.quad_force[i] - p.m[i] * p.g * E3
    for j, i in enumerate(taut):
        col = 6 + 3 * n + j
        r = slice(6 + 3 * i, 9 + 3 * i)
        di = x[i] - C[i]
        e = di / np.linalg.norm(di)
        A[0:3, col] = -e
        A[3:6, col] = -np.cross(p.rho[i], R0.T @ e)
        A[r, col] = e
        dd = v[i] - s.v0 - R0 @ np.cross(W0, p.rho[i])
        A[col, r] = di
        A[col, 0:3] = -di
        A[col, 3:6] = di @ R0 @ hat(p.rho[i])
        b[col] = di @ R0 @ np.cross(W0, np.cross(W0, p.rho[i])) - dd @ dd
    zz = np.linalg.solve(A, b)
    T = np.zeros(n)
    T[taut] = zz[6 + 3 * n:]
    xdd = zz[6:6 + 3 * n].reshape(n, 3)
    W0d = zz[3:6]
    Cdd = zz[0:3] + (R0 @ (np.cross(W0d, p.rho) + np.cross(W0, np.cross(W0, p.rho))).T).T
    wdot = np.cross(s.q, (Cdd - xdd) / p.l[:, None])
    wdot[~s.taut] = 0.0
    Wdot = np.array([np.linalg.solve(p.J[i], M[i] - np.cross(s.W[i], p.J[i] @ s.W[i]) + d.quad_moment[i])
                     for i in range(n)])
    return dict(x0_ddot=zz[0:3], W0_dot=W0d, x_ddot=xdd, tensions=T, w_dot=wdot, W_dot=Wdot)


def splayed_rest(p, theta):
    """The system at rest at x0 = (0, 0, 1) with every cable tilted by theta [rad] outwards
    from the vertical (vehicles above and outside), each b3 along the force it needs."""
    rh = p.rho / np.linalg.norm(p.rho, axis=1)[:, None]
    q = -(np.cos(theta) * E3 + np.sin(theta) * rh)
    u = p.m[:, None] * p.g * E3 - p.m0 * p.g / (p.n * np.cos(theta)) * q
    R = np.array([_attitude_b3(ui / np.linalg.norm(ui)) for ui in u])
    z = np.zeros(3)
    return PlantState(np.array([0.0, 0.0, 1.0]), z, np.eye(3), z, q, np.zeros((p.n, 3)), R, np.zeros((p.n, 3)))


def check_limits(plant):
    """No negative tension, no cable longer than 1e-9 l_i, at this recorded state."""
    o = plant.outputs()
    assert np.all(o["tensions"] >= 0.0), o["tensions"]
    assert np.all(o["lengths"] <= plant.params.l * (1 + 1e-9)), o["lengths"] - plant.params.l
    C = plant.state.attachment_points(plant.params)
    assert np.all(np.linalg.norm(C - o["quad_positions"], axis=1) <= plant.params.l * (1 + 1e-9))


# --------------------------------------------------------------------------- the twin
def test_hybrid_derivative_matches_the_readable_twin():
    rng = np.random.default_rng(2411)
    cases = 0
    for n in range(1, 7):
        for _ in range(30):
            p = random_params(rng, n)
            slack = rng.random(n) < 0.5
            if not slack.any():
                slack[rng.integers(n)] = True
            s = random_hybrid_state(rng, p, slack)
            f, M, d = rng.uniform(0.0, 40.0, n), rng.normal(size=(n, 3)) * 0.5, random_dist(rng, n)
            got = accelerations(s, f, M, d, p)
            ref = twin_accelerations(p, s, f, M, d)
            for key in ("x0_ddot", "W0_dot", "x_ddot", "tensions", "w_dot", "W_dot"):
                assert rel_err(got[key], ref[key]) < 1e-9 or np.allclose(got[key], ref[key], atol=1e-12), \
                    (n, key, got[key], ref[key])
            np.testing.assert_array_equal(got["tensions"][slack], 0.0)
            # the hybrid derivative: a slack vehicle's own state moves with its velocity and
            # free acceleration; its q_i, omega_i slots (and a taut one's x_i, v_i) stand still
            dz, o = got["dz"], 18 + 18 * n
            xs, vs = dz[o:o + 3 * n].reshape(n, 3), dz[o + 3 * n:].reshape(n, 3)
            np.testing.assert_allclose(xs[slack], s.quad_velocities(p)[slack], atol=1e-12)
            np.testing.assert_allclose(vs[slack], ref["x_ddot"][slack], atol=1e-12)
            assert np.all(xs[~slack] == 0) and np.all(vs[~slack] == 0)
            assert np.all(dz[18:18 + 6 * n].reshape(2, n, 3)[:, slack] == 0)
            cases += 1
    assert cases == 180


def test_the_twin_detects_a_slack_cable_that_still_pulls():
    """The comparison can fail: the all-taut model of a state with a slack cable differs."""
    rng = np.random.default_rng(5)
    p = random_params(rng, 3)
    s = random_hybrid_state(rng, p, np.array([True, False, False]))
    f, M, d = rng.uniform(5, 20, 3), np.zeros((3, 3)), random_dist(rng, 3)
    ref = twin_accelerations(p, s, f, M, d)
    s_taut = s.copy()
    s_taut.taut[:] = True
    wrong = twin_accelerations(p, s_taut, f, M, d)
    assert rel_err(wrong["x0_ddot"], ref["x0_ddot"]) > 1e-3


def twin_step(p, s, f, M, d, h):
    """One ODE3 (Bogacki-Shampine) step of the hybrid state written on its parts: the
    payload, the taut cables (q, omega), the slack vehicles (x, v), the attitudes;
    then q_i, omega_i of a slack cable from the geometry (H3) and the projection."""
    slack = ~s.taut

    def pack(s):
        return np.concatenate([s.x0, s.v0, s.R0.ravel(), s.W0, s.q.ravel(), s.w.ravel(), s.R.ravel(),
                               s.W.ravel(), s.quad_positions(p).ravel(), s.quad_velocities(p).ravel()])

    def rate(y):
        st = unpack(y)
        a = twin_accelerations(p, st, f, M, d)
        dq = np.where(slack[:, None], 0.0, np.cross(st.w, st.q))
        return np.concatenate([st.v0, a["x0_ddot"], (st.R0 @ hat(st.W0)).ravel(), a["W0_dot"], dq.ravel(),
                               a["w_dot"].ravel(), np.array([R @ hat(W) for R, W in zip(st.R, st.W)]).ravel(),
                               a["W_dot"].ravel(), np.where(slack[:, None], st.quad_velocities(p), 0.0).ravel(),
                               np.where(slack[:, None], a["x_ddot"], 0.0).ravel()])

    def unpack(y):
        z = np.asarray(y, dtype=float)
        return PlantState.from_hybrid(z, s.taut, p)

    A, b = np.array([[0, 0, 0], [1 / 2, 0, 0], [0, 3 / 4, 0]]), np.array([2 / 9, 1 / 3, 4 / 9])
    y = pack(s)
    k = []
    for j in range(3):
        k.append(rate(y + h * sum(A[j, i] * k[i] for i in range(j))))
    y = y + h * sum(b[j] * k[j] for j in range(3))
    # projection onto SO(3) x S^2, then a slack cable's q_i, omega_i from the geometry (H3)
    n = p.n
    st = PlantState.unpack(y[:18 + 18 * n], n)
    q = st.q / np.linalg.norm(st.q, axis=1)[:, None]
    w = st.w - np.einsum("ij,ij->i", st.w, q)[:, None] * q
    st = PlantState(st.x0, st.v0, project_so3(st.R0), st.W0, q, w, np.array([project_so3(R) for R in st.R]), st.W)
    return PlantState.from_hybrid(np.concatenate([st.pack(), y[18 + 18 * n:]]), s.taut, p)


def test_slack_flight_step_equals_the_readable_reference():
    """Five ODE3 steps of 0.5 ms with one or two cables slack (no event in them)."""
    rng = np.random.default_rng(7)
    p = paper_params(dt=5e-4)
    for seed in range(4):
        slack = np.array([True, seed % 2 == 0, False])
        s0 = random_hybrid_state(np.random.default_rng(seed), p, slack, spread=(0.6, 0.8))
        f, M = rng.uniform(5.0, 25.0, 3), rng.normal(scale=0.05, size=(3, 3))
        d = Disturbances(rng.normal(size=3), rng.normal(size=3) * 0.2, rng.normal(size=(3, 3)),
                         rng.normal(size=(3, 3)) * 0.01, rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1)
        tables = tuple(np.tile(v, (15,) + (1,) * v.ndim) for v in d)
        z = s0.hybrid(p)
        integrate(z, 5e-4, 5, f, M, tables, p, taut=s0.taut)
        want = s0
        for _ in range(5):
            want = twin_step(p, want, f, M, d, 5e-4)
        got = PlantState.from_hybrid(z, s0.taut, p)
        tol = 1e-12 * max(1.0, np.abs(want.hybrid(p)).max())      # as test_integrators' twin
        # the integrated parts (a slack cable's q_i, omega_i, d_i follow from them by (H3))
        for key in ("x0", "v0", "R0", "W0", "R", "W"):
            np.testing.assert_allclose(getattr(got, key), getattr(want, key), rtol=0, atol=tol, err_msg=key)
        for key in ("q", "w"):
            np.testing.assert_allclose(getattr(got, key)[~slack], getattr(want, key)[~slack], rtol=0, atol=tol)
        for fn in ("quad_positions", "quad_velocities"):
            np.testing.assert_allclose(getattr(got, fn)(p)[slack], getattr(want, fn)(p)[slack], rtol=0, atol=tol)
        assert np.all(got.d[slack] < p.l[slack])


# --------------------------------------------------------------------------- the impact
def lcp_by_enumeration(A, b, bilateral=None):
    """The LCP's solution as the one active set S with P_S = -A_SS^-1 b_S >= 0 and
    (A P + b) >= 0 off S (unique for a positive definite A); rows ``bilateral`` always
    in S, their P of either sign (a mixed LCP)."""
    m = b.size
    fixed = np.zeros(m, dtype=bool) if bilateral is None else bilateral
    found = []
    for mask in itertools.product([False, True], repeat=m):
        S = np.array(mask, dtype=bool) | fixed
        P = np.zeros(m)
        if S.any():
            P[S] = np.linalg.solve(A[np.ix_(S, S)], -b[S])
        sig = A @ P + b
        if np.all(P[S & ~fixed] >= -1e-12) and np.all(sig[~S] >= -1e-12):
            found.append(np.where(fixed, P, np.maximum(P, 0.0)))
    assert found
    return found[0]


def test_murty_solves_the_complementarity_problem():
    rng = np.random.default_rng(9)
    for m in range(1, 8):
        for _ in range(40):
            B = rng.normal(size=(m, m))
            A = B @ B.T + 0.1 * np.eye(m)
            b = rng.normal(size=m)
            np.testing.assert_allclose(hybrid.lcp_murty(A, b), lcp_by_enumeration(A, b), atol=1e-10)


def twin_impact(p, s, hit):
    """The impact in maximal coordinates: V = (v0, Omega0, v_1..v_n), M block diagonal,
    one row J_k per cable taking part (every taut one and ``hit``), d_dot- = J V, impulses
    from the LCP by enumeration, V+ = V- - M^-1 J^T P (Eqs. (H6)-(H8), e = 0)."""
    n = p.n
    part = np.flatnonzero(s.taut | hit)
    Mm = np.zeros((6 + 3 * n, 6 + 3 * n))
    Mm[0:3, 0:3] = p.m0 * np.eye(3)
    Mm[3:6, 3:6] = p.J0
    for i in range(n):
        Mm[6 + 3 * i:9 + 3 * i, 6 + 3 * i:9 + 3 * i] = p.m[i] * np.eye(3)
    V = np.concatenate([s.v0, s.W0, s.quad_velocities(p).ravel()])
    C, x = s.attachment_points(p), s.quad_positions(p)
    J = np.zeros((part.size, 6 + 3 * n))
    for j, k in enumerate(part):
        q = (C[k] - x[k]) / np.linalg.norm(C[k] - x[k])
        J[j, 0:3] = q
        J[j, 3:6] = np.cross(p.rho[k], s.R0.T @ q)
        J[j, 6 + 3 * k:9 + 3 * k] = -q
    Minv = np.linalg.inv(Mm)
    A = J @ Minv @ J.T
    P = lcp_by_enumeration(A, -(J @ V))
    # (H8'): a taut cable the impact leaves approaching slower than min_rebound_speed stays taut
    keep = s.taut[part] & (P == 0) & (A @ P - J @ V < p.min_rebound_speed)
    if keep.any():
        P = lcp_by_enumeration(A, -(J @ V), keep)
    return V - Minv @ J.T @ P, part, P


def test_impact_equals_the_mass_matrix_twin():
    rng = np.random.default_rng(12)
    p = paper_params(n=4)
    checked = 0
    for _ in range(60):
        slack = rng.random(4) < 0.5
        slack[0] = True
        s = random_hybrid_state(rng, p, slack, spread=(1.0, 1.0))   # the slack ones at their length
        s.d_dot = np.where(slack, np.abs(s.d_dot), 0.0)             # ... and stretching
        z, taut = s.hybrid(p), s.taut.astype(np.int64)
        P = hybrid.impact(z, taut, slack, p)
        Vt, part, Pt = twin_impact(p, s, slack)
        after = PlantState.from_hybrid(z, taut, p)
        V = np.concatenate([after.v0, after.W0, after.quad_velocities(p).ravel()])
        np.testing.assert_allclose(P[part], Pt, atol=1e-10)
        # the twin's velocities, but a cable that stays taut loses its (zero) rate along itself
        np.testing.assert_allclose(V, Vt, atol=1e-9)
        checked += 1
    assert checked == 60


def _momentum(p, st):
    v, x = st.quad_velocities(p), st.quad_positions(p)
    lin = p.m0 * st.v0 + p.m @ v
    ang = p.m0 * np.cross(st.x0, st.v0) + st.R0 @ p.J0 @ st.W0 + np.sum(p.m[:, None] * np.cross(x, v), axis=0)
    return lin, ang


def _kinetic(p, st):
    v = st.quad_velocities(p)
    return 0.5 * p.m0 * st.v0 @ st.v0 + 0.5 * st.W0 @ p.J0 @ st.W0 + 0.5 * np.sum(p.m * np.sum(v * v, axis=1))


@pytest.mark.parametrize("restitution", [0.0, 0.5, 1.0])
def test_momentum_is_conserved_across_every_impact(restitution):
    """Gravity and thrust off: every slack -> taut event conserves the linear and the
    angular momentum to 1e-10 (relative); it loses kinetic energy (>= 0), none with e = 1."""
    impacts = 0
    for seed in range(3):
        rng = np.random.default_rng(seed)
        base = paper_params(n=3, dt=5e-4, integrator="rk4")
        p = PlantParams(n=3, g=0.0, m0=1.0, J0=base.J0, rho=base.rho, l=base.l, m=np.array([1.0, 0.8, 1.3]),
                        J=base.J, physics_dt=5e-4, integrator="rk4", restitution=restitution)
        s = random_hybrid_state(rng, p, np.array([True, True, True]), rate=1.0, spread=(0.6, 0.9))
        plant = Plant(p, s)
        plant.event_log = []
        for _ in range(40):
            plant.step(plant.t, np.zeros(3), np.zeros((3, 3)), period=0.025)
            check_limits(plant)
        for ev in plant.event_log:
            if ev["kind"] != "impact":
                continue
            impacts += 1
            a = PlantState.from_hybrid(*ev["before"], p)
            b = PlantState.from_hybrid(*ev["after"], p)
            for m_a, m_b in zip(_momentum(p, a), _momentum(p, b)):
                assert np.linalg.norm(m_b - m_a) <= 1e-10 * max(np.linalg.norm(m_a), 1.0), (m_a, m_b)
            lost = _kinetic(p, a) - _kinetic(p, b)
            if restitution == 1.0 and np.all(ev["impulse"] >= 0):
                assert abs(lost) <= 1e-10 * _kinetic(p, a)
            assert lost >= -1e-10 * _kinetic(p, a)
            assert np.all(ev["impulse"] >= -p.min_rebound_speed * p.m.max())
    assert impacts >= 6


def test_energy_is_conserved_between_events_in_slack_flight():
    """No thrust, no disturbance, every cable slack at the start; RK4 at 0.5 ms over 5 s:
    the energy at every physics-step boundary and at every event stays that of the last
    impact to 1e-8 (relative; the sum over the segments between impacts); impacts only lose."""
    rng = np.random.default_rng(3)
    p = paper_params(n=3, dt=5e-4, integrator="rk4")
    s = random_hybrid_state(rng, p, np.array([True, True, True]), rate=0.3, spread=(0.7, 0.9))
    plant = Plant(p, s)
    plant.event_log = []
    E0 = energy(plant.state, p)
    seg_start, worst, total, seen = E0, 0.0, 0.0, 0
    for _ in range(10000):
        plant.step(plant.t, np.zeros(3), np.zeros((3, 3)))
        for ev in plant.event_log[seen:]:
            if ev["kind"] == "impact":
                Eb = energy(PlantState.from_hybrid(*ev["before"], p), p)
                total += max(worst, abs(Eb - seg_start))
                Ea = energy(PlantState.from_hybrid(*ev["after"], p), p)
                assert Ea <= Eb + 1e-10 * abs(E0)
                seg_start, worst = Ea, 0.0
        seen = len(plant.event_log)
        worst = max(worst, abs(energy(plant.state, p) - seg_start))
    total += worst
    assert plant.t == pytest.approx(5.0)
    assert sum(ev["kind"] == "impact" for ev in plant.event_log) >= 2
    assert total <= 1e-8 * abs(E0), total / abs(E0)


# --------------------------------------------------------------------------- the drop test
def drop_run(integrator, dt, t_end=None):
    """Four vehicles on a square hold the payload at rest, cables tilted 30 deg outwards;
    at t = 0 the first vehicle's thrust is cut. Returns the plant, the recorded
    (t, state, outputs) of every physics step, and the hover command."""
    p = paper_params(n=4, dt=dt, integrator=integrator)
    s = splayed_rest(p, np.radians(30.0))
    from cable_sim import hover_thrusts
    f, M = hover_thrusts(p, s)
    f = f.copy()
    f[0] = 0.0
    plant = Plant(p, s)
    plant.event_log = []
    rec = [(0.0, plant.state, plant.outputs())]
    while True:
        plant.step(plant.t, f, M)
        rec.append((plant.t, plant.state, plant.outputs()))
        if t_end is None and any(e["kind"] == "impact" for e in plant.event_log):
            return plant, rec, s
        if t_end is not None and plant.t >= t_end - 1e-12:
            return plant, rec, s


@pytest.mark.parametrize("integrator", ["ode3", "rk4"])
def test_drop_against_the_closed_form(integrator):
    plant, rec, s0 = drop_run(integrator, 5e-4)
    p = plant.params
    ev = plant.event_log
    # the cable slackens in the first step (at t = 0: the thrust cut makes its tension < 0)
    assert ev[0]["kind"] == "slack" and ev[0]["t"] == 0.0 and list(ev[0]["cables"]) == [0]
    assert not rec[1][2]["taut"][0] and rec[1][2]["taut"][1:].all()
    x0, v0 = s0.quad_positions(p)[0], s0.quad_velocities(p)[0]
    impact = next(e for e in ev if e["kind"] == "impact")
    assert list(impact["cables"]) == [0]
    t_hit = impact["t"]
    # free fall while slack: x(0) + v(0) t - g t^2/2 e3, to 1e-9 m
    slack_steps = [(t, o) for t, _, o in rec[1:] if t < t_hit]
    assert len(slack_steps) > 500
    for t, o in slack_steps:
        np.testing.assert_allclose(o["quad_positions"][0], x0 + v0 * t - 0.5 * p.g * t * t * E3, rtol=0, atol=1e-9)
        assert o["tensions"][0] == 0.0 and o["lengths"][0] < p.l[0]
    for _, _, o in rec:
        assert np.all(o["tensions"] >= 0.0) and np.all(o["lengths"] <= p.l * (1 + 1e-9))
    # the time the two ends' own trajectories predict: C_1 from the last recorded state
    # before the impact (second-order Taylor with its recorded acceleration; the payload does
    # not feel a slack cable) against the vehicle's closed form
    t_k, st, o = [r for r in rec if r[0] < t_hit][-1]
    rho = p.rho[0]
    Ck = st.x0 + st.R0 @ rho
    vCk = st.v0 + st.R0 @ np.cross(st.W0, rho)
    aCk = o["x0_ddot"] + st.R0 @ (np.cross(o["W0_dot"], rho) + np.cross(st.W0, np.cross(st.W0, rho)))

    def gap(t):
        tau = t - t_k
        C = Ck + vCk * tau + 0.5 * aCk * tau * tau
        return np.linalg.norm(C - (x0 + v0 * t - 0.5 * p.g * t * t * E3)) - p.l[0]

    t_pred = brentq(gap, t_k, t_k + p.physics_dt, xtol=1e-14)
    assert abs(t_hit - t_pred) < 1e-6, (t_hit, t_pred)
    # located to the tolerance: the cable's length at the event is l within 1e-9 l
    before = PlantState.from_hybrid(*impact["before"], p)
    assert abs(np.linalg.norm(before.attachment_points(p)[0] - before.quad_positions(p)[0]) - p.l[0]) < 1e-9
    assert EVENT_TIME_TOL <= 1e-9


# --------------------------------------------------------------------------- order with an event
@pytest.mark.parametrize("integrator,order", [("ode3", 3), ("rk4", 4)])
def test_event_splitting_keeps_the_order(integrator, order):
    """The drop run through its impact (0.55 s) to 0.6 s: the error of the final state
    against a fine-step run falls as h^order."""
    t_end = 0.6
    hs = [1 / 400, 1 / 800, 1 / 1600, 1 / 3200]
    errs = []
    ref_plant = drop_run("rk4", 1 / 12800, t_end)[0]
    for h in hs:
        plant = drop_run(integrator, h, t_end)[0]
        assert any(e["kind"] == "impact" for e in plant.event_log)
        np.testing.assert_array_equal(plant.taut, ref_plant.taut)
        errs.append(np.max(np.abs(plant.state_vector - ref_plant.state_vector)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert order - 0.3 < slope < order + 0.3, (slope, errs)


@pytest.mark.parametrize("integrator", ["ode3", "rk4"])
def test_a_tension_that_crosses_zero_inside_a_step_is_located_to_1e9_s(integrator):
    """A hovering system under a vertical payload force F(t) = A sin(2 pi t) moves as one rigid
    body while its cables are taut (a = F/m_tot), so each tension is
    T = (m0 g - F (1 - m0/m_tot))/3 and every cable slackens when F reaches
    m0 g m_tot/(m_tot - m0): at a time inside a physics step, located to 1e-9 s."""
    from cable_sim import hover_thrusts, state_on_reference
    from cable_sim.disturbances import DisturbanceModel
    p = paper_params(n=3, dt=5e-4, integrator=integrator)
    A = 20.0
    dist = DisturbanceModel.from_dict({"payload_force": {"type": "sinusoid", "amplitude": [0.0, 0.0, A],
                                                         "frequency_hz": [1.0, 1.0, 1.0]}}, 3)
    z = np.zeros(3)
    s = state_on_reference(p, np.array([0.0, 0.0, 1.0]), z, z, np.eye(3), z, z)
    f, M = hover_thrusts(p, s)
    plant = Plant(p, s, dist)
    plant.event_log = []
    while not plant.event_log:
        plant.step(plant.t, f, M, period=2.5e-3)
        check_limits(plant)
    t_star = np.arcsin(p.m0 * p.g * p.total_mass / (p.total_mass - p.m0) / A) / (2 * np.pi)
    first = plant.event_log[0]
    assert first["kind"] == "slack"
    assert abs(first["t"] - t_star) < 1e-9, (first["t"], t_star)
    assert (first["t"] / p.physics_dt) % 1.0 > 1e-3          # inside a step, not on its boundary
    assert first["tension"] < 0.0 and abs(first["tension"]) < 1e-6
    for _ in range(4):                                     # all three go slack there
        plant.step(plant.t, f, M, period=2.5e-3)
    assert not plant.taut.any()
    assert all(abs(e["t"] - t_star) < 1e-9 for e in plant.event_log[:3])


def test_lengths_kernel_equals_the_geometry():
    """dynamics.lengths_kernel (numba) against hybrid.lengths (numpy) and PlantState's (H3)."""
    from cable_sim.dynamics import lengths_kernel
    rng = np.random.default_rng(21)
    for n in (1, 3, 6):
        p = random_params(rng, n)
        slack = rng.random(n) < 0.6
        s = random_hybrid_state(rng, p, slack)
        z, taut = s.hybrid(p), s.taut.astype(np.int64)
        d, rate = np.empty(n), np.empty(n)
        worst = lengths_kernel(z, taut, p.rho, p.l, d, rate)
        dn, rn = hybrid.lengths(z, taut, p)
        np.testing.assert_allclose(d, dn, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(rate, rn, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(d, s.lengths(p), rtol=1e-12)
        np.testing.assert_allclose(rate, s.length_rates(), rtol=1e-10, atol=1e-12)
        assert worst == (np.min(d[slack] / p.l[slack]) if slack.any() else np.inf)
