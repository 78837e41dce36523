"""Every sanm_msgs type round-trips through CDR and through a real
publisher/subscriber pair, with every field filled with non-default values."""
from __future__ import annotations

import importlib
import random

import pytest

MSG_NAMES = ["CableState", "QuadrotorState", "SystemState", "PayloadWrenchCommand",
             "SanmDiagnostics", "CableSetpoint", "CableSetpoints", "VehicleSetpoint", "QuadrotorCommand",
             "Disturbances", "RunStatus", "NodeParameters"]


def msg_class(name):
    return getattr(importlib.import_module("sanm_msgs.msg"), name)


def fill(msg, rng: random.Random, depth: int = 0):
    """Set every field of ``msg`` to a random non-default value (recursively)."""
    for field, slot in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES):
        setattr(msg, field, _value(slot, getattr(msg, field), rng, depth))
    return msg


def _value(slot, current, rng, depth):
    from rosidl_parser.definition import (AbstractNestedType, Array, BasicType, NamespacedType,
                                          AbstractString)
    if isinstance(slot, AbstractNestedType):
        n = slot.size if isinstance(slot, Array) else rng.randint(1, 4)
        vals = [_value(slot.value_type, None, rng, depth + 1) for _ in range(n)]
        if isinstance(slot.value_type, BasicType) and isinstance(slot, Array):
            current[:] = vals
            return current
        return vals
    if isinstance(slot, BasicType):
        t = slot.typename
        if t in ("double", "float"):
            return rng.uniform(-1e3, 1e3) if t == "double" else float(rng.randint(-1000, 1000)) / 4
        if t == "boolean":
            return True
        if t.startswith("uint") or t in ("octet", "uint8"):
            return rng.randint(1, 200)
        if t.startswith("int"):
            return rng.randint(-100, 100)
        raise AssertionError(f"unhandled basic type {t}")
    if isinstance(slot, AbstractString):
        return "s%d" % rng.randint(0, 10 ** 6)
    if isinstance(slot, NamespacedType):
        mod = importlib.import_module(".".join(slot.namespaces))
        sub = getattr(mod, slot.name)()
        if slot.namespaces[0] == "builtin_interfaces":
            sub.sec, sub.nanosec = rng.randint(1, 10 ** 6), rng.randint(0, 999_999_999)
            return sub
        if slot.name == "Quaternion":
            sub.x, sub.y, sub.z, sub.w = 0.5, -0.5, 0.5, 0.5
            return sub
        return fill(sub, rng, depth + 1)
    raise AssertionError(f"unhandled slot {slot!r}")


@pytest.mark.parametrize("name", MSG_NAMES)
def test_cdr_roundtrip(name):
    from rclpy.serialization import deserialize_message, serialize_message
    cls = msg_class(name)
    msg = fill(cls(), random.Random(name))
    assert msg != cls(), "filler left the message at its defaults"
    back = deserialize_message(serialize_message(msg), cls)
    assert back == msg


def test_pubsub_roundtrip(ros_graph):
    """All types through real publishers/subscribers on one private domain."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    pub_node = ros_graph.add(Node, "roundtrip_pub")
    sub_node = ros_graph.add(Node, "roundtrip_sub")
    sent, got, pubs = {}, {}, {}
    for name in MSG_NAMES:
        cls = msg_class(name)
        sent[name] = fill(cls(), random.Random("pub" + name))
        pubs[name] = pub_node.create_publisher(cls, f"/rt/{name}", qos)
        sub_node.create_subscription(cls, f"/rt/{name}", lambda m, n=name: got.setdefault(n, m), qos)
    assert ros_graph.spin_until(lambda: all(p.get_subscription_count() == 1 for p in pubs.values()), 10.0)

    def publish_missing():
        for name, p in pubs.items():
            if name not in got:
                p.publish(sent[name])
        return len(got) == len(MSG_NAMES)

    assert ros_graph.spin_until(publish_missing, 10.0), f"missing: {set(MSG_NAMES) - set(got)}"
    for name in MSG_NAMES:
        assert got[name] == sent[name], name


STD_TYPES = [("nav_msgs.msg", "Odometry"), ("rosgraph_msgs.msg", "Clock"),
             ("geometry_msgs.msg", "WrenchStamped")]


def _cls(mod, name):
    return getattr(importlib.import_module(mod), name)


@pytest.mark.parametrize("mod,name", [("sanm_msgs.msg", n) for n in MSG_NAMES] + STD_TYPES)
def test_wire_layouts_speak_rclpy_cdr(mod, name):
    """The nodes' fixed-layout path (sanm_common.wire / cdr) reads exactly what
    rclpy writes and writes what rclpy reads back as the same message."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sanm_common.cdr import Layout
    from sanm_common.wire import type_name
    cls = _cls(mod, name)
    msg = fill(cls(), random.Random("wire" + name))
    raw = serialize_message(msg)
    lay = Layout.for_bytes(type_name(cls), raw)
    assert lay.matches(raw) and lay.size == len(raw)
    assert deserialize_message(Layout.of(type_name(cls), msg).template, cls) == msg


def test_wire_publisher_and_raw_subscription_talk_to_rclpy(ros_graph):
    """An Outgoing buffer arrives at an ordinary rclpy subscription as the
    message it was filled with; an ordinary rclpy publisher reaches a
    fixed-layout subscription with the right values."""
    import numpy as np
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sanm_common.wire import Outgoing, subscribe

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    cls = msg_class("SystemState")
    sent = fill(cls(), random.Random("wirepub"))
    a, b = ros_graph.add(Node, "wire_a"), ros_graph.add(Node, "wire_b")
    out = Outgoing(a, cls, "/wire/out", qos, prototype=cls(cables=sent.cables, quadrotors=sent.quadrotors,
                                                             header=sent.header))
    # the rest of the message through the accessors, as the nodes fill it
    out.floats(x0="payload_pose.position", q0="payload_pose.orientation", tw="payload_twist",
               mt="min_tension").write_flat(out.buf, np.array(
                   [sent.payload_pose.position.x, sent.payload_pose.position.y, sent.payload_pose.position.z,
                    sent.payload_pose.orientation.x, sent.payload_pose.orientation.y,
                    sent.payload_pose.orientation.z, sent.payload_pose.orientation.w,
                    sent.payload_twist.linear.x, sent.payload_twist.linear.y, sent.payload_twist.linear.z,
                    sent.payload_twist.angular.x, sent.payload_twist.angular.y, sent.payload_twist.angular.z,
                    sent.min_tension]))
    out.scalars("step", "slack").write(out.buf, sent.step, sent.slack)
    got_rclpy, got_raw = [], []
    b.create_subscription(cls, "/wire/out", got_rclpy.append, qos)
    plain_pub = b.create_publisher(cls, "/wire/in", qos)
    subscribe(a, cls, "/wire/in", got_raw.append, qos, floats={"q": "cables[*].q"}, scalars={"step": "step"})
    assert ros_graph.spin_until(lambda: out.get_subscription_count() == 1
                                and plain_pub.get_subscription_count() == 1, 10.0)

    def send():
        if not got_rclpy:
            out.publish()
        if not got_raw:
            plain_pub.publish(sent)
        return bool(got_rclpy and got_raw)

    assert ros_graph.spin_until(send, 10.0)
    assert got_rclpy[0] == sent
    assert got_raw[0]["step"] == sent.step
    assert got_raw[0]["q"].tolist() == [[c.q.x, c.q.y, c.q.z] for c in sent.cables]


def test_raw_subscription_drops_undecodable_bytes_and_keeps_going(ros_graph):
    """Garbage published as raw bytes on a typed topic (DDS does not check the
    payload) is logged and dropped; the next valid message is delivered."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sanm_common.wire import subscribe

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    cls = msg_class("SystemState")
    a, b = ros_graph.add(Node, "garbage_pub"), ros_graph.add(Node, "garbage_sub")
    pub = a.create_publisher(cls, "/wire/garbage", qos)
    got = []
    subscribe(b, cls, "/wire/garbage", got.append, qos, scalars={"step": "step"})
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() == 1, 10.0)
    pub.publish(b"\x00\x01\x00\x00" + b"\xff" * 7)            # a CDR header, then nonsense
    pub.publish(serialize_message(cls(step=42)))
    assert ros_graph.spin_until(lambda: bool(got), 10.0)
    assert [m["step"] for m in got] == [42]


def test_a_view_subscription_gathers_what_a_dict_subscription_reads(ros_graph):
    """subscribe(view=True) hands (float64 view, field elements, scalars) of the bytes an
    ordinary rclpy publisher sent: gathering the elements gives the dict reader's fields.
    A view of no float fields is refused when the subscription is made."""
    import numpy as np
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sanm_common.wire import subscribe

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    cls = msg_class("SystemState")
    sent = fill(cls(), random.Random("wireview"))
    a, b = ros_graph.add(Node, "view_a"), ros_graph.add(Node, "view_b")
    pub = a.create_publisher(cls, "/wire/view", qos)
    spec = {"floats": {"q": "cables[*].q", "x0": "payload_pose.position"}, "scalars": {"step": "step"}}
    got_view, got_dict = [], []
    subscribe(b, cls, "/wire/view", got_view.append, qos, view=True, **spec)
    subscribe(b, cls, "/wire/view", got_dict.append, qos, **spec)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() == 2, 10.0)
    pub.publish(sent)
    assert ros_graph.spin_until(lambda: bool(got_view and got_dict), 10.0)
    values, index, scalars = got_view[0]
    d = got_dict[0]
    assert np.array_equal(values[index], np.concatenate([d["q"].ravel(), d["x0"]]))
    assert scalars == (sent.step,)
    with pytest.raises(ValueError, match="view=True needs float fields"):
        subscribe(b, cls, "/wire/view", got_view.append, qos, scalars={"step": "step"}, view=True)
