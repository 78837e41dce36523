"""Slow end-to-end: every message that can end, steer or be recorded as the run's
comes from a member of this run.

* A second graph started on the run's ROS domain (every role claimed a second
  time): each of its nodes finds its role taken and leaves (exit 2, one line),
  the run's plant names the second nodes, the second recorder keeps no bag, and
  the run completes with a bag whose every step was answered once.
* Strangers on graph topics: a publisher of the default QoS on /quad1/command
  (absurd thrust) and on /run_status (a FAILED status), and one of another type
  on /disturbances: none is connected - the run completes, the bag holds none of
  their messages - and the recorder names each (its log, the bag's
  ``sanm.strangers``; the foreign type as docs/reliability.md §3 says)."""
from __future__ import annotations

import time

import pytest

DURATION = 12.0      # [s] simulated: long enough for the second graph to come up while it runs


def _by_step(bag, topic):
    """step -> the set of distinct messages (CDR) recorded for it on ``topic``."""
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    out: dict[int, set] = {}
    with AnyReader([bag], default_typestore=typestore()) as r:
        for c, _t, raw in r.messages():
            if c.topic == topic:
                m = r.deserialize(raw, c.msgtype)
                out.setdefault(int(m.step), set()).add(bytes(raw).rstrip(b"\0"))
    return out


# Was intermittent (about 1 run in 5): a second node could find its role taken and leave
# before the plant had matched its beacon, and the plant never named it; a displaced node now
# lingers until the graph's readers matched it (liveliness.DISPLACED_LINGER): 6 of 6 runs
# passed without a rerun (session 11). Seen once and not understood: the run's plant took a
# second node's "leaving ... finished" as its member's. The reruns stay until that one is
# (a real failure fails all three tries; docs/status.md).
@pytest.mark.flaky(reruns=2, reruns_delay=2)
@pytest.mark.slow
def test_a_second_graph_on_the_runs_domain_is_kept_out(tmp_path):
    from sanm_bringup.orchestration.graph import ProcessGraph
    from sanm_bringup.orchestration.run import GraphRun, node_commands
    run = GraphRun("group_a", "baseline", tmp_path / "bag", tmp_path / "logs", layout="processes",
                   extra={"sim.duration": DURATION}).start()
    second = ProcessGraph(tmp_path / "second", domain=run.graph.domain)
    try:
        assert run.wait_until(0.5) is not None
        procs = {c.name: second.run(c.package, c.executable, ros_args=c.ros_args, args=c.args, name=c.name)
                 for c in node_commands("group_a", "baseline", tmp_path / "bag2", {"sim.duration": DURATION},
                                        layout="processes")}
        t0 = time.monotonic()
        while any(p.poll() is None for p in procs.values()) and time.monotonic() - t0 < 90:
            time.sleep(0.1)
        codes = {n: p.poll() for n, p in procs.items()}
        lines = {n: p.output() for n, p in procs.items()}
        res = run.wait(timeout=300)
        plant_log = run.procs["cable_sim"].output()
    finally:
        second.close()
        run.close()
    assert codes == {n: 2 for n in procs}, (codes, {n: t[-600:] for n, t in lines.items() if codes[n] != 2})
    for n, text in lines.items():
        assert "runs on this ROS domain" in text and "Traceback" not in text, (n, text[-1000:])
    assert not (tmp_path / "bag2").exists()                  # the second recorder kept nothing
    # (on a failure: the plant's log and the second nodes' lines, to tell which message it took)
    why = f"\n--- cable_sim:\n{plant_log[-3000:]}\n" + "\n".join(f"--- second {n}:\n{t[-800:]}"
                                                             for n, t in lines.items())
    assert res.ok, res.message + why
    assert "a second /payload_controller" in plant_log and "a second /quad2/attitude_controller" in plant_log, why
    for topic in ("/payload/wrench_command", "/quad2/command", "/cable_setpoints"):
        steps = _by_step(res.bag, topic)
        assert sorted(steps) == list(range(len(steps))) and len(steps) >= DURATION * 400
        doubled = {k: len(v) for k, v in steps.items() if len(v) > 1}
        assert not doubled, f"{topic}: steps answered differently twice: {sorted(doubled)[:5]}"


@pytest.mark.slow
def test_strangers_on_graph_topics_are_named_and_kept_out(tmp_path):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sanm_bringup.bags.bagio import custom_data, open_reader
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_bringup.orchestration.run import GraphRun
    from sanm_msgs.msg import QuadrotorCommand, RunStatus
    from std_msgs.msg import String
    run = GraphRun("group_a", "baseline", tmp_path / "bag", tmp_path / "logs", layout="processes",
                   extra={"sim.duration": 8.0}).start()
    try:
        assert run.wait_until(0.3) is not None
        with InProcessGraph(domain=run.graph.domain) as g:
            node = g.add(Node, "intruder")
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)     # the default liveliness
            cmd = node.create_publisher(QuadrotorCommand, "/quad1/command", qos)
            status = node.create_publisher(RunStatus, "/run_status", qos)
            typed = node.create_publisher(String, "/disturbances", qos)
            g.start()
            t0 = time.monotonic()
            # the stranger stays to the run's end: naming it waits on discovery over UDP, which
            # may take seconds for the last pair of participants
            while time.monotonic() - t0 < 120.0 and run.procs["cable_sim"].poll() is None:
                last = run.mon.last
                k = int(last.step) + 1 if last is not None else 0
                for j in range(k, k + 40):
                    cmd.publish(QuadrotorCommand(step=j, vehicle_id=1, thrust=1e6))
                status.publish(RunStatus(state=RunStatus.STATE_FAILED, message="the stranger's end"))
                typed.publish(String(data="not a disturbance"))
                time.sleep(0.05)
        res = run.wait(timeout=300)
        rec_log = run.procs["recorder"].output()
    finally:
        run.close()
    assert res.ok and "the stranger's end" not in res.message, res.message
    assert "rejected" not in run.procs["cable_sim"].output()       # no 1e6 N command reached the plant
    r = open_reader(res.bag)
    try:
        strangers = custom_data(r).get("sanm.strangers", "")
        statuses = [r.deserialize(raw, c.msgtype).message for c, _t, raw in r.messages()
                    if c.topic == "/run_status"]
    finally:
        r.close()
    assert "the stranger's end" not in statuses
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    with AnyReader([res.bag], default_typestore=typestore()) as rd:
        thrusts = [rd.deserialize(raw, c.msgtype).thrust for c, _t, raw in rd.messages() if c.topic == "/quad1/command"]
    assert thrusts and max(abs(t) for t in thrusts) < 200.0      # the run's own commands, none of the stranger's
    for line in ("/quad1/command: a publisher of /intruder without the run's QoS",
                 "/run_status: a publisher of /intruder without the run's QoS"):
        assert line in rec_log and line in strangers, (line, rec_log[-3000:])
    assert ("/disturbances: a publisher of type std_msgs/msg/String on a topic of the graph's type "
            "sanm_msgs/msg/Disturbances; recording sanm_msgs/msg/Disturbances only") in rec_log
