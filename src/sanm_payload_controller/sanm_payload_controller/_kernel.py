"""What the three controller classes share around their fused kernel.

A controller owns ``self.constants`` and ``self.memory`` (records,
sanm_common.records) and ``self._out_dtype``; :meth:`KernelController._run`
calls its kernel ``status = kernel(*args, constants, memory, outputs)`` (``args``:
``(dt, inputs)``, the inputs a NamedTuple, or for a kernel of few inputs
``(dt, R, W, u)``, each its own named argument; with ``packed_too`` the outputs' flat
float64 view follows) into a fresh outputs record (:class:`sanm_common.records.FreshRecords`) and
keeps it as the last valid output, or raises InputRejected naming the input
(nothing changed; ``reject(status, names)`` makes the exception).
"""
from __future__ import annotations

import numpy as np

from sanm_common import records

from . import _inputs as _in


class KernelController(records.Memory):
    constants: np.ndarray
    _out_dtype: np.dtype

    def _run(self, kernel, args: tuple, names: tuple[str, ...], reject=_in.reject, packed_too: bool = False) -> None:
        fresh = self.__dict__.get("_fresh")
        if fresh is None:
            fresh = self._fresh = records.FreshRecords(self._out_dtype)
        out, packed, key = fresh.take()     # never handed out before: update()'s arrays stay valid
        # (packed_too: a kernel that scatters its outputs into messages takes their flat view too)
        st = kernel(*args, self.constants, self.memory, out, packed) if packed_too else \
            kernel(*args, self.constants, self.memory, out)
        if st:
            raise reject(st, names)
        self.outputs, self.packed, self._out_key = out, packed, key    # the last valid outputs
        self.steps += 1

    def output_views(self) -> dict[str, np.ndarray]:
        """{output: view into the last update's outputs} (what update() returns)."""
        return records.FreshRecords.views(self._out_key)

    def packed_index(self, names, vehicle: int | None = None) -> np.ndarray:
        """Flat indices into ``self.packed`` (the last update's outputs, of which the
        output dict's arrays are views) of the named outputs, each in the C order of its
        documented shape, concatenated; with ``vehicle`` (0-based) only that row of each
        (n, 3) output."""
        return records.flat_index(self._out_dtype, names, vehicle)
