#!/usr/bin/env python3
"""Where a bag's bytes go, per topic (issue 27's bag size; docs/status.md).

    python scripts/bag_topic_sizes.py BAG [--level 3]

BAG: a rosbag2 directory (its .mcap files) or one .mcap. Per topic: messages, payload bytes
and the zstd size of the topic's payloads compressed as one stream at ``--level`` (the
recorder compresses chunks that interleave topics, so the sum is an estimate of each topic's
share, not the file's size), largest first; then the totals, the message index's 16 bytes a
message, and the file size. Read with the mcap library (decompresses zstd chunks itself).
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
    a = ap.parse_args(argv)
    from mcap.reader import make_reader
    import zstandard
    files = sorted(a.bag.glob("*.mcap")) if a.bag.is_dir() else [a.bag]
    if not files or not all(f.is_file() for f in files):
        print(f"bag_topic_sizes: no .mcap file at {a.bag}", file=sys.stderr)
        return 2
    data: dict[str, list[bytes]] = collections.defaultdict(list)
    try:
        for f in files:
            with open(f, "rb") as fh:
                for _, ch, m in make_reader(fh).iter_messages():
                    data[ch.topic].append(m.data)
    except Exception as e:      # a truncated or foreign file: one line
        print(f"bag_topic_sizes: cannot read {f}: {e}", file=sys.stderr)
        return 2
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
