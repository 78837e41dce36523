#!/usr/bin/env python3
"""Where a bag's bytes go, per topic (issue 27's bag size; docs/status.md).

    python scripts/bag_topic_sizes.py BAG [--level 3] [--every TOPIC=K ...] [--drop TOPIC ...]
                                      [--zero TOPIC=FIELD,... ...] [--replay]

BAG: a rosbag2 directory (its .mcap files) or one .mcap. Per topic: messages, payload bytes
and the zstd size of the topic's payloads compressed as one stream at ``--level`` (the
recorder compresses chunks that interleave topics, so the sum is an estimate of each topic's
share, not the file's size), largest first; then the totals, the message index's 16 bytes a
message, and the file size. Read with the mcap library (decompresses zstd chunks itself).

``--every TOPIC=K``: count only TOPIC's messages of every K-th step and its last (what a
decimation of K would record; by the messages' ``step`` field); ``--drop TOPIC``: none of
TOPIC's (a topic's share of the file: the replayed size without it; zstd finds a topic that
repeats another's bytes in the same chunk, which the per-topic estimate does not);
``--zero TOPIC=FIELD,...``: TOPIC's float64 fields FIELD (sanm_common.cdr paths, e.g.
``cables[*].mu``) set to 0 (about what a message without them would add: zeros cost zstd
almost nothing). ``--replay``: also write the
messages counted again through the recorder's write path with zstd chunks as
bench/bench_bags.py's ``bag_mb_30s_zstd_replayed`` does (chunks as at RTF ~3.5, whatever the
load the bag was recorded under) and print that file's size.
"""
from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bag_topic_sizes", description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("--level", type=int, default=3, help="zstd level of the estimate (default 3, the recorder's)")
    ap.add_argument("--every", action="append", default=[], metavar="TOPIC=K",
                    help="only TOPIC's messages of every K-th step and the last (repeatable)")
    ap.add_argument("--drop", action="append", default=[], metavar="TOPIC", help="leave TOPIC out (repeatable)")
    ap.add_argument("--zero", action="append", default=[], metavar="TOPIC=FIELD,...",
                    help="set TOPIC's float64 FIELDs to 0 (repeatable)")
    ap.add_argument("--replay", action="store_true", help="write the messages again as bench_bags does: its size")
    a = ap.parse_args(argv)
    try:
        every = {t: int(k) for t, _, k in (e.rpartition("=") for e in a.every)}
        if any(k < 1 or not t for t, k in every.items()):
            raise ValueError
    except ValueError:
        print(f"bag_topic_sizes: --every takes TOPIC=K with K >= 1, got {a.every}", file=sys.stderr)
        return 2
    import zstandard
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
    from bench_bags import messages, write_path
    files = sorted(a.bag.glob("*.mcap")) if a.bag.is_dir() else [a.bag]
    if not files or not all(f.is_file() for f in files):
        print(f"bag_topic_sizes: no .mcap file at {a.bag}", file=sys.stderr)
        return 2
    try:
        order = messages(a.bag, files)        # (topic, type, cdr) in file order
    except Exception as e:      # a truncated or foreign file: one line
        print(f"bag_topic_sizes: cannot read {a.bag}: {e}", file=sys.stderr)
        return 2
    data: dict[str, list[bytes]] = collections.defaultdict(list)
    for t, _, d in order:
        data[t].append(d)
    if every or a.drop:
        order = decimated([m for m in order if m[0] not in a.drop], every)
    if a.zero:
        order = zeroed(order, {t: f.split(",") for t, _, f in (z.partition("=") for z in a.zero)})
    if every or a.drop or a.zero:
        data = collections.defaultdict(list)
        for t, _, d in order:
            data[t].append(d)
    z = zstandard.ZstdCompressor(level=a.level)
    rows = sorted(((len(z.compress(b"".join(v))), sum(map(len, v)), len(v), t) for t, v in data.items()),
                  reverse=True)
    total_z = sum(r[0] for r in rows) or 1
    print(f"{'topic':<32} {'msgs':>7} {'bytes':>10} {'zstd':>10} {'share':>6}")
    for zb, raw, n, t in rows:
        print(f"{t:<32} {n:>7} {raw:>10} {zb:>10} {100 * zb / total_z:>5.1f}%")
    msgs = sum(r[2] for r in rows)
    print(f"{'total':<32} {msgs:>7} {sum(r[1] for r in rows):>10} {total_z:>10}")
    print(f"message index: {16 * msgs} bytes; file(s): {sum(f.stat().st_size for f in files)} bytes")
    if a.replay:
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            _cpu, mb = write_path(order, True, Path(tmp))
        print(f"replayed (zstd, chunks as at RTF ~3.5): {mb * 1e6:.0f} bytes = {mb:.2f} MB")
    return 0


def zeroed(order: list, fields: dict[str, list[str]]) -> list:
    """``order`` with the float64 ``fields`` (topic -> cdr paths) of each topic's messages
    set to 0 (layouts from the project's typestore: sanm_common.cdr)."""
    import numpy as np
    from sanm_common.cdr import Layout
    out = []
    for t, ty, d in order:
        if t in fields:
            fl = Layout.for_bytes(ty, d).floats(**{f"f{i}": p for i, p in enumerate(fields[t])})
            buf = bytearray(d)
            fl.write_flat(buf, np.zeros(fl.index.size))
            d = bytes(buf)
        out.append((t, ty, d))
    return out


def decimated(order: list, every: dict[str, int]) -> list:
    """``order`` with only every K-th step's message and the last of each topic of ``every``
    (topic -> K; the step from the message's ``step`` field, decoded with the project's
    typestore)."""
    from sanm_common.typestore import typestore
    ts = typestore()
    step = {i: ts.deserialize_cdr(d, ty).step for i, (t, ty, d) in enumerate(order) if t in every}
    last = {t: max(i for i in step if order[i][0] == t) for t in every if any(order[i][0] == t for i in step)}
    return [m for i, m in enumerate(order)
            if i not in step or step[i] % every[m[0]] == 0 or i == last.get(m[0])]


if __name__ == "__main__":
    sys.exit(main())
