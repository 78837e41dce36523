"""The ``ros2`` verbs a ROS user types first, on rclpy, for a ROS 2 install without
ros2cli (the PyPI wheels): the ``ros2`` shim (scripts/ros2_run_shim.py) hands
``topic``, ``node`` and ``bag`` to :func:`main`.

    ros2 topic list [-t] [--include-hidden-topics]
    ros2 topic echo <topic> [type] [--once] [--csv] [--truncate-length N]
    ros2 topic hz <topic> [--window N]
    ros2 topic info <topic> [-v]
    ros2 node list
    ros2 bag info <bag>
    ros2 bag play <bag> [-r RATE] [--topics T ...] [-d DELAY]

Output as ros2cli and rosbag2 print it (:mod:`sanm_bringup.verbs.ros2_format`). Without
ros2cli's daemon every call discovers the graph itself: it waits ``--spin-time`` s
(default 1.5) for discovery, as ros2cli's ``--no-daemon`` does. An unknown topic is
one line on stderr and exit code 2; so is any other bad input. ``ros2 bag play`` is
the project's player (``ros2 run sanm_bringup bag play``). With a real ros2cli
installed the shim never gets here.
"""
from __future__ import annotations

import argparse
import functools
import os
import sys
import time

from . import ros2_format as fmt
from ..bags.bag_cli import PLAY_RATE, PLAY_WAIT
from ..common.cli import ArgumentParser

#: [s] how long a call waits for discovery (ros2cli's --spin-time)
SPIN_TIME = 1.5
#: [s] what --spin-time accepts
SPIN_BOUNDS = (0.0, 3600.0)
#: [s] how long echo/hz/info wait for a topic to appear before calling it unknown
TOPIC_WAIT = 5.0


class VerbError(Exception):
    """Bad input: one line, exit code 2."""


class _Parser(ArgumentParser):
    """The project's checked parser (bounded number options), one line on bad input."""

    def error(self, message):           # one line, exit 2 (argparse's own code), no usage dump
        self.exit(2, f"{self.prog}: {message}\n")


class Graph:
    """One hidden node (ros2cli hides its own the same way) on this environment's ROS
    domain, for looking at and listening to the graph; spins in this thread."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.node import Node
        from sanm_common.ros_spin import install_signal_handlers, init
        init(args=[])
        install_signal_handlers()
        self.rclpy = rclpy
        self.node = Node(f"_sanm_ros2cli_{os.getpid()}", start_parameter_services=False)
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def spin(self, seconds: float, until=None) -> bool:
        """Spin ``seconds`` (or until ``until()``); False once a signal arrived."""
        from sanm_common.ros_spin import signalled
        end = time.monotonic() + seconds
        while time.monotonic() < end and not signalled() and not (until and until()):
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))
        return not signalled()

    def topics(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def domain(self) -> int:
        return self.node.context.get_domain_id()

    def resolve(self, topic: str, wait: float, given_type: str | None = None) -> str:
        """The type of ``topic`` once discovered (waiting up to ``wait`` s); VerbError
        naming the topic when it is not there."""
        if not topic.startswith("/"):
            topic = "/" + topic
        self.spin(wait, until=lambda: topic in self.topics())
        types = self.topics().get(topic)
        if not types:
            known = sorted(self.topics())
            raise VerbError(f"Unknown topic '{topic}' on ROS domain {self.domain()} "
                            f"(known: {', '.join(known) if known else 'none: is the graph running here?'})")
        if given_type is not None:
            return given_type
        if len(types) > 1:
            raise VerbError(f"topic '{topic}' has more than one type ({', '.join(types)}): name the type")
        return types[0]

    def subscribe(self, topic: str, ros_type: str, callback):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sanm_common import topics
        try:
            cls = topics.msg_class(ros_type)
        except (ImportError, AttributeError, ValueError):
            raise VerbError(f"The message type '{ros_type}' is invalid or not installed here") from None
        # best effort: never holds up a publisher (a lockstep graph does not wait for a terminal)
        qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
        return self.node.create_subscription(cls, topic, callback, qos)

    def close(self) -> None:
        try:
            self.executor.remove_node(self.node)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown()


def _topic_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def _on_graph(quiet_pipe: bool = False):
    """A verb ``fn(g, a)`` on a fresh :class:`Graph`, closed whatever happens; exit
    code 0. ``quiet_pipe``: a reader that went away (``| head``) ends it quietly."""
    def verb(fn):
        @functools.wraps(fn)
        def run(a) -> int:
            g = Graph()
            try:
                fn(g, a)
            except BrokenPipeError:
                if not quiet_pipe:
                    raise
            finally:
                g.close()
            return 0
        return run
    return verb


@_on_graph()
def topic_list(g, a) -> None:
    g.spin(a.spin_time)
    from sanm_common.topics import hidden
    for name, types in sorted(g.topics().items()):
        if a.include_hidden_topics or not hidden(name):
            print(f"{name} [{', '.join(types)}]" if a.show_types else name)


@_on_graph()
def topic_info(g, a) -> None:
    topic = _topic_name(a.topic)
    g.spin(a.spin_time)                       # every endpoint, as ros2cli's --no-daemon
    g.resolve(topic, max(0.0, TOPIC_WAIT - a.spin_time))
    types = g.topics()[topic]
    end = "\n\n" if a.verbose else "\n"
    print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
    print(f"Publisher count: {g.node.count_publishers(topic)}", end=end)
    if a.verbose:
        for info in g.node.get_publishers_info_by_topic(topic):
            print(info, end=end)
    print(f"Subscription count: {g.node.count_subscribers(topic)}", end=end)
    if a.verbose:
        for info in g.node.get_subscriptions_info_by_topic(topic):
            print(info, end=end)


def topic_echo(a) -> int:
    if a.truncate_length < 0:
        raise VerbError(f"--truncate-length must be >= 0, got {a.truncate_length}")
    return _echo(a)


@_on_graph(quiet_pipe=True)
def _echo(g, a) -> None:
    topic = _topic_name(a.topic)
    ros_type = g.resolve(topic, max(a.spin_time, TOPIC_WAIT), a.message_type)
    got = []
    trunc = a.truncate_length or None

    def on_message(msg) -> None:
        if a.once and got:
            return
        got.append(1)
        if a.csv:
            print(fmt.to_csv(msg, trunc), flush=True)
        else:
            print(fmt.to_yaml(msg, trunc), end="---\n", flush=True)
    g.subscribe(topic, ros_type, on_message)
    while g.spin(3600.0, until=lambda: a.once and got):
        if a.once and got:
            break


@_on_graph(quiet_pipe=True)
def topic_hz(g, a) -> None:
    topic = _topic_name(a.topic)
    ros_type = g.resolve(topic, max(a.spin_time, TOPIC_WAIT))
    rate = fmt.Rate(a.window)

    def on_message(_msg, info) -> None:      # the time DDS received it, not when this loop got to it
        rate.add(info["received_timestamp"] * 1e-9)
    g.subscribe(topic, ros_type, on_message)
    while g.spin(1.0):
        line = rate.line()
        print(line if line is not None else "no new messages", flush=True)


@_on_graph()
def node_list(g, a) -> None:
    g.spin(a.spin_time)
    names = sorted({(ns.rstrip("/") + "/" + name) for name, ns in g.node.get_node_names_and_namespaces()
                    if not name.startswith("_")})
    for n in names:
        print(n)


def bag_info(a) -> int:
    try:
        print(fmt.bag_info(a.bag), end="")
    except fmt.BagInfoError as exc:
        raise VerbError(f"ros2 bag info: {exc}") from None
    return 0


def bag_play(a) -> int:
    from ..bags.bag_cli import main as bag_main
    argv = ["play", a.bag, "--rate", str(a.rate), "--wait", str(a.delay)] + (["--topics", *a.topics] if a.topics else [])
    return bag_main(argv)


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="ros2", description="ros2 verbs of sanm-transport (ros2cli is not installed here)")
    verbs = ap.add_subparsers(dest="verb", required=True, parser_class=_Parser)

    topic = verbs.add_parser("topic", help="topics of the running graph").add_subparsers(
        dest="cmd", required=True, parser_class=_Parser)
    p = topic.add_parser("list", help="every topic")
    p.add_argument("-t", "--show-types", action="store_true", help="also each topic's type")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="also hidden topics (the live taps /_live/...)")
    p.set_defaults(fn=topic_list)
    p = topic.add_parser("echo", help="print a topic's messages (YAML, or CSV)")
    p.add_argument("topic")
    p.add_argument("message_type", nargs="?", default=None, help="e.g. sanm_msgs/msg/SystemState (default: "
                   "the publishers' type)")
    p.add_argument("--once", action="store_true", help="print the first message and exit")
    p.add_argument("--csv", action="store_true", help="one comma-separated line per message")
    p.add_argument("--truncate-length", type=int, default=fmt.TRUNCATE, bounds=(0, 10**9),
                   help=f"cut strings and sequences longer than this (default {fmt.TRUNCATE}; 0: never)")
    p.set_defaults(fn=topic_echo)
    p = topic.add_parser("hz", help="a topic's rate, printed every second")
    p.add_argument("topic")
    p.add_argument("-w", "--window", type=int, default=10000, bounds=(1, 10**7),
                   help="messages the statistics span")
    p.set_defaults(fn=topic_hz)
    p = topic.add_parser("info", help="a topic's type, publishers and subscribers")
    p.add_argument("topic")
    p.add_argument("-v", "--verbose", action="store_true", help="every endpoint with its node and QoS")
    p.set_defaults(fn=topic_info)
    for p in topic.choices.values():
        p.add_argument("--spin-time", type=float, default=SPIN_TIME, bounds=SPIN_BOUNDS,
                       help=f"[s] to wait for discovery (default {SPIN_TIME})")

    node = verbs.add_parser("node", help="nodes of the running graph").add_subparsers(
        dest="cmd", required=True, parser_class=_Parser)
    p = node.add_parser("list", help="every node")
    p.add_argument("--spin-time", type=float, default=SPIN_TIME, bounds=SPIN_BOUNDS, help=f"[s] to wait for discovery (default {SPIN_TIME})")
    p.set_defaults(fn=node_list)

    bag = verbs.add_parser("bag", help="rosbag2 bags (the project's tools)").add_subparsers(
        dest="cmd", required=True, parser_class=_Parser)
    p = bag.add_parser("info", help="what a bag holds, as rosbag2 prints it")
    p.add_argument("bag")
    p.set_defaults(fn=bag_info)
    p = bag.add_parser("play", help="republish a bag (the project's player, with /clock)")
    p.add_argument("bag")
    p.add_argument("-r", "--rate", type=float, default=1.0, bounds=PLAY_RATE)
    p.add_argument("--topics", nargs="*", default=[])
    p.add_argument("-d", "--delay", type=float, default=1.0, bounds=PLAY_WAIT,
                   help="[s] before the first message, for subscribers to discover the player (default 1)")
    p.set_defaults(fn=bag_play)
    return ap


def main(argv=None) -> int:
    from ..common.cli import guard
    argv = list(sys.argv[1:] if argv is None else argv)

    def body() -> int:
        try:
            a = parser().parse_args(argv)
            return a.fn(a)
        except VerbError as exc:
            print(str(exc), file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            return 0
    # a closed pipe (`ros2 topic echo /x | head`) ends it quietly; a bug is one line
    return guard(f"ros2 {argv[0] if argv else ''}".strip(), body)


if __name__ == "__main__":
    sys.exit(main())
