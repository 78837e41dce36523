"""sanm_bringup.bags.columns and bagio.load_run: the table path (one numpy structured array
of a topic's CDR bytes) gives the arrays the readable path (rosbags' objects) gives, on a
bag the graph recorded (with a radio link), a synthetic one with slack cables, and a bag
of an older revision; several shapes on one topic take the objects."""
from __future__ import annotations

import tarfile
from pathlib import Path

import numpy as np
import pytest

OLD = Path(__file__).parent / "data" / "mislabelled_before_issue27.tar.gz"


def _same(a, b, where="run"):
    if isinstance(a, dict):
        assert set(a) == set(b), (where, set(a) ^ set(b))
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, \
            (where, a.dtype, b.dtype, a.shape, b.shape)
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where
    else:
        assert a == b, where


def _both(bag):
    from sanm_bringup.bags.bagio import load_run
    fast, readable = load_run(bag), load_run(bag, fast=False)
    _same(fast, readable)
    return fast


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory) -> Path:
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_bringup.orchestration.inprocess import run_inprocess
    bag = tmp_path_factory.mktemp("columns") / "bag"
    p = scenario_params("group_b", {"sim": {"duration": 0.25}, "sanm": {"enabled": True},
                                    "link": {"uplink": {"latency": 0.005}, "downlink": {"loss": 0.1}}})
    r = run_inprocess(p, bag=bag)
    assert r["done"] and not r["failed"], r["message"]
    return bag


def test_a_recorded_bag_reads_the_same_both_ways_and_takes_the_table(graph_bag):
    from sanm_bringup.bags.bagio import open_reader
    from sanm_bringup.bags.columns import columns
    from sanm_common import topics
    run = _both(graph_bag)
    assert len(run["step"]) == 101 and run["link"] and run["e_q"].shape == (101, 3, 3)
    r = open_reader(graph_bag)
    try:
        for topic in (topics.SYSTEM_STATE, topics.WRENCH_COMMAND, topics.CABLE_SETPOINTS, topics.DISTURBANCES):
            conn = next(c for c in r.connections if c.topic == topic)
            raws = [raw for _c, _t, raw in r.messages(connections=[conn])]
            assert columns(conn.msgtype, raws).path == "table", topic
    finally:
        r.close()


def test_a_synthetic_bag_with_slack_cables_reads_the_same_both_ways(tmp_path):
    from test_figures import write_run
    run = _both(write_run(tmp_path / "b", "group_b", "sanm", slack_from=40))
    assert run["slack"][40:].all() and not run["taut"][40:, 0].any() and np.isnan(run["dist_force"]).sum() == 0


def test_a_bag_of_an_older_revision_reads_the_same_both_ways(tmp_path):
    with tarfile.open(OLD) as tf:
        tf.extractall(tmp_path, filter="data")
    _both(tmp_path / "mislabelled_before_issue27")


def test_several_shapes_on_a_topic_take_the_objects_and_the_last_message_of_a_step_counts():
    from rclpy.serialization import serialize_message
    from sanm_bringup.bags.columns import columns
    from sanm_common import prototypes as P
    raws = []
    for k, n, x in ((0, 3, 1.0), (1, 2, 2.0), (1, 2, 3.0), (2, 3, 4.0)):
        s = P.system_state(n)
        s.step, s.payload_pose.position.x = k, x
        raws.append(bytes(serialize_message(s)))
    c = columns("sanm_msgs/msg/SystemState", raws)
    assert c.path == "objects" and list(c.steps) == [0, 1, 2]
    assert list(c.get("payload_pose.position.x")) == [1.0, 3.0, 4.0]          # step 1: its second message
    same = columns("sanm_msgs/msg/SystemState", [raws[0], raws[3], raws[0]])
    assert same.path == "table" and list(same.steps) == [0, 2] and list(same.get("payload_pose.position.x")) == [1.0, 4.0]
    assert same.length("cables") == 3 and same.has("cables[2].tension") and not same.has("cables[3].tension")
