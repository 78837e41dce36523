"""sanm_common.taut_cables and the kernels of sanm_common.so3 the plant and the ground
station's predictor share, against a plain numpy reading of their equations (the module
docstrings: a_i, (T), (W), b_i, (S); R_dot = R [W]x; the polar factor; S^2 and its tangent)."""
from __future__ import annotations

import numpy as np
import pytest

from sanm_common.so3 import (expm_so3, hat, polar_in_place, project_so3, rotation_rate_to,
                             unit_and_tangent_in_place)
from sanm_common.taut_cables import OR0, OW0, PAYLOAD_SIZE, add_cable_row, cable_rates

E3 = np.array([0.0, 0.0, 1.0])
G_ACC = 9.81


def _case(n: int, seed: int):
    """A random flat state (payload part, q (n,3) unit, w (n,3) [rad/s]) and parameters."""
    rng = np.random.default_rng(seed)
    R0 = expm_so3(rng.normal(size=3))
    W0 = rng.normal(size=3)
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w = rng.normal(size=(n, 3))           # (with a part along q: b_i uses |w x q|^2)
    y = np.concatenate([rng.normal(size=3), rng.normal(size=3), R0.ravel(), W0, q.ravel(), w.ravel()])
    rho = rng.normal(size=(n, 3))
    m = rng.uniform(0.5, 2.0, n)
    l = rng.uniform(0.5, 1.5, n)
    u = rng.normal(size=(n, 3)) * 10.0
    return y, R0, W0, q, w, rho, m, l, u


def _numpy_rows(R0, W0, q, w, rho, m, l, u):
    """G (n,6), b (n,), centripetal (n,3) of the module docstring, in vectors."""
    r = np.cross(rho, q @ R0)                                  # rho_i x R0^T q_i [m, B0]
    cen = np.cross(W0, np.cross(W0, rho)) @ R0.T               # R0 [W0]x^2 rho_i [m/s^2, I]
    qd = np.cross(w, q)
    b = (m * np.sum(q * (G_ACC * E3 + cen), axis=1) + m * l * np.sum(qd * qd, axis=1)
         - np.sum(q * u, axis=1))
    return np.hstack([q, r]), b, cen


@pytest.mark.parametrize("n, seed", [(1, 0), (3, 1), (6, 2)])
def test_add_cable_row_is_the_numpy_reading_of_S(n, seed):
    y, R0, W0, q, w, rho, m, l, u = _case(n, seed)
    oq, ow = PAYLOAD_SIZE, PAYLOAD_SIZE + 3 * n
    rng = np.random.default_rng(seed + 10)
    A0, z0 = np.diag(rng.uniform(1, 2, 6)), rng.normal(size=6)   # what the caller put there first
    A, z = A0.copy(), z0.copy()
    G, b, cen = np.empty((n, 6)), np.empty(n), np.empty((n, 3))
    for i in range(n):
        add_cable_row(y, (oq, ow), i, (rho, m, l), G_ACC, u, A, z, (G, b, cen))
    Gn, bn, cn = _numpy_rows(R0, W0, q, w, rho, m, l, u)
    np.testing.assert_allclose(G, Gn, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(b, bn, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cen, cn, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(A, A0 + Gn.T @ (m[:, None] * Gn), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(z, z0 - Gn.T @ bn, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n, seed", [(1, 3), (4, 4)])
def test_cable_rates_are_the_numpy_reading_of_T_and_W(n, seed):
    y, R0, W0, q, w, rho, m, l, u = _case(n, seed)
    oq, ow = PAYLOAD_SIZE, PAYLOAD_SIZE + 3 * n
    G, b, cen = np.empty((n, 6)), np.empty(n), np.empty((n, 3))
    A, z = np.eye(6), np.zeros(6)
    for i in range(n):
        add_cable_row(y, (oq, ow), i, (rho, m, l), G_ACC, u, A, z, (G, b, cen))
    acc = np.random.default_rng(seed + 20).normal(size=6)       # (x0_ddot, Omega0_dot)
    dy = np.full(y.size, np.nan)
    T, a = np.empty(n), np.empty((n, 3))
    for i in range(n):
        T[i], a[i, 0], a[i, 1], a[i, 2] = cable_rates(y, (oq, ow), i, (rho, m, l), G_ACC, u, acc, (G, b, cen), dy)
    # a_i = x0_ddot + g e3 + R0 [W0]x^2 rho_i - R0 [rho_i]x Omega0_dot
    a_n = acc[:3] + G_ACC * E3 + cen - np.cross(rho, acc[3:]) @ R0.T
    T_n = m * np.sum(q * a_n, axis=1) + m * l * np.sum(np.cross(w, q) ** 2, axis=1) - np.sum(q * u, axis=1)
    wd_n = np.cross(q, a_n - u / m[:, None]) / l[:, None]
    np.testing.assert_allclose(a, a_n, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(T, T_n, rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(dy[ow:ow + 3 * n].reshape(n, 3), wd_n, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dy[oq:oq + 3 * n].reshape(n, 3), np.cross(w, q), rtol=1e-13, atol=1e-13)
    assert np.isnan(dy[:PAYLOAD_SIZE]).all()                     # nothing else written


def test_the_kernels_read_R0_and_W0_where_the_layout_says():
    assert (OR0, OW0, PAYLOAD_SIZE) == (6, 15, 18)


def test_polar_in_place_is_the_svd_polar_factor():
    rng = np.random.default_rng(5)
    for eps in (0.0, 1e-10, 1e-4, 1e-2):
        R = expm_so3(rng.normal(size=3)) + eps * rng.normal(size=(3, 3))
        y = np.concatenate([rng.normal(size=4), R.ravel(), rng.normal(size=2)])
        before = y.copy()
        polar_in_place(y, 4)
        X = y[4:13].reshape(3, 3)
        np.testing.assert_allclose(X, project_so3(R), atol=1e-14)
        assert np.abs(X.T @ X - np.eye(3)).max() < 1e-15
        assert np.array_equal(y[:4], before[:4]) and np.array_equal(y[13:], before[13:])


def test_polar_in_place_of_a_non_finite_block_stays_non_finite():
    y = np.eye(3).ravel().copy()
    y[4] = np.nan
    polar_in_place(y, 0)
    assert not np.isfinite(y).all()


def test_unit_and_tangent_in_place_is_the_projection_onto_s2_and_its_tangent():
    rng = np.random.default_rng(6)
    q, w = rng.normal(size=3) * 1.3, rng.normal(size=3)
    y = np.concatenate([w, [7.0], q])
    unit_and_tangent_in_place(y, 4, 0)
    qn = q / np.linalg.norm(q)
    np.testing.assert_allclose(y[4:], qn, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(y[:3], w - (w @ qn) * qn, rtol=1e-14, atol=1e-15)
    assert abs(y[:3] @ y[4:]) < 1e-15 and y[3] == 7.0


def test_rotation_rate_to_is_R_hat_W():
    rng = np.random.default_rng(7)
    R, W = expm_so3(rng.normal(size=3)), rng.normal(size=3)
    y = np.concatenate([rng.normal(size=2), R.ravel()])
    dy = np.full(y.size, np.nan)
    rotation_rate_to(y, 2, W[0], W[1], W[2], dy)
    np.testing.assert_allclose(dy[2:].reshape(3, 3), R @ hat(W), rtol=1e-14, atol=1e-15)
    assert np.isnan(dy[:2]).all()
