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
    return table(dtype, 1, empty)


def table(dtype: np.dtype, rows: int, empty: bool = False) -> np.ndarray:
    """A zeroed (``empty``: not zeroed) array of ``rows`` records of ``dtype``: a
    kernel takes it whole and reads row ``k`` as ``tab[k].field`` (a recarray
    when kernels run as plain Python, as :func:`record`)."""
    if dtype not in _CHECKED:
        clash = _RESERVED.intersection(dtype.names)
        if clash:      # compiled kernels would read the field, plain Python the attribute
            raise ValueError(f"record fields {sorted(clash)} are numpy attribute names; rename them")
        _CHECKED.add(dtype)
    tab = (np.empty if empty else np.zeros)(rows, dtype=dtype)
    return tab if COMPILED else tab.view(np.recarray)


def params_fields(params, skip=()) -> list[tuple[str, object]]:
    """(name, value) of every numeric field of a frozen parameter dataclass, in its order:
    floats, ints, bools and float arrays (strings, dicts and nested parameter classes are
    the Python side's: a kernel takes what they mean as a derived field). ``skip``: names
    left out (e.g. one that another section's field of the same name shadows)."""
    import dataclasses
    out = []
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if f.name in skip or isinstance(v, (str, dict)) or dataclasses.is_dataclass(v):
            continue
        if isinstance(v, (bool, int, float, np.integer, np.floating, np.bool_, np.ndarray)):
            out.append((f.name, v))
    return out


def _field_type(name: str, v) -> tuple:
    if isinstance(v, (bool, np.bool_, int, np.integer)):
        return (name, "i8")
    a = np.asarray(v, dtype=np.float64)
    return (name, "f8", a.shape) if a.shape else (name, "f8")


def record_of(pairs) -> np.ndarray:
    """A record holding ``pairs`` [(name, value)], its dtype generated from them (bool and
    int: i8, the rest float64 of the value's shape): a kernel's constants made from
    :func:`params_fields` of its parameter sections plus its derived values, so a new gain
    is its params field, its YAML key and the kernel line that reads it. A name given
    twice is a ValueError (one section's field would shadow another's)."""
    pairs = list(pairs)
    names = [p[0] for p in pairs]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ValueError(f"record fields given twice: {dup}")
    rec = record(np.dtype([_field_type(k, v) for k, v in pairs]))
    for k, v in pairs:
        rec[k] = v
    return rec


def views(rec: np.ndarray) -> dict[str, np.ndarray]:
    """{field: view of that field of the record} (no copies)."""
    r = rec[0]
    return {name: r[name] for name in rec.dtype.names}


class FreshRecords:
    """Fresh records of one float64-only ``dtype`` for a kernel's outputs, one per
    :meth:`take`, carved from blocks of ``rows`` records allocated at once.

    No record is handed out twice, so the arrays of an ``update()``'s output
    dict stay valid for as long as anyone holds them (they keep their block
    alive); but a period pays for two slices instead of a structured
    allocation and its flat view (1.7 us here), and :meth:`views` indexes
    whole-block field views made once per block instead of building views
    of the record's memory (2.9 us for the attitude controller's 9 fields)."""

    def __init__(self, dtype: np.dtype, rows: int = 256):
        self.dtype, self.rows = np.dtype(dtype), int(rows)
        self._i = self.rows               # (the first take allocates)

    def _new_block(self) -> None:
        block = self._block = table(self.dtype, self.rows, empty=True)
        self._flat = block.view(np.float64).reshape(self.rows, -1)
        plain = block.view(np.ndarray)
        self._fields = [(name, plain[name]) for name in self.dtype.names]
        self._i = 0

    def take(self) -> tuple[np.ndarray, np.ndarray, tuple]:
        """(record, its flat float64 memory, a key for :meth:`views`) of a record not
        handed out before (its contents undefined: the kernel writes them all)."""
        if self._i == self.rows:
            self._new_block()
        i = self._i
        self._i = i + 1
        return self._block[i:i + 1], self._flat[i], (self._fields, i)

    @staticmethod
    def views(key: tuple) -> dict[str, np.ndarray]:
        """{field: view} of the record ``key`` names (a 0-d field: its value)."""
        fields, i = key
        return {name: a[i] for name, a in fields}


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
    e.g. sanm_bringup.analysis.linearize)."""

    memory: np.ndarray

    def state(self) -> dict:
        """A copy of the memory ({field of its dtype: array})."""
        return copy_fields(self.memory)

    def set_state(self, state) -> None:
        """Restore a :meth:`state` (every field)."""
        for k in self.memory.dtype.names:
            self.memory[k][0] = state[k]
