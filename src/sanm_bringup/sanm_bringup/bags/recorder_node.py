"""Recorder: every topic of the graph into a rosbag2 bag (metadata.yaml
version 9 + one .mcap file, profile ros2, ros2msg schemas, cdr), through a
:class:`sanm_bringup.bags.bag_session.BagSession` (the bag, no ROS). Parameters:
:class:`sanm_bringup.bags.recording.RecorderSettings`.

* Raw (serialized) subscriptions to the run's topics and to every other
  topic it discovers (or only ``recorder.topics``): nothing is deserialized
  on the hot path (:class:`sanm_bringup.bags.recording.TopicChoice`).
* /system_state is subscribed only once every other topic of the run has a
  publisher (:class:`sanm_bringup.bags.recording.Gate`).
* The bag closes once the run ended (the plant's final status, or its
  silence) and every per-step topic reached the stamp of the plant's last
  state or its publisher is gone (a SIGKILLed node's publishers stay matched
  for its 20 s lease: its lost liveliness counts as gone), and 0.3 s passed
  without a message; at the latest ``recorder.drain_timeout`` s after the
  end. Also on SIGINT and SIGTERM (with the same verdict in metadata.yaml).
"""
from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, DurabilityPolicy

from sanm_common import liveliness, members, run_params, topics
from sanm_common.ros_params import data_qos, is_run_qos, node_params
from sanm_common.ready import Ready
from sanm_common.ros_spin import run
from sanm_common.run_end import RunEnd
from sanm_common.typestore import typestore

from .bag_session import BagSession
from .recording import Gate, RecorderSettings, TopicChoice


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        self.params = node_params(self)
        run_params.controller_choice(self.params)      # a bad controller choice: before the bag is made
        s = self.settings = RecorderSettings.from_params(self.params)
        self.bag = BagSession(s, self.params, typestore(), on_error=self._on_bag_error)
        self.out = s.output
        self.choice = TopicChoice(s, self.bag.ts.types)
        self.gate = Gate(s.expect, s.gate)
        self._last_scan = 0.0
        self.subs: dict[str, object] = {}
        # the run's own topics with the run's QoS (a stranger's publisher there is not connected:
        # sanm_common.ros_params.data_qos), any other topic with the default liveliness
        self.run_qos = data_qos(s.depth)   # durable: every step, also from a writer that matched late
        self.qos = QoSProfile(depth=s.depth, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self.create_timer(s.flush_period, self.bag.flush)
        sim = self.params.get("sim", {})
        self.run_end = RunEnd(self, sim)
        self.ready = Ready(self, self.params, self.run_end.beacon)      # its one line once it joined
        # who went silent: a killed node's publishers outlive it in DDS's view for its
        # participant lease (20 s), so the bag's end must not wait for them
        self.lost: set[str] = set()
        #: "<name> <verb>: <why>" of each other member seen gone while the run was on (or after
        #: the plant's silence ended it): the verdict's cause when the plant's final word never came
        self.departures: list[str] = []
        #: name -> (start, token) of each member (their beacons): whose parameters are the run's
        self.members: dict = {}
        lease = float(sim.get("liveliness_lease", 1.0))
        if lease > 0 and s.n is not None:
            self._watch = liveliness.watch(self, [liveliness.PLANT] + liveliness.run_nodes(s.n, recorder=False),
                                           lease, self._on_gone, grace=lambda: liveliness.RUN_GRACE,
                                           members=self.members)
        # this node's own parameters, as every node's (sanm_common.run_params; recorded as theirs)
        self.node_params_pub, self.node_config = run_params.announce(self, self.params)
        self.owners = topics.publishers(s.n, s.link) if s.n is not None else {}
        self.strangers: list[str] = []         # publishers on graph topics that are not the run's
        self._last_strangers = 0.0
        self.create_timer(s.discovery_period, self._discover)
        self._discover()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return self.bag.counts

    def _discover(self) -> None:
        if self.bag.closed:
            return
        now = time.monotonic()
        if self.gate.open and now - self._last_scan < 1.0:
            return      # the run's graph is complete: look for late topics once a second only
        self._last_scan = now
        line = self.gate.update(now, lambda t: t in self.subs and self.subs[t].get_publisher_count() >= 1)
        if line:
            self.get_logger().info(line)
        for topic, ros_type in self.choice.named(self.gate.open):
            if topic not in self.subs:
                self._subscribe(topic, ros_type)
        strangers_due = now - self._last_strangers >= 1.0
        names = self.get_topic_names_and_types()
        for topic, types in names:
            if topic in self.subs:
                self.choice.check_types(topic, types)
                ros_type = None
            else:
                ros_type = self.choice.discovered(topic, types, self.gate.open)
            if ros_type is not None:
                self._subscribe(topic, ros_type)
        if strangers_due:
            self._name_strangers(names)
            self._last_strangers = now
        for line in self.choice.warnings:
            self.get_logger().warning(line)
        self.choice.warnings.clear()

    def _name_strangers(self, names=None) -> None:
        """Name (once) each publisher of a graph topic that is not the run's
        (sanm_common.members.strangers); the bag lists them (``sanm.strangers``)."""
        for topic, _types in (self.get_topic_names_and_types() if names is None else names):
            if topic not in self.owners:
                continue
            pubs = [(f"{i.node_namespace.rstrip('/')}/{i.node_name}", is_run_qos(i.qos_profile))
                    for i in self.get_publishers_info_by_topic(topic)]
            for line in members.strangers(topic, pubs, self.owners[topic]):
                if line not in self.strangers:
                    self.strangers.append(line)
                    self.get_logger().warning(line)

    def _subscribe(self, topic: str, ros_type: str) -> None:
        qos = self.run_qos if topic in self.choice.graph_types else self.qos
        self.subs[topic] = self.create_subscription(topics.msg_class(ros_type), topic, self.bag.add(topic, ros_type),
                                                    qos, raw=True)

    def _alive(self, topic: str) -> bool:
        """Some publisher of ``topic`` is matched and not of a node that went silent."""
        if self.subs[topic].get_publisher_count() == 0:
            return False
        if not self.lost:
            return True
        for info in self.get_publishers_info_by_topic(topic):
            fq = (info.node_namespace.rstrip("/") + "/" + info.node_name)
            if fq not in self.lost:
                return True
        return False

    def shortfall(self) -> dict[str, int | None]:
        """Per-step topics that may still complete (sanm_bringup.bags.recording.Completeness)."""
        return self.bag.complete.shortfall(self.run_end.final_stamp, self.subs, self._alive)

    def _on_gone(self, name: str, verb: str, why: str) -> None:
        """A member of the run left or went silent (its beacon, sanm_common.liveliness). Its
        topics stop counting as alive; a crash, or a departure before the run's end, is said
        here too: the plant names it as well, but a plant whose own sends stall after a
        node's SIGKILL may go silent to this node before its final status gets through."""
        self.lost.add("/" + name)
        end = self.run_end
        if name != liveliness.PLANT.lstrip("/") and (end.t_end is None or end.by_silence):
            self.departures.append(f"{name} {verb}: {why}")
            self.get_logger().error(f"{name} {verb} ({why})")

    def _on_bag_error(self, line: str) -> None:
        """The bag cannot be written (or its directory vanished): say so, leave the run at
        once (the plant ends it FAILED: ``recorder left ...: <line>``); the recorder then
        finishes (a bag made again is closed whole on the way out)."""
        self.get_logger().error(line)
        liveliness.leave(self, line)

    def finished(self) -> bool:
        """The run ended and the bag may close, or the bag failed: the stop condition of
        the one spin loop (a second executor would drop the first one's queued events)."""
        if self.bag.error is not None:
            return True
        return (self.run_end.ended and self.settings.stop_on_done
                and self.bag.settled(time.monotonic(), self.shortfall))

    def leave(self, why: str) -> None:
        """A recorder whose role another holds (a second graph on this ROS domain) records
        nothing of the run: its bag goes, empty as it is."""
        b = liveliness.beacon_of(self)
        if b is not None and b.displaced:
            self.bag.discard()

    def close(self) -> int:
        """Close the bag; exit code 1 when the run failed or this node left before its end."""
        self.finish()
        return 1 if self.bag.error is not None else self.run_end.exit_code()

    def finish(self) -> None:
        """Close the bag (idempotent)."""
        end = self.run_end
        run_end = end.verdict() if end.t_end is not None or self.bag.error is None else \
            f"failed: recorder left before the run's end: {self.bag.error}"
        if end.by_silence and self.departures:
            # the plant went silent and its final word never came: the first member this node
            # saw gone is the likelier cause
            run_end = f"failed: {self.departures[0]} (then {end.reason})"
        if not self.bag.closed:
            try:            # a stranger seen since the last once-a-second look is named too
                self._name_strangers()
            except Exception as exc:    # the graph may be gone already (a signal): the bag still closes
                self.get_logger().warning(f"no last look for strangers: {exc}")
        if self.strangers:
            self.bag.writer.set_custom_data("sanm.strangers", "\n".join(self.strangers))
        tokens = {name: m[1] for name, m in self.members.items()}
        own = self.node_config
        tokens[own.node] = own.token
        verdict = self.bag.close(end.final_stamp, run_end, tokens)
        if verdict is None:
            return
        if self.bag.error is not None and verdict.startswith("not closed"):
            self.get_logger().error(f"bag {self.out} {verdict}: `ros2 run sanm_bringup bag reindex {self.out}` "
                                    "rebuilds what reached the disk")
            return
        if verdict != "complete":
            self.get_logger().warning(f"bag {verdict}")
        swept = getattr(self, "swept", {})
        if swept:
            self.get_logger().info("taken by the drive loop's sweep, not by an event: " + ", ".join(
                f"{t} {k}" for t, k in sorted(swept.items())))
        self.get_logger().info(f"bag closed: {self.out} ({self.bag.total} messages)")


def main(args=None) -> int:
    # SIGINT/SIGTERM end the spin; the bag is finalized either way (close)
    return run(RecorderNode, "recorder")


if __name__ == "__main__":
    sys.exit(main())
