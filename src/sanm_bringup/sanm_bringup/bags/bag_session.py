"""The bag of one run, without ROS: the writer and its connections, the
per-message write path, completeness and the close. The recorder node
(:mod:`sanm_bringup.bags.recorder_node`) feeds it from its raw subscriptions.

* Log time of each message = its stamp (simulation time), read from the CDR
  bytes where the type's definition puts it
  (:func:`sanm_bringup.bags.recording.stamp_reader`), so a bag's timeline is the
  simulation's; a type without one takes the latest stamp seen.
* Written through :class:`sanm_bringup.bags.fast_bag.BagWriter` (rosbags' writer
  with a faster per-message path, byte-identical files; zstd chunk compression
  unless ``recorder.compress`` is false); :meth:`BagSession.flush`
  puts complete MCAP chunks on disk, so a crash loses at most what came since.
* metadata.yaml ``custom_data``: scenario, controller, git revision, every
  parameter (:func:`sanm_bringup.bags.recording.custom_data`), also written into the
  .mcap from the start as an MCAP Metadata record (:data:`CUSTOM_DATA_RECORD`:
  ``bag reindex`` takes it from there after a crash), and at the close
  ``sanm.run_end`` and ``sanm.recording``: ``complete`` or ``incomplete: ...``
  naming the per-step topics that fall short
  (:class:`sanm_bringup.bags.recording.Completeness`).
* Every node's parameters: the /sanm/node_params messages (one per node,
  sanm_common.run_params) are recorded as any topic, and read here too: at the close
  ``sanm.controller`` and ``sanm.scenario`` become what the nodes ran with (the payload
  controller's controller, the scenario they name: :func:`sanm_common.run_params.summary`),
  not the recorder's own word, and ``sanm.nodes`` lists each node's hash and controller.
* The disk: a write that fails (disk full, a read-only file system) ends the
  bag at once - nothing more is written, metadata.yaml neither, so what is on
  disk (every chunk flushed before) is rebuilt by ``bag reindex`` - and
  ``on_error`` gets one line naming the path and the cause. A bag directory that
  vanishes (checked at every flush) is made again and what was recorded is
  copied into it from the still open file, then closed as a whole bag.
"""
from __future__ import annotations

import os
from typing import Callable

from sanm_common import run_params, topics

from .fast_bag import BagWriter
from .recording import Completeness, Drain, RecorderSettings, custom_data, offered_qos, stamp_reader

#: the name of the MCAP Metadata record that holds the bag's custom data from its start
CUSTOM_DATA_RECORD = "sanm.custom_data"


def _ignore(line: str) -> None:
    pass


class BagSession:
    """``BagSession(settings, params, typestore)`` opens the bag at ``settings.output``;
    ``on_error(line)``: a write failed or the directory vanished (module docstring)."""

    def __init__(self, settings: RecorderSettings, params: dict, ts,
                 on_error: Callable[[str], None] = _ignore) -> None:
        self.out = settings.output
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.ts = ts
        self.depth = settings.depth
        self.on_error = on_error
        self.error: str | None = None          # the one line of a failed write
        n = settings.n
        self.complete = Completeness([t for t in topics.per_step_topics(n, settings.link) if settings.wanted(t)]
                                     if n is not None else (), topics.SYSTEM_STATE)
        self.drain = Drain(settings.drain_timeout)
        self.writer = BagWriter(self.out, compress=settings.compress)
        custom = custom_data(params)
        for key, value in custom.items():
            self.writer.set_custom_data(key, value)
        self.writer.open()
        self.mcap = self.writer.writer.storage.path
        # metadata.yaml is written at close: a recorder killed mid-run leaves this for `bag reindex`
        self.writer.write_metadata(CUSTOM_DATA_RECORD, custom)
        self.writer.flush()
        self.conns: dict[str, object] = {}
        self.total = 0                        # messages written
        self.closed = False
        self.last_t = 0                       # [ns] the latest stamp written
        #: the nodes' parameters recorded so far: name -> token -> sanm_common.run_params.NodeConfig
        self.configs: dict[str, dict[str, run_params.NodeConfig]] = {}

    def add(self, topic: str, ros_type: str) -> Callable[[bytes], None]:
        """A connection for ``topic``; returns its ``on_message(cdr_bytes)`` (stamp,
        write, count: one closure, it runs for every message of the graph)."""
        conn = self.writer.add_connection(topic, ros_type, typestore=self.ts, serialization_format="cdr",
                                          offered_qos_profiles=offered_qos(self.depth))
        self.conns[topic] = conn
        stamp = stamp_reader(self.ts, ros_type)
        write = self.writer.write
        last_stamp = self.complete.last
        params = topic == topics.NODE_PARAMS and ros_type == "sanm_msgs/msg/NodeParameters"

        def on_message(data: bytes) -> None:
            if self.closed:
                return
            if params:
                self._node_params(data)
            t = stamp(data)
            if t is None:
                t = self.last_t
            else:
                self.last_t = t
            try:
                write(conn, t, data)
            except OSError as exc:
                self._failed(exc)
                return
            last_stamp[topic] = t
            self.total += 1
        return on_message

    def _node_params(self, data: bytes) -> None:
        """Keep a node's parameters (the first per name and token); a message that does not
        decode is recorded all the same and left out here."""
        try:
            cfg = run_params.NodeConfig.of_message(self.ts.deserialize_cdr(data, "sanm_msgs/msg/NodeParameters"))
        except Exception:        # noqa: BLE001 (rosbags raises several types for bad CDR)
            return
        self.configs.setdefault(cfg.node, {}).setdefault(cfg.token, cfg)

    def node_configs(self, tokens: dict | None = None) -> dict[str, run_params.NodeConfig]:
        """One recorded config per node (``tokens``: name -> the member's beacon token, when
        known: :func:`sanm_common.run_params.pick`)."""
        return run_params.pick(self.configs, tokens or {})

    def _run_identity(self, tokens: dict | None) -> None:
        """custom data from what the nodes ran with (module docstring)."""
        configs = self.node_configs(tokens)
        if not configs:
            return
        import yaml
        controller, scenario = run_params.summary(configs)
        if controller:
            self.writer.set_custom_data("sanm.controller", controller)
        if scenario:
            self.writer.set_custom_data("sanm.scenario", scenario)
        nodes = {name: {"hash": c.hash, "controller": c.controller, "token": c.token}
                 for name, c in sorted(configs.items(), key=lambda kv: run_params.node_order(kv[0]))}
        self.writer.set_custom_data("sanm.nodes", yaml.safe_dump(nodes, sort_keys=False))

    def flush(self) -> None:
        """Chunks to disk (a failure ends the bag: :meth:`_failed`); a vanished directory is
        made again with what was recorded (:meth:`_rescue`)."""
        if self.closed:
            return
        try:
            self.writer.flush()
            if not self.mcap.exists():
                self._rescue()
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        """A write failed: close the file without its index (what is on disk stays as it is
        for `bag reindex`), write nothing more, say why in one line."""
        if self.closed:
            return
        self.closed = True
        self.error = f"cannot write {exc.filename or self.mcap}: {exc.strerror or exc}"
        try:
            self.writer.abort()
        except OSError:
            pass
        self.on_error(self.error)

    def _rescue(self) -> None:
        """The bag's directory (or file) vanished while the file is open: make it again and
        copy what was written into it from the open file (``/proc/self/fd``), then go on
        writing there; the run ends (``on_error``), and the bag is closed whole."""
        bio = self.writer.writer.storage.bio
        bio.flush()
        self.out.mkdir(parents=True, exist_ok=True)
        fresh = open(self.mcap, "xb")
        with open(f"/proc/self/fd/{bio.fileno()}", "rb") as old:
            while True:
                block = old.read(1 << 20)
                if not block:
                    break
                fresh.write(block)
        fresh.flush()
        os.dup2(fresh.fileno(), bio.fileno())       # the writer's file object now writes here
        fresh.close()
        self.error = f"bag directory {self.out} vanished; made again with what was recorded"
        self.on_error(self.error)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        counts = self.writer.writer.counts
        return {t: counts.get(c.id, 0) for t, c in self.conns.items()}

    def settled(self, now: float, shortfall: Callable[[], dict]) -> bool:
        """The bag may close (:class:`sanm_bringup.bags.recording.Drain`; ``shortfall()``: the
        per-step topics that may still complete)."""
        return self.drain.settled(now, self.total, lambda: not shortfall())

    def discard(self) -> None:
        """Close without writing the index and remove the bag (a recorder that is not the
        run's: what it took, if anything, is not the run's either)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.writer.abort()
        except OSError:
            pass
        import shutil
        shutil.rmtree(self.out, ignore_errors=True)

    def close(self, final_stamp: int | None, run_end: str | None, tokens: dict | None = None) -> str | None:
        """Close the bag (idempotent): chunk, summary, statistics, metadata.yaml with
        ``run_end`` (the run's end as text, None: not seen) and the run's controller and
        scenario from the nodes' parameters (``tokens``: :meth:`node_configs`). Returns the
        recording's verdict (None when it was closed already)."""
        if self.closed:
            return None
        self.closed = True
        self._run_identity(tokens)
        if run_end is not None:
            self.writer.set_custom_data("sanm.run_end", run_end)
        verdict = self.complete.verdict(final_stamp, self.conns)
        self.writer.set_custom_data("sanm.recording", verdict)
        try:
            self.writer.close()
        except OSError as exc:
            self.closed = False
            self._failed(exc)
            return f"not closed: {self.error}"
        return verdict
