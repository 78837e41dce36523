"""Small dense linear algebra inside compiled kernels, shared by the plant and the ground
station (numpy.linalg cannot be called from them without a copy per call).

``chol_solve6(A, b)``: the Newton-Euler solve of the taut-cable rigid-body system, 6x6 SPD
(the payload's force and moment balance with the cable constraints eliminated): the plant's
true dynamics (cable_sim.dynamics) and the ground station's nominal model
(sanm_payload_controller.delay_prediction) both solve it. Tested against numpy.linalg.solve
(tests/sanm_common/test_linalg.py).
"""
from __future__ import annotations

import numpy as np

from .jit import njit


@njit(cache=True)
def chol_solve6(A, b):
    """Solve A z = b in place (z -> b) for the 6x6 SPD matrix A (A overwritten)."""
    for j in range(6):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, 6):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(6):          # forward: L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(5, -1, -1):  # backward: L^T z = y
        s = b[i]
        for k in range(i + 1, 6):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]
