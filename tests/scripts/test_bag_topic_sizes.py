"""scripts/bag_topic_sizes.py: per-topic counts and bytes of a bag, largest first."""
from __future__ import annotations

import importlib.util
from pathlib import Path

from sanm_bringup.bags.fast_bag import BagWriter
from sanm_common.typestore import typestore

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bag_topic_sizes.py"


def _tool():
    spec = importlib.util.spec_from_file_location("bag_topic_sizes", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_counts_and_bytes_per_topic_largest_first(tmp_path, capsys):
    ts = typestore()
    bw = BagWriter(tmp_path / "bag")
    bw.open()
    big = bw.add_connection("/big", "std_msgs/msg/String", typestore=ts)
    small = bw.add_connection("/small", "std_msgs/msg/String", typestore=ts)
    ser = lambda s: bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=s), "std_msgs/msg/String"))
    raw_big = [ser(f"{k * 7919:x}" * 40) for k in range(30)]
    raw_small = [ser("a") for _ in range(5)]
    for k, d in enumerate(raw_big):
        bw.write(big, k + 1, d)
    for k, d in enumerate(raw_small):
        bw.write(small, k + 1, d)
    bw.close()
    assert _tool().main([str(tmp_path / "bag")]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [ln.split() for ln in lines[1:3]]
    assert [r[0] for r in rows] == ["/big", "/small"]
    assert [int(r[1]) for r in rows] == [30, 5]
    assert [int(r[2]) for r in rows] == [sum(map(len, raw_big)), sum(map(len, raw_small))]
    assert lines[3].split()[:2] == ["total", "35"]


def test_a_missing_bag_is_one_line_and_exit_2(tmp_path, capsys):
    assert _tool().main([str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no .mcap file" in err[0]
