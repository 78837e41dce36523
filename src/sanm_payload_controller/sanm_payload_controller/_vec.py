"""3-vector / 3x3 helpers for the compiled kernels (scalar arithmetic).

Conventions as in ``sanm_common.so3``: ``cross(a, b) = [a]x b``; matrices
are row-major ``(3, 3)``; ``R`` maps body vectors to the inertial frame.
Functions ending in ``_to`` write into a caller-supplied output array.
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import njit


@njit
def dot(a, b):
    """a . b"""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def norm(a):
    """||a||_2"""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit
def cross(a, b):
    """a x b = [a]x b, a new (3,)."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit
def matTmat(A, B):
    """A^T B"""
    out = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            out[r, c] = A[0, r] * B[0, c] + A[1, r] * B[1, c] + A[2, r] * B[2, c]
    return out


@njit
def attitude_error_to(R, Rd, out):
    """out = 1/2 (Rd^T R - R^T Rd)^vee  (paper Eq. (18) e_R0; == so3.attitude_error)."""
    E = matTmat(Rd, R)   # Rd^T R ; (R^T Rd) = E^T
    out[0] = 0.5 * (E[2, 1] - E[1, 2])
    out[1] = 0.5 * (E[0, 2] - E[2, 0])
    out[2] = 0.5 * (E[1, 0] - E[0, 1])


@njit
def all_finite(a):
    """True when every element of the (any-shape) array is finite."""
    for x in a.ravel():
        if not math.isfinite(x):
            return False
    return True


# ----------------------------------------------------------------------------- input checks
# status codes: 0 = ok, else 10 * idx + reason, ``idx`` the 1-based position of the input in
# the kernel's inputs NamedTuple (its ``*Arg`` IntEnum), reason one of these (_inputs.reject)
NOT_FINITE, NOT_UNIT, NOT_ROTATION, OUT_OF_RANGE = 1, 2, 3, 4
UNIT_TOL = 1e-5


@njit
def check_finite(a, idx):
    return 0 if all_finite(a) else 10 * idx + NOT_FINITE


@njit
def check_unit_rows(q, idx):
    """(n,3) rows must be finite unit vectors."""
    if not all_finite(q):
        return 10 * idx + NOT_FINITE
    for i in range(q.shape[0]):
        if abs(q[i, 0] * q[i, 0] + q[i, 1] * q[i, 1] + q[i, 2] * q[i, 2] - 1.0) > 2.0 * UNIT_TOL:
            return 10 * idx + NOT_UNIT
    return 0


@njit
def check_rotation(R, idx):
    """(3,3) finite, R^T R = I within UNIT_TOL, det > 0."""
    if not all_finite(R):
        return 10 * idx + NOT_FINITE
    for r in range(3):
        for c in range(3):
            s = R[0, r] * R[0, c] + R[1, r] * R[1, c] + R[2, r] * R[2, c]
            if abs(s - (1.0 if r == c else 0.0)) > UNIT_TOL:
                return 10 * idx + NOT_ROTATION
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
           - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    if det <= 0.0:
        return 10 * idx + NOT_ROTATION
    return 0
