"""controller.tension_floor (cable_control.floor_tensions_to, docs/equations.md §5.1): the
planned tension along each measured cable kept in [tension_min, tension_max], q_id held
below the floor, a_i from the wrench actually planned; 'off' is the paper bit for bit."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError
from sanm_common.so3 import hat
from sanm_payload_controller import CableController
from sanm_payload_controller.cable_control import floor_tensions_to
from sanm_payload_controller.params import ControllerParams

from spc_testkit import base_params
from test_ctrl_cable_control import DT, _hover, _random_case

T_MIN, T_MAX = 2.5, 40.0


def _params(mode="project", accel="command"):
    p = base_params()
    c = p["controller"]
    c.update(tension_floor=mode, tension_min=T_MIN, tension_max=T_MAX, accel_estimate=accel,
             cable_feedforward="none")
    return p


def twin(c, s, F_d, M_d, d_xi, payload):
    """Vector-form numpy of Secs. 3.5-3.6 with the floor, one period without history
    (a floored cable's held q_id is then its measured q_i), written from §5.1 independently
    of the kernels: lstsq's minimum-norm tensions, per-cable projection, [.]x matrices."""
    n, e3 = c.n, np.array([0.0, 0.0, 1.0])
    R0, W0, q, w = s["R0"], s["W0"], s["q"], s["w"]
    A = np.vstack([np.hstack([np.eye(3)] * n), np.hstack([hat(r) @ R0.T for r in c.rho])])
    mu_d = np.linalg.lstsq(A, np.concatenate([F_d, M_d]), rcond=None)[0].reshape(n, 3)
    T = -np.einsum("ij,ij->i", q, mu_d)
    target = np.clip(T, c.tension_min, c.tension_max)
    dmu = -(target - T)[:, None] * q
    mu_d = mu_d + dmu
    low = T < c.tension_min
    q_d = np.where(low[:, None], q, -mu_d / np.linalg.norm(mu_d, axis=1)[:, None])
    dF = dmu.sum(axis=0)
    dM = sum(np.cross(c.rho[i], R0.T @ dmu[i]) for i in range(n))
    if c.accel_estimate == "command":
        a0 = (payload["U_x"] + dF) / payload["m0_hat"] - c.g * e3
        Wd0 = (payload["U_R"] + dM) / payload["J0_hat"]
    else:
        J0 = np.diag(c.J0_ref)
        a0 = (F_d + dF) / c.m0_ref - c.g * e3
        Wd0 = np.linalg.solve(J0, M_d + dM - np.cross(W0, J0 @ W0))
    out = {k: np.zeros((n, 3)) for k in ("mu", "u_par", "u_perp", "e_q", "e_w", "a")}
    for i in range(n):
        qi, Qx = q[i], hat(q[i])
        wi = w[i] - (w[i] @ qi) * qi
        a = a0 + c.g * e3 + R0 @ hat(W0) @ hat(W0) @ c.rho[i] - R0 @ hat(c.rho[i]) @ Wd0
        mu = np.outer(qi, qi) @ mu_d[i]
        u_par = mu + c.m_ref[i] * c.l[i] * (wi @ wi) * qi + c.m_ref[i] * np.outer(qi, qi) @ a
        e_q = np.cross(q_d[i], qi)
        e_w = wi
        u_perp = (c.m_ref[i] * c.l[i] * Qx @ (-c.kq * e_q - c.kw * e_w)
                  - c.m_ref[i] * Qx @ Qx @ a + Qx @ Qx @ d_xi[i])
        for k, v in (("mu", mu), ("u_par", u_par), ("u_perp", u_perp), ("e_q", e_q), ("e_w", e_w), ("a", a)):
            out[k][i] = v
    out.update(mu_d=mu_d, q_d=q_d, u=out["u_par"] + out["u_perp"], floored=low)
    return out


@pytest.mark.parametrize("accel", ["command", "model"])
def test_kernel_equals_the_readable_twin_with_cables_floored_and_capped(accel):
    rng = np.random.default_rng(11)
    p = _params(accel=accel)
    seen = np.zeros(3, int)           # cases with a floored cable / a capped one / none changed
    for _ in range(60):
        cc = CableController(p)
        c = cc.params
        s = _random_case(rng)[0]
        F_d = np.array([0.0, 0.0, rng.uniform(-20.0, 150.0)]) + rng.normal(scale=5.0, size=3)
        M_d = rng.normal(scale=3.0, size=3)
        d_xi = rng.normal(scale=0.5, size=(c.n, 3))
        payload = {"U_x": F_d + rng.normal(size=3), "U_R": M_d + rng.normal(size=3),
                   "m0_hat": 1.0 + rng.uniform(size=3), "J0_hat": 0.1 + rng.uniform(size=3)}
        got = cc.update(0.0, DT, s, F_d, M_d, d_xi, payload=payload)
        want = twin(c, s, F_d, M_d, d_xi, payload)
        T = -np.einsum("ij,ij->i", s["q"], got["mu_d"])
        seen += [want["floored"].any(), (T > T_MAX - 1e-9).any(), not want["floored"].any() and (T < T_MAX - 1e-9).all()]
        assert np.array_equal(got["floored"], want["floored"])
        assert np.array_equal(got["q_d_hold"], want["floored"])
        for k, v in want.items():
            if k != "floored":
                np.testing.assert_allclose(got[k], v, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(v).max()), err_msg=k)
        assert np.all(T >= T_MIN - 1e-12) and np.all(T <= T_MAX + 1e-12)
    assert np.all(seen > 0), seen


def test_projection_is_the_nearest_point_and_leaves_feasible_cables_alone():
    rng = np.random.default_rng(3)
    for _ in range(50):
        s = _random_case(rng)[0]
        q, R0 = s["q"], s["R0"]
        rho = np.asarray(ControllerParams.from_dict(base_params()["controller"]).rho)
        mu0 = rng.normal(scale=6.0, size=(3, 3))
        mu = mu0.copy()
        fl, dF, dM = np.zeros(3), np.zeros(3), np.zeros(3)
        k = floor_tensions_to(q, R0, rho, T_MIN, T_MAX, mu, fl, dF, dM)
        T0 = -np.einsum("ij,ij->i", q, mu0)
        inside = (T0 >= T_MIN) & (T0 <= T_MAX)
        assert k == int((~inside).sum())
        assert np.array_equal(mu[inside], mu0[inside]) and np.array_equal(fl, (T0 < T_MIN).astype(float))
        np.testing.assert_allclose(-np.einsum("ij,ij->i", q, mu)[~inside], np.clip(T0, T_MIN, T_MAX)[~inside], atol=1e-12)
        np.testing.assert_allclose(dF, (mu - mu0).sum(axis=0), atol=1e-12)
        np.testing.assert_allclose(dM, sum(np.cross(rho[i], R0.T @ (mu - mu0)[i]) for i in range(3)), atol=1e-12)
        # nearest feasible point: no random feasible point is closer to mu0
        for _ in range(20):
            cand = mu + rng.normal(scale=0.5, size=(3, 3))
            Tc = -np.einsum("ij,ij->i", q, cand)
            if np.all((Tc >= T_MIN) & (Tc <= T_MAX)):
                assert np.linalg.norm(cand - mu0) >= np.linalg.norm(mu - mu0) - 1e-12


def test_negative_planned_tension_flips_q_d_off_and_holds_it_on():
    """The slack mechanism (docs/equations.md §5.1): F_d pointing down makes the paper's
    q_id flip upwards (the vehicle is sent below the payload); 'project' holds it."""
    s = _hover()
    F_up = np.array([1.6, 0.2, 9.81])
    F_down = np.array([1.6, 0.2, -5.0])
    for mode in ("off", "project"):
        cc = CableController(_params(mode, accel="model"))
        c0 = cc.update(0.0, DT, s, F_up, np.zeros(3))
        c1 = cc.update(DT, DT, s, F_down, np.zeros(3))
        if mode == "off":
            assert np.all(c1["q_d"][:, 2] > 0.5) and not c1["floored"].any()     # flipped above
        else:
            assert c1["floored"].all() and np.array_equal(c1["q_d"], c0["q_d"])
            np.testing.assert_allclose(-np.einsum("ij,ij->i", s["q"], c1["mu_d"]), T_MIN, atol=1e-12)
            # a_i of the wrench planned: sum mu_d / m0' - g e3 + g e3
            np.testing.assert_allclose(c1["a"][:, 2], c1["mu_d"][:, 2].sum() / cc.params.m0_ref, atol=1e-12)


def test_parameters_are_checked():
    for bad in ({"tension_floor": "clip"}, {"tension_min": 0.0}, {"tension_min": 5.0, "tension_max": 5.0}):
        p = base_params()
        p["controller"].update(bad)
        with pytest.raises(ConfigError):
            ControllerParams.from_dict(p["controller"])
    c = ControllerParams.from_dict(base_params()["controller"])
    assert c.tension_floor == "off" and (c.tension_min, c.tension_max) == (2.5, 40.0)


@pytest.mark.parametrize("sanm", [False, True])
def test_a_group_b_run_is_bit_for_bit_the_same_with_the_floor_on(sanm):
    """Group B (30 s) plans tensions in [3.31, 9.2] N: inside [2.5, 40], so 'project'
    changes nothing, to the last bit, in any recorded array."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    tr = {}
    for mode in ("off", "project"):
        loop = NumpyLoop(scenario_params("group_b", {"sanm": {"enabled": sanm}, "controller": {
            "tension_floor": mode, "tension_min": T_MIN, "tension_max": T_MAX}}))
        tr[mode] = loop.run(30.0, stop_err=3.0)
        assert loop.ending is None
    for k, v in tr["off"].items():
        assert np.array_equal(v, tr["project"][k]), k
