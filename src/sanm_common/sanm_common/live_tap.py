"""Live taps (no rclpy import: the plant's run config checks the rate): a display-rate copy of every per-step message, for the live view.

Why: a viewer in another process that reads a topic at the graph's own rate
costs the graph one more DDS delivery per message - even a reader whose
process never takes them (bench/ab_live_transport.py: 1.18-1.33x a lockstep
step), and a lockstep graph runs a few thousand steps a wall second while a
screen shows some tens. So each :class:`sanm_common.wire.Outgoing` also
publishes its buffer, as it is, on the hidden topic ``/_live<topic>`` at most
``sim.live_tap_rate`` times a wall second (the first message, then the first
one a period after the last tapped one): a tap nobody reads is one extra
rclpy publish per period, and DDS sends nothing to no reader.

Hidden (a name token starting with ``_``, ROS 2's rule,
:func:`rclpy.topic_or_service_is_hidden`): ``ros2 topic list`` and the
recorder leave taps out unless asked, as ros2cli and rosbag2 do. The live
view (``live.source: taps``, its default) subscribes a topic's tap when the
graph has one, the topic itself otherwise; ``live.source: topics`` reads
every message of the topics themselves (and costs the graph that).
"""
from __future__ import annotations

from .errors import ConfigError

#: the taps' namespace: ``/_live/system_state`` is /system_state's tap
PREFIX = "/_live"
#: [Hz wall] the shipped sim.live_tap_rate (config/base_sim.yaml holds the same)
DEFAULT_RATE = 30.0
PARAMETER = "sim.live_tap_rate"


def tap_topic(topic: str) -> str:
    """``/system_state`` -> ``/_live/system_state``."""
    return PREFIX + topic


def tapped(tap: str) -> str | None:
    """The topic a tap copies (``/_live/system_state`` -> ``/system_state``), or None."""
    return tap[len(PREFIX):] if tap.startswith(PREFIX + "/") else None


def qos():
    """A tap's QoS: best effort, the newest message only (nothing kept for a late or slow
    reader: a tap never holds up its publisher)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def check_rate(value) -> float:
    """``sim.live_tap_rate`` [Hz wall] as a float; ConfigError naming it unless a number in
    [0, 10000] (0: no taps)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 10000:
        raise ConfigError(f"{PARAMETER} must be a number in [0, 10000] Hz wall (0: no live taps), got {value!r}")
    return float(value)


def period_of(node) -> float:
    """[s wall] between two tapped messages of ``node``'s outgoing topics, from its
    ``sim.live_tap_rate`` parameter (:data:`DEFAULT_RATE` when it has none); 0: no taps."""
    rate = check_rate(node.get_parameter(PARAMETER).value if node.has_parameter(PARAMETER) else DEFAULT_RATE)
    return 1.0 / rate if rate > 0 else 0.0
