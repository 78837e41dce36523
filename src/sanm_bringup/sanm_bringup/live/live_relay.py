"""The live view's front door: a TCP relay between each WebSocket client and the
foxglove-sdk server, which sheds a slow client's data messages and counts them.

Why: foxglove-sdk's server already keeps one bounded outbox per client and
drops the oldest data message when it is full, so a slow client never holds
up the sender - but it reports no count (0.30: a log line at most every 30 s).
The relay makes the drops visible: the SDK server listens on an ephemeral
loopback port, the relay on the public one (``live.host``:``live.port``), and
for every client it

* passes the client's bytes to the SDK unchanged (handshake, subscribe, ...);
* reads the SDK's bytes as fast as they come (so the SDK's own outbox never
  fills), splits them into WebSocket frames (:class:`FrameSplitter`: RFC 6455
  framing; the server's frames are never masked) and queues them in an
  :class:`Outbox`: text frames (serverInfo, advertise, status: the protocol's
  control plane) always, binary frames (message data, time) up to ``backlog``
  of them, the oldest dropped and counted beyond that;
* writes the outbox to the client as fast as the client's socket takes it.

A client that stops reading therefore fills only its own outbox and socket
buffer (``sndbuf`` bytes when set) and loses its oldest data, counted in
:attr:`ClientStats.dropped`; the SDK, the other clients and the graph go on.

Everything here is plain asyncio on one background thread; nothing imports ROS.
"""
from __future__ import annotations

import asyncio
import socket
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

#: the HTTP response of the handshake ends here; WebSocket frames follow
_HEADER_END = b"\r\n\r\n"
_TEXT, _BINARY, _CONTINUATION = 0x1, 0x2, 0x0


class FrameSplitter:
    """Splits a byte stream of WebSocket frames (RFC 6455 section 5.2) into whole
    messages: :meth:`feed` returns ``[(bytes, droppable)]``, each the frame(s) of one
    message (a fragmented message stays one unit) or one control frame, and whether
    it is data (binary: the Foxglove protocol's message data and time) that may be
    shed. Text messages (the protocol's JSON control messages) and WebSocket control
    frames (ping, pong, close) are never droppable. With ``http=True`` the stream
    begins with the handshake's HTTP response, passed on as one undroppable unit."""

    def __init__(self, http: bool = True) -> None:
        self.buf = bytearray()
        self.http = http
        self._partial: list[bytes] = []      # frames of a fragmented message so far
        self._partial_binary = False

    def feed(self, data: bytes) -> list[tuple[bytes, bool]]:
        self.buf += data
        out: list[tuple[bytes, bool]] = []
        buf = self.buf
        pos = 0
        if self.http:
            end = buf.find(_HEADER_END)
            if end < 0:
                return out
            pos = end + len(_HEADER_END)
            out.append((bytes(buf[:pos]), False))
            self.http = False
        while True:
            if len(buf) - pos < 2:
                break
            b0, b1 = buf[pos], buf[pos + 1]
            n = b1 & 0x7F
            head = 2
            if n == 126:
                if len(buf) - pos < 4:
                    break
                n = int.from_bytes(buf[pos + 2:pos + 4], "big")
                head = 4
            elif n == 127:
                if len(buf) - pos < 10:
                    break
                n = int.from_bytes(buf[pos + 2:pos + 10], "big")
                head = 10
            if b1 & 0x80:
                head += 4                    # a masking key (clients mask; a server must not)
            if len(buf) - pos < head + n:
                break
            frame = bytes(buf[pos:pos + head + n])
            pos += head + n
            fin, opcode = b0 & 0x80, b0 & 0x0F
            if opcode >= 0x8:                # ping, pong, close: may come between fragments
                out.append((frame, False))
                continue
            if opcode != _CONTINUATION:
                self._partial_binary = opcode == _BINARY
            self._partial.append(frame)
            if fin:
                out.append((b"".join(self._partial), self._partial_binary))
                self._partial = []
        del buf[:pos]
        return out


@dataclass
class ClientStats:
    """One client of the relay: ``forwarded`` data messages written to it, ``dropped``
    data messages shed because it did not keep up; ``open`` while connected."""
    id: int
    peer: str
    forwarded: int = 0
    dropped: int = 0
    open: bool = True


@dataclass
class Outbox:
    """The queue of one client: control units in order, data units up to ``backlog``
    (the oldest dropped beyond it: ``stats.dropped``). :meth:`pop` returns the units in
    the order they were put."""
    backlog: int
    stats: ClientStats
    control: deque = field(default_factory=deque)
    data: deque = field(default_factory=deque)
    seq: int = 0

    def put(self, unit: bytes, droppable: bool) -> None:
        self.seq += 1
        if droppable:
            self.data.append((self.seq, unit))
            if len(self.data) > self.backlog:
                self.data.popleft()
                self.stats.dropped += 1
        else:
            self.control.append((self.seq, unit))

    def __len__(self) -> int:
        return len(self.control) + len(self.data)

    def pop(self) -> bytes:
        """The oldest unit (raises IndexError when empty)."""
        if self.control and (not self.data or self.control[0][0] < self.data[0][0]):
            return self.control.popleft()[1]
        unit = self.data.popleft()[1]
        self.stats.forwarded += 1
        return unit


class Relay:
    """``Relay(host, port, upstream_port, backlog)``: :meth:`start` binds ``host:port``
    (raises OSError when it cannot: port in use, bad host) and relays each client to
    ``127.0.0.1:upstream_port`` on a background thread. ``sndbuf``: SO_SNDBUF of the
    client sockets [bytes] (0: the kernel's). ``on_change(stats)`` is called from
    that thread when a client connects or leaves."""

    READ = 1 << 16

    def __init__(self, host: str, port: int, upstream_port: int, backlog: int = 512, sndbuf: int = 0,
                 on_change: Callable[[ClientStats], None] | None = None) -> None:
        self.host, self.port, self.upstream_port = host, port, upstream_port
        self.backlog, self.sndbuf, self.on_change = backlog, sndbuf, on_change
        self.clients: list[ClientStats] = []
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server = None
        self._thread: threading.Thread | None = None
        self._next_id = 1
        self._lock = threading.Lock()

    # -- lifecycle ---------------------------------------------------------
    def start(self) -> "Relay":
        sock = socket.socket(socket.AF_INET6 if ":" in self.host else socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.host, self.port))
            sock.listen(16)
        except OSError:
            sock.close()
            raise
        sock.setblocking(False)
        self.port = sock.getsockname()[1]
        self._loop = asyncio.new_event_loop()
        ready = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(self._loop)

            async def serve():
                self._server = await asyncio.start_server(self._client, sock=sock)
                ready.set()
            self._loop.run_until_complete(serve())
            self._loop.run_forever()
            self._loop.run_until_complete(self._loop.shutdown_asyncgens())
            self._loop.close()
        self._thread = threading.Thread(target=run, name="sanm-live-relay", daemon=True)
        self._thread.start()
        ready.wait(10.0)
        return self

    def stop(self) -> None:
        loop = self._loop
        if loop is None or self._thread is None:
            return

        async def shutdown():
            if self._server is not None:
                self._server.close()
            for task in [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]:
                task.cancel()
        try:
            asyncio.run_coroutine_threadsafe(shutdown(), loop).result(timeout=5.0)
        except Exception:
            pass
        loop.call_soon_threadsafe(loop.stop)
        self._thread.join(timeout=5.0)
        self._thread = None

    def stats(self) -> list[ClientStats]:
        """A copy of every client's counts so far (connected or gone)."""
        with self._lock:
            return [ClientStats(c.id, c.peer, c.forwarded, c.dropped, c.open) for c in self.clients]

    # -- one client ----------------------------------------------------------
    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peer = writer.get_extra_info("peername")
        with self._lock:
            stats = ClientStats(self._next_id, f"{peer[0]}:{peer[1]}" if peer else "?")
            self._next_id += 1
            self.clients.append(stats)
        sock = writer.get_extra_info("socket")
        if self.sndbuf > 0 and sock is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.sndbuf)
        try:
            up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.upstream_port)
        except OSError:
            writer.close()
            stats.open = False
            return
        self._changed(stats)
        box = Outbox(self.backlog, stats)
        more = asyncio.Event()
        tasks = [asyncio.ensure_future(self._to_server(reader, up_writer)),
                 asyncio.ensure_future(self._from_server(up_reader, box, more)),
                 asyncio.ensure_future(self._to_client(writer, box, more))]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            for w in (writer, up_writer):
                try:
                    w.close()
                except Exception:
                    pass
            stats.open = False
            self._changed(stats)

    def _changed(self, stats: ClientStats) -> None:
        if self.on_change is not None:
            try:
                self.on_change(ClientStats(stats.id, stats.peer, stats.forwarded, stats.dropped, stats.open))
            except Exception:
                pass

    async def _to_server(self, reader, up_writer) -> None:
        while True:
            data = await reader.read(self.READ)
            if not data:
                return
            up_writer.write(data)
            await up_writer.drain()

    async def _from_server(self, up_reader, box: Outbox, more: asyncio.Event) -> None:
        split = FrameSplitter(http=True)
        while True:
            data = await up_reader.read(self.READ)
            if not data:
                return
            for unit, droppable in split.feed(data):
                box.put(unit, droppable)
            more.set()

    async def _to_client(self, writer, box: Outbox, more: asyncio.Event) -> None:
        while True:
            if not box:
                more.clear()
                await more.wait()
                continue
            while box:
                writer.write(box.pop())
                if writer.transport.get_write_buffer_size() > self.READ:
                    break
            await writer.drain()
