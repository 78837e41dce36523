"""Issue 22's structure rule: no function in src/ takes more than 12 parameters (kernels take
named structures or tuples of the arrays that belong together: docs/architecture.md, "The
kernel contract"). ``self``/``cls`` do not count; ``*args`` and ``**kwargs`` count one each."""
from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
LIMIT = 12


def _count(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = fn.args
    names = [p.arg for p in a.posonlyargs + a.args]
    n = len(names) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
    return n - 1 if names and names[0] in ("self", "cls") else n


def test_no_function_in_src_takes_more_than_twelve_parameters():
    over = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _count(node) > LIMIT:
                over.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({_count(node)})")
    assert not over, "more than 12 parameters: " + ", ".join(over)


def test_the_count_sees_a_long_signature():
    fn = ast.parse("def f(self, a, b, c, d, e, f, g, h, i, j, k, l, m, *r, n=1, **kw): pass").body[0]
    assert _count(fn) == 16
