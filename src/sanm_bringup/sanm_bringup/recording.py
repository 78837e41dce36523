"""What the recorder knows about a bag, without ROS: where a message's stamp
is, the QoS a bag states, the revision it was made from, and whether it is
complete at the end of a run (:class:`Completeness`).

The recorder node (:mod:`sanm_bringup.recorder_node`) wires these to its
subscriptions; ``bag reindex`` uses :func:`offered_qos` too.
"""
from __future__ import annotations

import struct
import subprocess
from pathlib import Path
from typing import Callable, Iterable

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
