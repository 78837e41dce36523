"""Optional numba compilation of the hot kernels.

Every per-step kernel of this package is written as plain scalar/loop
Python decorated with :data:`njit`. With numba installed (pinned in
requirements.txt) the kernels are compiled once and cached on disk
(``cache=True``); without numba, or with ``NUMBA_DISABLE_JIT=1``, the very
same code runs as ordinary Python (slow, identical results) - useful for
debugging and coverage.

Why numba: the prototype's plain numpy controllers spent 140-410 us per
call, almost all of it in ~1 us small-array numpy calls. The compiled
kernels bring a full payload/cable/attitude step to a few us of math plus
the Python wrapper (input validation, dict of outputs); see
``bench/bench_controllers.py``.

Cache hygiene: numba keys a cached kernel on the source file of *that*
kernel only, so a fused kernel in ``payload_control.py`` that inlines a
function of ``rbf_slice.py`` would silently keep the old code after
``rbf_slice.py`` is edited. :func:`_purge_stale_cache` therefore hashes all
sources of this package at import time and deletes the package's numba
cache files when the hash changed (only files in this package's own
``__pycache__``; failures, e.g. a read-only install, are ignored - numba
then falls back to its user cache directory or recompiles).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _purge_stale_cache() -> None:
    h = hashlib.sha1()
    for p in sorted(_PKG.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    digest = h.hexdigest()
    cache = _PKG / "__pycache__"
    stamp = cache / "numba-sources.sha1"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for pattern in ("*.nbi", "*.nbc"):
            for f in cache.glob(pattern):
                f.unlink()
        stamp.write_text(digest)
    except OSError:
        pass


try:  # pragma: no cover - exercised implicitly
    import numba as _numba

    _purge_stale_cache()
    #: compiled, disk-cached, no Python ZeroDivisionError checks (all divisions are guarded)
    njit = _numba.njit(cache=True, nogil=True, error_model="numpy")
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    def njit(fn):  # type: ignore[no-redef]
        return fn
    HAVE_NUMBA = False
