"""The plant derivative against an independent constrained Newton-Euler model."""
import numpy as np
import pytest

from cable_sim.disturbances import Disturbances
from cable_sim.dynamics import accelerations, derivative, energy
from cable_sim.params import PlantParams
from cable_sim.state import PlantState, offsets
from sanm_common.so3 import expm_so3, hat

E3 = np.array([0.0, 0.0, 1.0])


def random_inertia(rng, scale):
    """A physically valid inertia: principal moments of some mass
    distribution (b+c, a+c, a+b), randomly rotated."""
    a, b, c = rng.uniform(0.05, 1.0, 3) * scale
    Q = expm_so3(rng.normal(size=3) * 2.0)
    return Q @ np.diag([b + c, a + c, a + b]) @ Q.T


def random_params(rng, n):
    return PlantParams(
        n=n, g=rng.uniform(5.0, 12.0), m0=rng.uniform(0.3, 6.0),
        J0=random_inertia(rng, 0.5), rho=rng.normal(size=3 * n) * 0.7,
        l=rng.uniform(0.4, 2.5, n), m=rng.uniform(0.3, 2.5, n),
        J=np.array([random_inertia(rng, 0.03) for _ in range(n)]), physics_dt=1e-3)


def random_state(rng, n, rate=2.0):
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w = np.cross(q, rng.normal(size=(n, 3))) * rate          # omega_i normal to q_i
    return PlantState(rng.normal(size=3), rng.normal(size=3), expm_so3(rng.normal(size=3) * 2),
                      rng.normal(size=3) * rate, q, w,
                      np.array([expm_so3(rng.normal(size=3) * 2) for _ in range(n)]),
                      rng.normal(size=(n, 3)) * rate)


def random_dist(rng, n):
    return Disturbances(rng.normal(size=3) * 5, rng.normal(size=3), rng.normal(size=(n, 3)),
                        rng.normal(size=(n, 3)) * 0.1, rng.normal(size=3), rng.normal(size=3))


def newton_euler(p, s, f, M, d):
    """Independent model: payload, n point-mass quadrotors and n massless
    rigid links |x_i - x0 - R0 rho_i| = l_i. Unknowns (x0_ddot, W0_dot,
    x_i_ddot, T_i) from one linear system: Newton-Euler for every body plus
    the second time derivative of each squared length constraint. T_i is
    the tension (force +T_i e_i on the payload at C_i, e_i = (x_i - C_i)/l_i)."""
    n = p.n
    R0, W0 = s.R0, s.W0
    C = s.x0 + (R0 @ p.rho.T).T
    x = C - p.l[:, None] * s.q
    v = s.v0 + (R0 @ np.cross(W0, p.rho).T).T - p.l[:, None] * np.cross(s.w, s.q)
    N = 6 + 4 * n
    A = np.zeros((N, N))
    b = np.zeros(N)
    iT = 6 + 3 * n
    # payload translation
    A[0:3, 0:3] = p.m0 * np.eye(3)
    b[0:3] = d.payload_force + p.m0 * d.phi_x - p.m0 * p.g * E3
    # payload rotation
    A[3:6, 3:6] = p.J0
    b[3:6] = d.payload_moment + p.J0 @ d.phi_r - np.cross(W0, p.J0 @ W0)
    for i in range(n):
        di = x[i] - C[i]
        e = di / np.linalg.norm(di)
        A[0:3, iT + i] = -e
        A[3:6, iT + i] = -np.cross(p.rho[i], R0.T @ e)
        # quadrotor translation
        r = slice(6 + 3 * i, 9 + 3 * i)
        A[r, r] = p.m[i] * np.eye(3)
        A[r, iT + i] = e
        b[r] = f[i] * s.R[i][:, 2] + d.quad_force[i] - p.m[i] * p.g * E3
        # d/dt^2 |d_i|^2 = 0:  d.d_ddot + |d_dot|^2 = 0
        dd = v[i] - s.v0 - R0 @ np.cross(W0, p.rho[i])
        row = iT + i
        A[row, r] = di
        A[row, 0:3] = -di
        A[row, 3:6] = di @ R0 @ hat(p.rho[i])               # -R0 (W0_dot x rho) term
        b[row] = di @ R0 @ np.cross(W0, np.cross(W0, p.rho[i])) - dd @ dd
    z = np.linalg.solve(A, b)
    x0dd, W0d = z[0:3], z[3:6]
    xdd = z[6:iT].reshape(n, 3)
    T = z[iT:]
    Cdd = x0dd + (R0 @ (np.cross(W0d, p.rho) + np.cross(W0, np.cross(W0, p.rho))).T).T
    qdd = (Cdd - xdd) / p.l[:, None]
    wdot = np.cross(s.q, qdd)                               # = omega_dot when omega . q = 0
    Wdot = np.array([np.linalg.solve(p.J[i], M[i] - np.cross(s.W[i], p.J[i] @ s.W[i])
                                     + d.quad_moment[i]) for i in range(n)])
    return dict(x0_ddot=x0dd, W0_dot=W0d, x_ddot=xdd, tensions=T, w_dot=wdot, W_dot=Wdot)


def rel_err(a, b):
    return np.linalg.norm(np.asarray(a) - b) / max(np.linalg.norm(b), 1e-300)


def test_derivative_matches_newton_euler_random():
    rng = np.random.default_rng(20240611)
    worst = 0.0
    cases = 0
    for n in range(1, 7):
        for _ in range(40):
            p = random_params(rng, n)
            s = random_state(rng, n)
            f = rng.uniform(0.0, 40.0, n)
            M = rng.normal(size=(n, 3)) * 0.5
            d = random_dist(rng, n)
            got = accelerations(s.pack(), f, M, d, p)
            ref = newton_euler(p, s, f, M, d)
            for key in ("x0_ddot", "W0_dot", "x_ddot", "tensions", "w_dot", "W_dot"):
                e = rel_err(got[key], ref[key])
                worst = max(worst, e)
                assert e < 1e-9, (n, key, e)
            # kinematic part of the derivative and its consistency with the dict
            dy, o = got["dy"], offsets(n)
            np.testing.assert_allclose(dy[o["x0"]], s.v0, rtol=0, atol=0)
            np.testing.assert_allclose(dy[o["v0"]], got["x0_ddot"], rtol=0, atol=0)
            np.testing.assert_allclose(dy[o["R0"]].reshape(3, 3), s.R0 @ hat(s.W0), atol=1e-14)
            np.testing.assert_allclose(dy[o["q"]].reshape(n, 3), np.cross(s.w, s.q), atol=1e-14)
            np.testing.assert_allclose(dy[o["R"]].reshape(n, 3, 3),
                                       np.array([s.R[i] @ hat(s.W[i]) for i in range(n)]),
                                       atol=1e-14)
            np.testing.assert_allclose(derivative(s, f, M, d, p), dy, rtol=0, atol=0)
            cases += 1
    assert cases >= 200
    assert worst < 1e-9


def test_newton_euler_reference_detects_a_wrong_model():
    """The comparison can fail: a sign error in a disturbance channel is caught."""
    rng = np.random.default_rng(1)
    p, s = random_params(rng, 3), random_state(rng, 3)
    f, M, d = rng.uniform(5, 20, 3), np.zeros((3, 3)), random_dist(rng, 3)
    flipped = Disturbances(-d.payload_force, d.payload_moment, d.quad_force, d.quad_moment,
                           d.phi_x, d.phi_r)
    got = accelerations(s.pack(), f, M, flipped, p)
    assert rel_err(got["x0_ddot"], newton_euler(p, s, f, M, d)["x0_ddot"]) > 1e-3


def test_cable_angular_acceleration_stays_normal_to_cable():
    rng = np.random.default_rng(2)
    p, s = random_params(rng, 4), random_state(rng, 4)
    got = accelerations(s.pack(), rng.uniform(0, 30, 4), np.zeros((4, 3)), random_dist(rng, 4), p)
    assert np.max(np.abs(np.sum(got["w_dot"] * s.q, axis=1))) < 1e-12 * np.max(np.abs(got["w_dot"]))


def test_power_balance():
    """dE/dt along the derivative equals the power of all non-conservative
    inputs (thrust, moments, disturbances) - an energy-based check of the
    derivative independent of the Newton-Euler one."""
    rng = np.random.default_rng(3)
    for n in (1, 3, 5):
        p, s = random_params(rng, n), random_state(rng, n)
        f, M, d = rng.uniform(0, 30, n), rng.normal(size=(n, 3)), random_dist(rng, n)
        y = s.pack()
        dy = derivative(y, f, M, d, p)
        eps = 1e-6
        E = lambda yy: energy(PlantState.unpack(yy, n), p)
        dEdt = (E(y + eps * dy) - E(y - eps * dy)) / (2 * eps)
        vi = s.quad_velocities(p)
        power = (np.sum((f[:, None] * s.R[:, :, 2] + d.quad_force) * vi)
                 + np.sum((M + d.quad_moment) * s.W)
                 + (d.payload_force + p.m0 * d.phi_x) @ s.v0
                 + (d.payload_moment + p.J0 @ d.phi_r) @ s.W0)
        assert abs(dEdt - power) < 1e-6 * max(1.0, abs(power)), (n, dEdt, power)


def test_free_fall_has_zero_tension():
    """Zero thrust, no rotation: everything falls at g and the cables carry nothing."""
    rng = np.random.default_rng(4)
    p = random_params(rng, 3)
    s = random_state(rng, 3, rate=0.0)
    got = accelerations(s.pack(), np.zeros(3), np.zeros((3, 3)), None, p)
    np.testing.assert_allclose(got["tensions"], 0.0, atol=1e-12)
    np.testing.assert_allclose(got["x0_ddot"], -p.g * E3, atol=1e-12)
    np.testing.assert_allclose(got["x_ddot"], np.tile(-p.g * E3, (3, 1)), atol=1e-12)


def test_bad_state_vector_shape():
    rng = np.random.default_rng(5)
    p = random_params(rng, 2)
    with pytest.raises(ValueError):
        derivative(np.zeros(10), np.zeros(2), np.zeros((2, 3)), None, p)


def test_quad_kinematics_kernel_matches_state_helpers():
    from cable_sim.dynamics import quad_kinematics
    rng = np.random.default_rng(6)
    for n in (1, 4):
        p, s = random_params(rng, n), random_state(rng, n)
        xq, vq = quad_kinematics(s.pack(), p)
        np.testing.assert_allclose(xq, s.quad_positions(p), atol=1e-14)
        np.testing.assert_allclose(vq, s.quad_velocities(p), atol=1e-14)
        # consistent with the derivative: d/dt x_i along dy
        y = s.pack()
        dy = derivative(y, np.zeros(n), np.zeros((n, 3)), None, p)
        eps = 1e-7
        fd = (quad_kinematics(y + eps * dy, p)[0] - quad_kinematics(y - eps * dy, p)[0]) / (2 * eps)
        np.testing.assert_allclose(fd, vq, atol=1e-6)
