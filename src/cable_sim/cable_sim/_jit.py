"""numba for this package's kernels: :func:`sanm_common.jit.jit_for` (stale-cache safe)."""
from sanm_common.jit import jit_for

njit = jit_for(__file__)
