"""robust_adaptation.py (docs/equations.md §3.6): every remedy against a readable twin
written from the equations, the projection's Lyapunov property and invariance, and the
signs of the leaks (a flipped sign fails here)."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError
from sanm_payload_controller import PayloadController
from sanm_payload_controller import robust_adaptation as rb
from sanm_payload_controller.lyapunov import lyapunov_matrices

from spc_testkit import base_params
from test_ctrl_payload_control import DT, random_inputs

KINDS = ("none", "projection", "sigma", "e_mod")


def robust_params(kind, integral=True, **over):
    d = base_params()
    d["sanm"]["gamma_x"] = [2000.0, 2000.0, 1000.0]
    d["sanm"]["r_x"] = d["sanm"]["r_R"] = 0.05          # small balls: the bounds act
    d["sanm"]["robust"] = {
        "kind": kind, "integral": integral, "epsilon": 0.2,
        "sigma": {"m": [0.3, 0.4, 0.5], "J": 0.6, "W_x": [0.7, 0.8, 0.9], "W_R": 1.1, "delta": 0.05},
        "e_mod": {"m": [3.0, 4.0, 5.0], "J": 6.0, "W_x": 7.0, "W_R": [8.0, 9.0, 10.0], "delta": 0.5},
        "delta_x0_max": 0.02, "delta_R0_max": 0.01, "delta_xi_max": 0.005}
    d["sanm"]["robust"].update(over)
    return d


# ------------------------------------------------------------------ the readable twin
def twin_step(pc, est, out, state, cable):
    """The estimates after one period, written from docs/equations.md §3.3, §3.4, §3.6
    in vector form (numpy), independent of the kernel's code."""
    c, s = pc.params.controller, pc.params.sanm
    r = s.robust
    P = lyapunov_matrices(c.kp, c.kd, s.Q)
    y = P[:, 0, 1] * out["e_x"] + P[:, 1, 1] * out["e_v"]              # E^T P B   (3,)
    sR = out["e_W"] + s.c_R * out["e_R"]                               # (3,)
    kind = r.kind
    g = {"sigma": r.sigma, "e_mod": r.e_mod}.get(kind)

    def leak(key, sig):
        if g is None:
            return np.zeros_like(np.asarray(sig, dtype=float))
        return g[key] * (1.0 if kind == "sigma" else np.abs(sig))

    new = {}
    # ---- integral terms (Eqs. (26), (27)) and their remedy
    q = state["q"]
    rate_x0 = c.h_x0 / c.m0_ref * y
    rate_R0 = c.h_R0 * sR / c.J0_ref
    a = sR / c.J0_ref
    gvec = y / c.m0_ref - (state["R0"] @ np.cross(c.rho, a).T).T                 # (n,3)
    par = np.einsum("ij,ij->i", q, gvec)[:, None] * q
    e_q, e_w = cable if cable is not None else (np.zeros_like(q), np.zeros_like(q))
    nor = np.cross(q, e_w + c.cq * e_q) / (c.m_ref * c.l)[:, None] if cable is not None else 0.0
    rate_xi = c.h_xi * (par + nor)

    def ball_proj(p, rate, radius):
        f = ((1 + r.epsilon) * p @ p - radius ** 2) / (r.epsilon * radius ** 2)
        if f > 0 and p @ rate > 0:
            rate = rate - f * (p @ rate) / (p @ p) * p
        p = p + DT * rate
        nrm = np.linalg.norm(p)
        return p * radius / nrm if nrm > radius else p

    def vec_step(p, rate, sig_norm, radius):
        if not r.integral or kind == "none":
            return p + DT * rate
        if kind == "projection":
            return ball_proj(p, rate, radius)
        lk = r.sigma["delta"] if kind == "sigma" else r.e_mod["delta"] * sig_norm
        return p + DT * (rate - lk * p)

    new["delta_x0"] = vec_step(est["delta_x0"], rate_x0, np.linalg.norm(y), r.delta_x0_max)
    new["delta_R0"] = vec_step(est["delta_R0"], rate_R0, np.linalg.norm(sR), r.delta_R0_max)
    new["delta_xi"] = np.array([vec_step(est["delta_xi"][i], rate_xi[i],
                                         np.linalg.norm(rate_xi[i]) / c.h_xi, r.delta_xi_max)
                                for i in range(len(q))])
    # ---- mass / inertia slices in theta = 1/estimate (Eqs. (31), (32) + remedy)
    def slice_step(est_v, chi, eta, sfac, emax, emin, prior, lk):
        theta = 1.0 / est_v
        lo, hi = 1.0 / emax, 1.0 / emin
        if kind == "projection":
            rate = chi / eta
            f_up = (lo * (1 + r.epsilon) - theta) / (r.epsilon * lo)         # near the max
            f_dn = (theta - hi / (1 + r.epsilon)) / (hi - hi / (1 + r.epsilon))
            f = np.where(rate < 0, f_up, np.where(rate > 0, f_dn, 0.0))
            rate = rate * (1 - np.clip(f, 0.0, 1.0))
            return 1.0 / np.clip(theta + DT * rate, lo, hi)
        # the printed switching law (cases 1-3) plus the leak in theta, then its clamps
        case2 = (chi <= 0) & (est_v < emax)
        rate = np.where((chi <= 0) & (est_v >= emax), sfac / eta, chi / eta)
        th1 = theta + DT * rate - DT * lk * (theta - 1.0 / prior)
        th1 = np.where(case2, np.maximum(th1, lo), th1)
        return 1.0 / np.minimum(th1, hi)

    new["m0_bar"] = slice_step(est["m0_bar"], y * out["U_x"], s.eta_m, s.s_m, s.m0_max, s.m0_min,
                               c.m0_ref, leak("m", y))
    new["J0_bar"] = slice_step(est["J0_bar"], sR * out["U_R"], s.eta_J, s.s_J, s.J0_max, s.J0_min,
                               c.J0_ref, leak("J", sR))
    # ---- RBF weights (Eqs. (37), (38) + remedy, ball ||W|| <= r)
    for key, W, drive, h, gam, rad, lkey in (
            ("W_x", est["W_x"], y, out["h_x"], s.gamma_x, s.r_x, "W_x"),
            ("W_R", est["W_R"], sR, out["h_R"], s.gamma_R, s.r_R, "W_R")):
        Wn = np.empty_like(W)
        lk = leak(lkey, drive)
        for j in range(3):
            rate = gam[j] * drive[j] * h[j]
            if kind == "projection":
                Wn[j] = ball_proj(W[j], rate, rad[j])
                continue
            w = W[j] + DT * (rate - lk[j] * W[j])
            nrm = np.linalg.norm(w)
            Wn[j] = w * rad[j] / nrm if nrm > rad[j] else w
        new[key] = Wn
    return new


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("integral", [True, False])
def test_kernel_matches_twin(kind, integral):
    pc = PayloadController(robust_params(kind, integral))
    rng = np.random.default_rng(11)
    hit = {"m3": 0, "Wproj": 0}
    for k in range(300):
        state, ref, cable = random_inputs(rng, scale=1.5)
        est = pc.estimates
        cab = cable if k else None
        out = pc.update(k * DT, DT, state, ref, cab)
        exp = twin_step(pc, est, out, state, cab)
        new = pc.estimates
        for key, v in exp.items():
            np.testing.assert_allclose(new[key], v, rtol=1e-12, atol=1e-15, err_msg=f"{kind} {key} step {k}")
        hit["m3"] += int(np.any(out["m_case"] == 3))
        hit["Wproj"] += int(np.any(out["W_x_norm"] > pc.params.sanm.r_x / np.sqrt(1.2)))
    assert hit["m3"] > 0 and hit["Wproj"] > 0         # the bounds were exercised


def test_none_is_the_printed_law_bit_for_bit():
    """kind none with every remedy parameter set = no sanm.robust section at all."""
    a = PayloadController(robust_params("none"))
    d = robust_params("none")
    del d["sanm"]["robust"]
    b = PayloadController(d)
    rng = np.random.default_rng(12)
    for k in range(200):
        state, ref, cable = random_inputs(rng, scale=1.5)
        a.update(k * DT, DT, state, ref, cable)
        b.update(k * DT, DT, state, ref, cable)
    for key, v in a.estimates.items():
        assert np.array_equal(v, b.estimates[key]), key


# ------------------------------------------------------------------ signs and properties
@pytest.mark.parametrize("kind", ["sigma", "e_mod"])
def test_leak_pulls_towards_the_prior(kind):
    """With the printed drive switched off (eta huge, gamma tiny) a leaking estimate moves
    towards its prior by dt * leak * (theta - theta0): the sign is checked, not only the size."""
    est, est0, dt = 3.0, 1.0, DT
    lk = rb.leak_rate(rb.SIGMA if kind == "sigma" else rb.E_MOD, 0.5, -2.0)
    assert lk == (0.5 if kind == "sigma" else 1.0)
    e1, case = rb.robust_law_step(est, 0.0, 1e300, 0.0, 6.0, 0.1, dt, rb.KINDS.index(kind), lk, est0, 0.1)
    assert 1 / e1 == pytest.approx(1 / est - dt * lk * (1 / est - 1 / est0), rel=1e-14)
    assert est0 < e1 < est                                  # closer to the prior, from above
    e2, _ = rb.robust_law_step(0.5, 0.0, 1e300, 0.0, 6.0, 0.1, dt, rb.KINDS.index(kind), lk, est0, 0.1)
    assert 0.5 < e2 < est0                                  # and from below
    W = np.array([0.3, -0.4, 0.5])
    W1 = W.copy()
    rb.robust_weight_step(W1, 0.0, np.ones(3), 1.0, 10.0, dt, rb.KINDS.index(kind), lk, 0.1)
    np.testing.assert_allclose(W1, W * (1 - dt * lk), rtol=1e-15)


def test_leak_bounds_a_drifting_estimate():
    """A persistent negative drive (the drift of docs/closed_loop.md §4.7) runs the printed law
    to m0_max; sigma holds theta where drive and leak balance: theta0 + chi/(eta sigma)."""
    chi, eta, sig, est0 = -0.02, 0.1, 0.5, 1.0
    m_none = m_sig = est0
    for _ in range(40000):                                  # 100 s
        m_none, _ = rb.robust_law_step(m_none, chi, eta, 0.1, 6.0, 0.1, DT, rb.NONE, 0.0, est0, 0.1)
        m_sig, _ = rb.robust_law_step(m_sig, chi, eta, 0.1, 6.0, 0.1, DT, rb.SIGMA, sig, est0, 0.1)
    assert 5.9 < m_none <= 6.0          # at m0_max, chattering with the printed case 3 leak
    theta_eq = 1 / est0 + chi / (eta * sig)
    assert 1 / m_sig == pytest.approx(theta_eq, rel=1e-6)


def test_projection_never_increases_the_lyapunov_derivative():
    """(p - p*) (Proj(p, r) - r) <= 0 for every p* in the inner set, and Proj = r inside it."""
    rng = np.random.default_rng(13)
    eps, lo, hi = 0.1, 1 / 6.0, 1 / 0.1
    for _ in range(5000):
        theta = rng.uniform(lo, hi)
        rate = rng.normal(scale=10 ** rng.uniform(-3, 3))
        star = rng.uniform(lo * (1 + eps), hi / (1 + eps))
        pr, active = rb.projected_scalar_rate(theta, rate, lo, hi, eps)
        assert (theta - star) * (pr - rate) <= 1e-15
        if lo * (1 + eps) <= theta <= hi / (1 + eps):
            assert pr == rate and not active
        W = rng.normal(size=5) * rng.uniform(0, 2)
        R = rng.normal(size=5)
        Wstar = rng.normal(size=5)
        Wstar *= rng.uniform(0, 1) / np.sqrt(1 + eps) / np.linalg.norm(Wstar)       # radius 1 inner ball
        Rp = R.copy()
        rb.project_ball_rate(W, Rp, 1.0, eps)
        assert (W - Wstar) @ (Rp - R) <= 1e-12


def test_projection_keeps_the_set_under_an_outward_drive():
    th_lo, th_hi = 1 / 6.0, 1 / 0.1
    m = 1.0
    for _ in range(20000):
        m, case = rb.robust_law_step(m, -50.0, 0.01, 0.1, 6.0, 0.1, DT, rb.PROJECTION, 0.0, 1.0, 0.1)
        assert 0.1 <= m <= 6.0
    assert case == 3 and 6.0 / 1.1 < m <= 6.0              # in the boundary layer, not past it
    W = np.zeros(4)
    h = np.array([1.0, 0.5, 0.2, 0.1])
    for _ in range(20000):
        nrm = rb.robust_weight_step(W, 1.0, h, 1e3, 2.0, DT, rb.PROJECTION, 0.0, 0.1)
        assert nrm <= 2.0
    assert 2.0 / np.sqrt(1.1) < np.linalg.norm(W) <= 2.0
    assert th_lo < th_hi


def test_params_refuse_bad_values():
    for over, msg in (({"kind": "leaky"}, "sanm.robust.kind must be one of"),
                      ({"epsilon": 0.0}, "sanm.robust.epsilon"),
                      ({"sigma": {"m": -1.0}}, r"sanm.robust.sigma.m\[0\] must be >= 0"),
                      ({"sigma": {"mass": 1.0}}, "unknown parameter sanm.robust.sigma.mass"),
                      ({"sigma": {"W_x": 500.0}}, "must be < 100"),
                      ({"extra": 1}, "unknown parameter sanm.robust.extra")):
        d = robust_params("sigma")
        for k, v in over.items():
            d["sanm"]["robust"][k] = v if not isinstance(v, dict) else {**d["sanm"]["robust"][k], **v}
        with pytest.raises(ConfigError, match=msg):
            PayloadController(d)
