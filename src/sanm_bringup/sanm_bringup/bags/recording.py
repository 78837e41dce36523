"""What the recorder knows about a bag, without ROS: its settings
(:class:`RecorderSettings`, the ``recorder.*`` parameters), which discovered
topics it records and as which type (:class:`TopicChoice`), when it
subscribes the gate topic (:class:`Gate`), where a
message's stamp is, the QoS and custom data a bag states, the revision it
was made from, whether it is complete at the end of a run
(:class:`Completeness`) and when it may close (:class:`Drain`).

The recorder node (:mod:`sanm_bringup.bags.recorder_node`) wires these to its
subscriptions; ``bag reindex`` uses :func:`offered_qos` too.
"""
from __future__ import annotations

import re
import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from sanm_common import topics
from sanm_common.errors import ConfigError

_STAMP = struct.Struct("<iI")
_COUNT = struct.Struct("<I")


def offered_qos(depth: int = 10000) -> list:
    """The QoS the recorder subscribes with, as rosbags records it in metadata.yaml."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    return [Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
                durability=QosDurability.VOLATILE, deadline=QosTime(0, 0), lifespan=QosTime(0, 0),
                liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=QosTime(0, 0),
                avoid_ros_namespace_conventions=False)]


def stamp_reader(ts, type_name: str) -> Callable[[bytes], int | None]:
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


def git_revision() -> str:
    """The source tree's git revision (``-dirty`` with uncommitted changes), or ``unknown``."""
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


class Completeness:
    """Is the bag complete at the end of a run?

    Every per-step topic (sanm_common.topics.per_step_topics) carries one
    message per control step, stamped with the step's simulated time, and the
    last of them answers the plant's last published state. So a bag is
    complete when each per-step topic being recorded has reached the stamp of
    that state: :meth:`end` is the stamp of the plant's final status (which
    is its last state's), or, when the plant went silent, that of the last
    /system_state recorded. ``last`` [ns] is what the recorder wrote per topic
    (it updates the dict itself, on the hot path)."""

    def __init__(self, per_step: Iterable[str], state_topic: str) -> None:
        self.per_step = frozenset(per_step)
        self.state_topic = state_topic
        self.last: dict[str, int] = {}

    def end(self, final_stamp: int | None) -> int | None:
        """[ns] The stamp every per-step topic should reach (None: not known)."""
        return final_stamp if final_stamp is not None else self.last.get(self.state_topic)

    def shortfall(self, final_stamp: int | None, recorded: Iterable[str],
                  alive: Callable[[str], bool] | None = None) -> dict[str, int | None]:
        """Per-step topics among ``recorded`` (those subscribed: a topic never
        published is not waited for) that fall short of :meth:`end` -> their
        latest stamp [ns] (None: nothing written). With ``alive(topic)``: only
        those whose publisher is still there (the others can bring nothing more)."""
        end = self.end(final_stamp)
        if end is None:
            return {}
        out = {}
        for topic in sorted(self.per_step.intersection(recorded)):
            last = self.last.get(topic)
            if last is not None and last >= end:
                continue
            if alive is not None and not alive(topic):
                continue
            out[topic] = last
        return out

    def verdict(self, final_stamp: int | None, recorded: Iterable[str]) -> str:
        """``complete``, or ``incomplete: ...`` naming the last state's stamp and where
        each short topic ends (metadata.yaml's ``sanm.recording``)."""
        short = self.shortfall(final_stamp, recorded)
        if not short:
            return "complete"
        what = ", ".join(f"{t} ends at {'nothing' if v is None else f'{v / 1e9:.4f} s'}"
                         for t, v in short.items())
        return f"incomplete: the last state is at {self.end(final_stamp) / 1e9:.4f} s; {what}"


@dataclass
class RecorderSettings:
    """The recorder's parameters (``recorder.*``; ``plant.n`` gives the run's topics).

    ``output``: bag directory, must not exist; ``topics``: record only these
    (empty: all); ``expect_topics`` (``expect``): subscribe ``gate_topic``
    (``gate``, /system_state) only once each of these has a matched publisher
    (default: the run's topics, sanm_common.topics.graph_topics; none without a
    scenario); ``qos_depth``; ``stop_on_done``; ``flush_period`` [s wall]
    (chunks go to disk at least this often); ``discovery_period`` [s wall];
    ``drain_timeout`` [s wall] (longest wait for a complete bag after the run's
    end; longer than Fast DDS's 3 s heartbeat period, so that a lost sample has
    time to be repaired); ``compress`` (default true): zstd chunk compression
    (:mod:`sanm_bringup.bags.fast_bag`; ``run``/``demo --no-compress`` set it false);
    ``exclude_regex`` (``exclude``): topics it matches (``re.search``, as ``ros2 bag
    record --exclude-regex``) are not recorded, nor waited for; ``""`` records every topic.
    The shipped value leaves out the per-vehicle views that repeat an aggregate the bag
    holds (docs/performance.md §9): ``/quad<i>/odom`` (``/system_state``'s vehicle i, the
    velocity in the body frame) and ``/quad<i>/cable_setpoint`` (``/cable_setpoints``' u_i
    and status)."""
    output: Path
    only: list
    gate: str
    expect: list
    depth: int
    stop_on_done: bool
    flush_period: float
    discovery_period: float
    drain_timeout: float
    n: int | None
    link: bool = False        # a radio link is configured: its diagnostic topics are the run's too
    compress: bool = True     # zstd chunk compression
    exclude: "re.Pattern | None" = None     # topics not recorded (recorder.exclude_regex)

    def wanted(self, topic: str) -> bool:
        """``topic`` is recorded: in ``topics`` (when given) and not ``exclude``d."""
        return (not self.only or topic in self.only) and not (self.exclude is not None and self.exclude.search(topic))

    @classmethod
    def from_params(cls, params: dict) -> "RecorderSettings":
        """Raises ConfigError naming the parameter (a missing or existing output)."""
        rec = params.get("recorder", {}) or {}
        if "output" not in rec:
            raise ConfigError("missing parameter recorder.output (bag directory to create)")
        out = Path(rec["output"])
        if out.exists():
            raise ConfigError(f"recorder.output: {out} exists already (bags are never overwritten)")
        n = params.get("plant", {}).get("n")
        n = n if isinstance(n, int) and not isinstance(n, bool) else None
        gate = str(rec.get("gate_topic", topics.SYSTEM_STATE))
        link = False
        if n is not None:
            from sanm_common.link import LinkSpec
            link = not LinkSpec.from_params(params, n).is_ideal
        compress = rec.get("compress", True)
        if not isinstance(compress, bool):
            raise ConfigError(f"recorder.compress: true or false expected, got {compress!r}")
        pattern = rec.get("exclude_regex", "")
        if pattern is not None and not isinstance(pattern, str):
            raise ConfigError(f"recorder.exclude_regex: a regular expression (a string) expected, got {pattern!r}")
        try:
            exclude = re.compile(pattern) if pattern else None
        except re.error as exc:
            raise ConfigError(f"recorder.exclude_regex: not a regular expression ({exc}): {pattern!r}") from None
        expect = rec.get("expect_topics")
        if expect is None and n is not None:
            expect = topics.graph_topics(n, link)
        s = cls(output=out, only=[t for t in (rec.get("topics", []) or []) if t], gate=gate, expect=[],
                depth=int(rec.get("qos_depth", 10000)), stop_on_done=bool(rec.get("stop_on_done", True)),
                flush_period=float(rec.get("flush_period", 0.25)),
                discovery_period=float(rec.get("discovery_period", 0.1)),
                drain_timeout=float(rec.get("drain_timeout", 5.0)), n=n, link=link, compress=compress,
                exclude=exclude)
        if exclude is not None and exclude.search(gate):
            raise ConfigError(f"recorder.exclude_regex {pattern!r} leaves out the gate topic {gate}: the "
                              "recorder subscribes it last, and a lockstep plant waits for that subscription")
        # the gate waits only for topics it records (one it never subscribes would hold it shut)
        s.expect = [t for t in (expect or []) if t and t != gate and s.wanted(t)]
        return s


def custom_data(params: dict) -> dict[str, str]:
    """metadata.yaml ``custom_data`` of a run's bag as the recorder opens it: scenario,
    controller, git revision, every parameter (YAML; the recorder's own), project. The
    controller is what the recorder was told (``unknown`` when nothing): at the close
    the bag takes the run's controller and scenario from what the nodes ran with
    (:class:`sanm_bringup.bags.bag_session.BagSession`)."""
    import yaml

    from sanm_common.run_params import told
    return {"sanm.scenario": str(params.get("scenario", {}).get("name", "unknown")),
            "sanm.controller": told(params, runs=False) or "unknown",
            "sanm.git_revision": git_revision(),
            "sanm.parameters": yaml.safe_dump(params, sort_keys=True),
            "sanm.project": "sanm-transport"}


class TopicChoice:
    """Which topics the recorder subscribes, and as which type.

    The run's own topics by name and type, discovered or not (:meth:`named`:
    under a Fast DDS discovery server a client learns only of the endpoints
    it matches, docs/deployment.md); any other discovered topic
    (:meth:`discovered`) as its first type, except ROS' own and the
    liveliness beacons (they carry no data), the gate before it opens, and
    types the typestore does not know. A graph topic is recorded as the
    graph's type only: a publisher of another type there is a stranger (one
    warning per topic and type). ``warnings`` collects the lines to log."""

    def __init__(self, s: RecorderSettings, known_types) -> None:
        self.s = s
        self.graph_types = topics.graph_topic_types(s.n, s.link) if s.n is not None else {}
        self.known = known_types
        self.warned: set[tuple[str, str]] = set()
        self.unknown: set[str] = set()
        self.warnings: list[str] = []

    def named(self, gate_open: bool) -> list[tuple[str, str]]:
        """[(topic, type)] of the run's own topics to subscribe now."""
        names = self.s.expect + ([self.s.gate] if gate_open else [])
        return [(t, self.graph_types[t]) for t in names if t in self.graph_types and self.s.wanted(t)]

    def check_types(self, topic: str, types: list[str]) -> None:
        """A warning (once per topic and type) for a publisher of another type on a graph
        topic: it is never connected (DDS matches by type), the graph's type is recorded.
        Looked at on every scan, also for a topic subscribed already (a stranger that
        comes later: was not logged)."""
        ros_type = self.graph_types.get(topic)
        if ros_type is None:
            return
        for other in types:
            if other != ros_type and (topic, other) not in self.warned:
                self.warned.add((topic, other))
                self.warnings.append(f"{topic}: a publisher of type {other} on a topic of the graph's "
                                     f"type {ros_type}; recording {ros_type} only")

    def discovered(self, topic: str, types: list[str], gate_open: bool) -> str | None:
        """The type to record a discovered ``topic`` (publishers' ``types``) as, or None (not now)."""
        if not self.s.wanted(topic) or topic in self.unknown or (topic == self.s.gate and not gate_open):
            return None
        if (topic in ("/rosout", "/parameter_events") or topic.startswith(topics.ALIVE_PREFIX + "/")) and not self.s.only:
            return None
        if topics.hidden(topic) and topic not in self.s.only:
            return None        # as rosbag2 without --include-hidden-topics (the live taps: sanm_common.live_tap)
        ros_type = self.graph_types.get(topic, types[0])
        self.check_types(topic, types)
        if ros_type not in types:
            return None        # only a stranger's publisher so far: wait for the graph's own
        if ros_type not in self.known:
            self.unknown.add(topic)
            self.warnings.append(f"not recording {topic}: unknown type {ros_type}")
            return None
        return ros_type


class Gate:
    """The gate topic (/system_state) is subscribed only once each expected
    topic has a matched publisher: the lockstep plant counts the recorder among
    the subscribers it waits for, so step 0 is not published before every topic
    of the graph is recorded (without the gate a slow discovery lost the first
    steps of a controller's topic)."""

    def __init__(self, expect: list, topic: str, remind: float = 10.0) -> None:
        self.expect, self.topic, self.remind = expect, topic, remind
        self.open = not expect
        self._since: float | None = None

    def update(self, now: float, connected: Callable[[str], bool]) -> str | None:
        """Open if every expected topic is ``connected``; returns a line to log (it
        opened, or every ``remind`` s what it still waits for) or None."""
        if self.open:
            return None
        if self._since is None:
            self._since = now
        missing = [t for t in self.expect if not connected(t)]
        if not missing:
            self.open = True
            return f"all {len(self.expect)} expected topics connected; subscribing {self.topic}"
        if now - self._since > self.remind:
            self._since = now
            return f"waiting for publishers on {', '.join(missing)} before subscribing {self.topic}"
        return None


class Drain:
    """When the bag may close after the run's end: once it is complete and no
    message arrived for ``quiet`` s, or ``timeout`` s after the first look
    (times [s] from one monotonic clock, ``total`` the messages written so far)."""

    def __init__(self, timeout: float, quiet: float = 0.3) -> None:
        self.timeout, self.quiet = timeout, quiet
        self.since: float | None = None
        self.last_total = 0
        self.last_change = 0.0

    def settled(self, now: float, total: int, complete: Callable[[], bool]) -> bool:
        if self.since is None:
            self.since, self.last_total, self.last_change = now, total, now
        if total != self.last_total:
            self.last_total, self.last_change = total, now
        if now - self.last_change > self.quiet and complete():
            return True
        return now - self.since > self.timeout
