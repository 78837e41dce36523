"""tension_planner.py (Sec. 3.5): exact wrench reproduction, min norm, ill-posed geometry."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError, InputRejected
from sanm_common.so3 import hat
from sanm_payload_controller.tension_planner import TensionPlanner, allocation_matrix

from spc_testkit import random_rotation


@pytest.mark.parametrize("n", [3, 4, 5, 6, 7, 8])
def test_reproduces_wrench_exactly(n):
    rng = np.random.default_rng(n)
    rho = rng.normal(size=(n, 3))
    tp = TensionPlanner(rho)
    for _ in range(20):
        R0 = random_rotation(rng)
        F, M = rng.normal(scale=20, size=3), rng.normal(scale=5, size=3)
        mu = tp.plan(R0, F, M)
        scale = np.linalg.norm(F) + np.linalg.norm(M)
        np.testing.assert_allclose(mu.sum(axis=0), F, atol=1e-12 * scale)
        Mrec = sum(hat(rho[i]) @ R0.T @ mu[i] for i in range(n))
        np.testing.assert_allclose(Mrec, M, atol=1e-12 * scale * (1 + np.abs(rho).max()))
        # minimum norm among all solutions: equals lstsq's min-norm solution
        A = allocation_matrix(rho)
        x = np.linalg.lstsq(A, np.concatenate([R0.T @ F, M]), rcond=None)[0].reshape(n, 3)
        np.testing.assert_allclose(mu, x @ R0.T, atol=1e-11 * scale)


def test_paper_geometry_hover_shares_weight():
    rho = [[1, 0, 0], [-.5, np.sqrt(3) / 2, 0], [-.5, -np.sqrt(3) / 2, 0]]
    mu = TensionPlanner(rho).plan(np.eye(3), [0, 0, 9.81], [0, 0, 0])
    np.testing.assert_allclose(mu, np.tile([0, 0, 9.81 / 3], (3, 1)), atol=1e-14)


def test_ill_posed_geometry_rejected_at_construction():
    with pytest.raises(ConfigError, match="n >= 3"):
        TensionPlanner([[1, 0, 0], [-1, 0, 0]])
    with pytest.raises(ConfigError, match="collinear"):
        TensionPlanner([[1, 0, 0], [0, 0, 0], [-2, 0, 0], [3, 0, 0]])
    with pytest.raises(ConfigError, match="collinear"):
        TensionPlanner([[0.5, 0.5, 0.5]] * 3)


def test_bad_runtime_input():
    tp = TensionPlanner(np.eye(3))
    with pytest.raises(InputRejected, match="F_d is not finite"):
        tp.plan(np.eye(3), [np.nan, 0, 0], [0, 0, 0])
    with pytest.raises(InputRejected, match="R0 is not a rotation"):
        tp.plan(2 * np.eye(3), [0, 0, 1], [0, 0, 0])
    with pytest.raises(InputRejected, match="shape"):
        tp.plan(np.eye(3), [0, 0], [0, 0, 0])
