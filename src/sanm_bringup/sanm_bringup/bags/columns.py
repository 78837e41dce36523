"""One topic of a bag as columns: every field of its messages, one row per control step.

:func:`columns` reads a topic's raw CDR messages into :class:`Columns` (one row per
``step``, the last message of a step kept, rows by step). Two paths give the same
arrays:

* the table (fast): when every message has one shape, the bytes are one numpy
  structured array of :attr:`sanm_common.cdr.Layout.dtype` (fields at the offsets the
  typestore's definitions give, checked against rosbags' own serialization), so a
  column is one field of it - no Python object per message;
* the objects (readable): rosbags' ``deserialize_cdr`` of each message and the field
  read by its path. Taken when the shapes differ (a sequence whose length changes) or
  the layout cannot be derived, and by ``fast=False``;
  tests/sanm_bringup/test_columns.py holds both equal on bags of every kind the
  report reads.

Paths are :class:`sanm_common.cdr.Leaf` paths: ``payload_pose.position.x``,
``cables[1].tension``, ``header.stamp.sec``.
"""
from __future__ import annotations

import re
from typing import Callable, Sequence

import numpy as np

_INDEX = re.compile(r"^(\w+)\[(\d+)\]$")


class Columns:
    """The rows of one topic, one per step (``step``, ascending); :meth:`get` a field's
    column, :meth:`has` whether the messages have it (bags of older revisions may not)."""

    def __init__(self, steps: np.ndarray, get: Callable[[str], np.ndarray], has: Callable[[str], bool],
                 length: Callable[[str], int], path: str):
        self.steps, self._get, self._has, self._length, self.path = steps, get, has, length, path

    def get(self, path: str) -> np.ndarray:
        """The column of leaf ``path`` (K,) over the rows."""
        return self._get(path)

    def has(self, path: str) -> bool:
        return self._has(path)

    def length(self, seq: str) -> int:
        """Elements of the sequence ``seq`` (the same in every row: one shape)."""
        return self._length(seq)

    def vec3(self, path: str) -> np.ndarray:
        """(K, 3) of the x, y, z leaves under ``path`` (a Vector3 or Point)."""
        return np.stack([self.get(f"{path}.{a}") for a in "xyz"], axis=1) if len(self.steps) else np.zeros((0, 3))

    def rows(self, steps: np.ndarray) -> "Columns":
        """These columns at ``steps`` (each one of :attr:`steps`)."""
        ix = np.searchsorted(self.steps, steps)
        if len(steps) and (ix.max(initial=0) >= len(self.steps) or (self.steps[ix] != steps).any()):
            raise KeyError("a step this topic has no row for")
        return Columns(np.asarray(steps), lambda p: self._get(p)[ix], self._has, self._length, self.path)


def _last_per_step(steps: np.ndarray) -> np.ndarray:
    """Indices of the last message of each step, ordered by step."""
    u, first_of_reversed = np.unique(steps[::-1], return_index=True)
    return len(steps) - 1 - first_of_reversed


def columns(type_name: str, raws: Sequence, fast: bool = True) -> Columns:
    """The :class:`Columns` of a topic's messages (raw CDR, log order) of ``type_name``."""
    table = _table(type_name, raws) if fast else None
    if table is not None:
        keep = _last_per_step(table["step"].astype(np.int64))
        table = table[keep]
        names = set(table.dtype.names)

        def length(seq: str) -> int:
            elems = re.compile(re.escape(seq) + r"\[(\d+)\]")
            return 1 + max((int(m.group(1)) for n in names if (m := elems.match(n))), default=-1)
        return Columns(table["step"].astype(np.int64), lambda p: table[p], names.__contains__, length, "table")
    from sanm_common.typestore import typestore
    ts = typestore()
    msgs = [ts.deserialize_cdr(bytes(r), type_name) for r in raws]
    steps = np.array([int(m.step) for m in msgs], dtype=np.int64)
    keep = _last_per_step(steps) if len(msgs) else np.zeros(0, dtype=np.int64)
    kept = [msgs[i] for i in keep]
    return Columns(steps[keep], lambda p: np.array([_attr(m, p) for m in kept]),
                   lambda p: bool(kept) and _has_attr(kept[0], p),
                   lambda seq: len(_attr(kept[0], seq)) if kept else 0, "objects")


def _table(type_name: str, raws: Sequence) -> np.ndarray | None:
    """Every message as one row of the layout's structured dtype, or None (no messages,
    several shapes, or a layout this module cannot read)."""
    if not len(raws):
        return None
    from sanm_common.cdr import Layout
    try:
        layout = Layout.for_bytes(type_name, raws[0])
    except Exception:       # (rosbags' SerdeError or a shape sanm_common.cdr refuses): the objects
        return None
    if not all(layout.matches(r) for r in raws):
        return None
    size = layout.size
    buf = b"".join(bytes(memoryview(r)[:size]) for r in raws)     # received bytes may carry padding
    return np.frombuffer(buf, dtype=layout.dtype)


def _parts(path: str):
    for part in path.split("."):
        m = _INDEX.match(part)
        yield (m.group(1), int(m.group(2))) if m else (part, None)


def _attr(msg, path: str):
    v = msg
    for name, index in _parts(path):
        v = getattr(v, name)
        if index is not None:
            v = v[index]
    return v


def _has_attr(msg, path: str) -> bool:
    try:
        _attr(msg, path)
    except (AttributeError, IndexError):
        return False
    return True
