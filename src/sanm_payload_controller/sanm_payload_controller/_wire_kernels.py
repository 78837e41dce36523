"""Compiled helpers of the nodes' message path (sanm_common.wire): what a node's one
compiled step needs besides the float64 views of its messages.

:func:`put_ints` writes integer leaves (stamps, step counters, status codes) into a
message's bytes from a :attr:`sanm_common.cdr.Scalars.int_plan` - the offsets and sizes
the layout (derived from the rosbags typestore) gives, so no offset is typed by hand;
tests hold it byte-identical to ``Scalars.write`` (``struct.pack_into``).
"""
from __future__ import annotations

import math

import numpy as np

from sanm_common.so3 import quat_to_rot_to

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


@njit
def plan_fits(u8, plan) -> bool:
    """Every leaf of ``plan`` lies inside ``u8`` (check before :func:`put_ints`)."""
    for j in range(plan.shape[0]):
        if plan[j, 0] < 0 or plan[j, 0] + plan[j, 1] > u8.shape[0]:
            return False
    return True


@njit
def put_ints(u8, plan, values):
    """u8: the message's bytes as uint8 (writable); plan (k, 2): (byte offset, size) of k
    integer leaves; values (k,) int64: written little-endian, two's complement, each in
    its leaf's size (as ``struct`` packs '<b', '<H', '<i', '<Q'... ). No bounds check:
    the caller checked :func:`plan_fits`."""
    for j in range(plan.shape[0]):
        off, size, v = plan[j, 0], plan[j, 1], values[j]
        for b in range(size):
            u8[off + b] = (v >> (8 * b)) & 0xFF
