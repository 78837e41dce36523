#!/usr/bin/env python3
"""Compare two report summary.csv files cell by cell (as written, i.e. to their last digit).

    python scripts/compare_summaries.py docs/figures/demo_summary.csv reports/latest/summary.csv

Wall-clock columns (``wall_s``) are skipped by default (``--ignore``). Prints
every differing cell and the count; exit code 1 when any differ, 2 on bad input.
With ``--common``, rows are matched by (group, controller) and only the columns
and rows both files have are compared; the others are listed (a report that
gained columns or runs against an older one).
"""
from __future__ import annotations

import argparse
import csv
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--ignore", nargs="*", default=["wall_s"])
    ap.add_argument("--common", action="store_true",
                    help="compare the rows (by group, controller) and columns both files have")
    a = ap.parse_args(argv)
    try:
        ra, rb = (list(csv.DictReader(open(p))) for p in (a.a, a.b))
    except OSError as exc:
        print(f"compare_summaries: {exc}", file=sys.stderr)
        return 2
    if a.common and ra and rb:
        key = lambda r: (r.get("group"), r.get("controller"))    # noqa: E731
        ka, kb = {key(r): r for r in ra}, {key(r): r for r in rb}
        only = [k for k in ka if k not in kb] + [k for k in kb if k not in ka]
        extra = sorted(set(ra[0]) ^ set(rb[0]))
        if only or extra:
            print(f"only in one file: rows {only}, columns {extra}")
        ra = [ka[k] for k in ka if k in kb]
        rb = [kb[k] for k in ka if k in kb]
        a.ignore = list(a.ignore) + extra
    if len(ra) != len(rb) or (ra and set(ra[0]) - set(a.ignore) != set(rb[0]) - set(a.ignore)):
        print(f"compare_summaries: different rows or columns ({len(ra)} vs {len(rb)} rows)", file=sys.stderr)
        return 1
    cols = [k for k in (ra[0] if ra else {}) if k not in a.ignore]
    diffs = 0
    for x, y in zip(ra, rb):
        for k in cols:
            if x[k] != y[k]:
                diffs += 1
                print(f"{x.get('group')} {x.get('controller')} {k}: {x[k]} -> {y[k]}")
    print(f"{len(ra)} rows x {len(cols)} columns compared ({', '.join(a.ignore)} ignored): {diffs} differ")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
