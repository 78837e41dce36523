"""live_view: the running graph over the Foxglove WebSocket protocol.

    ros2 run sanm_bringup live_view [--ros-args -p live.port:=8765 -p live.host:=127.0.0.1]

then in Foxglove: "Open connection" -> Foxglove WebSocket -> ws://127.0.0.1:8765
(and the layout config/foxglove/layout.json). What is served, and how slow
clients are handled: :mod:`sanm_bringup.live.live_view` (ROS-free).

The node discovers the graph's topics (every ``live.discovery_period`` s) and
advertises each one whose type the typestore knows; it subscribes a topic on
DDS (raw bytes, best effort: a live view never holds up a publisher) only
while some client subscribes it - its live tap, ``/_live<topic>``, at most
``sim.live_tap_rate`` messages a wall second, where the graph has one and
``live.source`` is ``taps`` (the default; :mod:`sanm_common.live_tap`), the
topic itself otherwise - and forwards each message's bytes as they came. With ``live.max_rate`` > 0 a topic's reader keeps only its newest
message (depth 1, on a node no executor spins: no callback per message) and a
timer forwards it at most that often. Started with no graph it waits; when a run ends it announces the end and
keeps serving (a new run on the same ROS domain is served in turn) until
SIGINT/SIGTERM.
"""
from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sanm_common import live_tap, topics
from sanm_common.rclpy_internals import take
from sanm_common.ros_params import node_params
from sanm_common.ros_spin import run
from sanm_common.typestore import typestore

from .live_view import LiveSettings, LiveView, lower_priority, servable

#: [s wall] how often the subscriptions follow what the clients subscribe
FOLLOW_PERIOD = 0.05


class LiveViewNode(Node):
    def __init__(self, **kwargs):
        super().__init__("live_view", automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        from rclpy.event_handler import SubscriptionEventCallbacks
        from sanm_msgs.msg import RunStatus

        self.settings = s = LiveSettings.from_params(node_params(self))
        lower_priority(s.nice)   # the control loop first (live.nice); threads started later inherit it
        self.ts = typestore()
        self.view = LiveView(s, self.ts, log=lambda line: self.get_logger().info(line))
        self.qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
        self._events = SubscriptionEventCallbacks
        self.subs: dict[str, tuple] = {}     # served topic -> (the DDS topic read, its subscription, forward)
        self.tapped: dict[str, str] = {}     # topic -> its live tap, as discovered
        self.lost: dict[str, int] = {}       # messages DDS lost for this node's best-effort readers, per topic
        self.unservable: set[str] = set()
        self._done = (RunStatus.STATE_DONE, RunStatus.STATE_FAILED)
        self._failed = RunStatus.STATE_FAILED
        self.create_subscription(RunStatus, topics.RUN_STATUS, self._on_status, 10)
        self.create_timer(s.discovery_period, self._discover)
        self.create_timer(FOLLOW_PERIOD, self._follow)
        if s.max_rate > 0:
            # the readers of a rate-capped view: polled by the timer, never by the executor
            self.taps = Node("live_view_taps", context=self.context, start_parameter_services=False)
            self.tap_qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                                      reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
            self.create_timer(1.0 / s.max_rate, self._poll)
        self.get_logger().info(f"serving {self.view.url} (Foxglove: Open connection -> Foxglove WebSocket); "
                               f"waiting for the graph's topics on ROS domain {self.context.get_domain_id()} "
                               f"(the foxglove-sdk server behind it: 127.0.0.1:{self.view.server.port})")
        self._discover()

    def _on_status(self, m) -> None:
        self.view.run_status(m.state, m.message, self._done, self._failed)

    def _discover(self) -> None:
        first = not self.view.channels
        for topic, types in self.get_topic_names_and_types():
            if topics.hidden(topic):
                of = live_tap.tapped(topic)
                if of is not None:
                    self.tapped[of] = topic      # served under its topic's name
                continue
            if topic in self.view.channels or topic in self.unservable:
                continue
            ros_type = servable(topic, types, self.ts.types, self.settings.only)
            if ros_type is None:
                continue
            try:
                topics.msg_class(ros_type)
            except (ImportError, AttributeError):
                self.unservable.add(topic)
                self.get_logger().warning(f"not serving {topic}: no Python message class for {ros_type} here")
                continue
            self.view.advertise(topic, ros_type)
        if first and self.view.channels:
            self.get_logger().info(f"serving {len(self.view.channels)} topics")

    def _follow(self) -> None:
        """Subscribe on DDS exactly what the clients subscribe (and /clock, the server
        time, while anyone is connected): each topic's live tap where the graph has one
        (``live.source`` taps), the topic itself otherwise."""
        view = self.view
        view.tick(time.monotonic())
        want = view.wanted()
        if view.has_clients() and topics.CLOCK in view.channels:
            want.add(topics.CLOCK)
        capped = self.settings.max_rate > 0
        node = self.taps if capped else self
        by_tap = self.settings.source == "taps"
        for topic in set(self.subs).difference(want) | {
                t for t, (read, _s, _f) in self.subs.items() if by_tap and read != self.tapped.get(t, t)}:
            node.destroy_subscription(self.subs.pop(topic)[1])     # gone, or its tap came after it
        for topic in want.difference(self.subs):
            cls = topics.msg_class(view.types[topic])
            read = self.tapped.get(topic, topic) if by_tap else topic
            forward = view.forward(topic)
            if capped:
                sub = node.create_subscription(cls, read, lambda _m: None, self.tap_qos, raw=True)
            else:
                sub = node.create_subscription(
                    cls, read, forward, self.qos, raw=True,
                    event_callbacks=self._events(message_lost=lambda info, t=topic: self._on_lost(t, info)))
            self.subs[topic] = (read, sub, forward)

    def _poll(self) -> None:
        """(live.max_rate) forward each capped topic's newest message, if a new one came."""
        for _read, sub, forward in list(self.subs.values()):
            got = take(sub)           # (a raw subscription: the bytes)
            if got is not None:
                forward(got[0])

    def _on_lost(self, topic: str, info) -> None:
        self.lost[topic] = self.lost.get(topic, 0) + int(info.total_count_change)

    def close(self) -> int:
        lost = {t: n for t, n in self.lost.items() if n}
        if lost:
            self.get_logger().info("lost by DDS before the live view took them: "
                                   + ", ".join(f"{t} {n}" for t, n in sorted(lost.items())))
        self.view.close()
        if hasattr(self, "taps"):
            self.taps.destroy_node()
        return 0


def main(args=None) -> int:
    return run(LiveViewNode, "live_view")


if __name__ == "__main__":
    sys.exit(main())
