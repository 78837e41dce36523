"""Slow end-to-end: the same scenario in every process layout (one process
per node, vehicles / ground station / recorder, everything in one process),
and twice in the same layout, records the same data: a lockstep run is
deterministic, and how nodes are grouped into processes is a deployment
choice that results must not depend on. Only /run_status carries wall-clock
figures (real-time factor, step timing in its final message); every data
topic must match byte for byte (docs/reliability.md). The runs have a radio link with
delay compensation: its receiving ends sit in the ground-station and vehicle nodes,
wherever their processes are (the two sides of ``split`` are the link's two ends)."""
from __future__ import annotations

from pathlib import Path

import pytest

DURATION = 0.5      # [s] simulated
#: latency both ways, loss on the downlink, the ground station predicting over them
LINK = {"link.uplink.latency": 0.005, "link.downlink.latency": 0.0025, "link.downlink.loss": 0.1,
        "ground_station.prediction": "model"}
#: every topic recorded: the per-vehicle views the shipped recorder leaves out are compared too
EVERY_TOPIC = {"recorder.exclude_regex": "''"}      # as --set reads it: YAML, the empty string
#: wall-clock figures (real-time factor, the plant's step timing) live on /run_status only
WALL_CLOCK_TOPICS = {"/run_status"}
#: each node's parameters (sanm_common.run_params) differ by layout and run where they should:
#: the bag's path, the plant's wait (a composed process gives every node its options), the
#: beacon tokens; compared by what they say (test_every_layout_runs_with_the_same_configuration)
PER_RUN_TOPICS = {"/sanm/node_params"}


def canonical(bag: Path) -> dict[str, list[bytes]]:
    """topic -> every message's CDR as rosbags writes it (bytes received across
    processes carry up to 3 bytes of DDS padding; in one process they do not),
    without repeats: the lockstep plant resends a step nobody answered yet during
    start-up (sim.resend_period), and a resent message is the same bytes."""
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    ts = typestore()
    out: dict[str, list[bytes]] = {}
    with AnyReader([bag], default_typestore=ts) as r:
        for c, _t, raw in r.messages():
            data = bytes(ts.serialize_cdr(r.deserialize(raw, c.msgtype), c.msgtype))
            seq = out.setdefault(c.topic, [])
            if not seq or seq[-1] != data:
                seq.append(data)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Layout (and ``processes#2``) -> the bag of its run."""
    from sanm_bringup.orchestration.layouts import LAYOUTS
    from sanm_bringup.orchestration.run import run_scenario
    tmp = tmp_path_factory.mktemp("layouts")
    out = {}
    for name in (*LAYOUTS, "processes#2"):       # the first layout again: a second, independent run
        layout = name.split("#")[0]
        res = run_scenario("group_b", "sanm", tmp / name / "bag", tmp / name / "logs", layout=layout,
                           extra={"sim.duration": DURATION, **LINK, **EVERY_TOPIC}, timeout=600.0)
        assert res.ok, (name, res.message)
        out[name] = res.bag
    return out


@pytest.fixture(scope="module")
def bags(runs) -> dict[str, dict[str, list[bytes]]]:
    return {name: canonical(bag) for name, bag in runs.items()}


@pytest.mark.slow
def test_every_layout_records_the_same_data(bags):
    from sanm_common.topics import graph_topics
    ref = bags["composed"]
    assert set(ref) == set(graph_topics(3, link=True)), sorted(set(graph_topics(3, link=True)) ^ set(ref))
    steps = int(round(DURATION * 400)) + 1
    assert len(ref["/system_state"]) == steps
    for layout, got in bags.items():
        assert set(got) == set(ref), layout
        for topic in sorted(set(ref) - WALL_CLOCK_TOPICS - PER_RUN_TOPICS):
            assert len(got[topic]) == len(ref[topic]), (layout, topic)
            diff = [k for k, (a, b) in enumerate(zip(got[topic], ref[topic])) if a != b]
            assert not diff, f"{layout}: {topic} differs from composed at messages {diff[:5]}"


@pytest.mark.slow
def test_every_layout_runs_with_the_same_configuration(runs):
    """Each layout's bag holds every node's parameters once, they agree, and the controller
    and scenario they say are the same in every layout."""
    from sanm_bringup.bags.bagio import open_reader, run_identity
    from sanm_common.run_params import differences
    said = {}
    for layout, bag in runs.items():
        r = open_reader(bag)
        try:
            who = run_identity(r)
        finally:
            r.close()
        assert len(who["configs"]) == 7 and differences(who["configs"]) == [], layout
        said[layout] = (who["controller"], who["scenario"], sorted(who["configs"]))
    assert len(set(map(repr, said.values()))) == 1 and said["composed"][:2] == ("sanm", "group_b"), said


@pytest.mark.slow
def test_the_views_the_shipped_recorder_leaves_out_repeat_what_it_records(runs):
    """config/base_sim.yaml's recorder.exclude_regex leaves out /quad<i>/odom and
    /quad<i>/cable_setpoint because the bag holds them already: each is, step by step,
    /system_state's vehicle i (the velocity in the body frame, as nav_msgs/Odometry's twist)
    and /cable_setpoints' u_i with its status."""
    import re

    import numpy as np
    from rosbags.highlevel import AnyReader
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common.so3 import quat_to_rot
    from sanm_common.typestore import typestore
    pattern = re.compile(scenario_params("group_b")["recorder"]["exclude_regex"])
    by: dict[str, dict] = {}
    with AnyReader([runs["composed"]], default_typestore=typestore()) as r:
        wanted = [c for c in r.connections if c.topic in ("/system_state", "/cable_setpoints") or pattern.search(c.topic)]
        for c, _t, raw in r.messages(connections=wanted):
            m = r.deserialize(raw, c.msgtype)
            by.setdefault(c.topic, {})[(m.header.stamp.sec, m.header.stamp.nanosec)] = m
    left = sorted(t for t in by if pattern.search(t))
    assert left == sorted(f"/quad{i}/{v}" for i in (1, 2, 3) for v in ("cable_setpoint", "odom")), left
    vec = lambda v: np.array([v.x, v.y, v.z])
    for i in (1, 2, 3):
        sp, od = by[f"/quad{i}/cable_setpoint"], by[f"/quad{i}/odom"]
        assert set(sp) == set(by["/cable_setpoints"]) and set(od) == set(by["/system_state"])
        for k, m in sp.items():
            row = by["/cable_setpoints"][k].cables[i - 1]
            assert (m.vehicle_id, m.status, m.step) == (row.vehicle_id, row.status, by["/cable_setpoints"][k].step)
            assert (vec(m.u) == vec(row.u)).all(), (i, k)
        for k, m in od.items():
            q = by["/system_state"][k].quadrotors[i - 1]
            p, o = m.pose.pose.position, m.pose.pose.orientation
            assert (vec(p) == vec(q.position)).all() and (o.x, o.y, o.z, o.w) == \
                (q.orientation.x, q.orientation.y, q.orientation.z, q.orientation.w), (i, k)
            R = quat_to_rot(np.array([o.x, o.y, o.z, o.w]))
            assert np.allclose(vec(m.twist.twist.linear), R.T @ vec(q.velocity), rtol=0, atol=1e-12), (i, k)
            assert (vec(m.twist.twist.angular) == vec(q.angular_velocity)).all(), (i, k)
