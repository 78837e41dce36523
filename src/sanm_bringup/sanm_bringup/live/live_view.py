"""What the live view serves, without ROS: a Foxglove WebSocket server
(foxglove-sdk) with one channel per graph topic, fed the topics' raw CDR bytes.

* Channels: one per topic the graph publishes, advertised once it is
  discovered (:func:`servable`), with its ROS 2 schema: ``ros2msg`` schema
  encoding, the type's full definition from the project's typestore (the one
  the recorder writes into bags: :func:`schema_of`), ``cdr`` message encoding.
* Messages: the bytes as DDS delivered them, logged unchanged with the
  message's stamp (simulation time) as its log time
  (:func:`sanm_bringup.bags.recording.stamp_reader`, as in the bag). Nothing is
  decoded or re-encoded on the way.
* Only what a client subscribes costs anything: :meth:`LiveView.wanted` is
  the set of topics some client subscribes (the node subscribes those on DDS,
  best effort, and drops the others); /clock also feeds the protocol's
  server time (the Time capability) while any client is connected.
* Slow clients: the public port is a :class:`sanm_bringup.live.live_relay.Relay`
  in front of the SDK server, which sheds a client's oldest data messages when
  it does not keep up and counts them (:meth:`LiveView.client_stats`); nothing
  ever waits for a client.
* The run's end: :meth:`LiveView.run_status` announces it to every client as
  a status message (id ``sanm.run_end``) and keeps serving; a new run's first
  status takes it back.

Parameters (:class:`LiveSettings`): ``live.host`` (default 127.0.0.1: loopback
only), ``live.port`` (8765, Foxglove's default; 0: any free port),
``live.backlog`` (data messages queued per client before the oldest is
dropped), ``live.sndbuf`` (a client socket's send buffer [bytes], 0: the
kernel's), ``live.discovery_period`` [s], ``live.topics`` (serve only these;
empty: every topic), ``live.max_rate`` [Hz wall] (0, the default: every
message; > 0: at most this many per topic and second, the newest each time:
a lockstep graph steps faster than a screen shows, and each message costs the
live view's process and the client CPU, bench/bench_live_view.py),
``live.source`` (``taps``, the default: a topic is read from its live tap,
``/_live<topic>``, where the graph has one - every node copies its per-step
topics there at most ``sim.live_tap_rate`` times a wall second, so watching
costs the graph a few tens of messages a second, not one per step; ``topics``:
every message of the topics themselves, each one more DDS delivery for the
graph: :mod:`sanm_common.live_tap`), ``live.nice`` (the live view process's niceness, 0..19, default 10: on a
machine the graph shares, the scheduler gives the control loop the CPU first;
a lockstep step waits for no viewer, and a viewer that falls behind drops its
oldest messages).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable

from sanm_common import topics
from sanm_common.errors import ConfigError

from .live_relay import ClientStats, Relay
from ..bags.recording import stamp_reader

#: ``live.source``: read each topic's live tap where the graph has one (sanm_common.live_tap), or
#: every message of the topics themselves
SOURCES = ("taps", "topics")
#: the status id of the run's end announcement
RUN_END_STATUS = "sanm.run_end"
#: the SDK server's own per-client outbox [messages]: the relay reads it as it fills
SDK_BACKLOG = 16384
#: [s wall] after a client connects to a view whose run has ended, the end is announced again
REANNOUNCE_DELAY = 0.5


@dataclass
class LiveSettings:
    host: str
    port: int
    backlog: int
    sndbuf: int
    discovery_period: float
    only: list
    max_rate: float
    nice: int = 0
    source: str = "taps"

    @classmethod
    def from_params(cls, params: dict) -> "LiveSettings":
        """Raises ConfigError naming the parameter."""
        live = params.get("live", {}) or {}

        def integer(name, default, lo, hi):
            v = live.get(name, default)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigError(f"live.{name} must be an integer in [{lo}, {hi}], got {v!r}")
            return v
        host = live.get("host", "127.0.0.1")
        if not isinstance(host, str) or not host:
            raise ConfigError(f"live.host must be a host name or address, got {host!r}")
        period = live.get("discovery_period", 0.5)
        if isinstance(period, bool) or not isinstance(period, (int, float)) or not 0.01 <= period <= 60:
            raise ConfigError(f"live.discovery_period must be a number in [0.01, 60] s, got {period!r}")
        rate = live.get("max_rate", 0.0)
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0 <= rate <= 10000:
            raise ConfigError(f"live.max_rate must be a number in [0, 10000] Hz (0: every message), got {rate!r}")
        source = live.get("source", "taps")
        if source not in SOURCES:
            raise ConfigError(f"live.source must be one of {', '.join(SOURCES)}, got {source!r}")
        only = live.get("topics", []) or []
        if isinstance(only, str):
            only = [t for t in only.split(",") if t]
        return cls(host=host, port=integer("port", 8765, 0, 65535), backlog=integer("backlog", 512, 1, 1 << 20),
                   sndbuf=integer("sndbuf", 0, 0, 1 << 30), discovery_period=float(period),
                   only=[str(t) for t in only if t], max_rate=float(rate), nice=integer("nice", 10, 0, 19),
                   source=source)


def schema_of(ts, ros_type: str) -> bytes:
    """The ``ros2msg`` schema of ``ros_type`` (``pkg/msg/Name``): its definition followed by
    every type it uses, as rosbags writes it into a bag's MCAP schema record."""
    return ts.generate_msgdef(ros_type, ros_version=2)[0].encode()


def servable(topic: str, types: list[str], known, only: list) -> str | None:
    """The type to serve a discovered ``topic`` (its publishers' ``types``) as, or None:
    ROS' own topics and the liveliness beacons carry nothing to look at, a type the
    typestore does not know has no schema (hidden topics, the live taps among them, are
    left out by the node before)."""
    if only and topic not in only:
        return None
    if topic in ("/rosout", "/parameter_events") or topic.startswith(topics.ALIVE_PREFIX + "/"):
        return None
    for t in types:
        if t in known:
            return t
    return None


class LiveView:
    """The server. ``LiveView(settings, typestore, log)`` starts it (raises ConfigError
    when the port cannot be had); ``log(line)`` gets the lines worth a log entry."""

    def __init__(self, s: LiveSettings, ts, log: Callable[[str], None] = print) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self.s, self.ts, self.log = s, ts, log
        self._lock = threading.Lock()
        self._subscribers: dict[str, set[int]] = {}     # topic -> ids of the SDK clients subscribing it
        self.context = foxglove.Context()                # this server's channels only (several may share a process)
        self.channels: dict[str, object] = {}           # topic -> foxglove.Channel
        self.types: dict[str, str] = {}
        self.received: dict[str, int] = {}               # messages forwarded per topic
        self.ended: str | None = None                    # the run's end as announced
        self._foxglove = foxglove
        view = self

        class Listener:
            def on_subscribe(self, client, channel) -> None:
                with view._lock:
                    view._subscribers.setdefault(channel.topic, set()).add(client.id)

            def on_unsubscribe(self, client, channel) -> None:
                with view._lock:
                    view._subscribers.get(channel.topic, set()).discard(client.id)

        self.server = foxglove.start_server(name="sanm-transport live view", host="127.0.0.1", port=0,
                                            capabilities=[Capability.Time], server_listener=Listener(),
                                            supported_encodings=["cdr"], context=self.context,
                                            # only ever holds what the relay has not read yet
                                            message_backlog_size=SDK_BACKLOG)
        self.relay = Relay(s.host, s.port, self.server.port, backlog=s.backlog, sndbuf=s.sndbuf,
                           on_change=self._client_changed)
        try:
            self.relay.start()
        except OSError as exc:
            self.server.stop()
            raise ConfigError(f"live.port: cannot serve on {s.host}:{s.port} ({exc.strerror or exc})") from None
        self.port = self.relay.port
        self._clients = 0
        self._reannounce: float | None = None

    @property
    def url(self) -> str:
        host = f"[{self.s.host}]" if ":" in self.s.host else self.s.host
        return f"ws://{host}:{self.port}"

    # -- channels ------------------------------------------------------------
    def advertise(self, topic: str, ros_type: str) -> None:
        """Serve ``topic`` (idempotent)."""
        if topic in self.channels:
            return
        fg = self._foxglove
        schema = fg.Schema(name=ros_type, encoding="ros2msg", data=schema_of(self.ts, ros_type))
        self.channels[topic] = fg.Channel(topic, message_encoding="cdr", schema=schema, context=self.context)
        self.types[topic] = ros_type
        self.received.setdefault(topic, 0)

    def wanted(self) -> set[str]:
        """The served topics some client subscribes now."""
        with self._lock:
            return {t for t, ids in self._subscribers.items() if ids}

    def has_clients(self) -> bool:
        return self._clients > 0

    def forward(self, topic: str) -> Callable[[bytes], None]:
        """``on_message(cdr_bytes)`` for ``topic``'s raw subscription: log the bytes as
        they are, stamped with the message's own stamp (the latest one seen for a type
        without one). /clock's also sets the server time."""
        log = self.channels[topic].log
        stamp = stamp_reader(self.ts, self.types[topic])
        received = self.received
        last = [0]
        time = self.server.broadcast_time if topic == topics.CLOCK else None

        def on_message(data: bytes) -> None:
            t = stamp(data)
            if t is None:
                t = last[0]
            else:
                last[0] = t
            log(data, log_time=t)
            received[topic] += 1
            if time is not None:
                time(t)
        return on_message

    # -- the run -------------------------------------------------------------
    def run_status(self, state: int, message: str, done_states: tuple, failed_state: int) -> None:
        """/run_status's ``state`` and ``message``: announce the run's end once; a
        running status after it (a new run) withdraws the announcement."""
        fg = self._foxglove
        if state in done_states:
            if self.ended is None:
                self._ok = state != failed_state
                self.ended = f"run {'completed' if self._ok else 'FAILED'}: {message}"
                self._announce()
                self.log(self.ended + self._drops_clause())
        elif self.ended is not None:
            self.ended = None
            self.server.remove_status([RUN_END_STATUS])
            self.log("a new run started")

    def _announce(self) -> None:
        fg = self._foxglove
        self.server.publish_status(self.ended + " (the live view keeps serving)",
                                   fg.StatusLevel.Info if self._ok else fg.StatusLevel.Error, id=RUN_END_STATUS)

    def tick(self, now: float) -> None:
        """Called every few tens of ms: a client that connected after the run's end
        hears of it too (a status is not kept for late comers by the SDK)."""
        if self._reannounce is not None and now >= self._reannounce:
            self._reannounce = None
            if self.ended is not None:
                self._announce()

    # -- clients -------------------------------------------------------------
    def client_stats(self) -> list[ClientStats]:
        """Per client of the relay: data messages forwarded and dropped so far."""
        return self.relay.stats()

    def _drops_clause(self) -> str:
        dropped = [c for c in self.client_stats() if c.dropped]
        return ("; dropped for slow clients: " + ", ".join(f"client {c.id} ({c.peer}) {c.dropped}" for c in dropped)
                if dropped else "")

    def _client_changed(self, c: ClientStats) -> None:
        self._clients += 1 if c.open else -1
        if c.open:
            self.log(f"client {c.id} connected from {c.peer}")
            if self.ended is not None:
                self._reannounce = time.monotonic() + REANNOUNCE_DELAY
        else:
            self.log(f"client {c.id} ({c.peer}) left: {c.forwarded} data messages sent, {c.dropped} dropped "
                     "(it did not keep up)" if c.dropped else
                     f"client {c.id} ({c.peer}) left: {c.forwarded} data messages sent, none dropped")

    def close(self) -> None:
        self.relay.stop()
        for ch in self.channels.values():
            try:
                ch.close()
            except Exception:
                pass
        self.server.stop()


def lower_priority(nice: int) -> int:
    """Raise every thread of this process (DDS's own threads too, which were started
    before any node: a Linux niceness is per thread) to niceness ``nice``; returns
    how many threads were changed. Never raises: a niceness it may not set is left."""
    import os
    changed = 0
    for tid in os.listdir("/proc/self/task") if os.path.isdir("/proc/self/task") else []:
        try:
            if os.getpriority(os.PRIO_PROCESS, int(tid)) < nice:
                os.setpriority(os.PRIO_PROCESS, int(tid), nice)
                changed += 1
        except (OSError, ValueError):
            pass
    return changed
