"""integral_compensation.py: the re-derived laws cancel the Lyapunov cross terms.

With m0 = m0', J0 = J0' (so the paper's residual Xi terms vanish), the
terms of V' that contain the estimation errors Delta~ are (Sec. 4.2)

    (1/m0) y_x . Delta~_x0 + (J0^-1 s_R) . Delta~_R0
    + sum_i [(1/m0) y_x . Delta~_i^par + (J0^-1 s_R) . ([rho_i]x R0^T Delta~_i^par)
             - (e_w + c_q e_q) . [q_i]x Delta~_i^perp / (m_i l_i)]
    - (1/h_x0) Delta~_x0 . D_x0' - (1/h_R0) Delta~_R0 . D_R0' - sum_i (1/h_xi) Delta~_i . D_i'

and must vanish for every Delta~: that is what the laws are for.
"""
import numpy as np
import pytest

from sanm_common.records import record_of
from sanm_common.so3 import hat
from sanm_payload_controller.integral_compensation import (delta_R0_rate_to, delta_x0_rate_to,
                                                           delta_xi_rate_to, normal_part,
                                                           parallel_part)

from spc_testkit import random_rotation


def _setup(rng, n=4):
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    d = dict(q=q, y_x=rng.normal(size=3), s_R=rng.normal(size=3), R0=random_rotation(rng),
             rho=rng.normal(size=(n, 3)), J0=np.array([0.7, 0.2, 0.45]), m0=2.3,
             m=rng.uniform(0.5, 2, n), l=rng.uniform(0.5, 2, n), h_xi=0.37, cq=0.05,
             e_q=rng.normal(size=(n, 3)), e_w=rng.normal(size=(n, 3)))
    return d


def _rates(d, use_cable=True):
    n = d["q"].shape[0]
    out = np.empty((n, 3))
    c = record_of([("rho", d["rho"]), ("J0_ref", d["J0"]), ("m0_ref", d["m0"]), ("m_ref", d["m"]),
                   ("l", d["l"]), ("h_xi", d["h_xi"]), ("cq", d["cq"])])
    delta_xi_rate_to(d["q"], d["y_x"], d["s_R"], d["R0"], c[0], d["e_q"], d["e_w"], use_cable, out)
    return out


def _coupling(d, Dt):
    """sum_i of the V' cross terms that contain Delta~_i."""
    Jinv_s = d["s_R"] / d["J0"]
    tot = 0.0
    for i, qi in enumerate(d["q"]):
        par = np.outer(qi, qi) @ Dt[i]
        perp = Dt[i] - par
        tot += d["y_x"] @ par / d["m0"]
        tot += Jinv_s @ (hat(d["rho"][i]) @ d["R0"].T @ par)
        tot -= (d["e_w"][i] + d["cq"] * d["e_q"][i]) @ (hat(qi) @ perp) / (d["m"][i] * d["l"][i])
    return tot


def test_delta_xi_law_cancels_cross_terms():
    rng = np.random.default_rng(7)
    for _ in range(50):
        d = _setup(rng)
        rate = _rates(d)
        Dt = rng.normal(size=rate.shape)
        assert _coupling(d, Dt) - np.sum(Dt * rate) / d["h_xi"] == pytest.approx(0.0, abs=1e-12)


def test_printed_delta_xi_law_does_not_cancel():
    """Printed form: h (q q^T){y/m0 - J0^-1 R0 [rho]x e_W + h/(m l) [q]x(e_w + cq e_q)}."""
    rng = np.random.default_rng(8)
    d = _setup(rng)
    d["s_R"] = d["s_R"]          # (printed uses e_Omega only; any s_R shows the defect)
    printed = np.empty_like(d["q"])
    for i, qi in enumerate(d["q"]):
        inner = d["y_x"] / d["m0"] - (d["R0"] @ hat(d["rho"][i]) @ d["s_R"]) / d["J0"] \
            + d["h_xi"] / (d["m"][i] * d["l"][i]) * hat(qi) @ (d["e_w"][i] + d["cq"] * d["e_q"][i])
        printed[i] = d["h_xi"] * np.outer(qi, qi) @ inner
    Dt = rng.normal(size=printed.shape)
    assert abs(_coupling(d, Dt) - np.sum(Dt * printed) / d["h_xi"]) > 1e-2


def test_structure_parallel_and_normal_parts():
    rng = np.random.default_rng(9)
    d = _setup(rng)
    with_cable, without = _rates(d, True), _rates(d, False)
    for i, qi in enumerate(d["q"]):
        # without cable errors the rate is parallel to q_i; the cable part is normal to it
        np.testing.assert_allclose(np.cross(without[i], qi), 0, atol=1e-12)
        assert abs((with_cable[i] - without[i]) @ qi) < 1e-12
        np.testing.assert_allclose(
            with_cable[i] - without[i],
            d["h_xi"] / (d["m"][i] * d["l"][i]) * np.cross(qi, d["e_w"][i] + d["cq"] * d["e_q"][i]),
            atol=1e-12)
    D = rng.normal(size=d["q"].shape)
    np.testing.assert_allclose(parallel_part(d["q"], D) + normal_part(d["q"], D), D, atol=1e-15)


def test_payload_integral_laws_cancel():
    rng = np.random.default_rng(10)
    y, s, J0, m0 = rng.normal(size=3), rng.normal(size=3), np.array([.7, .2, .45]), 2.3
    rx, rR = np.empty(3), np.empty(3)
    delta_x0_rate_to(y, 1.3, m0, rx)
    delta_R0_rate_to(s, 0.4, J0, rR)
    Dx, DR = rng.normal(size=3), rng.normal(size=3)
    assert y @ Dx / m0 - Dx @ rx / 1.3 == pytest.approx(0, abs=1e-13)
    assert (s / J0) @ DR - DR @ rR / 0.4 == pytest.approx(0, abs=1e-13)
