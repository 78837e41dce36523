"""Tension planner: desired cable tensions mu_id (paper Sec. 3.5).

Constraints (Eqs. (43)/(44) tension equation1/2):

    sum_i mu_id = F_d                              [N, inertial]
    sum_i [rho_i]x R0^T mu_id = M_d                [N m, payload body]

Minimum-norm solution (paper's pseudo-inverse formula, Eq. (45), no label):

    [mu_1d; ...; mu_nd] = diag(R0, ..., R0) A^+ [R0^T F_d; M_d],
    A = [[I, ..., I], [[rho_1]x, ..., [rho_n]x]]   (6 x 3n, body frame)

A depends only on the geometry, so A^+ (3n x 6) is computed once
(``np.linalg.pinv``); per step this is one (3n x 6)(6) product and n
rotations. Because R0 is orthogonal, the solution is also the minimum-norm
solution of the inertial-frame problem. A must have rank 6 (n >= 3
attachment points not all on one line); otherwise some wrench component
cannot be produced at all and construction fails with ConfigError.
"""
from __future__ import annotations

import numpy as np

from sanm_common.errors import ConfigError

from . import _inputs as _in
from ._jit import njit
from ._vec import check_finite, check_rotation

#: A is rejected when sigma_min / sigma_max of A falls below this (numerically collinear)
RANK_RTOL = 1e-9


def allocation_matrix(rho: np.ndarray) -> np.ndarray:
    """A = [[I ... I], [[rho_1]x ... [rho_n]x]], shape (6, 3n) [-; m], payload body frame."""
    rho = np.asarray(rho, dtype=float).reshape(-1, 3)
    n = rho.shape[0]
    A = np.zeros((6, 3 * n))
    for i, r in enumerate(rho):
        A[:3, 3 * i:3 * i + 3] = np.eye(3)
        A[3:, 3 * i:3 * i + 3] = [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]]
    return A


def tension_pinv(rho: np.ndarray, where: str = "controller.rho") -> np.ndarray:
    """A^+ (3n, 6); ConfigError (naming ``where``) for n < 3 or rank(A) < 6."""
    rho = np.asarray(rho, dtype=float)
    if rho.ndim != 2 or rho.shape[1] != 3:
        raise ConfigError(f"{where} must be n x 3 attachment points, got shape {rho.shape}")
    n = rho.shape[0]
    if n < 3:
        raise ConfigError(f"{where}: the tension planner needs n >= 3 cables to produce an "
                          f"arbitrary payload wrench, got n = {n}")
    if not np.all(np.isfinite(rho)):
        raise ConfigError(f"{where} must be finite, got {rho.tolist()}")
    A = allocation_matrix(rho)
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[-1] <= RANK_RTOL * sv[0]:
        rank = int(np.sum(sv > RANK_RTOL * sv[0]))
        raise ConfigError(f"{where}: attachment points are collinear (rank {rank} < 6): the "
                          f"moment about their common line cannot be produced")
    return np.ascontiguousarray(np.linalg.pinv(A))


@njit
def plan_tensions_to(pinv, R0, F_d, M_d, mu_d):
    """Sec. 3.5 min-norm tensions (Eq. (45)), written into mu_d (n,3) [N, inertial].

    pinv : (3n,6) A^+;  R0 : (3,3) payload attitude (body -> inertial)
    F_d  : (3,) [N, inertial];  M_d : (3,) [N m, payload body]"""
    b = np.empty(6)
    for r in range(3):
        b[r] = R0[0, r] * F_d[0] + R0[1, r] * F_d[1] + R0[2, r] * F_d[2]   # R0^T F_d
        b[3 + r] = M_d[r]
    n = mu_d.shape[0]
    for i in range(n):
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        for c in range(6):
            m0 += pinv[3 * i, c] * b[c]
            m1 += pinv[3 * i + 1, c] * b[c]
            m2 += pinv[3 * i + 2, c] * b[c]
        for r in range(3):                                                  # R0 (body tension)
            mu_d[i, r] = R0[r, 0] * m0 + R0[r, 1] * m1 + R0[r, 2] * m2


@njit
def _plan_checked(pinv, R0, F_d, M_d, mu_d):
    st = check_rotation(R0, 1)
    if st == 0:
        st = check_finite(F_d, 2)
    if st == 0:
        st = check_finite(M_d, 3)
    if st == 0:
        plan_tensions_to(pinv, R0, F_d, M_d, mu_d)
    return st


class TensionPlanner:
    """``TensionPlanner(rho)``: rho (n,3) or flat 3n [m, payload body] (or ControllerParams).

    ``plan(R0, F_d, M_d) -> mu_d (n,3) [N, inertial]``; InputRejected on
    NaN or a non-rotation R0."""

    _NAMES = ("R0", "F_d", "M_d")

    def __init__(self, rho) -> None:
        rho = getattr(rho, "rho", rho)
        rho = np.asarray(rho, dtype=float)
        self.rho = rho.reshape(-1, 3) if rho.ndim == 1 and rho.size % 3 == 0 else rho
        self.pinv = tension_pinv(self.rho)
        self.n = self.rho.shape[0]

    def plan(self, R0, F_d, M_d) -> np.ndarray:
        R0 = _in.array(R0, (3, 3), "R0")
        F_d = _in.array(F_d, (3,), "F_d")
        M_d = _in.array(M_d, (3,), "M_d")
        mu = np.empty((self.n, 3))
        st = _plan_checked(self.pinv, R0, F_d, M_d, mu)
        if st:
            raise _in.reject(st, self._NAMES)
        return mu
