"""sanm_common.linalg against numpy.linalg."""
from __future__ import annotations

import numpy as np


def test_chol_solve6_is_numpys_solve_of_an_spd_system():
    from sanm_common.linalg import chol_solve6
    rng = np.random.default_rng(3)
    for _ in range(20):
        B = rng.normal(size=(6, 6))
        A = B @ B.T + 6 * np.eye(6)
        b = rng.normal(size=6)
        z = b.copy()
        chol_solve6(A.copy(), z)
        np.testing.assert_allclose(z, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)
