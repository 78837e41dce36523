"""Lyapunov matrices P_j of the translational error slices (paper Sec. 4.2).

For each inertial axis j the translational error E_xj = (e_x0^[j], e_v0^[j])
obeys E_xj' = Lambda_xj E_xj + B {...} (Eq. (61)) with (Eq. (62) Lambda_xj)

    Lambda_xj = [[0, 1], [-kp_j, -kd_j]],     B = (0, 1)^T,

and P_j is the symmetric positive-definite solution of (Eq. (72) Lyapunov equations)

    Lambda_xj^T P_j + P_j Lambda_xj = -Q_j.

The paper solves it with MATLAB ``lyap(A, Q)``, which solves
``A X + X A^T + Q = 0``, i.e. it must be called with ``A = Lambda^T``.
scipy's ``solve_continuous_lyapunov(a, q)`` solves ``a X + X a^H = q``, so
here ``a = Lambda^T`` and ``q = -Q``. (Equation numbers: the printed ones,
docs/equations.md, "Printed equation numbers".)

The control laws only ever need the scalar ``E_xj^T P_j B`` (the "sliding"
combination driving the integral, mass and weight laws):
``E^T P B = P_j[0,1] e_x^[j] + P_j[1,1] e_v^[j]``.
"""
from __future__ import annotations

import numpy as np

from sanm_common.errors import ConfigError


def lambda_x(kp_j: float, kd_j: float) -> np.ndarray:
    """Lambda_xj (Eq. (62) Lambda_xj): (2,2) closed-loop PD matrix of axis j.

    kp_j : position gain [1/s^2];  kd_j : velocity gain [1/s]."""
    return np.array([[0.0, 1.0], [-float(kp_j), -float(kd_j)]])


def lyapunov_matrix(kp_j: float, kd_j: float, Q_j) -> np.ndarray:
    """P_j solving Lambda_xj^T P + P Lambda_xj = -Q_j (Eq. (72) Lyapunov equations).

    kp_j, kd_j : PD gains of axis j [1/s^2], [1/s]
    Q_j        : (2,) diagonal or (2,2) symmetric positive-definite matrix [-]
    returns P_j : (2,2) symmetric positive definite [-]
    Raises ConfigError when Lambda is not Hurwitz or Q not positive definite."""
    Q = np.asarray(Q_j, dtype=float)
    Q = np.diag(Q) if Q.shape == (2,) else Q
    if Q.shape != (2, 2) or np.any(np.linalg.eigvalsh(0.5 * (Q + Q.T)) <= 0.0):
        raise ConfigError(f"Q_j must be symmetric positive definite, got {Q.tolist()}")
    if not (kp_j > 0.0 and kd_j > 0.0):
        raise ConfigError(f"kp_j, kd_j must be > 0 for a Hurwitz Lambda_xj, got {kp_j}, {kd_j}")
    L = lambda_x(kp_j, kd_j)
    from scipy.linalg import solve_continuous_lyapunov     # here: a vehicle's process never needs scipy
    P = solve_continuous_lyapunov(L.T, -Q)
    P = 0.5 * (P + P.T)
    if np.any(np.linalg.eigvalsh(P) <= 0.0):  # pragma: no cover - cannot happen for Hurwitz L
        raise ConfigError(f"Lyapunov solution not positive definite: {P.tolist()}")
    return P


def lyapunov_matrices(kp, kd, Q) -> np.ndarray:
    """(3,2,2) stack of P_j for j = 1..3 (kp, kd: (3,); Q: (3,2) diagonals or (3,2,2))."""
    Q = np.asarray(Q, dtype=float)
    return np.stack([lyapunov_matrix(kp[j], kd[j], Q[j]) for j in range(3)])


def pb_coefficients(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p12, p22), each (3,): E_xj^T P_j B = p12_j e_x^[j] + p22_j e_v^[j]."""
    P = np.asarray(P, dtype=float)
    return np.ascontiguousarray(P[:, 0, 1]), np.ascontiguousarray(P[:, 1, 1])
