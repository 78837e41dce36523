"""Compiled helpers of the controller nodes' one-call steps that read their inputs'
float64 views: :func:`gather`, :func:`rotation_at` (the integer leaves' writer is
:mod:`sanm_common.wire_kernels`).
"""
from __future__ import annotations

import math

import numpy as np

from sanm_common.so3 import quat_to_rot_to

from ._jit import njit


@njit
def gather(view, at, first, out):
    """out (C-contiguous, any shape) <- view[at[first + m]] for each of its elements m in C
    order: a field of a message's float64 view by the layout's element indices. Returns out."""
    flat = out.reshape(-1)
    for m in range(flat.shape[0]):
        flat[m] = view[at[first + m]]
    return out


@njit
def rotation_at(view, at, quat_tol, R) -> bool:
    """The quaternion [x, y, z, w] at elements at[0:4] of a message's float64 view into R
    (3,3); False (R untouched) when it is not unit to quat_tol (a corrupt input, not an
    attitude: the node's input policy; NaN fails too)."""
    q = np.empty(4)
    for k in range(4):
        q[k] = view[at[k]]
    nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not abs(nq - 1.0) <= quat_tol:
        return False
    quat_to_rot_to(q, R)
    return True
