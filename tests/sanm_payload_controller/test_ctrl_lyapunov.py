"""lyapunov.py: P_j solves Lambda^T P + P Lambda = -Q to 1e-12 (Eq. Lyapunov equations)."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError
from sanm_payload_controller.lyapunov import lambda_x, lyapunov_matrices, lyapunov_matrix, pb_coefficients


@pytest.mark.parametrize("kp,kd,Q", [(20, 10, [0.05, 0.05]), (1000, 200, [1, 1]),
                                     (3.0, 0.5, [2.0, 0.1])])
def test_solves_lyapunov_equation(kp, kd, Q):
    P = lyapunov_matrix(kp, kd, Q)
    L = lambda_x(kp, kd)
    res = L.T @ P + P @ L + np.diag(Q)
    assert np.max(np.abs(res)) <= 1e-12 * max(1.0, np.max(np.abs(P)) * (kp + kd))
    np.testing.assert_allclose(P, P.T, atol=0)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_paper_gains_and_closed_form():
    # closed form for Lambda = [[0,1],[-a,-b]], Q = diag(q1, q2):
    # p12 = q1/(2a), p22 = (p12 + q2/2)/b, p11 = a p22 + b p12 - ... (from the 3 scalar eqs)
    P = lyapunov_matrices([20, 20, 1000], [10, 10, 200], [[.05, .05], [.05, .05], [1, 1]])
    for j, (a, b, q1, q2) in enumerate([(20, 10, .05, .05), (20, 10, .05, .05), (1000, 200, 1, 1)]):
        p12 = q1 / (2 * a)
        p22 = (p12 + q2 / 2) / b
        p11 = a * p22 + b * p12
        np.testing.assert_allclose(P[j], [[p11, p12], [p12, p22]], rtol=1e-12)
    p12, p22 = pb_coefficients(P)
    np.testing.assert_array_equal(p12, P[:, 0, 1])
    np.testing.assert_array_equal(p22, P[:, 1, 1])


def test_random_gains():
    rng = np.random.default_rng(3)
    for _ in range(50):
        kp, kd = rng.uniform(0.1, 2000), rng.uniform(0.1, 300)
        Q = rng.uniform(0.01, 5, size=2)
        P = lyapunov_matrix(kp, kd, Q)
        L = lambda_x(kp, kd)
        assert np.max(np.abs(L.T @ P + P @ L + np.diag(Q))) <= 1e-12 * max(1, np.abs(P).max() * (kp + kd))


def test_rejects_bad_input():
    with pytest.raises(ConfigError):
        lyapunov_matrix(-1, 1, [1, 1])
    with pytest.raises(ConfigError):
        lyapunov_matrix(1, 1, [1, -1])
