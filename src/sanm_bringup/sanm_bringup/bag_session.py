"""The bag of one run, without ROS: the writer and its connections, the
per-message write path, completeness and the close. The recorder node
(:mod:`sanm_bringup.recorder_node`) feeds it from its raw subscriptions.

* Log time of each message = its stamp (simulation time), read from the CDR
  bytes where the type's definition puts it
  (:func:`sanm_bringup.recording.stamp_reader`), so a bag's timeline is the
  simulation's; a type without one takes the latest stamp seen.
* Written through :class:`sanm_bringup.fast_bag.BagWriter` (rosbags' writer
  with a faster per-message path, byte-identical files); :meth:`BagSession.flush`
  puts complete MCAP chunks on disk, so a crash loses at most what came since.
* metadata.yaml ``custom_data``: scenario, controller, git revision, every
  parameter (:func:`sanm_bringup.recording.custom_data`), also written beside
  the bag from the start (``bag reindex`` takes it from there after a crash),
  and at the close ``sanm.run_end`` and ``sanm.recording``: ``complete`` or
  ``incomplete: ...`` naming the per-step topics that fall short
  (:class:`sanm_bringup.recording.Completeness`).
"""
from __future__ import annotations

from typing import Callable

import yaml

from sanm_common import topics

from .fast_bag import BagWriter
from .recording import Completeness, Drain, RecorderSettings, custom_data, offered_qos, stamp_reader
from .reindex import CUSTOM_DATA_SIDECAR


class BagSession:
    """``BagSession(settings, params, typestore)`` opens the bag at ``settings.output``."""

    def __init__(self, settings: RecorderSettings, params: dict, ts) -> None:
        self.out = settings.output
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.ts = ts
        self.depth = settings.depth
        n = settings.n
        self.complete = Completeness(topics.per_step_topics(n) if n is not None else (), topics.SYSTEM_STATE)
        self.drain = Drain(settings.drain_timeout)
        self.writer = BagWriter(self.out)
        for key, value in custom_data(params).items():
            self.writer.set_custom_data(key, value)
        self.writer.open()
        # metadata.yaml is written at close: a recorder killed mid-run leaves this for `bag reindex`
        self._sidecar = self.out / CUSTOM_DATA_SIDECAR
        self._sidecar.write_text(yaml.safe_dump(dict(self.writer.writer.custom_data), sort_keys=True))
        self.conns: dict[str, object] = {}
        self.total = 0                        # messages written
        self.closed = False
        self.last_t = 0                       # [ns] the latest stamp written

    def add(self, topic: str, ros_type: str) -> Callable[[bytes], None]:
        """A connection for ``topic``; returns its ``on_message(cdr_bytes)`` (stamp,
        write, count: one closure, it runs for every message of the graph)."""
        conn = self.writer.add_connection(topic, ros_type, typestore=self.ts, serialization_format="cdr",
                                          offered_qos_profiles=offered_qos(self.depth))
        self.conns[topic] = conn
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

    def flush(self) -> None:
        if not self.closed:
            self.writer.flush()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        counts = self.writer.writer.counts
        return {t: counts.get(c.id, 0) for t, c in self.conns.items()}

    def settled(self, now: float, shortfall: Callable[[], dict]) -> bool:
        """The bag may close (:class:`sanm_bringup.recording.Drain`; ``shortfall()``: the
        per-step topics that may still complete)."""
        return self.drain.settled(now, self.total, lambda: not shortfall())

    def close(self, final_stamp: int | None, run_end: str | None) -> str | None:
        """Close the bag (idempotent): chunk, summary, statistics, metadata.yaml with
        ``run_end`` (the run's end as text, None: not seen). Returns the recording's
        verdict (None when it was closed already)."""
        if self.closed:
            return None
        self.closed = True
        if run_end is not None:
            self.writer.set_custom_data("sanm.run_end", run_end)
        verdict = self.complete.verdict(final_stamp, self.conns)
        self.writer.set_custom_data("sanm.recording", verdict)
        self.writer.close()
        self._sidecar.unlink(missing_ok=True)
        return verdict
