"""Run-time input handling shared by the controllers.

Shapes and dtypes are checked here (cheap, in Python); finiteness and
unit-norm / orthonormality are checked inside the compiled kernels before
anything is written. Both raise :class:`InputRejected` *before* any
internal state changes, so a node can log the reject and hold its last
output.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from sanm_common.errors import InputRejected

from ._vec import NOT_FINITE, NOT_ROTATION, NOT_UNIT, OUT_OF_RANGE


#: kernel status codes -> reason (the name of the input is added by the caller)
REASONS = {NOT_FINITE: "is not finite (NaN/inf)", NOT_UNIT: "is not a unit vector (tolerance 1e-5)",
           NOT_ROTATION: "is not a rotation matrix (tolerance 1e-5)", OUT_OF_RANGE: "is out of range"}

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
    if not math.isfinite(v):         # (math's: np.isfinite on a float costs ~0.5 us)
        raise InputRejected(f"{name} is not finite: {v!r}")
    if positive and v <= 0.0:
        raise InputRejected(f"{name} must be > 0, got {v!r}")
    return v


def not_unit_quaternion(q, field: str, tol: float) -> InputRejected | None:
    """InputRejected naming ``field`` when quaternion ``q`` is not unit to ``tol`` (a
    corrupt input, not an attitude: normalising it would hide that), else None."""
    nrm = float(np.sqrt(np.dot(q, q)))
    if abs(nrm - 1.0) <= tol:
        return None
    return InputRejected(f"{field} has norm {nrm:.6g}, not 1 (tolerance {tol:g})")


def reject(code: int, names: tuple[str, ...]) -> InputRejected:
    """InputRejected for a kernel status ``code = 10 * (index + 1) + reason``."""
    idx, reason = divmod(int(code), 10)
    return InputRejected(f"{names[idx - 1]} {REASONS.get(reason, 'is invalid')}")


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only, as views of received bytes are (numba types the two apart: a
    warm-up must call a kernel with the flags the node will)."""
    a.setflags(write=False)
    return a
