"""sanm_common.jit: a numba cache that cannot go stale across files.

Two kernels in two files of a temporary package, the second inlining the
first; each run is a fresh interpreter that loads the kernels from numba's
on-disk cache. After an edit of the *first* file only, plain
``numba.njit(cache=True)`` keeps running the old compiled code (the trap this
helper exists for; checked here so that the test's setup is known to
reproduce it), and ``jit_for``'s ``njit`` runs the new code.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

INNER = "from ._jit import njit\n\n\n@njit(cache=True)\ndef inner(x):\n    return x + {add}\n"
OUTER = ("from ._jit import njit\nfrom .inner import inner\n\n\n"
         "@njit(cache=True)\ndef outer(x):\n    return 2.0 * inner(x)\n")
JITS = {
    "helper": "from sanm_common.jit import jit_for\n\nnjit = jit_for(__file__)\n",
    "plain": textwrap.dedent("""\
        import numba


        def njit(*args, **kw):
            if args and callable(args[0]):
                return numba.njit(cache=True)(args[0])
            return numba.njit(cache=True)
        """),
}


def _package(root: Path, jit: str) -> Path:
    pkg = root / f"kern_{jit}"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "_jit.py").write_text(JITS[jit])
    (pkg / "inner.py").write_text(INNER.format(add=1.0))
    (pkg / "outer.py").write_text(OUTER)
    return pkg


def _outer_of_1(root: Path, pkg: Path) -> tuple[float, bool]:
    """outer(1.0) in a fresh interpreter, and whether numba's cache had it."""
    code = (f"from {pkg.name}.outer import outer\n"
            "v = outer(1.0)\n"
            "print(v, bool(outer.stats.cache_hits))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
               NUMBA_DISABLE_JIT="0")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    v, hit = r.stdout.split()
    return float(v), hit == "True"


def _edit_inner(pkg: Path) -> None:
    f = pkg / "inner.py"
    st = f.stat()
    f.write_text(INNER.format(add=2.0))
    # a different mtime even on a coarse clock (numba's own index keys on it)
    os.utime(f, (st.st_atime, st.st_mtime + 10))


@pytest.mark.parametrize("jit, after_edit", [("plain", 4.0), ("helper", 6.0)])
def test_an_edit_of_an_inlined_kernel_reaches_the_compiled_caller(tmp_path, jit, after_edit):
    pkg = _package(tmp_path, jit)
    assert _outer_of_1(tmp_path, pkg) == (4.0, False)           # compiled, cached
    assert _outer_of_1(tmp_path, pkg) == (4.0, True)            # loaded from the cache
    _edit_inner(pkg)
    v, _hit = _outer_of_1(tmp_path, pkg)
    # plain numba: the stale 2 * (1 + 1); the helper: the edited 2 * (1 + 2)
    assert v == after_edit
    if jit == "helper":
        assert _outer_of_1(tmp_path, pkg) == (6.0, True)        # and it caches again
