#!/usr/bin/env python3
"""What numba's dispatcher costs per call for the argument kinds of the kernel
contract (docs/performance.md §7, docs/architecture.md): an empty kernel called with
a float, an array, a record (1-element structured array), a NamedTuple of three
arrays, a plain tuple of three, and the attitude kernel's five arguments; then
records.FreshRecords' take and views and a fresh structured record, for the
attitude controller's outputs dtype.
Median of 5 repeats of N calls; one line per kind, ``name: value us``."""
import os
import sys
import time
from typing import NamedTuple

import numpy as np
from numba import njit

_SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
for _pkg in ("sanm_common", "sanm_payload_controller"):
    sys.path.insert(0, os.path.join(_SRC, _pkg))
from sanm_common import records  # noqa: E402
from sanm_payload_controller.attitude_control import OUTPUTS  # noqa: E402

N = 50000


class Inputs(NamedTuple):
    R: np.ndarray
    W: np.ndarray
    u: np.ndarray


@njit
def one(a):
    return 0


@njit
def five(dt, inputs, constants, memory, outputs):
    return 0


def per_call_us(fn) -> float:
    fn()
    times = []
    for _ in range(5):
        t0 = time.perf_counter_ns()
        for _ in range(N):
            fn()
        times.append((time.perf_counter_ns() - t0) / N)
    return sorted(times)[2] / 1e3


R, W, u = np.eye(3), np.zeros(3), np.zeros(3)
rec = np.zeros(1, np.dtype([("J", "f8", (3, 3)), ("k", "f8")]))
mem = np.zeros(1, np.dtype([("x", "f8", (3, 3))]))
out = np.zeros(1, np.dtype([("y", "f8", (27,))]))
inp = Inputs(R, W, u)
for name, fn in (("float", lambda: one(0.1)), ("array", lambda: one(R)), ("record", lambda: one(rec)),
                 ("namedtuple3", lambda: one(inp)), ("tuple3", lambda: one((R, W, u))),
                 ("contract5_namedtuple", lambda: five(0.1, inp, rec, mem, out)),
                 ("contract5_tuple", lambda: five(0.1, (R, W, u), rec, mem, out))):
    print(f"dispatch_{name}: {per_call_us(fn):.2f} us")

# the outputs record of a period (records.FreshRecords, the attitude controller's dtype)
fresh = records.FreshRecords(OUTPUTS)
key = fresh.take()[2]
print(f"fresh_records_take: {per_call_us(fresh.take):.2f} us")
print(f"fresh_records_views_attitude: {per_call_us(lambda: records.FreshRecords.views(key)):.2f} us")
print(f"structured_empty_attitude: {per_call_us(lambda: np.empty(1, OUTPUTS)):.2f} us")
