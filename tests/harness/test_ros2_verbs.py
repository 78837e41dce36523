"""The `ros2` verbs of the shim without ros2cli (issue 26): each against a running
in-process graph (on its private ROS domain) or a bag of the project, compared with
what the graph or the bag holds; bad input is one line and exit code 2.

The shim is run from the repository (scripts/ros2_run_shim.py, which the bootstrap
installs as the venv's `ros2`), so the test sees this tree's verbs.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest
import yaml

from tests.conftest import REPO

SHIM = REPO / "scripts" / "ros2_run_shim.py"
#: discovery of a whole graph on a loaded machine takes longer than the default 1.5 s
SETTLE = ("--spin-time", "4")


def ros2(*args, domain=None, timeout=60, **kw):
    env = dict(os.environ)
    if domain is not None:
        env["ROS_DOMAIN_ID"] = str(domain)
    return subprocess.run([sys.executable, str(SHIM), *args], capture_output=True, text=True, timeout=timeout,
                          env=env, **kw)


@pytest.fixture(scope="module")
def graph():
    """The whole graph, stepping (lockstep) for longer than the tests take."""
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_bringup.orchestration.inprocess import add_graph
    from sanm_bringup.common.scenarios import scenario_params
    params = scenario_params("group_a")
    params["sim"]["duration"] = 3600.0
    with InProcessGraph(executor="events") as g:
        nodes = add_graph(g, params)
        g.start()
        assert g.spin_until(lambda: nodes["plant"].k > 10, timeout=120), nodes["plant"].message
        yield g, nodes


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_bringup.common.scenarios import scenario_params
    params = scenario_params("group_b")
    params["sim"]["duration"] = 0.25
    path = tmp_path_factory.mktemp("verbs") / "group_b_sanm"
    res = run_inprocess(params, bag=path)
    assert res["done"] and not res["failed"], res["message"]
    return path


def _domain(graph_) -> int:
    return graph_[0].domain.domain_id


def test_topic_list(graph):
    from sanm_common.topics import graph_topic_types
    r = ros2("topic", "list", *SETTLE, domain=_domain(graph))
    assert r.returncode == 0, r.stderr
    listed = r.stdout.split()
    assert listed == sorted(listed)
    assert set(graph_topic_types(3)) <= set(listed)
    r = ros2("topic", "list", "-t", *SETTLE, domain=_domain(graph))
    typed = dict(re.fullmatch(r"(\S+) \[(.+)\]", line).groups() for line in r.stdout.splitlines())
    for topic, ros_type in graph_topic_types(3).items():
        if topic in typed:
            assert typed[topic] == ros_type, topic
    assert typed["/system_state"] == "sanm_msgs/msg/SystemState"
    # hidden topics (the live taps) only when asked, as ros2cli
    assert not any(t.startswith("/_") for t in listed)
    r = ros2("topic", "list", "--include-hidden-topics", *SETTLE, domain=_domain(graph))
    assert "/_live/system_state" in r.stdout.split() and "/system_state" in r.stdout.split()


def test_topic_info(graph):
    g, nodes = graph
    r = ros2("topic", "info", "/system_state", *SETTLE, domain=_domain(graph))
    assert r.returncode == 0, r.stderr
    pub = nodes["plant"].msgs.o_state.pub
    assert r.stdout.splitlines() == ["Type: sanm_msgs/msg/SystemState", "Publisher count: 1",
                                     f"Subscription count: {pub.get_subscription_count()}"]
    r = ros2("topic", "info", "/system_state", "-v", *SETTLE, domain=_domain(graph))
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert out.startswith("Type: sanm_msgs/msg/SystemState\n\nPublisher count: 1\n\nNode name: cable_sim\n")
    assert "Endpoint type: PUBLISHER" in out and "Endpoint type: SUBSCRIPTION" in out
    assert "  Reliability: RELIABLE" in out
    assert out.count("Node name: ") == 1 + pub.get_subscription_count()


def test_topic_echo_once_yaml_is_the_message(graph):
    from sanm_msgs.msg import QuadrotorCommand
    r = ros2("topic", "echo", "/quad2/command", "--once", domain=_domain(graph))
    assert r.returncode == 0, r.stderr
    assert r.stdout.endswith("\n---\n")
    m = yaml.safe_load(r.stdout[:-len("---\n")])
    assert list(m) == list(QuadrotorCommand.get_fields_and_field_types())
    assert m["vehicle_id"] == 2 and m["header"]["frame_id"] == "world"
    assert set(m["moment"]) == {"x", "y", "z"} and isinstance(m["thrust"], float)


def test_topic_echo_csv(graph):
    r = ros2("topic", "echo", "/quad1/command", "--once", "--csv", domain=_domain(graph))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 1
    fields = lines[0].split(",")
    # header (sec, nanosec, frame_id), step, vehicle_id, thrust, moment 3, attitude 4, omega 3, e_R 3,
    # e_Omega 3, status
    assert len(fields) == 3 + 1 + 1 + 1 + 3 + 4 + 3 + 3 + 3 + 1
    assert fields[2] == "world" and fields[4] == "1"


def test_topic_hz_prints_rosclis_lines(graph):
    env = dict(os.environ, ROS_DOMAIN_ID=str(_domain(graph)), PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, str(SHIM), "topic", "hz", "/clock"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        lines = []
        deadline = time.monotonic() + 60
        while len(lines) < 4 and time.monotonic() < deadline:
            line = p.stdout.readline()
            if not line:
                break
            if line.startswith(("average rate:", "\t")):
                lines.append(line.rstrip("\n"))
    finally:
        os.killpg(p.pid, signal.SIGINT)
        p.wait(timeout=30)
    assert p.returncode == 0, p.stderr.read()
    assert re.fullmatch(r"average rate: \d+\.\d{3}", lines[0]), lines
    assert re.fullmatch(r"\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: \d+", lines[1]), lines
    assert float(lines[0].split()[-1]) > 0


def test_node_list(graph):
    g, _ = graph
    r = ros2("node", "list", *SETTLE, domain=_domain(graph))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == sorted(n.get_fully_qualified_name() for n in g.nodes)


def test_bag_info_in_rosbag2s_layout(bag):
    from rosbags.highlevel import AnyReader
    r = ros2("bag", "info", str(bag))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.split("\n")
    assert lines[0] == ""
    assert lines[1] == f"Files:             {bag.name}.mcap"
    assert lines[3] == "Storage id:        mcap"
    with AnyReader([bag]) as rd:
        counts = {c.topic: (c.msgtype, c.msgcount) for c in rd.connections}
        dur = rd.end_time - 1 - rd.start_time      # (rosbags' end_time is one past the last message)
        total = rd.message_count
    assert lines[5] == f"Duration:          {dur // 10**9}.{dur % 10**9:09d}s"
    assert lines[8] == f"Messages:          {total}"
    assert lines[9].startswith("Topic information: Topic: ")
    topic_lines = [ln[19:] for ln in lines[9:] if "| Count:" in ln]     # (the label column is 19 wide)
    assert all(ln.startswith(" " * 19) for ln in lines[10:len(topic_lines) + 9])
    want = [f"Topic: {t} | Type: {ty} | Count: {n} | Serialization Format: cdr" for t, (ty, n) in sorted(counts.items())]
    assert topic_lines == want
    assert r.stdout.endswith("Service:           0\nService information: \n")


def test_bag_play_republishes_the_bag(bag):
    """`ros2 bag play` (the project's player) on a private domain: a listener receives
    the bag's /system_state messages, in the bag's order."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_common.typestore import typestore
    ts = typestore()
    with AnyReader([bag], default_typestore=ts) as rd:
        want = [rd.deserialize(raw, c.msgtype).step for c, _, raw in rd.messages()
                if c.topic == "/system_state"]
    with InProcessGraph() as g:
        node = g.add(Node, "listener")
        got = []
        node.create_subscription(__import__("sanm_msgs.msg", fromlist=["SystemState"]).SystemState,
                                 "/system_state", lambda m: got.append(m.step),
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        g.start()
        # (a delay long enough for discovery on a loaded machine: what is played before it is lost)
        r = ros2("bag", "play", str(bag), "-r", "5", "--topics", "/system_state", "--delay", "5",
                 domain=g.domain.domain_id, timeout=120)
        g.spin_until(lambda: len(got) >= len(want), timeout=10)
    assert r.returncode == 0, r.stderr
    assert f"played {len(want)} messages" in r.stdout
    assert got and got == want[len(want) - len(got):]        # all of them, or (discovery) all but the first few
    assert len(got) >= len(want) // 2


@pytest.mark.parametrize("argv", [("topic", "echo", "/no_such_topic"), ("topic", "hz", "/no_such_topic"),
                                  ("topic", "info", "/no_such_topic")])
def test_unknown_topic_is_one_line_and_exit_2(argv, tmp_path):
    r = ros2(*argv, "--spin-time", "0.5", domain=_free_domain())
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Unknown topic '/no_such_topic'" in lines[0], r.stderr
    assert r.stdout == ""


@pytest.mark.parametrize("argv,what", [(("topic",), "required"), (("topic", "echo"), "topic"),
                                       (("topic", "hz", "/x", "--window", "0"), "--window"),
                                       (("bag", "info", "/no/such/bag"), "/no/such/bag"),
                                       (("launch", "x"), "launch")])
def test_bad_input_is_one_line_and_exit_2(argv, what):
    r = ros2(*argv, domain=_free_domain())
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and what in lines[0], r.stderr


@pytest.mark.parametrize("argv", [("--help",), ("topic", "--help"), ("topic", "echo", "--help"),
                                  ("topic", "hz", "--help"), ("topic", "info", "--help"), ("topic", "list", "--help"),
                                  ("node", "list", "--help"), ("bag", "info", "--help"), ("bag", "play", "--help")])
def test_help(argv):
    r = ros2(*argv)
    assert r.returncode == 0, r.stderr
    assert "usage: ros2" in r.stdout


def _free_domain() -> int:
    from sanm_bringup.orchestration.domain import DomainLease
    lease = DomainLease()
    _leases.append(lease)
    return lease.domain_id


_leases: list = []


@pytest.fixture(autouse=True, scope="module")
def _release_leases():
    yield
    for lease in _leases:
        lease.release()
