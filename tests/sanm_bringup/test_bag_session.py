"""sanm_bringup.bags.bag_session.BagSession: a run's bag without ROS - log times
from the stamps, counts, custom data and the close."""
from __future__ import annotations

import yaml

from sanm_bringup.bags.bag_session import BagSession
from sanm_bringup.bags.recording import RecorderSettings
from sanm_common.typestore import typestore


def _session(tmp_path, params=None):
    params = {"recorder": {"output": str(tmp_path / "bag")}, "scenario": {"name": "unit"}, **(params or {})}
    return BagSession(RecorderSettings.from_params(params), params, typestore())


def test_messages_are_logged_at_their_stamp_and_the_bag_reads_back(tmp_path):
    from rosbags.highlevel import AnyReader
    ts = typestore()
    Clock, Time, String = (ts.types[t] for t in ("rosgraph_msgs/msg/Clock", "builtin_interfaces/msg/Time",
                                                 "std_msgs/msg/String"))
    bag = _session(tmp_path)
    clock, text = bag.add("/clock", "rosgraph_msgs/msg/Clock"), bag.add("/chatter", "std_msgs/msg/String")
    for k in range(3):
        clock(bytes(ts.serialize_cdr(Clock(clock=Time(sec=k, nanosec=5)), "rosgraph_msgs/msg/Clock")))
        text(bytes(ts.serialize_cdr(String(data=f"m{k}"), "std_msgs/msg/String")))
    assert bag.counts == {"/clock": 3, "/chatter": 3} and bag.total == 6
    assert bag.close(None, "completed: unit") == "complete"
    assert bag.close(None, None) is None                      # idempotent
    text(bytes(ts.serialize_cdr(String(data="late"), "std_msgs/msg/String")))
    assert bag.total == 6                                     # nothing written after the close
    assert sorted(p.name for p in bag.out.iterdir()) == ["bag.mcap", "metadata.yaml"]
    with AnyReader([bag.out]) as r:
        got = [(c.topic, t) for c, t, _raw in r.messages()]
    meta = yaml.safe_load((bag.out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    # a stampless String takes the latest stamp seen (that of the Clock just before it)
    assert got == [(topic, k * 10**9 + 5) for k in range(3) for topic in ("/clock", "/chatter")]
    assert meta["sanm.scenario"] == "unit" and meta["sanm.recording"] == "complete"
    # (a recorder told no controller does not guess one; no node's parameters came: it stays so)
    assert meta["sanm.run_end"] == "completed: unit" and meta["sanm.controller"] == "unknown"


def test_a_bag_short_of_the_last_state_says_so(tmp_path):
    bag = _session(tmp_path, {"plant": {"n": 3}})
    bag.add("/cable_setpoints", "sanm_msgs/msg/CableSetpoints")
    bag.complete.last["/cable_setpoints"] = 250_000_000
    assert bag.close(500_000_000, None).startswith("incomplete: the last state is at 0.5000 s; "
                                                   "/cable_setpoints ends at 0.2500 s")


def _fill(bag, k0: int, k1: int) -> None:
    """/clock messages k0..k1-1 (stamps k s), flushed."""
    ts = typestore()
    Clock, Time = ts.types["rosgraph_msgs/msg/Clock"], ts.types["builtin_interfaces/msg/Time"]
    clock = bag.add("/clock", "rosgraph_msgs/msg/Clock") if "/clock" not in bag.conns else bag._clock
    bag._clock = clock
    for k in range(k0, k1):
        clock(bytes(ts.serialize_cdr(Clock(clock=Time(sec=k, nanosec=0)), "rosgraph_msgs/msg/Clock")))
    bag.flush()


def _custom(bag_dir):
    from sanm_bringup.bags.bagio import custom_data, open_reader
    r = open_reader(bag_dir)
    try:
        return custom_data(r), sum(c.msgcount for c in r.connections)
    finally:
        r.close()


def test_reindex_of_a_closed_bag_keeps_every_custom_data_entry(tmp_path):
    """Was: the scenario, parameters, revision and run end thrown away, and `bag info`
    refused the bag afterwards (no sanm.project)."""
    from sanm_bringup.bags.reindex import reindex
    bag = _session(tmp_path)
    _fill(bag, 0, 10)
    assert bag.close(None, "completed: unit") == "complete"
    before, n = _custom(bag.out)
    r = reindex(bag.out)
    after, n2 = _custom(bag.out)
    assert r["messages"] == n2 == n == 10
    assert {k: v for k, v in after.items() if k != "sanm.reindexed"} == before
    assert after["sanm.run_end"] == "completed: unit" and after["sanm.project"] == "sanm-transport"
    assert "its recorder had not closed it" not in after["sanm.reindexed"]


def test_reindex_after_a_kill_takes_the_custom_data_from_the_mcap(tmp_path):
    """A recorder killed mid-run: no metadata.yaml, no summary; its custom data is in the .mcap
    from the start (an MCAP Metadata record) and comes back."""
    from sanm_bringup.bags.bag_session import CUSTOM_DATA_RECORD
    from sanm_bringup.bags.reindex import read_records, reindex
    bag = _session(tmp_path, {"sanm": {"enabled": True}})
    _fill(bag, 0, 7)                 # ... and the recorder dies here: the file is never closed
    assert sorted(p.name for p in bag.out.iterdir()) == ["bag.mcap"]
    *_, metadata = read_records(bag.mcap)
    assert metadata[CUSTOM_DATA_RECORD]["sanm.controller"] == "sanm"
    assert reindex(bag.out)["messages"] == 7
    meta, n = _custom(bag.out)
    assert n == 7 and meta["sanm.scenario"] == "unit" and meta["sanm.controller"] == "sanm"
    assert "sanm.parameters" in meta and "its recorder had not closed it" in meta["sanm.reindexed"]


def test_the_custom_data_record_is_counted_in_the_summary(tmp_path):
    """rosbags' close counts its own Metadata record only: the summary's count is corrected."""
    from mcap.reader import make_reader
    from sanm_bringup.bags.reindex import read_records
    bag = _session(tmp_path)
    _fill(bag, 0, 3)
    bag.close(None, "completed: unit")
    *_, metadata = read_records(bag.mcap)
    with open(bag.mcap, "rb") as f:
        stats = make_reader(f).get_summary().statistics
    assert sorted(metadata) == ["rosbag2", "sanm.custom_data"] and stats.metadata_count == 2


_WRITE_UNTIL_FULL = """
import resource, sys
from pathlib import Path
from sanm_bringup.bags.bag_session import BagSession
from sanm_bringup.bags.recording import RecorderSettings
from sanm_common.typestore import typestore
ts = typestore()
params = {"recorder": {"output": sys.argv[1]}, "scenario": {"name": "unit"}}
errors = []
bag = BagSession(RecorderSettings.from_params(params), params, ts, on_error=errors.append)
String = ts.types["std_msgs/msg/String"]
text = bag.add("/chatter", "std_msgs/msg/String")
raw = bytes(ts.serialize_cdr(String(data="x" * 5000), "std_msgs/msg/String"))
for k in range(200):
    text(raw)
bag.flush()
size = bag.mcap.stat().st_size
# the file may not grow more than 64 kB from here: the disk is full (EFBIG instead of ENOSPC)
resource.setrlimit(resource.RLIMIT_FSIZE, (size + 65536, resource.RLIM_INFINITY))
k = 0
while not errors and k < 100000:
    text(raw)
    k += 1
    if k % 20 == 0:
        bag.flush()
written = bag.total
for _ in range(50):
    text(raw)                       # nothing more is written once the bag failed
print(written, bag.total, len(errors), file=sys.stderr)
print(errors[0] if errors else "no error")
print(bag.close(None, "completed: unit"))
"""


def test_a_full_disk_ends_the_bag_in_one_line_and_what_reached_it_is_rebuilt(tmp_path):
    """A write that fails ends the bag: one line naming the path and the cause, nothing more
    written, no metadata.yaml; `bag reindex` rebuilds every chunk that reached the disk.
    (A file-size limit, EFBIG, stands in for a full disk, ENOSPC: the same failed write.)"""
    import subprocess
    import sys
    from sanm_bringup.bags.reindex import reindex
    out = tmp_path / "bag"
    r = subprocess.run([sys.executable, "-c", _WRITE_UNTIL_FULL, str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    line, closed = r.stdout.strip().splitlines()
    written, total, n_errors = map(int, r.stderr.split())
    assert line == f"cannot write {out / 'bag.mcap'}: File too large", line
    assert closed == "None" and total == written and n_errors == 1      # once, then nothing more
    assert not (out / "metadata.yaml").exists()
    got = reindex(out)["messages"]
    meta, n = _custom(out)
    assert 200 <= n == got <= written and meta["sanm.scenario"] == "unit"


def test_a_vanished_bag_directory_is_made_again_with_what_was_recorded(tmp_path):
    import shutil
    lines: list[str] = []
    bag = _session(tmp_path)
    bag.on_error = lines.append
    _fill(bag, 0, 5)
    shutil.rmtree(bag.out)
    _fill(bag, 5, 8)                 # the flush finds the directory gone
    assert lines == [f"bag directory {bag.out} vanished; made again with what was recorded"]
    _fill(bag, 8, 9)
    assert bag.close(None, "failed: unit") == "complete"
    meta, n = _custom(bag.out)
    assert n == 9 and meta["sanm.run_end"] == "failed: unit"
