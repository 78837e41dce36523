"""The live view's relay and settings without a graph: WebSocket framing (against the
`websockets` package's own frame encoder), the per-client outbox that sheds data and
counts it, the settings' bad input, and the relay in front of a real foxglove-sdk
server with a client that stops reading."""
from __future__ import annotations

import asyncio
import json
import socket
import time

import pytest
from websockets.frames import Frame, Opcode

from sanm_bringup.live.live_relay import ClientStats, FrameSplitter, Outbox, Relay
from sanm_bringup.live.live_view import LiveSettings, servable
from sanm_common.errors import ConfigError

HTTP = b"HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\n\r\n"


def frame(opcode, payload: bytes, fin: bool = True, mask: bool = False) -> bytes:
    return Frame(opcode, payload, fin=fin).serialize(mask=mask)


def test_splitter_gives_whole_messages_and_which_may_be_shed():
    text = frame(Opcode.TEXT, b'{"op":"advertise"}')
    small = frame(Opcode.BINARY, b"\x01" + bytes(100))
    mid = frame(Opcode.BINARY, b"\x01" + bytes(1000))           # 16-bit length
    big = frame(Opcode.BINARY, b"\x02" + bytes(70000))          # 64-bit length
    ping = frame(Opcode.PING, b"hi")
    frag = [frame(Opcode.BINARY, b"\x01ab", fin=False), frame(Opcode.CONT, b"cd", fin=False),
            frame(Opcode.CONT, b"ef")]
    stream = HTTP + text + small + mid + frag[0] + ping + frag[1] + frag[2] + big
    want = [(HTTP, False), (text, False), (small, True), (mid, True), (ping, False),
            (b"".join(frag), True), (big, True)]
    assert FrameSplitter().feed(stream) == want
    # the same stream byte by byte, and in odd pieces: the same units
    s = FrameSplitter()
    assert [u for i in range(len(stream)) for u in s.feed(stream[i:i + 1])] == want
    s = FrameSplitter()
    assert [u for i in range(0, len(stream), 777) for u in s.feed(stream[i:i + 777])] == want
    assert s.buf == bytearray()


def test_splitter_reads_masked_frames():
    masked = frame(Opcode.BINARY, b"\x01xyz", mask=True)
    assert FrameSplitter(http=False).feed(masked) == [(masked, True)]


def test_outbox_keeps_order_and_control_and_sheds_the_oldest_data():
    stats = ClientStats(1, "peer")
    box = Outbox(backlog=3, stats=stats)
    box.put(b"adv", False)
    for i in range(6):
        box.put(b"d%d" % i, True)
    box.put(b"status", False)
    box.put(b"d6", True)
    assert stats.dropped == 4                    # d0..d3: the oldest beyond 3 queued
    out = []
    while box:
        out.append(box.pop())
    assert out == [b"adv", b"d4", b"d5", b"status", b"d6"]
    assert stats.forwarded == 3


def test_settings_defaults_and_bad_input():
    s = LiveSettings.from_params({})
    assert (s.host, s.port, s.backlog, s.sndbuf, s.only, s.max_rate, s.nice, s.source) == (
        "127.0.0.1", 8765, 512, 0, [], 0.0, 10, "taps")
    assert LiveSettings.from_params({"live": {"source": "topics"}}).source == "topics"
    assert LiveSettings.from_params({"live": {"topics": "/a,/b"}}).only == ["/a", "/b"]
    for bad, name in (({"port": 70000}, "live.port"), ({"port": "x"}, "live.port"), ({"backlog": 0}, "live.backlog"),
                      ({"host": ""}, "live.host"), ({"discovery_period": 0}, "live.discovery_period"),
                      ({"max_rate": -1}, "live.max_rate"), ({"max_rate": "fast"}, "live.max_rate"),
                      ({"nice": 20}, "live.nice"), ({"nice": -1}, "live.nice"), ({"source": "tap"}, "live.source"),
                      ({"source": 1}, "live.source")):
        with pytest.raises(ConfigError, match=name):
            LiveSettings.from_params({"live": bad})


def test_config_live_yaml_is_the_nodes_defaults():
    """config/live.yaml (what `run --live` passes) and the node's own defaults are one set."""
    from sanm_bringup.common.scenarios import config_dir
    from sanm_common.config import load_params_file
    assert LiveSettings.from_params(load_params_file(config_dir() / "live.yaml")) == LiveSettings.from_params({})


def test_lower_priority_renices_every_thread():
    """A thread started before the call (as DDS's are, before any node) is reniced too."""
    import subprocess
    import sys
    import os
    want = min(19, os.getpriority(os.PRIO_PROCESS, 0) + 3)    # (the tests may run niced already)
    code = ("import os, threading, sys; from sanm_bringup.live.live_view import lower_priority; "
            "box = {}; go = threading.Event(); "
            "t = threading.Thread(target=lambda: (go.wait(5), box.update(n=os.getpriority(os.PRIO_PROCESS, "
            "threading.get_native_id())))); t.start(); "
            f"lower_priority({want}); go.set(); t.join(); "
            "print(box['n'], os.getpriority(os.PRIO_PROCESS, 0))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == [str(want), str(want)], out.stderr[-500:]


def test_servable():
    known = {"sanm_msgs/msg/SystemState", "std_msgs/msg/String"}
    assert servable("/system_state", ["sanm_msgs/msg/SystemState"], known, []) == "sanm_msgs/msg/SystemState"
    assert servable("/x", ["other/msg/T"], known, []) is None
    assert servable("/rosout", ["std_msgs/msg/String"], known, []) is None
    assert servable("/sanm/alive/cable_sim", ["std_msgs/msg/String"], known, []) is None
    assert servable("/system_state", ["sanm_msgs/msg/SystemState"], known, ["/other"]) is None


def _foxglove_server(context):
    import foxglove
    return foxglove.start_server(name="t", host="127.0.0.1", port=0, context=context)


def test_relay_sheds_for_a_client_that_stops_reading_and_not_for_one_that_reads():
    """A real foxglove-sdk server behind the relay, 3000 messages of 1 kB on one channel
    at about 1 MB/s: the client that reads gets every one; the one that stopped reading
    after its subscribe loses the oldest (beyond its backlog of 256 and the socket
    buffers), counted."""
    import foxglove
    import websockets
    ctx = foxglove.Context()
    server = _foxglove_server(ctx)
    ch = foxglove.Channel("/t", message_encoding="cdr",
                          schema=foxglove.Schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data"),
                          context=ctx)
    relay = Relay("127.0.0.1", 0, server.port, backlog=256, sndbuf=8192).start()
    N = 3000
    payload = bytes(1000)

    async def subscribe(ws) -> None:
        assert json.loads(await ws.recv())["op"] == "serverInfo"
        adv = json.loads(await ws.recv())
        cid = adv["channels"][0]["id"]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": cid}]}))

    async def main():
        url = f"ws://127.0.0.1:{relay.port}"
        async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], compression=None,
                                      max_queue=None, ping_interval=None) as reader:
            await subscribe(reader)
            # (the SDK takes handshakes one at a time: connect the second once the first is in)
            lazy_sock = socket.create_connection(("127.0.0.1", relay.port))
            lazy_sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            lazy = await websockets.connect(url, sock=lazy_sock, subprotocols=["foxglove.sdk.v1"],
                                            compression=None, max_queue=1, ping_interval=None)
            await subscribe(lazy)
            deadline = time.monotonic() + 10
            while not ch.has_sinks() and time.monotonic() < deadline:
                await asyncio.sleep(0.01)
            await asyncio.sleep(0.3)                 # both subscriptions are in
            async def read_all():
                got = 0
                while got < N:
                    m = await asyncio.wait_for(reader.recv(), 10)
                    if isinstance(m, bytes) and m[0] == 1:
                        got += 1
                return got
            counting = asyncio.ensure_future(read_all())
            for i in range(N):
                ch.log(payload, log_time=i)
                await asyncio.sleep(0.001)      # ~1 MB/s: the reader reads meanwhile; the lazy one does not
            got = await counting
            await lazy.close()
            return got

    try:
        got = asyncio.run(main())
        time.sleep(0.2)
        stats = sorted(relay.stats(), key=lambda c: c.id)
    finally:
        relay.stop()
        server.stop()
    assert got == N
    assert len(stats) == 2
    assert stats[0].dropped == 0 and stats[0].forwarded == N
    assert stats[1].dropped > 0
    assert stats[1].forwarded + stats[1].dropped <= N


def test_relay_port_in_use_is_an_oserror():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    try:
        with pytest.raises(OSError):
            Relay("127.0.0.1", s.getsockname()[1], 1).start()
    finally:
        s.close()
