"""numba for this package's kernels: :func:`sanm_common.jit.jit_for` (stale-cache safe).

Why numba: the prototype's plain numpy controllers spent 140-410 us per
call, almost all of it in ~1 us small-array numpy calls. The compiled
kernels bring a full payload/cable/attitude step to a few us of math plus
the Python wrapper (``bench/bench_controllers.py``).
"""
from sanm_common.jit import jit_for

njit = jit_for(__file__)
