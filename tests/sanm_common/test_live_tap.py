"""sanm_common.live_tap through sanm_common.wire.Outgoing: every per-step topic's
copy on /_live<topic>, at most sim.live_tap_rate a wall second, byte for byte a
message of the topic; none with the rate 0; a bad rate one line naming it."""
from __future__ import annotations

import time

import pytest

from sanm_common import live_tap
from sanm_common.errors import ConfigError


def test_tap_names_and_rate_checks():
    assert live_tap.tap_topic("/system_state") == "/_live/system_state"
    assert live_tap.tapped("/_live/quad1/command") == "/quad1/command"
    assert live_tap.tapped("/system_state") is None
    assert live_tap.check_rate(30) == 30.0 and live_tap.check_rate(0) == 0.0
    for bad in (-1.0, "30", True, 1e6):
        with pytest.raises(ConfigError, match=r"^sim\.live_tap_rate must be a number"):
            live_tap.check_rate(bad)


def test_the_hidden_rule_is_ros2s():
    from sanm_common.topics import hidden
    assert hidden(live_tap.tap_topic("/system_state")) and not hidden("/system_state")


def _node(ros_graph, name, rate):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    over = [] if rate is None else [Parameter(live_tap.PARAMETER, value=rate)]
    return ros_graph.add(Node, name, parameter_overrides=over, automatically_declare_parameters_from_overrides=True)


def test_outgoing_taps_at_most_the_rate_and_copies_the_bytes(ros_graph):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sanm_common.wire import Outgoing

    rate = 20.0
    a, b = _node(ros_graph, "tap_a", rate), _node(ros_graph, "tap_b", None)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    out = Outgoing(a, Clock, "/tap/clock", qos)
    assert out.tap_period == pytest.approx(1 / rate)
    stamp = out.scalars("clock.sec", "clock.nanosec")
    every, taps = [], []              # raw bytes as they arrived
    b.create_subscription(Clock, "/tap/clock", every.append, qos, raw=True)
    b.create_subscription(Clock, live_tap.tap_topic("/tap/clock"), taps.append,
                          QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
    assert ros_graph.spin_until(lambda: out.get_subscription_count() == 1
                                and out.tap_pub.get_subscription_count() == 1, 10.0)
    t0 = time.monotonic()
    sent = 0
    while time.monotonic() - t0 < 1.0:          # far faster than the rate, for 1 s wall
        stamp.write(out.buf, sent, 0)
        out.publish()
        sent += 1
        time.sleep(0.0005)
    wall = time.monotonic() - t0
    assert ros_graph.spin_until(lambda: len(every) == sent, 10.0)      # the topic itself: every message
    time.sleep(0.3)
    assert set(taps) <= set(every)                           # each copy is a message of the topic, bytes and all
    from rclpy.serialization import deserialize_message
    every = [deserialize_message(m, Clock).clock.sec for m in every]
    taps = [deserialize_message(m, Clock).clock.sec for m in taps]
    assert every == list(range(sent))
    assert sent > 10 * rate * wall               # the loop outran the rate: the cap is what is tested
    assert 2 <= len(taps) <= rate * wall + 1, (len(taps), sent)
    assert taps[0] == 0 and taps == sorted(set(taps))      # the first message, then copies in order
    # copies a period apart at least: message numbers advance by about the loop's messages a period
    assert min(b_ - a_ for a_, b_ in zip(taps, taps[1:])) >= sent / (rate * wall) * 0.5


def test_rate_0_makes_no_tap(ros_graph):
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from sanm_common.wire import Outgoing
    a = _node(ros_graph, "tap_off", 0.0)
    out = Outgoing(a, Clock, "/tap/off", QoSProfile(depth=1))
    assert out.tap_period == 0.0 and not hasattr(out, "tap_pub")
    out.publish()
    assert live_tap.tap_topic("/tap/off") not in dict(a.get_topic_names_and_types())


def test_a_bad_rate_is_one_line_naming_it(ros_graph):
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from sanm_common.wire import Outgoing
    a = _node(ros_graph, "tap_bad", -5.0)
    with pytest.raises(ConfigError, match=r"^sim\.live_tap_rate must be a number in \[0, 10000\] Hz wall"):
        Outgoing(a, Clock, "/tap/bad", QoSProfile(depth=1))
