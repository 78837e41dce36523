"""What the studies share: the repository root, the project's checked parser
(sanm_bringup.common.cli: bounded number options, bad input one line, exit 2), its guard
(what a study raises is one line, exit 1), and output that goes to the terminal
and to the file the docs quote (``--out``; ``--out -`` only prints).

Every study in this folder is ``python studies/<name>.py [--help]`` from the
repository root with ``source scripts/env.sh`` done; each has ``parser()`` and
``main(argv)`` (tests/sanm_bringup/test_cli.py walks them).
"""
from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

ROOT = Path(__file__).resolve().parents[1]


def parser(prog: str, doc: str):
    """The checked parser of study ``prog``: its description is the docstring's first paragraph."""
    from sanm_bringup.common.cli import ArgumentParser
    return ArgumentParser(prog=f"studies/{prog}.py", description=doc.split("\n\n")[0].strip(),
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def add_out(ap, rel: str) -> None:
    """``--out``: the file the docs quote (``rel``, under the repository root) by default."""
    ap.add_argument("--out", default=str(ROOT / rel),
                    help=f"write what is printed to this file too (default: {rel}, the file the docs quote; "
                         "'-': only print)")


class _Tee:
    def __init__(self, stream):
        self.stream, self.parts = stream, []

    def write(self, text: str) -> int:
        self.parts.append(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


@contextmanager
def tee(out: str | None) -> Iterator[None]:
    """Inside, print() goes to stdout and, once the block ends without an error, to ``out``
    as a whole (unless ``out`` is None or '-'): a failed study leaves the quoted file as it was."""
    if out in (None, "-"):
        yield
        return
    t = _Tee(sys.stdout)
    sys.stdout = t
    try:
        yield
    finally:
        sys.stdout = t.stream
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(t.parts))
    print(f"wrote {path}", file=sys.stderr)


def run(prog: str, make_parser: Callable, body: Callable, argv=None) -> int:
    """Parse ``argv`` with ``make_parser()`` and run ``body(args)`` under the project's guard."""
    from sanm_bringup.common.cli import guard
    a = make_parser().parse_args(argv)
    return guard(prog, lambda: body(a))
