"""payload_control.py (Sec. 3.1): laws vs an independent numpy form, baseline, rejects."""
import copy

import numpy as np
import pytest

from sanm_common.errors import InputRejected
from sanm_common.so3 import attitude_error, expm_so3, hat
from sanm_payload_controller import PayloadController
from sanm_payload_controller.lyapunov import lyapunov_matrices

from spc_testkit import base_params

DT = 0.0025
KEYS = ["F_d", "M_d", "U_x", "U_R", "delta_x0", "delta_R0", "delta_xi", "m0_hat", "J0_hat",
        "phi_x", "phi_R", "e_x", "e_v", "e_R", "e_W", "W_x", "W_R", "W_x_norm", "W_R_norm",
        "h_x", "h_R", "m_case", "J_case"]


def random_inputs(rng, n=3, scale=0.2):
    q = np.tile([0.0, 0.0, -1.0], (n, 1)) + rng.normal(scale=0.2, size=(n, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    R0 = expm_so3(rng.normal(scale=scale, size=3))
    state = dict(x0=rng.normal(scale=scale, size=3), v0=rng.normal(scale=scale, size=3), R0=R0,
                 W0=rng.normal(scale=scale, size=3), q=q, w=rng.normal(size=(n, 3)))
    ref = dict(x=rng.normal(scale=scale, size=3), v=rng.normal(scale=scale, size=3),
               a=rng.normal(size=3), R=R0 @ expm_so3(rng.normal(scale=scale, size=3)),
               W=rng.normal(scale=scale, size=3), W_dot=rng.normal(scale=scale, size=3))
    cable = (rng.normal(scale=0.05, size=(n, 3)), rng.normal(scale=0.1, size=(n, 3)))
    return state, ref, cable


def expected(pc, est, state, ref):
    """Independent numpy implementation of Sec. 3.1-3.4 at the given estimates."""
    c, s = pc.params.controller, pc.params.sanm
    P = lyapunov_matrices(c.kp, c.kd, s.Q)
    e_x = state["x0"] - ref["x"]
    e_v = state["v0"] - ref["v"]
    e_R = attitude_error(state["R0"], ref["R"])
    RtRd = state["R0"].T @ ref["R"]
    e_W = state["W0"] - RtRd @ ref["W"]
    if s.enabled:
        m, J = est["m0_bar"], est["J0_bar"]
        phi_x, phi_R = np.zeros(3), np.zeros(3)
        for j in range(3):
            hx = np.exp(-np.sum((np.array([e_x[j], e_v[j]])[:, None] - s.x_centres[j]) ** 2, 0)
                        / (2 * s.x_widths[j] ** 2))
            hR = np.exp(-np.sum((np.array([e_R[j], e_W[j]])[:, None] - s.R_centres[j]) ** 2, 0)
                        / (2 * s.R_widths[j] ** 2))
            phi_x[j] = est["W_x"][j] @ hx
            phi_R[j] = est["W_R"][j] @ hR
    else:
        m, J = np.full(3, c.m0_ref), c.J0_ref
        phi_x = phi_R = np.zeros(3)
    U_x = m * (-c.kp * e_x - c.kd * e_v + ref["a"] + np.array([0, 0, c.g]) - phi_x)
    U_R = J * (-c.kR0 * e_R - c.kOmega0 * e_W - np.cross(state["W0"], RtRd @ ref["W"])
               + RtRd @ ref["W_dot"] - phi_R)
    par = [np.outer(qi, qi) @ d for qi, d in zip(state["q"], est["delta_xi"])]
    F_d = U_x - est["delta_x0"] - sum(par)
    M_d = U_R - est["delta_R0"] - sum(hat(r) @ state["R0"].T @ p for r, p in zip(c.rho, par))
    y = P[:, 0, 1] * e_x + P[:, 1, 1] * e_v
    return dict(F_d=F_d, M_d=M_d, U_x=U_x, U_R=U_R, e_x=e_x, e_v=e_v, e_R=e_R, e_W=e_W,
                phi_x=phi_x, phi_R=phi_R, y=y, s_R=e_W + s.c_R * e_R)


@pytest.mark.parametrize("enabled", [True, False])
def test_matches_independent_implementation(enabled):
    d = base_params()
    d["sanm"]["enabled"] = enabled
    d["sanm"]["gamma_x"] = [50.0, 50.0, 10.0]      # keep random excitation tame
    pc = PayloadController(d)
    rng = np.random.default_rng(1)
    for k in range(60):
        state, ref, cable = random_inputs(rng)
        est = pc.estimates
        out = pc.update(k * DT, DT, state, ref, cable if k else None)
        exp = expected(pc, est, state, ref)
        for key in ("F_d", "M_d", "U_x", "U_R", "e_x", "e_v", "e_R", "e_W", "phi_x", "phi_R"):
            np.testing.assert_allclose(out[key], exp[key], rtol=1e-12, atol=1e-12, err_msg=key)
        np.testing.assert_allclose(out["y_x"], exp["y"], rtol=1e-12, atol=1e-15)
        # explicit Euler, output-then-update, of the payload integral laws
        new = pc.estimates
        c = pc.params.controller
        np.testing.assert_allclose(new["delta_x0"], est["delta_x0"] + DT * c.h_x0 / c.m0_ref * exp["y"],
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(new["delta_R0"], est["delta_R0"] + DT * c.h_R0 * exp["s_R"] / c.J0_ref,
                                   rtol=1e-12, atol=1e-15)
    assert sorted(set(KEYS) - set(out)) == []


def test_disabled_is_exact_baseline():
    d = base_params()
    d["sanm"]["enabled"] = False
    pc = PayloadController(d)
    c = pc.params.controller
    rng = np.random.default_rng(2)
    W0 = pc.estimates["W_x"].copy()
    for k in range(200):
        state, ref, cable = random_inputs(rng, scale=1.0)
        out = pc.update(k * DT, DT, state, ref, cable)
        assert np.array_equal(out["m0_hat"], np.full(3, c.m0_ref))
        assert np.array_equal(out["J0_hat"], c.J0_ref)
        assert np.array_equal(out["phi_x"], np.zeros(3)) and np.array_equal(out["phi_R"], np.zeros(3))
        assert np.array_equal(out["m_case"], [0, 0, 0])
    est = pc.estimates
    assert np.array_equal(est["m0_bar"], np.full(3, c.m0_ref)) and np.array_equal(est["W_x"], W0)
    assert np.any(est["delta_x0"] != 0) and np.any(est["delta_xi"] != 0)   # integral terms kept


def test_enabled_estimates_stay_in_bounds():
    pc = PayloadController(base_params())
    s = pc.params.sanm
    rng = np.random.default_rng(3)
    for k in range(400):
        state, ref, cable = random_inputs(rng, scale=2.0)
        out = pc.update(k * DT, DT, state, ref, cable)
        assert np.all(out["m0_hat"] >= s.m0_min) and np.all(out["m0_hat"] <= s.m0_max * (1 + 1e-12))
        assert np.all(out["J0_hat"] >= s.J0_min) and np.all(out["J0_hat"] <= s.J0_max * (1 + 1e-12))
        assert np.all(out["W_x_norm"] <= s.r_x * (1 + 1e-12)) and np.all(out["W_R_norm"] <= s.r_R * (1 + 1e-12))
        assert set(out["m_case"]) <= {1, 2, 3} and set(out["J_case"]) <= {1, 2, 3}
        assert all(np.all(np.isfinite(v)) for v in out.values())


@pytest.mark.parametrize("where,key,value,message", [
    ("state", "x0", [np.nan, 0, 0], "state.x0 is not finite"),
    ("state", "q", [[0, 0, -1], [0, 0, -1], [0, 0, -2]], "state.q is not a unit vector"),
    ("state", "R0", np.diag([1, 1, -1]), "state.R0 is not a rotation"),
    ("ref", "W_dot", [0, np.inf, 0], "ref.W_dot is not finite"),
    ("state", "v0", [0, 0], "state.v0 must have shape"),
    ("cable", 0, np.full((3, 3), np.nan), "cable_errors.e_q is not finite"),
])
def test_rejects_bad_input_without_touching_state(where, key, value, message):
    pc = PayloadController(base_params())
    rng = np.random.default_rng(4)
    for k in range(5):
        state, ref, cable = random_inputs(rng)
        pc.update(k * DT, DT, state, ref, cable)
    before = copy.deepcopy(pc.estimates)
    state, ref, cable = random_inputs(rng)
    if where == "cable":
        cable = (np.asarray(value), cable[1])
    else:
        {"state": state, "ref": ref}[where][key] = value
    with pytest.raises(InputRejected, match=message):
        pc.update(1.0, DT, state, ref, cable)
    after = pc.estimates
    for k in before:
        assert np.array_equal(before[k], after[k]), k


def test_rejects_missing_key_and_bad_dt():
    pc = PayloadController(base_params())
    state, ref, _ = random_inputs(np.random.default_rng(5))
    del state["W0"]
    with pytest.raises(InputRejected, match="state.W0 is missing"):
        pc.update(0.0, DT, state, ref)
    state, ref, _ = random_inputs(np.random.default_rng(5))
    with pytest.raises(InputRejected, match="dt must be > 0"):
        pc.update(0.0, 0.0, state, ref)


def test_outputs_are_fresh_arrays_and_reset():
    pc = PayloadController(base_params())
    rng = np.random.default_rng(6)
    state, ref, cable = random_inputs(rng)
    a = pc.update(0.0, DT, state, ref)
    keep = {k: np.array(v) for k, v in a.items()}
    pc.update(DT, DT, *random_inputs(rng)[:2], cable)
    for k in keep:
        assert np.array_equal(keep[k], a[k]), k            # first output not overwritten
    pc.reset()
    b = pc.update(0.0, DT, state, ref)
    for k in keep:
        np.testing.assert_array_equal(b[k], keep[k], err_msg=k)


def test_warm_up_leaves_no_trace():
    from sanm_payload_controller import AttitudeController, CableController
    d = base_params()
    pc = PayloadController(d)
    before = copy.deepcopy(pc.estimates)
    pc.warm_up()
    after = pc.estimates
    assert all(np.array_equal(before[k], after[k]) for k in before) and pc.steps == 0
    cc, ac = CableController(d), AttitudeController(d, 1)
    cc.warm_up()
    ac.warm_up()
    assert cc.steps == 0 and ac.steps == 0 and not cc.state()["has_prev"] and not ac.state()["has_prev"]
