"""SO(3) and S² algebra shared by the plant and the controllers.

Conventions (paper Notation 1 and 2): ``hat(a) @ b == np.cross(a, b)``,
``vee(hat(a)) == a``. Rotation matrices map body-frame vectors to the
inertial ENU frame. Quaternions are (x, y, z, w) as in geometry_msgs.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import njit


def hat(a: np.ndarray) -> np.ndarray:
    """[a]_x, the skew-symmetric matrix of a 3-vector (Notation 1)."""
    return np.array([[0.0, -a[2], a[1]],
                     [a[2], 0.0, -a[0]],
                     [-a[1], a[0], 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """S^vee, inverse of :func:`hat` (Notation 2). Uses the antisymmetric part."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def expm_so3(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: exp([w]_x) for a rotation vector w [rad]."""
    th = float(np.linalg.norm(w))
    K = hat(w)
    if th < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / th**2 * K @ K


def project_so3(R: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition via SVD). Works on (...,3,3)."""
    U, _, Vt = np.linalg.svd(R)
    D = np.ones(U.shape[:-1])
    D[..., -1] = np.sign(np.linalg.det(U @ Vt))
    return (U * D[..., None, :]) @ Vt


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (x, y, z, w), w >= 0 (Shepperd's method)."""
    t = np.trace(R)
    if t > 0.0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0.0 else -q


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) -> rotation matrix (normalises first)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def attitude_error(R: np.ndarray, Rd: np.ndarray) -> np.ndarray:
    """e_R = 1/2 (Rd^T R - R^T Rd)^vee  (paper Eq. (18) e_R0; Lee 2010) [-]; R, Rd (3,3)
    or stacks (..., 3, 3) (then (..., 3))."""
    A = np.swapaxes(Rd, -1, -2) @ R                # Rd^T R; R^T Rd is its transpose
    S = A - np.swapaxes(A, -1, -2)
    return 0.5 * np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


# -- compiled twins for the per-step message path (tests hold them to the functions above) --

@njit
def rot_to_quat_of(R):
    """:func:`rot_to_quat` of one R (3,3): the tuple (x, y, z, w), w >= 0."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        s = 2.0 * np.sqrt(t + 1.0)
        x, y, z, w = (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        x, y, z, w = 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        x, y, z, w = (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        x, y, z, w = (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s
    nrm = np.sqrt(x * x + y * y + z * z + w * w)
    sg = 1.0 if w >= 0.0 else -1.0
    return sg * x / nrm, sg * y / nrm, sg * z / nrm, sg * w / nrm


@njit
def rots_to_quats(Rs, out):
    """:func:`rot_to_quat` of each of Rs (m,3,3) into out (m,4) [x, y, z, w], w >= 0."""
    for k in range(Rs.shape[0]):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = rot_to_quat_of(Rs[k])


@njit
def quat_to_rot_to(q, out):
    """:func:`quat_to_rot` of q (4,) [x, y, z, w] into out (3,3) (normalises first)."""
    nrm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    x, y, z, w = q[0] / nrm, q[1] / nrm, q[2] / nrm, q[3] / nrm
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)


@njit
def rotate_t_to(Rs, vs, out):
    """out[k] = Rs[k]^T vs[k] (inertial -> body) for Rs (m,3,3), vs (m,3)."""
    for k in range(Rs.shape[0]):
        for i in range(3):
            out[k, i] = Rs[k, 0, i] * vs[k, 0] + Rs[k, 1, i] * vs[k, 1] + Rs[k, 2, i] * vs[k, 2]


@njit
def so3_log(R):
    """log(R)^vee: the rotation vector [rad] of R in SO(3), for every angle in [0, pi].

    The angle is atan2(sin, cos) with sin = ||(R - R^T)^vee / 2|| and cos =
    (tr R - 1) / 2, not acos(cos): acos loses half the digits at small angles
    (at 1e-6 rad the angle came out 1e-4 wrong relative, and the axis part,
    which is exact, was then scaled by that error). Near pi the axis comes
    from the symmetric part, R + I = 2 a a^T."""
    v = np.empty(3)
    v[0] = 0.5 * (R[2, 1] - R[1, 2])
    v[1] = 0.5 * (R[0, 2] - R[2, 0])
    v[2] = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])        # sin(th)
    th = math.atan2(s, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0))
    if th < 1e-6:
        return v * (1.0 + th * th / 6.0)
    if th < math.pi - 1e-4:
        return v * (th / s)
    a = np.empty(3)
    k = 0
    if R[1, 1] > R[k, k]:
        k = 1
    if R[2, 2] > R[k, k]:
        k = 2
    for r in range(3):
        a[r] = 0.5 * (R[r, k] + R[k, r]) + (1.0 if r == k else 0.0)
    a /= math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if a[0] * v[0] + a[1] * v[1] + a[2] * v[2] < 0.0:
        a = -a
    return a * th


# -- kernels of the plant's and the ground station's equations of motion (cable_sim.dynamics,
#    sanm_payload_controller.delay_prediction) --

@njit(inline="always")
def rotation_rate_to(y, base, wx, wy, wz, dy):
    """R_dot = R [W]x [1/s] of the row-major R = y[base:base+9] [-] (body -> inertial) and
    the body angular velocity W = (wx, wy, wz) [rad/s, body], into dy[base:base+9]
    (row r of R_dot is row r of R cross W)."""
    for r in range(3):
        a, b, c = y[base + 3 * r], y[base + 1 + 3 * r], y[base + 2 + 3 * r]
        dy[base + 3 * r] = b * wz - c * wy
        dy[base + 1 + 3 * r] = c * wx - a * wz
        dy[base + 2 + 3 * r] = a * wy - b * wx


# -- in-place re-projection kernels of the integrators (the plant's cable_sim.integrators and
#    the ground station's predictor, sanm_payload_controller.delay_prediction) --

#: Newton-Schulz polar iteration: stop when max |X^T X - I| is at rounding level; from the
#: O(h^p) drift of one integration step two iterations normally suffice, the cap only guards
#: against a block far off SO(3) (a blown-up step)
POLAR_TOL = 8.0 * np.finfo(np.float64).eps
POLAR_MAX_ITER = 20


@njit
def polar_in_place(y, base):
    """The polar factor of the row-major 3x3 block y[base:base+9] [-], written back in place.

    Newton-Schulz iteration X <- X (3 I - X^T X) / 2 = X (I - S/2), S = X^T X - I, until
    max |S| <= :data:`POLAR_TOL` (at most :data:`POLAR_MAX_ITER` times): the rotation
    nearest to a nearly orthogonal block, the same matrix as :func:`project_so3` (SVD) to
    rounding. ``err`` is never NaN (``max`` keeps its first argument when the comparison
    is false, in numba as in Python), so ``err <= POLAR_TOL`` and ``not err > POLAR_TOL``
    are the same test; a non-finite block stays non-finite (the caller rejects it)."""
    X = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            X[r, c] = y[base + 3 * r + c]
    S = np.empty((3, 3))
    for _ in range(POLAR_MAX_ITER):
        err = 0.0
        for r in range(3):            # S = X^T X - I
            for c in range(3):
                s = X[0, r] * X[0, c] + X[1, r] * X[1, c] + X[2, r] * X[2, c]
                if r == c:
                    s -= 1.0
                S[r, c] = s
                err = max(err, abs(s))
        if err <= POLAR_TOL:
            break
        Y = np.empty((3, 3))          # X <- X (I - S/2) (a new Y: faster than a copy back)
        for r in range(3):
            for c in range(3):
                Y[r, c] = X[r, c] - 0.5 * (X[r, 0] * S[0, c] + X[r, 1] * S[1, c]
                                           + X[r, 2] * S[2, c])
        X = Y
    for r in range(3):
        for c in range(3):
            y[base + 3 * r + c] = X[r, c]


@njit(inline="always")
def unit_and_tangent_in_place(y, a, b):
    """A cable's (q, omega) back onto S^2 x its tangent plane, in place: q = y[a:a+3] [-]
    normalised, then omega = y[b:b+3] [rad/s] minus its part along q, omega - (omega . q) q
    (so that q_dot = omega x q and omega . q = 0 hold again)."""
    nq = np.sqrt(y[a] ** 2 + y[a + 1] ** 2 + y[a + 2] ** 2)
    for k in range(3):
        y[a + k] /= nq
    wq = y[b] * y[a] + y[b + 1] * y[a + 1] + y[b + 2] * y[a + 2]
    for k in range(3):
        y[b + k] -= wq * y[a + k]
