"""Compiled helpers of the controller nodes' one-call steps besides the float64 views of
their messages: :func:`rotation_at`; the integer leaves' writer is
:mod:`sanm_common.wire_kernels` (re-exported here).
"""
from __future__ import annotations

import math

import numpy as np

from sanm_common.so3 import quat_to_rot_to
from sanm_common.wire_kernels import Scatter, plan_fits, put_ints  # noqa: F401  (the controllers' kernels use them)

from ._jit import njit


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
