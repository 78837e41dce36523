"""The kernel contract: named structures instead of long argument lists.

A fused kernel takes its inputs as a ``NamedTuple`` of arrays (one period's
data, built per call) and its constants, memory and outputs as numpy
*records* (1-element structured arrays), each defined once by a dtype:

    status = _kernel(dt, inputs, constants, memory, outputs)

numba compiles record fields to fixed offsets, so ``c.kq`` or ``o.u[i, r]``
in a kernel costs what a positional argument did, and a record passes to a
kernel in ~0.2 us (a namedtuple of 12 arrays: ~1.6 us, 12 positional arrays:
~0.7 us, measured here). Outputs records hold float64 fields only, so their
memory is one flat float64 buffer too: nodes gather a message's floats from
it by :func:`flat_index`, readers take :func:`views` - both from the dtype.
"""
from __future__ import annotations

import numpy as np

from sanm_common.jit import COMPILED


#: attributes of a numpy record that would hide a field of the same name in plain Python
_RESERVED = frozenset(n for n in dir(np.zeros(1, [("x", "f8")]).view(np.recarray)[0]) if not n.startswith("_"))


_CHECKED: set = set()       # dtypes whose field names passed the check


def record(dtype: np.dtype, empty: bool = False) -> np.ndarray:
    """A zeroed record (1-element structured array) of ``dtype`` (``empty``: not
    zeroed, for outputs a kernel writes entirely).

    Compiled kernels take a plain structured array (numba's fast dispatch path;
    a recarray costs ~2 us more per call); kernels running as plain Python
    (NUMBA_DISABLE_JIT=1) get a recarray view of it, whose element allows the
    same ``c.kq`` / ``o.u[i, r] = x`` attribute syntax the compiled code uses."""
    if dtype not in _CHECKED:
        clash = _RESERVED.intersection(dtype.names)
        if clash:      # compiled kernels would read the field, plain Python the attribute
            raise ValueError(f"record fields {sorted(clash)} are numpy attribute names; rename them")
        _CHECKED.add(dtype)
    rec = (np.empty if empty else np.zeros)(1, dtype=dtype)
    return rec if COMPILED else rec.view(np.recarray)


def views(rec: np.ndarray) -> dict[str, np.ndarray]:
    """{field: view of that field of the record} (no copies)."""
    r = rec[0]
    return {name: r[name] for name in rec.dtype.names}


class FieldViews:
    """``FieldViews(dtype)(flat)`` = {field: view} of a float64-only record's flat
    memory (:func:`flat`), as :func:`views` but ~3x cheaper: a field of whole rows of
    three is a row slice of one (rows, 3) view, a 1-D field a slice; only the rest
    (e.g. (3, l) blocks) is reshaped. Built once per dtype (the output dict of every
    controller update is made this way)."""

    def __init__(self, dtype: np.dtype):
        self.plan = []
        for name in dtype.names:
            sub, offset = dtype.fields[name][:2]
            shape = sub.shape
            a = offset // 8
            size = int(np.prod(shape, dtype=int)) if shape else 1
            if not shape:
                self.plan.append((name, 0, a, None))                      # a scalar
            elif shape[-1] == 3 and a % 3 == 0 and len(shape) <= 2:
                r = a // 3
                self.plan.append((name, 1, r, None) if len(shape) == 1 else (name, 2, r, r + shape[0]))
            elif len(shape) == 1:
                self.plan.append((name, 3, a, a + size))
            else:
                self.plan.append((name, 4, a, (a + size, shape)))
        self.rows = (dtype.itemsize // 8) // 3

    def __call__(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        rows = flat[:3 * self.rows].reshape(self.rows, 3)
        out = {}
        for name, kind, a, b in self.plan:
            if kind == 1:
                out[name] = rows[a]
            elif kind == 2:
                out[name] = rows[a:b]
            elif kind == 3:
                out[name] = flat[a:b]
            elif kind == 0:
                out[name] = flat[a]
            else:
                out[name] = flat[a:b[0]].reshape(b[1])
        return out


def copy_fields(rec: np.ndarray) -> dict[str, np.ndarray]:
    """{field: copy} of a record (a snapshot that later steps do not change)."""
    return {k: np.array(v) for k, v in views(rec).items()}


def flat(rec: np.ndarray) -> np.ndarray:
    """The record's memory as one flat float64 array (float64-only dtypes)."""
    f = rec.view(np.float64)          # 1-D already for a 1-element record
    return f if f.ndim == 1 else f.reshape(-1)


def flat_index(dtype: np.dtype, names, row: int | None = None) -> np.ndarray:
    """Indices into :func:`flat` of the named fields, each in its C order, concatenated;
    with ``row``, only row ``row`` of each (n, 3) field (a vehicle's part)."""
    parts = []
    for name in names:
        sub, offset = dtype.fields[name][:2]
        shape = sub.shape or ()
        start = offset // 8
        idx = start + np.arange(int(np.prod(shape, dtype=int))).reshape(shape or (1,))
        parts.append((idx if row is None else idx[row]).ravel())
    return np.concatenate(parts).astype(np.intp) if parts else np.empty(0, np.intp)


class Memory:
    """Mixin of a kernel's owner whose between-period memory is the record
    ``self.memory``: :meth:`state` / :meth:`set_state` (snapshots for analysis,
    e.g. sanm_bringup.linearize)."""

    memory: np.ndarray

    def state(self) -> dict:
        """A copy of the memory ({field of its dtype: array})."""
        return copy_fields(self.memory)

    def set_state(self, state) -> None:
        """Restore a :meth:`state` (every field)."""
        for k in self.memory.dtype.names:
            self.memory[k][0] = state[k]
