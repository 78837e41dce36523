"""The one numba helper of every package: ``njit = jit_for(__file__)``.

Every per-step kernel of the project is plain scalar/loop Python decorated
with the ``njit`` this returns. With numba installed (pinned in
requirements.txt) kernels are compiled once and cached on disk
(``cache=True``, ``nogil``, ``error_model="numpy"``: every division is
guarded); without numba, or with ``NUMBA_DISABLE_JIT=1``, the very same
code runs as ordinary Python (slow, same results).

Cache hygiene: numba keys a cached kernel on the source file of *that*
kernel only, so a kernel that inlines a function of another file keeps
running the old compiled code after that other file is edited (seen: an
edit of ``cable_sim/dynamics.py`` did not reach the compiled integrator).
:func:`jit_for` therefore hashes, at import time, every ``.py`` source of
the calling package *and* of ``sanm_common`` (whose kernels the packages
inline) and deletes the package's numba cache files when the hash changed.
Only files in the package's own ``__pycache__`` are touched; failures (a
read-only install) are ignored, numba then recompiles. A package whose kernels call
another package's (sanm_bringup.analysis.loop_kernel: the plant's and the
controllers') names those with ``also``: their sources enter its hash too.
"""
from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Callable

_COMMON = Path(__file__).resolve().parent
_purged: set[Path] = set()


def _compiled() -> bool:
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is pinned
        return False
    return not numba.config.DISABLE_JIT


#: True when kernels are compiled (numba present and NUMBA_DISABLE_JIT unset)
COMPILED = _compiled()


def _sources_digest(pkg: Path, also: tuple[Path, ...] = ()) -> str:
    h = hashlib.sha1()
    for d in dict.fromkeys([pkg, _COMMON, *also]):
        for p in sorted(d.glob("*.py")):
            h.update(str(p.relative_to(d.parent)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def purge_stale_cache(pkg: Path, also: tuple[Path, ...] = ()) -> bool:
    """Delete ``pkg/__pycache__``'s numba files when a source changed (of ``pkg``,
    sanm_common or the directories ``also``); True if it did."""
    digest = _sources_digest(pkg, also)
    cache = pkg / "__pycache__"
    stamp = cache / "numba-sources.sha1"
    try:
        if stamp.read_text() == digest:
            return False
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
    return True


def jit_for(module_file: str, also: tuple[str, ...] = ()) -> Callable:
    """The ``njit`` decorator for the package of ``module_file`` (call once per
    package, e.g. in its ``_jit.py``; ``also``: the importable names of the packages whose
    kernels its kernels call, hashed with it). Use as ``@njit`` or ``@njit(cache=True)``
    (options are fixed here; the call form exists for readability). The one option
    taken: ``@njit(inline="always")``, numba inlines the kernel into every compiled
    caller (at numba's IR level: the same operations, no call) - for the small
    per-cable kernels a caller runs in its loops (sanm_common.taut_cables: as calls
    they cost the plant's compiled ODE3 step ~12 % (n = 12) and the ground station's
    prediction kernel ~20 %; LLVM does not inline them by itself)."""
    pkg = Path(module_file).resolve().parent
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is pinned
        def plain(*args, **_kw):
            if args and callable(args[0]):
                return args[0]
            return lambda fn: fn
        return plain
    if pkg not in _purged:
        import importlib.util
        dirs = tuple(Path(importlib.util.find_spec(m).origin).resolve().parent for m in also)
        purge_stale_cache(pkg, dirs)
        _purged.add(pkg)
    compiled = numba.njit(cache=True, nogil=True, error_model="numpy")
    inlined = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")

    def njit(*args, inline: str = "never", **_kw):
        dec = inlined if inline == "always" else compiled
        if args and callable(args[0]):
            return dec(args[0])
        return dec
    return njit


njit = jit_for(__file__)
