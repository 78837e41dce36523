"""Recorder: every topic of the graph into a rosbag2 bag (metadata.yaml
version 9 + one .mcap file, profile ros2, ros2msg schemas, cdr).

* Subscribes to every topic it discovers (or ``recorder.topics``) with raw
  (serialized) subscriptions: nothing is deserialized on the hot path.
* Log time of each message = its stamp (simulation time), read straight
  from the CDR bytes where the type's definition in the typestore puts it
  (:func:`stamp_reader`: a leading Header or Time, or that of a sequence's
  first element as in MarkerArray), so a bag's timeline is the simulation's;
  a type without one takes the latest stamp seen.
* Messages go to the bag through :class:`sanm_bringup.fast_bag.BagWriter`
  (rosbags' writer with a faster per-message path, byte-identical files).
* The scenario's parameters, its name, the controller and the git revision
  go into metadata.yaml ``custom_data``.
* Finalized on the plant's DONE/FAILED status, on SIGINT and on SIGTERM.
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
``recorder.flush_period`` [s wall] (chunks go to disk at least this often).
"""
from __future__ import annotations

import struct
import subprocess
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

from sanm_common.liveliness import PREFIX as ALIVE_PREFIX
from sanm_common.topics import graph_topic_types, graph_topics

from .reindex import CUSTOM_DATA_SIDECAR
from sanm_common.typestore import typestore

_STAMP = struct.Struct("<iI")


def offered_qos(depth: int = 10000) -> list:
    """The QoS the recorder subscribes with, as rosbags records it in metadata.yaml."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    return [Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
                durability=QosDurability.VOLATILE, deadline=QosTime(0, 0), lifespan=QosTime(0, 0),
                liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=QosTime(0, 0),
                avoid_ros_namespace_conventions=False)]
_COUNT = struct.Struct("<I")


def stamp_reader(ts, type_name: str):
    """``reader(raw) -> stamp [ns] or None`` for CDR bytes of ``type_name``,
    derived from the typestore's field definitions: the first field is a
    std_msgs/Header or builtin_interfaces/Time (its sec, nanosec sit right
    after the 4-byte CDR header), or a sequence whose elements start with one
    (the first element's, after the uint32 count). None: the type has no
    leading stamp (or the sequence is empty)."""
    from rosbags.interfaces import Nodetype

    def leading_time(name: str) -> bool:
        fields = ts.fielddefs[name][1]
        if not fields:
            return False
        kind, arg = fields[0][1]
        return kind == Nodetype.NAME and (arg == "builtin_interfaces/msg/Time"
                                          or (arg == "std_msgs/msg/Header" or leading_time(arg)))

    fields = ts.fielddefs[type_name][1]
    if leading_time(type_name):
        def at4(raw):
            sec, nsec = _STAMP.unpack_from(raw, 4)
            return sec * 1_000_000_000 + nsec
        return at4
    if fields and fields[0][1][0] == Nodetype.SEQUENCE:
        elem = fields[0][1][1][0]
        if elem[0] == Nodetype.NAME and leading_time(elem[1]):
            def first_element(raw):
                if len(raw) < 16 or _COUNT.unpack_from(raw, 4)[0] == 0:
                    return None
                sec, nsec = _STAMP.unpack_from(raw, 8)
                return sec * 1_000_000_000 + nsec
            return first_element
    return lambda raw: None


def _git_revision() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        rev = out.stdout.strip()
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return (rev + ("-dirty" if dirty else "")) if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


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
        self.ts = typestore()
        self.writer = BagWriter(self.out)
        scen = self.params.get("scenario", {})
        self.writer.set_custom_data("sanm.scenario", str(scen.get("name", "unknown")))
        self.writer.set_custom_data("sanm.controller",
                                    "sanm" if self.params.get("sanm", {}).get("enabled", False) else "baseline")
        self.writer.set_custom_data("sanm.git_revision", _git_revision())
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
        self.run_end = RunEnd(self, self.params.get("sim", {}))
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
        self.subs[topic] = self.create_subscription(cls, topic, self._writer_for(conn, ros_type), qos, raw=True)

    def _writer_for(self, conn, ros_type: str):
        """The raw subscription's callback for one connection: stamp, write, count
        (one closure: this runs for every message of the graph)."""
        stamp = stamp_reader(self.ts, ros_type)
        write = self.writer.write

        def on_message(data: bytes) -> None:
            if self.closed:
                return
            t = stamp(data)
            if t is None:
                t = self.last_t
            else:
                self.last_t = t
            write(conn, t, data)
            self.total += 1
        return on_message

    def _flush(self) -> None:
        if not self.closed:
            self.writer.flush()

    @property
    def done_seen(self) -> bool:
        return self.run_end.ended

    def settled(self, quiet: float = 0.3, limit: float = 10.0) -> bool:
        """True once the plant reported DONE/FAILED and no message arrived for
        ``quiet`` s (wall), or ``limit`` s after DONE: the stop condition of the
        one spin loop (a second executor would drop the first one's queued events)."""
        now = time.monotonic()
        total = self.total
        if self._drain is None:
            self._drain = {"since": now, "last": total, "t": now}
        d = self._drain
        if total != d["last"]:
            d["last"], d["t"] = total, now
        return now - d["t"] > quiet or now - d["since"] > limit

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
            self.writer.close()
            self._sidecar.unlink(missing_ok=True)
            self.get_logger().info(f"bag closed: {self.out} ({self.total} messages)")


def main(args=None) -> int:
    # SIGINT/SIGTERM end the spin; the bag is finalized either way (close)
    return run(RecorderNode, "recorder")


if __name__ == "__main__":
    sys.exit(main())
