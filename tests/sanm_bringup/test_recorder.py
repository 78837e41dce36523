"""The recorder writes bags that rosbags' AnyReader and the mcap reader with
ros2 decoding both read, every message decoded, custom types included; it
finalizes the bag on SIGTERM."""
from __future__ import annotations

import pytest

from sanm_common.ros_params import data_qos  # the run's QoS: these stand in for its members

import time

import yaml
from rclpy.node import Node

from sanm_common.ros_params import overrides


def test_a_recorder_that_matches_late_still_records_from_the_first_message(ros_graph, tmp_path):
    """The run's writers are durable (data_qos): what they published before the recorder's
    reader was matched reaches it as history. (With VOLATILE writers a recorder whose gate
    opened on its own side's match lost the first steps of a run: 142-185 steps of a 60 s
    split-layout soak, every step of a 0.25 s run.) A controller's VOLATILE input gets none
    of the old ones: a lockstep join never sees a step twice."""
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_common.conversions import stamp
    from sanm_msgs.msg import Disturbances

    src = ros_graph.add(Node, "source")
    pub = src.create_publisher(Disturbances, "/disturbances", data_qos(1000))
    ros_graph.start()
    K = 50
    def msg(k):
        m = Disturbances(step=k)
        m.header.stamp = stamp(k * 0.0025)
        return m
    for k in range(K):
        pub.publish(msg(k))                     # nobody is listening yet
    got: list[int] = []
    late = ros_graph.add(Node, "controller_like")
    late.create_subscription(Disturbances, "/disturbances", lambda m: got.append(m.step),
                             data_qos(1000, durable=False))
    bag = tmp_path / "bag"
    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(bag), "qos_depth": 1000, "discovery_period": 0.05, "expect_topics": [""]},
         "plant": {"n": 3}, "scenario": {"name": "unit"}, "sanm": {"enabled": True}}))
    assert ros_graph.spin_until(lambda: rec.counts.get("/disturbances", 0) == K, 10.0), rec.counts
    assert pub.get_subscription_count() == 2
    pub.publish(msg(K))
    assert ros_graph.spin_until(lambda: got == [K] and rec.counts.get("/disturbances", 0) == K + 1, 10.0), got
    rec.finish()


@pytest.mark.parametrize("compress", [None, False], ids=["default (zstd)", "compress false"])
def test_recorder_inprocess_roundtrip(ros_graph, tmp_path, compress):
    """Also: the bag's chunks are zstd compressed by default, uncompressed with
    recorder.compress false (run/demo --no-compress); both read alike."""
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_common.conversions import stamp
    from sanm_msgs.msg import CableState, SystemState

    bag = tmp_path / "bag"
    src = ros_graph.add(Node, "source")
    pub = src.create_publisher(SystemState, "/system_state", data_qos(1000))
    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(bag), "qos_depth": 1000, "discovery_period": 0.05,
                      **({} if compress is None else {"compress": compress})},
         "scenario": {"name": "unit"}, "sanm": {"enabled": True}}))
    ros_graph.start()
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0)
    K = 200
    for k in range(K):
        m = SystemState(step=k, cables=[CableState(tension=float(k))])
        m.header.stamp = stamp(k * 0.0025)
        pub.publish(m)
    assert ros_graph.spin_until(lambda: rec.counts.get("/system_state", 0) == K, 10.0)
    rec.finish()

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["custom_data"]["sanm.scenario"] == "unit"
    assert meta["custom_data"]["sanm.controller"] == "sanm"

    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    with AnyReader([bag], default_typestore=typestore()) as r:
        got = [r.deserialize(raw, c.msgtype) for c, t, raw in r.messages()
               if c.topic == "/system_state"]
        times = [t for c, t, raw in r.messages() if c.topic == "/system_state"]
    assert [g.step for g in got] == list(range(K))
    assert [g.cables[0].tension for g in got] == [float(k) for k in range(K)]
    assert times == [round(k * 0.0025 * 1e9) for k in range(K)]   # log time = header stamp

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    mcap_file = next(bag.glob("*.mcap"))
    with open(mcap_file, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == K
        assert {c.compression for c in summary.chunk_indexes} == {"" if compress is False else "zstd"}
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas["sanm_msgs/msg/SystemState"].encoding == "ros2msg"
        decoded = [m.step for _, _, _, m in reader.iter_decoded_messages(topics=["/system_state"])]
    assert decoded == list(range(K))


def test_recorder_subscribes_the_gate_topic_only_when_every_expected_topic_is_connected(ros_graph, tmp_path):
    """The lockstep plant starts when the recorder subscribes /system_state:
    that must wait until every expected topic is being recorded."""
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_msgs.msg import RunStatus, SystemState

    qos = data_qos(10)
    src = ros_graph.add(Node, "source")
    pub_state = src.create_publisher(SystemState, "/system_state", qos)
    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(tmp_path / "bag"), "discovery_period": 0.05,
                      "expect_topics": ["/late_a", "/late_b"]}, "scenario": {"name": "unit"}}))
    ros_graph.start()
    pub_a = src.create_publisher(RunStatus, "/late_a", qos)
    assert ros_graph.spin_until(lambda: pub_a.get_subscription_count() >= 1, 10.0)
    ros_graph.spin_until(lambda: False, 1.0)
    assert pub_state.get_subscription_count() == 0 and not rec.gate.open   # /late_b still missing
    pub_b = src.create_publisher(RunStatus, "/late_b", qos)
    assert ros_graph.spin_until(lambda: pub_state.get_subscription_count() >= 1, 10.0)
    assert pub_b.get_subscription_count() >= 1
    rec.finish()


def test_recorder_process_finalizes_on_sigterm(ros_processes, tmp_path):
    import signal
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_common.conversions import stamp
    from sanm_msgs.msg import SystemState

    bag = tmp_path / "bag2"
    proc = ros_processes.run("sanm_bringup", "recorder", ros_args=[
        "-p", f"recorder.output:={bag}", "-p", "scenario.name:=sigterm"])
    with InProcessGraph(domain=ros_processes.domain) as g:
        node = g.add(Node, "src")
        pub = node.create_publisher(SystemState, "/system_state", data_qos(1000))
        assert g.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0), proc.output()
        for k in range(50):
            m = SystemState(step=k)
            m.header.stamp = stamp(k * 0.01)
            pub.publish(m)
        time.sleep(1.0)
    proc.popen.send_signal(signal.SIGTERM)
    # it left before a run's end (exit 1), and closed the bag first
    assert proc.popen.wait(timeout=20) == 1, proc.output()
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    with AnyReader([bag], default_typestore=typestore()) as r:
        steps = [r.deserialize(raw, c.msgtype).step for c, t, raw in r.messages()]
    assert steps == list(range(50))


def test_recorder_records_the_graphs_type_not_a_strangers(ros_graph, tmp_path, caplog):
    """A publisher of another type on a graph topic, there before the graph: the
    recorder warns naming the topic and both types, and records the graph's messages."""
    from rosbags.highlevel import AnyReader
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_common.conversions import stamp
    from sanm_msgs.msg import SystemState
    from std_msgs.msg import String

    from sanm_bringup.orchestration.graph import InProcessGraph
    qos = data_qos(1000)
    bag = tmp_path / "bag"
    other = InProcessGraph(domain=ros_graph.domain)     # a process of its own (DDS: one type a topic each)
    stranger = other.add(Node, "stranger")
    bad = stranger.create_publisher(String, "/disturbances", qos)
    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(bag), "qos_depth": 1000, "discovery_period": 0.05, "expect_topics": [""]},
         "scenario": {"name": "unit"}, "plant": {"n": 3}}))
    ros_graph.start()
    time.sleep(0.5)                                   # the recorder has seen only the stranger
    src = ros_graph.add(Node, "source")
    from sanm_msgs.msg import Disturbances
    good = src.create_publisher(Disturbances, "/disturbances", qos)
    assert ros_graph.spin_until(lambda: good.get_subscription_count() >= 1, 10.0)
    for k in range(20):
        m = Disturbances(step=k)
        m.header.stamp = stamp(k * 0.0025)
        good.publish(m)
        bad.publish(String(data="not a Disturbances"))
    assert ros_graph.spin_until(lambda: rec.counts.get("/disturbances", 0) == 20, 10.0), rec.counts
    rec.finish()
    other.close()
    with AnyReader([bag]) as r:
        (conn,) = [c for c in r.connections if c.topic == "/disturbances"]
        assert conn.msgtype == "sanm_msgs/msg/Disturbances"
        steps = [r.deserialize(raw, conn.msgtype).step for _c, _t, raw in r.messages(connections=[conn])]
    assert steps == list(range(20))
    assert rec.choice.warned == {("/disturbances", "std_msgs/msg/String")}


def test_marker_arrays_are_logged_at_their_stamp():
    """MarkerArray has no header of its own: the log time is its first marker's stamp."""
    from rclpy.serialization import serialize_message
    from sanm_bringup.bags.recording import stamp_reader
    from sanm_common.typestore import typestore
    from visualization_msgs.msg import Marker, MarkerArray
    m = MarkerArray(markers=[Marker(), Marker()])
    m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec = 3, 250_000_000
    read = stamp_reader(typestore(), "visualization_msgs/msg/MarkerArray")
    assert read(serialize_message(m)) == 3_250_000_000
    assert read(serialize_message(MarkerArray())) is None          # empty: no stamp
    from sanm_msgs.msg import SystemState
    s = SystemState()
    s.header.stamp.sec, s.header.stamp.nanosec = 7, 5
    assert stamp_reader(typestore(), "sanm_msgs/msg/SystemState")(serialize_message(s)) == 7_000_000_005


def _late_topic_run(ros_graph, tmp_path, publish_late: bool):
    """A stand-in plant publishes /system_state and /cable_setpoints for steps 0..N
    and its DONE status at step N, but the cable setpoints after step K only
    LATE s after DONE (as when the recorder's copy of a sample is repaired by
    DDS seconds later, or a process is starved), or never. Returns the
    recorder and the wall time from DONE until it was finished."""
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_common.conversions import stamp
    from sanm_msgs.msg import CableSetpoints, RunStatus, SystemState

    qos = data_qos(1000)
    src = ros_graph.add(Node, "stand_in_plant")
    pubs = {"/system_state": src.create_publisher(SystemState, "/system_state", qos),
            "/cable_setpoints": src.create_publisher(CableSetpoints, "/cable_setpoints", qos),
            "/run_status": src.create_publisher(RunStatus, "/run_status", data_qos(10))}
    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(tmp_path / "bag"), "discovery_period": 0.05, "expect_topics": [""],
                      "drain_timeout": 2.0},
         "scenario": {"name": "unit"}, "plant": {"n": 1}, "sim": {"liveliness_lease": 0.0}}))
    ros_graph.start()
    assert ros_graph.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 10.0)
    N, K, LATE, dt = 40, 20, 1.0, 0.0025

    def msg(cls, k):
        m = cls(step=k)
        m.header.stamp = stamp(k * dt)
        return m
    for k in range(N + 1):
        pubs["/system_state"].publish(msg(SystemState, k))
        if k <= K:
            pubs["/cable_setpoints"].publish(msg(CableSetpoints, k))
    done = msg(RunStatus, N)
    done.state = RunStatus.STATE_DONE
    pubs["/run_status"].publish(done)
    t_done = time.monotonic()
    assert ros_graph.spin_until(lambda: rec.run_end.ended, 5.0)
    if publish_late:
        assert not ros_graph.spin_until(rec.finished, LATE), "finished with steps of /cable_setpoints missing"
        for k in range(K + 1, N + 1):
            pubs["/cable_setpoints"].publish(msg(CableSetpoints, k))
    assert ros_graph.spin_until(rec.finished, 10.0)
    waited = time.monotonic() - t_done
    rec.finish()
    return rec, waited


def _recording_verdict(bag):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return meta["custom_data"]["sanm.recording"]


def test_recorder_waits_at_the_end_for_per_step_topics_that_lag(ros_graph, tmp_path):
    """The end of the run is not the end of the bag: a per-step topic whose last
    steps arrive after the plant's DONE is recorded to the last step."""
    rec, _ = _late_topic_run(ros_graph, tmp_path, publish_late=True)
    assert rec.counts["/cable_setpoints"] == 41 and rec.counts["/system_state"] == 41
    assert _recording_verdict(tmp_path / "bag") == "complete"


def test_recorder_names_the_topics_a_bag_lacks_after_the_drain_timeout(ros_graph, tmp_path):
    """Steps that never come: the recorder ends after recorder.drain_timeout and the
    bag (metadata.yaml) and the log name the topic and where it ends."""
    rec, waited = _late_topic_run(ros_graph, tmp_path, publish_late=False)
    assert waited >= 2.0
    assert rec.counts["/cable_setpoints"] == 21
    assert _recording_verdict(tmp_path / "bag") == (
        "incomplete: the last state is at 0.1000 s; /cable_setpoints ends at 0.0500 s")


def test_a_member_the_recorder_saw_go_is_named_when_the_plant_goes_silent_first(ros_graph, tmp_path, caplog):
    """A node's SIGKILL can stall the plant's own sends, so that its liveliness lapses for the
    recorder before its final status ("X went silent") gets through (seen in a full test run:
    the bag said "failed: cable_sim went silent"). The recorder names the member it saw go
    itself, in its log and as the cause in the bag's run end; its departures after a run's
    end said by the plant are no news."""
    from sanm_bringup.bags.bagio import custom_data, open_reader
    from sanm_bringup.bags.recorder_node import RecorderNode

    bag = tmp_path / "bag"
    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(bag)}, "plant": {"n": 3}, "scenario": {"name": "unit"}, "sanm": {"enabled": False},
         "sim": {"liveliness_lease": 0.8}}))
    ros_graph.start()
    said = []
    rec.get_logger().error = said.append            # (the node's own logger: rclpy's, not caplog's)
    rec.run_end._on_gone("cable_sim", "went silent", "its process ended or hangs")
    rec._on_gone("payload_controller", "went silent", "its process ended or hangs")
    assert rec.run_end.by_silence                  # the plant's final word never came
    rec.finish()
    assert "payload_controller went silent (its process ended or hangs)" in said
    r = open_reader(bag)
    try:
        end = custom_data(r)["sanm.run_end"]
    finally:
        r.close()
    assert end == ("failed: payload_controller went silent: its process ended or hangs "
                   "(then cable_sim went silent: its process ended or hangs)"), end


def test_members_leaving_after_the_plants_final_status_are_not_said(ros_graph, tmp_path):
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_msgs.msg import RunStatus

    rec = ros_graph.add(RecorderNode, parameter_overrides=overrides(
        {"recorder": {"output": str(tmp_path / "bag")}, "plant": {"n": 3}, "scenario": {"name": "unit"},
         "sanm": {"enabled": False}, "sim": {"liveliness_lease": 0.8}}))
    ros_graph.start()
    said = []
    rec.get_logger().error = said.append
    rec.run_end._on_status(RunStatus(state=RunStatus.STATE_DONE, message="completed"))
    rec._on_gone("payload_controller", "left", "finished")
    rec.finish()
    assert said == [] and rec.departures == [] and "/payload_controller" in rec.lost
