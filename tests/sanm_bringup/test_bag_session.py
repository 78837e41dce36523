"""sanm_bringup.bag_session.BagSession: a run's bag without ROS - log times
from the stamps, counts, custom data and the close."""
from __future__ import annotations

import yaml

from sanm_bringup.bag_session import BagSession
from sanm_bringup.recording import RecorderSettings
from sanm_bringup.reindex import CUSTOM_DATA_SIDECAR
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
    assert (bag.out / CUSTOM_DATA_SIDECAR).exists()          # for `bag reindex` until the close
    clock, text = bag.add("/clock", "rosgraph_msgs/msg/Clock"), bag.add("/chatter", "std_msgs/msg/String")
    for k in range(3):
        clock(bytes(ts.serialize_cdr(Clock(clock=Time(sec=k, nanosec=5)), "rosgraph_msgs/msg/Clock")))
        text(bytes(ts.serialize_cdr(String(data=f"m{k}"), "std_msgs/msg/String")))
    assert bag.counts == {"/clock": 3, "/chatter": 3} and bag.total == 6
    assert bag.close(None, "completed: unit") == "complete"
    assert bag.close(None, None) is None                      # idempotent
    text(bytes(ts.serialize_cdr(String(data="late"), "std_msgs/msg/String")))
    assert bag.total == 6                                     # nothing written after the close
    assert not (bag.out / CUSTOM_DATA_SIDECAR).exists()
    with AnyReader([bag.out]) as r:
        got = [(c.topic, t) for c, t, _raw in r.messages()]
    meta = yaml.safe_load((bag.out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    # a stampless String takes the latest stamp seen (that of the Clock just before it)
    assert got == [(topic, k * 10**9 + 5) for k in range(3) for topic in ("/clock", "/chatter")]
    assert meta["sanm.scenario"] == "unit" and meta["sanm.recording"] == "complete"
    assert meta["sanm.run_end"] == "completed: unit" and meta["sanm.controller"] == "baseline"


def test_a_bag_short_of_the_last_state_says_so(tmp_path):
    bag = _session(tmp_path, {"plant": {"n": 3}})
    bag.add("/cable_setpoints", "sanm_msgs/msg/CableSetpoints")
    bag.complete.last["/cable_setpoints"] = 250_000_000
    assert bag.close(500_000_000, None).startswith("incomplete: the last state is at 0.5000 s; "
                                                   "/cable_setpoints ends at 0.2500 s")
