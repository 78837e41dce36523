"""Recorder: every topic of the graph into a rosbag2 bag (metadata.yaml
version 9 + one .mcap file, profile ros2, ros2msg schemas, cdr).

* Subscribes to every topic it discovers (or ``recorder.topics``) with raw
  (serialized) subscriptions: nothing is deserialized on the hot path.
* Log time of each message = its stamp (simulation time), read straight
  from the CDR bytes where the type's definition in the typestore puts it
  (:func:`sanm_bringup.recording.stamp_reader`: a leading Header or Time, or that of a sequence's
  first element as in MarkerArray), so a bag's timeline is the simulation's;
  a type without one takes the latest stamp seen.
* Messages go to the bag through :class:`sanm_bringup.fast_bag.BagWriter`
  (rosbags' writer with a faster per-message path, byte-identical files).
* The scenario's parameters, its name, the controller and the git revision
  go into metadata.yaml ``custom_data``.
* Finalized once the run ended (the plant's DONE/FAILED status, or its
  silence) and the bag is complete: every per-step topic
  (sanm_common.topics.per_step_topics) recorded up to the stamp of the
  plant's last state, or its publisher is gone, and the graph went quiet
  for 0.3 s; or after ``recorder.drain_timeout`` s, and then the topics
  that fall short are named in the log and in metadata.yaml
  (``custom_data`` ``sanm.recording``: ``complete`` or ``incomplete: ...``).
  Also finalized on SIGINT and SIGTERM (then with the same check).
  Complete MCAP chunks (1 MiB) are on disk as the run goes, so a crash of
  the recorder itself loses at most the last chunk.
* It subscribes to ``recorder.gate_topic`` (/system_state) only once each
  of ``recorder.expect_topics`` has a subscription matched to a publisher;
  by default those are the run's topics (sanm_common.topics.graph_topics of the
  scenario's ``plant.n``; none when no scenario is loaded). The lockstep plant counts the
  recorder among the /system_state subscribers it waits for, so step 0 is
  not published before every topic of the graph is being recorded (without
  the gate a slow discovery lost the first steps of a controller's topic).
Parameters: ``recorder.output`` (bag directory, must not exist),
``recorder.topics`` (list; empty = all), ``recorder.expect_topics`` (list),
``recorder.gate_topic``, ``recorder.qos_depth``,
``recorder.discovery_period`` [s wall], ``recorder.stop_on_done``,
``recorder.flush_period`` [s wall] (chunks go to disk at least this often),
``recorder.drain_timeout`` [s wall] (longest wait for a complete bag after the run's end;
longer than Fast DDS's 3 s heartbeat period, so a lost sample has time to be repaired).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import yaml
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, DurabilityPolicy

from sanm_common import topics
from sanm_common.errors import ConfigError
from sanm_common.ros_params import node_params
from sanm_common.ros_spin import run
from sanm_msgs.msg import RunStatus

from sanm_common import liveliness
from sanm_common.liveliness import PREFIX as ALIVE_PREFIX
from sanm_common.topics import graph_topic_types, graph_topics, per_step_topics
from sanm_common.typestore import typestore

from .recording import Completeness, git_revision, offered_qos, stamp_reader
from .reindex import CUSTOM_DATA_SIDECAR

class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        from .fast_bag import BagWriter

        self.params = node_params(self)
        rec = self.params.get("recorder", {})
        if "output" not in rec:
            raise ConfigError("missing parameter recorder.output (bag directory to create)")
        self.out = Path(rec["output"])
        if self.out.exists():
            raise ConfigError(f"recorder.output: {self.out} exists already (bags are never overwritten)")
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.only = [t for t in (rec.get("topics", []) or []) if t]
        self.gate = str(rec.get("gate_topic", topics.SYSTEM_STATE))
        expect = rec.get("expect_topics")
        n = self.params.get("plant", {}).get("n")
        # the graph's own types: a publisher of another type on one of its topics is a stranger
        self.graph_types = graph_topic_types(int(n)) if isinstance(n, int) else {}
        self._warned: set[tuple[str, str]] = set()
        if expect is None and n is not None:
            expect = graph_topics(int(n))
        self.expect = [t for t in (expect or []) if t and t != self.gate]
        self._waiting_since = time.monotonic()
        self._last_scan = 0.0
        self.gate_open = not self.expect
        self.depth = int(rec.get("qos_depth", 10000))
        self.stop_on_done = bool(rec.get("stop_on_done", True))
        self.drain_timeout = float(rec.get("drain_timeout", 5.0))
        self.complete = Completeness(per_step_topics(int(n)) if isinstance(n, int) else (), topics.SYSTEM_STATE)
        self.ts = typestore()
        self.writer = BagWriter(self.out)
        scen = self.params.get("scenario", {})
        self.writer.set_custom_data("sanm.scenario", str(scen.get("name", "unknown")))
        self.writer.set_custom_data("sanm.controller",
                                    "sanm" if self.params.get("sanm", {}).get("enabled", False) else "baseline")
        self.writer.set_custom_data("sanm.git_revision", git_revision())
        self.writer.set_custom_data("sanm.parameters", yaml.safe_dump(self.params, sort_keys=True))
        self.writer.set_custom_data("sanm.project", "sanm-transport")
        self.writer.open()
        # the custom data also beside the bag from the start: metadata.yaml is written at close,
        # so a recorder killed mid-run leaves this for `bag reindex` (removed at a clean close)
        self._sidecar = self.out / CUSTOM_DATA_SIDECAR
        self._sidecar.write_text(yaml.safe_dump(dict(self.writer.writer.custom_data), sort_keys=True))
        # chunks on disk every flush_period: a killed recorder loses at most that
        self.create_timer(float(rec.get("flush_period", 0.25)), self._flush)
        self.conns: dict[str, object] = {}
        self.subs: dict[str, object] = {}
        self.total = 0                        # messages written
        self.closed = False
        self._drain = None
        self.last_t = 0
        from sanm_common.run_end import RunEnd
        # the run's end: the plant's final status, or its silence (then the bag ends there)
        sim = self.params.get("sim", {})
        self.run_end = RunEnd(self, sim)
        # who went silent: a killed node's publishers outlive it in DDS's view for its
        # participant lease (20 s), so the bag's end must not wait for them
        self.lost: set[str] = set()
        lease = float(sim.get("liveliness_lease", 1.0))
        if lease > 0 and isinstance(n, int):
            self._watch = liveliness.watch(self, [liveliness.PLANT] + liveliness.run_nodes(int(n), recorder=False),
                                           lease, lambda name: self.lost.add("/" + name),
                                           grace=lambda: liveliness.RUN_GRACE)
        self.create_timer(float(rec.get("discovery_period", 0.1)), self._discover)
        self._discover()

    # ------------------------------------------------------------------
    def _discover(self) -> None:
        if self.closed:
            return
        now = time.monotonic()
        if self.gate_open and now - self._last_scan < 1.0:
            return      # the run's graph is complete: look for late topics once a second only
        self._last_scan = now
        if not self.gate_open and all(t in self.subs and self.subs[t].get_publisher_count() >= 1
                                      for t in self.expect):
            self.gate_open = True
            self.get_logger().info(f"all {len(self.expect)} expected topics connected; "
                                   f"subscribing {self.gate}")
        elif not self.gate_open and time.monotonic() - self._waiting_since > 10.0:
            self._waiting_since = time.monotonic()
            missing = [t for t in self.expect if t not in self.subs or self.subs[t].get_publisher_count() < 1]
            self.get_logger().info(f"waiting for publishers on {', '.join(missing)} before subscribing {self.gate}")
        # the run's own topics by name and type, discovered or not: under a Fast DDS discovery
        # server a client learns only of the endpoints it matches (docs/deployment.md)
        for topic in self.expect + ([self.gate] if self.gate_open else []):
            if topic not in self.conns and topic in self.graph_types and (not self.only or topic in self.only):
                self._subscribe(topic, self.graph_types[topic])
        for topic, types in self.get_topic_names_and_types():
            if topic in self.conns or (self.only and topic not in self.only):
                continue
            if topic == self.gate and not self.gate_open:
                continue
            if (topic in ("/rosout", "/parameter_events") or topic.startswith(ALIVE_PREFIX + "/")) and not self.only:
                continue      # ROS' own, and the liveliness beacons (they carry no data)
            ros_type = self.graph_types.get(topic, types[0])
            for other in types:
                if other != ros_type and (topic, other) not in self._warned:
                    self._warned.add((topic, other))
                    self.get_logger().warning(f"{topic}: a publisher of type {other} on a topic of the graph's "
                                              f"type {ros_type}; recording {ros_type} only")
            if ros_type not in types:
                continue        # only a stranger's publisher so far: wait for the graph's own
            if ros_type not in self.ts.types:
                self.get_logger().warning(f"not recording {topic}: unknown type {ros_type}")
                self.conns[topic] = None
                continue
            self._subscribe(topic, ros_type)

    def _subscribe(self, topic: str, ros_type: str) -> None:
        from sanm_common.topics import msg_class
        cls = msg_class(ros_type)
        qos = QoSProfile(depth=self.depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        offered = offered_qos(self.depth)
        conn = self.writer.add_connection(topic, ros_type, typestore=self.ts, serialization_format="cdr",
                                          offered_qos_profiles=offered)
        self.conns[topic] = conn
        self.subs[topic] = self.create_subscription(cls, topic, self._writer_for(topic, conn, ros_type), qos,
                                                    raw=True)

    def _writer_for(self, topic: str, conn, ros_type: str):
        """The raw subscription's callback for one connection: stamp, write, count
        (one closure: this runs for every message of the graph)."""
        stamp = stamp_reader(self.ts, ros_type)
        write = self.writer.write
        last_stamp = self.complete.last

        def on_message(data: bytes) -> None:
            if self.closed:
                return
            t = stamp(data)
            if t is None:
                t = self.last_t
            else:
                self.last_t = t
            write(conn, t, data)
            last_stamp[topic] = t
            self.total += 1
        return on_message

    def _flush(self) -> None:
        if not self.closed:
            self.writer.flush()

    @property
    def done_seen(self) -> bool:
        return self.run_end.ended

    def _alive(self, topic: str) -> bool:
        """Some publisher of ``topic`` may still send: one is matched and not all of
        them belong to nodes that went silent."""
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
        """Per-step topics that may still complete (:class:`Completeness`)."""
        return self.complete.shortfall(self.run_end.final_stamp, self.subs, self._alive)

    def settled(self, quiet: float = 0.3) -> bool:
        """True once the run ended, every per-step topic is complete (or its publisher
        gone) and no message arrived for ``quiet`` s (wall); or ``drain_timeout`` s
        after the end. The stop condition of the one spin loop (a second executor
        would drop the first one's queued events)."""
        now = time.monotonic()
        total = self.total
        if self._drain is None:
            self._drain = {"since": now, "last": total, "t": now}
        d = self._drain
        if total != d["last"]:
            d["last"], d["t"] = total, now
        if now - d["t"] > quiet and not self.shortfall():
            return True
        return now - d["since"] > self.drain_timeout

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        counts = self.writer.writer.counts
        return {t: counts.get(c.id, 0) for t, c in self.conns.items() if c is not None}

    def finished(self) -> bool:
        """The end of the run was seen and the graph went quiet (see :meth:`settled`)."""
        return self.done_seen and self.stop_on_done and self.settled()

    def close(self) -> int:
        self.finish()
        return 0

    def finish(self) -> None:
        """Close the bag (idempotent): chunk, summary, statistics, metadata.yaml."""
        if not self.closed:
            self.closed = True
            if self.run_end.ended:
                self.writer.set_custom_data("sanm.run_end", ("failed: " if self.run_end.failed else "completed: ")
                                            + self.run_end.reason)
            verdict = self.complete.verdict(self.run_end.final_stamp, self.subs)
            if verdict != "complete":
                self.get_logger().warning(f"bag {verdict}")
            self.writer.set_custom_data("sanm.recording", verdict)
            swept = getattr(self, "swept", {})
            if swept:
                self.get_logger().info("taken by the drive loop's sweep, not by an event: " + ", ".join(
                    f"{t} {k}" for t, k in sorted(swept.items())))
            self.writer.close()
            self._sidecar.unlink(missing_ok=True)
            self.get_logger().info(f"bag closed: {self.out} ({self.total} messages)")


def main(args=None) -> int:
    # SIGINT/SIGTERM end the spin; the bag is finalized either way (close)
    return run(RecorderNode, "recorder")


if __name__ == "__main__":
    sys.exit(main())
