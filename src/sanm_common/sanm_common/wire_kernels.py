"""Compiled helpers of the nodes' message path (sanm_common.wire) for the nodes' one-call
steps: integer leaves (stamps, step counters, status codes, flags) written into a
message's bytes from a :attr:`sanm_common.cdr.Scalars.int_plan` - the offsets and sizes
the layout (derived from the rosbags typestore) gives, so no offset is typed by hand;
tests/sanm_common/test_wire_kernels.py holds :func:`put_ints` byte-identical to
``Scalars.write`` (``struct.pack_into``).
"""
from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .jit import njit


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
    integer leaves; values (k,) int64 (or more: the first k are written): little-endian,
    two's complement, each in its leaf's size (as ``struct`` packs '<b', '<H', '<i',
    '<Q'... ). No bounds check: the caller checked :func:`plan_fits`."""
    for j in range(plan.shape[0]):
        off, size, v = plan[j, 0], plan[j, 1], values[j]
        for b in range(size):
            u8[off + b] = (v >> (8 * b)) & 0xFF


class Scatter(NamedTuple):
    """Where a one-call step writes one outgoing message (or, with tuples of views and
    (n, k) index arrays, n messages of one layout): ``out`` the buffer's float64 view
    (sanm_common.cdr.Floats.view), ``src`` the source elements of its floats, ``at``
    their elements in ``out`` (Floats.index), ``u8`` the buffer's bytes as uint8,
    ``plan`` its integer leaves (Scalars.int_plan). Kernels take it as a plain tuple in
    this order (``tuple(Scatter(...))``) and unpack it by position: numba types a
    NamedTuple on its slow path at every call, a tuple on its fast one."""
    out: Any
    src: np.ndarray
    at: np.ndarray
    u8: Any
    plan: np.ndarray
