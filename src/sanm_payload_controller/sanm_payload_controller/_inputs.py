"""Run-time input handling shared by the controllers.

Shapes and dtypes are checked here (cheap, in Python); finiteness and
unit-norm / orthonormality are checked inside the compiled kernels before
anything is written. Both raise :class:`InputRejected` *before* any
internal state changes, so a node can log the reject and hold its last
output.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from sanm_common.errors import InputRejected

#: tolerance on ||q_i|| - 1 and on ||R^T R - I||_max for accepted inputs
UNIT_TOL = 1e-5

#: kernel status codes -> reason (the name of the input is added by the caller)
REASONS = {1: "is not finite (NaN/inf)", 2: "is not a unit vector (tolerance 1e-5)",
           3: "is not a rotation matrix (tolerance 1e-5)", 4: "is out of range"}

_F64 = np.float64
_F64DT = np.dtype(np.float64)
_CSTRIDES: dict = {}


def _cstrides(shape: tuple[int, ...]) -> tuple[int, ...]:
    st = _CSTRIDES.get(shape)
    if st is None:
        st = np.empty(shape).strides
        _CSTRIDES[shape] = st
    return st


def field(obj: Any, key: str, where: str) -> Any:
    """obj[key] for dict-like inputs, else getattr(obj, key)."""
    try:
        return obj[key]
    except (KeyError, TypeError, IndexError):
        pass
    try:
        return getattr(obj, key)
    except AttributeError:
        raise InputRejected(f"{where}.{key} is missing") from None


def array(x: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """C-contiguous float64 array of exactly ``shape`` (no copy when already so)."""
    if type(x) is np.ndarray and x.dtype is _F64DT and x.shape == shape \
            and x.strides == _cstrides(shape):
        return x                                   # fast path: already what the kernels take
    if type(x) is not np.ndarray or x.dtype != _F64 or not x.flags.c_contiguous:
        try:
            x = np.ascontiguousarray(x, dtype=_F64)
        except (TypeError, ValueError):
            raise InputRejected(f"{name} is not numeric") from None
    if x.shape != shape:
        raise InputRejected(f"{name} must have shape {shape}, got {x.shape}")
    return x


def scalar(x: Any, name: str, positive: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputRejected(f"{name} is not a number: {x!r}") from None
    if not np.isfinite(v):
        raise InputRejected(f"{name} is not finite: {v!r}")
    if positive and v <= 0.0:
        raise InputRejected(f"{name} must be > 0, got {v!r}")
    return v


def reject(code: int, names: tuple[str, ...]) -> InputRejected:
    """InputRejected for a kernel status ``code = 10 * (index + 1) + reason``."""
    idx, reason = divmod(int(code), 10)
    return InputRejected(f"{names[idx - 1]} {REASONS.get(reason, 'is invalid')}")


def layout(spec: list[tuple[str, tuple[int, ...]]]) -> tuple[list, int]:
    """Rows of a packed (rows, 3) output buffer for outputs of shape (3,), (k,3) or (3,k).

    Returns [(name, row0, row1, kind)], total rows; kind 0: one row (3,),
    1: rows (k,3), 2: rows (k,3) seen transposed as (3,k). The kernel writes
    the same order row-major (a (3,k) output is stored transposed)."""
    out, row = [], 0
    for name, shape in spec:
        if shape == (3,):
            out.append((name, row, row + 1, 0))
            row += 1
        elif len(shape) == 2 and shape[1] == 3:
            out.append((name, row, row + shape[0], 1))
            row += shape[0]
        elif len(shape) == 2 and shape[0] == 3:
            out.append((name, row, row + shape[1], 2))
            row += shape[1]
        else:  # pragma: no cover
            raise ValueError(f"unsupported output shape {shape}")
    return out, row


def unpack(buf: np.ndarray, lay: list) -> dict:
    """Dict of views into a freshly allocated (rows, 3) buffer (one view per key)."""
    d = {}
    for name, a, b, kind in lay:
        if kind == 0:
            d[name] = buf[a]
        elif kind == 1:
            d[name] = buf[a:b]
        else:
            d[name] = buf[a:b].T
    return d


def packed_index(lay: list, names) -> np.ndarray:
    """Flat indices into ``buf.ravel()`` of a (rows, 3) output buffer (see :func:`layout`)
    of the named outputs, each in the C order of its documented shape, concatenated:
    ``buf.ravel()[packed_index(lay, names)]`` is ``np.concatenate([out[k].ravel() for k in names])``
    in one gather (nodes fill a message's floats this way)."""
    rows = {name: (a, b, kind) for name, a, b, kind in lay}
    parts = []
    for name in names:
        a, b, kind = rows[name]
        if kind == 2:      # stored transposed: element [j, k] of the (3, k) output is row a + k, column j
            parts.append(((a + np.arange(b - a))[None, :] * 3 + np.arange(3)[:, None]).ravel())
        else:
            parts.append(np.arange(3 * a, 3 * b))
    return np.concatenate(parts).astype(np.intp) if parts else np.empty(0, np.intp)
