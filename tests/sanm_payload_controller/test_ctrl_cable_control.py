"""cable_control.py (Secs. 2.1 Eq. (14), 3.6): physics of u_par / u_perp, degenerate input."""
import copy

import numpy as np
import pytest

from sanm_common.errors import InputRejected
from sanm_common.records import record_of
from sanm_common.so3 import expm_so3, hat
from sanm_payload_controller import CableController, PayloadController
from sanm_payload_controller.cable_control import (attachment_acceleration_to, cable_errors_to,
                                                   normal_component_to, parallel_component_to)
from sanm_payload_controller.tension_planner import TensionPlanner

from spc_testkit import RigidCablePlant, base_params

DT = 0.0025
RHO = np.array([[1, 0, 0], [-.5, np.sqrt(3) / 2, 0], [-.5, -np.sqrt(3) / 2, 0]])


def _frame_from_b3(b3):
    b1 = np.cross([0.3, 1.0, 0.2], b3)
    b1 /= np.linalg.norm(b1)
    return np.column_stack([b1, np.cross(b3, b1), b3])


def _u_from_kernels(s, mu_d, q_d, w_d, w_d_dot, a0, Wd0, m, l, kq, kw, sign=+1.0):
    n = s["q"].shape[0]
    a, mu, u_par, u_perp = (np.empty((n, 3)) for _ in range(4))
    e_q, e_w = np.empty((n, 3)), np.empty((n, 3))
    attachment_acceleration_to(s["R0"], s["W0"], a0, Wd0, RHO, 9.81, a)
    parallel_component_to(mu_d, s["q"], s["w"], a, m, l, mu, u_par)
    if sign < 0:   # the printed Eq. (14): - m (q q^T) a
        u_par -= 2 * m[:, None] * np.einsum("ij,ij->i", s["q"], a)[:, None] * s["q"]
    cable_errors_to(s["q"], q_d, s["w"], w_d, e_q, e_w)
    c = record_of([("m_ref", m), ("l", l), ("kq", kq), ("kw", kw)])
    normal_component_to(s["q"], s["w"], e_q, e_w, w_d, w_d_dot, a, np.zeros((n, 3)), c[0], u_perp)
    return u_par + u_perp, mu, e_q, e_w


def _closed_loop_accels(plant, s, mu_d, q_d, w_d, w_d_dot, kq, kw, sign=+1.0):
    """Fixed point of  a_i(x) -> u -> plant accelerations x  (affine: solve it exactly)."""
    def plant_acc(x):
        u, *_ = _u_from_kernels(s, mu_d, q_d, w_d, w_d_dot, x[:3], x[3:], plant.m, plant.l, kq, kw, sign)
        s2 = dict(s)
        s2["R"] = np.stack([_frame_from_b3(ui / np.linalg.norm(ui)) for ui in u])
        d = plant.deriv(0.0, s2, np.linalg.norm(u, axis=1), np.zeros((3, 3)))
        return np.concatenate([d["v0"], d["W0"]]), d
    b, _ = plant_acc(np.zeros(6))
    A = np.column_stack([plant_acc(e)[0] - b for e in np.eye(6)])
    x = np.linalg.solve(np.eye(6) - A, b)
    _, d = plant_acc(x)
    return x, d


def _random_case(rng):
    q = np.tile([0.0, 0.0, -1.0], (3, 1)) + rng.normal(scale=0.3, size=(3, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w = rng.normal(size=(3, 3))
    w -= np.einsum("ij,ij->i", w, q)[:, None] * q
    s = dict(x0=np.zeros(3), v0=rng.normal(size=3), R0=expm_so3(rng.normal(scale=0.3, size=3)),
             W0=rng.normal(scale=0.5, size=3), q=q, w=w, R=np.tile(np.eye(3), (3, 1, 1)),
             W=np.zeros((3, 3)))
    mu_d = TensionPlanner(RHO).plan(s["R0"], rng.normal(size=3) + [0, 0, 30], rng.normal(size=3))
    q_d = -mu_d / np.linalg.norm(mu_d, axis=1)[:, None]
    w_d = rng.normal(size=(3, 3))
    w_d -= np.einsum("ij,ij->i", w_d, q_d)[:, None] * q_d
    return s, mu_d, q_d, w_d, rng.normal(size=(3, 3))


def test_corrected_parallel_component_delivers_the_planned_tension():
    """With the exact a_i, the plant's cable force on the payload equals mu_i = (q q^T) mu_id."""
    rng = np.random.default_rng(11)
    plant = RigidCablePlant(m0=2.0, J0=[0.3, 0.2, 0.4], rho=RHO, l=[1.0, 0.8, 1.2],
                            m=[1.0, 1.3, 0.7], J=[0.04, 0.04, 0.08])
    for _ in range(10):
        s, mu_d, q_d, w_d, w_dd = _random_case(rng)
        x, d = _closed_loop_accels(plant, s, mu_d, q_d, w_d, w_dd, 100.0, 20.0)
        _, mu, *_ = _u_from_kernels(s, mu_d, q_d, w_d, w_dd, x[:3], x[3:], plant.m, plant.l, 100., 20.)
        np.testing.assert_allclose(-d["T"][:, None] * s["q"], mu, atol=1e-9)
        # printed sign: the delivered tension is off by 2 m_i (q . a_i)
        x2, d2 = _closed_loop_accels(plant, s, mu_d, q_d, w_d, w_dd, 100.0, 20.0, sign=-1.0)
        _, mu2, *_ = _u_from_kernels(s, mu_d, q_d, w_d, w_dd, x2[:3], x2[3:], plant.m, plant.l, 100., 20.,
                                     sign=-1.0)
        assert np.max(np.abs(-d2["T"][:, None] * s["q"] - mu2)) > 1.0


def test_normal_component_gives_the_designed_cable_error_dynamics():
    """-[q]x^2 e_w' = -kq e_q - kw e_w (paper Sec. 4.1 (3)) with exact a_i, Delta = 0."""
    rng = np.random.default_rng(12)
    plant = RigidCablePlant(m0=2.0, J0=[0.3, 0.2, 0.4], rho=RHO, l=[1.0, 0.8, 1.2],
                            m=[1.0, 1.3, 0.7], J=[0.04, 0.04, 0.08])
    kq, kw = 37.0, 11.0
    for _ in range(10):
        s, mu_d, q_d, w_d, w_dd = _random_case(rng)
        x, d = _closed_loop_accels(plant, s, mu_d, q_d, w_d, w_dd, kq, kw)
        _, _, e_q, e_w = _u_from_kernels(s, mu_d, q_d, w_d, w_dd, x[:3], x[3:], plant.m, plant.l, kq, kw)
        for i in range(3):
            q, w = s["q"][i], s["w"][i]
            qdot = np.cross(w, q)
            Q, Qd = hat(q), hat(qdot)
            e_w_dot = d["w"][i] + (Qd @ Q + Q @ Qd) @ w_d[i] + Q @ Q @ w_dd[i]
            np.testing.assert_allclose(-Q @ Q @ e_w_dot, -kq * e_q[i] - kw * e_w[i], atol=1e-8)


def _hover(n=3):
    return dict(x0=np.zeros(3), v0=np.zeros(3), R0=np.eye(3), W0=np.zeros(3),
                q=np.tile([0.0, 0.0, -1.0], (n, 1)), w=np.zeros((n, 3)))


def test_hover_exact():
    d = base_params()
    pc, cc = PayloadController(d), CableController(d)
    ref = dict(x=np.zeros(3), v=np.zeros(3), a=np.zeros(3), R=np.eye(3), W=np.zeros(3), W_dot=np.zeros(3))
    o = pc.update(0, DT, _hover(), ref)
    for mode in ("command", "model"):
        d["controller"]["accel_estimate"] = mode
        c = CableController(d).update(0, DT, _hover(), o["F_d"], o["M_d"], o["delta_xi"], payload=o)
        np.testing.assert_allclose(c["u"], np.tile([0, 0, 9.81 / 3 + 9.81], (3, 1)), atol=1e-12)
        np.testing.assert_allclose(c["q_d"], _hover()["q"], atol=1e-15)
        assert np.abs(c["e_q"]).max() < 1e-14 and np.all(c["w_d"] == 0) and not c["q_d_hold"].any()
    assert cc is not None


def test_zero_tension_holds_direction_never_nan():
    d = base_params()
    d["controller"]["accel_estimate"] = "model"
    cc = CableController(d)
    s = _hover()
    s["q"][1] = [0.6, 0.0, -0.8]
    c = cc.update(0, DT, s, np.zeros(3), np.zeros(3))                 # mu_d = 0 from the start
    assert c["q_d_hold"].all() and np.allclose(c["q_d"], s["q"])
    assert all(np.all(np.isfinite(v)) for v in c.values())
    c1 = cc.update(DT, DT, s, [0, 0, 9.81], np.zeros(3))
    c2 = cc.update(2 * DT, DT, s, [0, 0, 1e-9], np.zeros(3))         # ||mu_d|| < mu_min
    assert c2["q_d_hold"].all() and np.array_equal(c2["q_d"], c1["q_d"])
    assert all(np.all(np.isfinite(v)) for v in c2.values())


@pytest.mark.parametrize("key,value,message", [
    ("w", np.full((3, 3), np.nan), "state.w is not finite"),
    ("q", np.tile([0.0, 0.0, -1.1], (3, 1)), "state.q is not a unit vector"),
    ("R0", np.ones((3, 3)), "state.R0 is not a rotation"),
    ("F_d", [np.nan, 0, 0], "F_d is not finite"),
])
def test_rejects_without_touching_state(key, value, message):
    cc = CableController(base_params())
    pc = PayloadController(base_params())
    ref = dict(x=np.zeros(3), v=np.zeros(3), a=np.zeros(3), R=np.eye(3), W=np.zeros(3), W_dot=np.zeros(3))
    s = _hover()
    o = pc.update(0, DT, s, ref)
    cc.update(0, DT, s, o["F_d"], o["M_d"], o["delta_xi"], payload=o)
    before = copy.deepcopy(cc.__dict__)
    F = o["F_d"]
    if key == "F_d":
        F = value
    else:
        s[key] = value
    with pytest.raises(InputRejected, match=message):
        cc.update(DT, DT, s, F, o["M_d"], o["delta_xi"], payload=o)
    for k, v in before.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, cc.__dict__[k]), k


def test_command_mode_needs_payload():
    cc = CableController(base_params())
    with pytest.raises(InputRejected, match="needs payload="):
        cc.update(0, DT, _hover(), [0, 0, 9.81], np.zeros(3))


def test_feedforward_off_gives_zero_and_filtered_tracks_rotation():
    d = base_params()
    d["controller"]["accel_estimate"] = "model"
    d["controller"]["cable_feedforward"] = "none"
    c = CableController(d).update(0, DT, _hover(), [3.0, 0, 9.81], np.zeros(3))
    assert np.all(c["w_d"] == 0) and np.all(c["w_d_dot"] == 0)
    # filtered: F_d rotating about e3 at Om -> q_d rotates at Om: w_d -> Om P_perp(q_d) e3
    d["controller"]["cable_feedforward"] = "filtered"
    cc = CableController(d)
    Om = 0.2
    for k in range(int(6.0 / DT)):
        t = k * DT
        F = [3.0 * np.cos(Om * t), 3.0 * np.sin(Om * t), 9.81]
        c = cc.update(t, DT, _hover(), F, np.zeros(3))
    for qd, wd in zip(c["q_d"], c["w_d"]):
        true = Om * (np.array([0, 0, 1.0]) - qd[2] * qd)
        np.testing.assert_allclose(wd, true, atol=0.05 * np.linalg.norm(true))


# --------------------------------------------------------------------------- readable reference
def expected(c, s, F_d, M_d, d_xi, payload=None):
    """Vector-form numpy of Secs. 3.5-3.6 for one period without history (the first
    step, or cable_feedforward 'none': w_id = w_id' = 0), written from the paper's
    equations (Eq. (14) with the corrected sign, docs/equations.md §2) and
    independent of the kernels: the tension planner as lstsq's minimum-norm
    solution, cross products and [.]x matrices instead of unrolled loops."""
    n, e3 = c.n, np.array([0.0, 0.0, 1.0])
    R0, W0, q, w = s["R0"], s["W0"], s["q"], s["w"]
    # Sec. 3.5: sum mu_id = F_d, sum [rho_i]x R0^T mu_id = M_d, minimum norm
    A = np.vstack([np.hstack([np.eye(3)] * n), np.hstack([hat(r) @ R0.T for r in c.rho])])
    mu_d = np.linalg.lstsq(A, np.concatenate([F_d, M_d]), rcond=None)[0].reshape(n, 3)
    q_d = -mu_d / np.linalg.norm(mu_d, axis=1)[:, None]
    w_d = w_d_dot = np.zeros((n, 3))
    if c.accel_estimate == "command":   # x0'' = U_x / m_bar - g e3, Omega0' = U_R / J_bar
        a0, Wd0 = payload["U_x"] / payload["m0_hat"] - c.g * e3, payload["U_R"] / payload["J0_hat"]
    else:                               # the reference model m0', J0'
        J0 = np.diag(c.J0_ref)
        a0 = F_d / c.m0_ref - c.g * e3
        Wd0 = np.linalg.solve(J0, M_d - np.cross(W0, J0 @ W0))
    out = {k: np.zeros((n, 3)) for k in ("mu", "u_par", "u_perp", "e_q", "e_w", "a")}
    for i in range(n):
        qi, Qx = q[i], hat(q[i])
        wi = w[i] - (w[i] @ qi) * qi                      # the part that moves q_i
        a = a0 + c.g * e3 + R0 @ hat(W0) @ hat(W0) @ c.rho[i] - R0 @ hat(c.rho[i]) @ Wd0   # Eq. a_i
        mu = np.outer(qi, qi) @ mu_d[i]
        u_par = mu + c.m_ref[i] * c.l[i] * (wi @ wi) * qi + c.m_ref[i] * np.outer(qi, qi) @ a
        e_q = np.cross(q_d[i], qi)
        e_w = wi + Qx @ Qx @ w_d[i]
        q_dot = np.cross(wi, qi)
        u_perp = (c.m_ref[i] * c.l[i] * Qx @ (-c.kq * e_q - c.kw * e_w - (qi @ w_d[i]) * q_dot
                                               - Qx @ Qx @ w_d_dot[i])
                  - c.m_ref[i] * Qx @ Qx @ a - (-Qx @ Qx @ d_xi[i]))
        for k, v in (("mu", mu), ("u_par", u_par), ("u_perp", u_perp), ("e_q", e_q), ("e_w", e_w),
                     ("a", a)):
            out[k][i] = v
    out.update(mu_d=mu_d, q_d=q_d, u=out["u_par"] + out["u_perp"])
    return out


@pytest.mark.parametrize("accel", ["command", "model"])
def test_kernels_equal_the_readable_reference(accel):
    rng = np.random.default_rng(7)
    p = base_params()
    p["controller"]["accel_estimate"] = accel
    p["controller"]["cable_feedforward"] = "none"
    for _ in range(20):
        cc = CableController(p)
        c = cc.params
        s = _random_case(rng)[0]
        s["w"] = s["w"] + rng.normal(size=(c.n, 1)) * s["q"]     # a part along q_i: does not move it
        F_d = np.array([0.0, 0.0, c.m0_ref * c.g]) + rng.normal(scale=5.0, size=3)
        M_d = rng.normal(scale=2.0, size=3)
        d_xi = rng.normal(scale=0.5, size=(c.n, 3))
        payload = {"U_x": F_d + rng.normal(size=3), "U_R": M_d + rng.normal(size=3),
                   "m0_hat": 1.0 + rng.uniform(size=3), "J0_hat": 0.1 + rng.uniform(size=3)}
        got = cc.update(0.0, DT, s, F_d, M_d, d_xi, payload=payload)
        want = expected(c, s, F_d, M_d, d_xi, payload)
        for k, v in want.items():
            np.testing.assert_allclose(got[k], v, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(v).max()),
                                       err_msg=k)
