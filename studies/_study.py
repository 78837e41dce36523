"""What the studies share: the repository root, the project's checked parser
(sanm_bringup.common.cli: bounded number options, bad input one line, exit 2), its guard
(what a study raises is one line, exit 1), and output that goes to the terminal
and to a file (``--out``; ``--out -`` only prints).

Where: under ``reports/studies/`` (not versioned) unless told otherwise. The files
the docs quote (docs/results/, docs/figures/) are written only when asked for by
name - ``--out docs/results/<file>`` (and ``--figure docs/figures/<file>``), as
each document's "how to regenerate" command says - so that trying a study never
rewrites what the documents quote.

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
#: where a study writes unless its --out / --figure say otherwise
REPORTS = ROOT / "reports" / "studies"


def default_path(docs_rel: str) -> Path:
    """The default output of a study whose docs quote ``docs_rel`` (docs/results/x.txt):
    reports/studies/x.txt."""
    return REPORTS / Path(docs_rel).name


def parser(prog: str, doc: str):
    """The checked parser of study ``prog``: its description is the docstring's first paragraph."""
    from sanm_bringup.common.cli import ArgumentParser
    return ArgumentParser(prog=f"studies/{prog}.py", description=doc.split("\n\n")[0].strip(),
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def add_out(ap, rel: str, **kwargs) -> None:
    """``--out``: reports/studies/<name> by default; ``rel`` is the file the docs quote
    (docs/results/<name>), written when given as ``--out``. ``kwargs``: e.g. ``type=Path``
    (then no ``-``)."""
    _add_path(ap, "--out", rel, "write what is printed to this file too", "rewrites it", "only print", **kwargs)


def add_figure(ap, rel: str, **kwargs) -> None:
    """``--figure``: reports/studies/<name> by default; ``rel`` the figure the docs show."""
    _add_path(ap, "--figure", rel, "draw the figure to this file", "redraws it", "none", **kwargs)


def _add_path(ap, option: str, rel: str, what: str, then: str, dash: str, **kwargs) -> None:
    default = default_path(rel)
    path_typed = kwargs.get("type") is Path
    ap.add_argument(option, default=default if path_typed else str(default),
                    help=f"{what} (default: {default.relative_to(ROOT)}; the docs quote {rel}: "
                         f"`{option} {rel}` {then}" + ("" if path_typed else f"; '-': {dash}") + ")", **kwargs)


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
    return guard(prog, lambda: body(make_parser().parse_args(argv)))


def run_table(prog: str, make_parser: Callable, table: Callable, argv=None) -> int:
    """:func:`run` of a study that prints a table: ``table(args)`` with what it prints
    teed to ``args.out`` (:func:`tee`)."""
    def body(a) -> int:
        with tee(a.out):
            table(a)
        return 0
    return run(prog, make_parser, body, argv)


#: the transports a study compares on one host: ``udp`` the project's (config/fastdds/
#: localhost_udp.xml), ``shm`` rmw_fastrtps's LOCALHOST setup with shared memory
TRANSPORTS = ("udp", "shm")


@contextmanager
def transport(name: str) -> Iterator[None]:
    """Inside, the processes this study starts use transport ``name`` (:data:`TRANSPORTS`;
    ``SANM_FASTDDS_SHM``, sanm_common.localhost_over_udp); the environment is restored after."""
    import os
    saved = os.environ.get("SANM_FASTDDS_SHM")
    if name == "shm":
        os.environ["SANM_FASTDDS_SHM"] = "1"
    else:
        os.environ.pop("SANM_FASTDDS_SHM", None)
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("SANM_FASTDDS_SHM", None)
        else:
            os.environ["SANM_FASTDDS_SHM"] = saved
