"""The live view (issue 26) on a running in-process graph, seen by WebSocket clients
speaking the Foxglove protocol's own subprotocol (the `websockets` package):

* serverInfo and the advertisements: every graph topic, ``cdr`` with its ``ros2msg``
  schema, the very schema the bag of the same run holds;
* a client subscribing /system_state and /quad1/command receives messages whose
  bytes decode (rosbags) to the values the bag holds for the same steps, with the
  bag's log times;
* a second client, connected while the first is, subscribes and never reads: the
  graph runs to its end, and the live view counts what it dropped for that client;
* the run's end is announced, and the server stays up: a client connecting after
  the end is told too;
* by default (``live.source`` taps) the live view reads each topic's live tap: at
  most ``sim.live_tap_rate`` messages a wall second, each the bag's message of its
  step, in order.
"""
from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import threading
import time

import pytest

from sanm_bringup.orchestration.live_process import free_port
from sanm_common.ros_params import overrides

DURATION = 1.5       # [s] simulated
STEPS = int(round(DURATION * 400))
SUBPROTOCOL = "foxglove.sdk.v1"
READ = ("/system_state", "/quad1/command")
LAZY = ("/system_state", "/quad1/odom", "/quad2/odom", "/disturbances")


async def _hello(ws, want: set[str]) -> tuple[dict, dict]:
    """serverInfo, then advertisements until every topic of ``want`` is advertised."""
    info = json.loads(await asyncio.wait_for(ws.recv(), 30))
    channels: dict[str, dict] = {}
    deadline = time.monotonic() + 60
    while not want <= set(channels):
        m = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
        if isinstance(m, str):
            j = json.loads(m)
            if j["op"] == "advertise":
                channels.update({c["topic"]: c for c in j["channels"]})
    return info, channels


async def _subscribe(ws, channels: dict, topics_: tuple[str, ...]) -> dict[int, str]:
    subs = {k: t for k, t in enumerate(topics_, start=1)}
    await ws.send(json.dumps({"op": "subscribe",
                              "subscriptions": [{"id": k, "channelId": channels[t]["id"]} for k, t in subs.items()]}))
    return subs


async def _read_until_end(ws, subs: dict[int, str], out: dict, at_end=None) -> dict[str, list]:
    """Every message data of ``subs``' topics as (log time, bytes), until a second after
    the run's end was announced (``out["end"]`` set then; ``at_end()`` called then)."""
    got: dict[str, list] = {t: [] for t in subs.values()}
    while True:
        try:
            m = await asyncio.wait_for(ws.recv(), 120 if "end" not in out else 1.0)
        except asyncio.TimeoutError:
            break
        if isinstance(m, bytes) and m[0] == 1:
            sid, log_time = struct.unpack_from("<IQ", m, 1)
            got[subs[sid]].append((log_time, m[13:]))
        elif isinstance(m, str) and json.loads(m).get("id") == "sanm.run_end":
            out["end"] = True
            if at_end is not None:
                at_end()
    return got


def _clients(url: str, out: dict, started: threading.Event) -> None:
    import websockets

    async def main():
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL], compression=None, max_queue=None,
                                      ping_interval=None) as ws:
            out["subprotocol"] = ws.subprotocol
            out["info"], out["channels"] = await _hello(ws, {"/system_state", "/quad1/command", "/sanm/markers"})
            subs = await _subscribe(ws, out["channels"], READ)
            # the second client, while the first is connected: subscribes and never reads again
            # (a small receive buffer and a queue of one message: its socket fills at once)
            sock = socket.create_connection(("127.0.0.1", int(url.rsplit(":", 1)[1])))
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            lazy = await websockets.connect(url, sock=sock, subprotocols=[SUBPROTOCOL], compression=None,
                                            max_queue=1, ping_interval=None)
            _, lazy_channels = await _hello(lazy, set(LAZY))
            await _subscribe(lazy, lazy_channels, LAZY)
            started.set()
            got: dict[str, list] = {t: [] for t in READ}
            while True:
                try:      # after the end, what is still on its way (the answers to the last state)
                    m = await asyncio.wait_for(ws.recv(), 120 if "end" not in out else 1.0)
                except asyncio.TimeoutError:
                    if "end" in out:
                        break
                    raise
                if isinstance(m, bytes) and m[0] == 1:               # message data
                    sid, log_time = struct.unpack_from("<IQ", m, 1)
                    got[subs[sid]].append((log_time, m[13:]))
                elif isinstance(m, str) and json.loads(m).get("id") == "sanm.run_end":
                    out["end"] = json.loads(m)
            out["got"] = got
            await lazy.close()
        # after the end: a new client still gets served, and told how the run ended
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL], compression=None,
                                      ping_interval=None) as late:
            out["late_info"], out["late_channels"] = await _hello(late, {"/system_state"})
            while True:
                m = json.loads(await asyncio.wait_for(late.recv(), 30))
                if m.get("id") == "sanm.run_end":
                    out["late_end"] = m
                    break

    try:
        asyncio.run(main())
    except BaseException as exc:     # the test reports it
        out["error"] = repr(exc)
        started.set()


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_bringup.orchestration.inprocess import add_graph
    from sanm_bringup.live.live_view_node import LiveViewNode
    from sanm_bringup.common.scenarios import scenario_params

    bag = tmp_path_factory.mktemp("live") / "bag"
    params = scenario_params("group_b")
    params["sim"]["duration"] = DURATION
    params["recorder"]["exclude_regex"] = ""     # every topic in the bag: each served one is compared
    out: dict = {}
    with InProcessGraph(executor="events") as g:
        # every message of the topics themselves (live.source topics): the lossless path
        lv = g.add(LiveViewNode, parameter_overrides=overrides(
            {"live": {"port": 0, "backlog": 1024, "sndbuf": 8192, "source": "topics"}}))
        # the plant waits for one more /system_state subscriber: the live view's, made
        # once the first client subscribed
        nodes = add_graph(g, params, bag, more_subscribers=1)
        started = threading.Event()
        th = threading.Thread(target=_clients, args=(lv.view.url, out, started), daemon=True)
        th.start()
        g.spin_here_until(lambda: not th.is_alive(), timeout=300)
        nodes["recorder"].finish()
        out["stats"] = sorted(lv.view.client_stats(), key=lambda c: c.id)
        out["plant"] = (nodes["plant"].done, nodes["plant"].failed, nodes["plant"].k, nodes["plant"].message)
        out["received"] = dict(lv.view.received)
    out["bag"] = bag
    assert "error" not in out, out["error"]
    return out


def _bag(bag):
    """topic -> [(log time, decoded message)], and topic -> schema data of the bag's .mcap."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    msgs: dict[str, list] = {}
    with AnyReader([bag], default_typestore=typestore()) as r:
        for c, t, raw in r.messages():
            msgs.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype)))
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        summary = make_reader(fh).get_summary()
    schemas = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    return msgs, schemas


@pytest.mark.slow
def test_server_info_and_advertisements_carry_the_bags_schemas(live_run):
    from sanm_common.topics import graph_topic_types
    assert live_run["subprotocol"] == SUBPROTOCOL
    info = live_run["info"]
    assert info["op"] == "serverInfo" and "time" in info["capabilities"] and info["supportedEncodings"] == ["cdr"]
    channels = live_run["channels"]
    _, schemas = _bag(live_run["bag"])
    for topic, ros_type in graph_topic_types(3).items():
        if topic not in channels:
            continue                      # advertised as it was discovered: the first ones are enough here
        c = channels[topic]
        assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", ros_type), topic
        assert c["schema"].encode() == schemas[topic].data, topic
        assert schemas[topic].encoding == "ros2msg"
    assert {"/system_state", "/quad1/command", "/sanm/markers"} <= set(channels)


@pytest.mark.slow
def test_received_bytes_decode_to_what_the_bag_holds(live_run):
    from sanm_common.typestore import typestore
    ts = typestore()
    done, failed, k, message = live_run["plant"]
    assert done and not failed and k == STEPS, message
    bag, _ = _bag(live_run["bag"])
    for topic in READ:
        ros_type = live_run["channels"][topic]["schemaName"]
        by_step = {m.step: (t, bytes(ts.serialize_cdr(m, ros_type))) for t, m in bag[topic]}
        got = live_run["got"][topic]
        steps = []
        for log_time, data in got:
            m = ts.deserialize_cdr(data, ros_type)
            assert m.step in by_step, (topic, m.step)
            t, canonical = by_step[m.step]
            assert bytes(ts.serialize_cdr(m, ros_type)) == canonical, (topic, m.step)
            assert log_time == t, (topic, m.step)
            steps.append(m.step)
        # from its subscription on the reader lost nothing, up to the last step
        assert steps == list(range(steps[0], steps[-1] + 1)), topic
        assert steps[-1] == max(by_step), topic
    # the plant waited for the live view's /system_state reader: every state from step 0
    states = [ts.deserialize_cdr(d, "sanm_msgs/msg/SystemState").step for _, d in live_run["got"]["/system_state"]]
    assert states[0] == 0 and len(states) >= STEPS + 1


@pytest.mark.slow
def test_a_client_that_never_reads_has_its_drops_counted_and_the_graph_goes_on(live_run):
    done, failed, k, message = live_run["plant"]
    assert done and not failed and k == STEPS, message        # the run went to its end
    reader, lazy = live_run["stats"][:2]
    assert reader.dropped == 0
    assert reader.forwarded >= STEPS + 1
    # it got at most what was sent to it; the rest was dropped for it, counted
    offered = sum(live_run["received"][t] for t in LAZY)
    assert lazy.dropped > 0
    assert lazy.forwarded + lazy.dropped <= offered


@pytest.mark.slow
def test_the_end_is_announced_and_the_server_stays_up(live_run):
    assert live_run["end"]["message"].startswith("run completed: completed ")
    assert live_run["end"]["level"] == 0
    assert live_run["late_info"]["op"] == "serverInfo"
    assert "/system_state" in live_run["late_channels"]
    assert live_run["late_end"]["message"] == live_run["end"]["message"]


def test_run_print_shows_the_live_view_command():
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "sanm_bringup.run", "group_a", "--live", "--live-port", "9999",
                        "--print"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-2:] == [
        "# live_view", 'ros2 run sanm_bringup live_view --ros-args --params-file "$SANM_ROOT"/config/live.yaml '
                       "-p live.host:=127.0.0.1 -p live.port:=9999"]


@pytest.mark.slow
def test_run_live_serves_the_run_and_its_end_until_ctrl_c(tmp_path):
    """`python -m sanm_bringup.run <scenario> --live` as the README and docs/usage.md have it: the live view
    serves before the run starts, announces its end, and keeps serving until SIGINT."""
    import signal
    import subprocess
    import sys

    import websockets
    port = free_port()
    p = subprocess.Popen([sys.executable, "-m", "sanm_bringup.run", "group_a", "--duration", "0.5", "--live",
                          "--live-port", str(port), "--bag", str(tmp_path / "bag"), "--logs", str(tmp_path / "logs")],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    out: list[str] = []
    try:
        line = p.stdout.readline()
        assert line.startswith(f"live view: ws://127.0.0.1:{port} "), line

        async def client():
            async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
                info, channels = await _hello(ws, {"/system_state"})
                while True:
                    m = await asyncio.wait_for(ws.recv(), 300)
                    if isinstance(m, str) and json.loads(m).get("id") == "sanm.run_end":
                        return info, channels, json.loads(m)
        info, channels, end = asyncio.run(client())
        while True:
            line = p.stdout.readline()
            out.append(line)
            if not line or line.startswith("live view: still serving"):
                break
        # still up after the end: a new client is served
        info2, _ = asyncio.run(_connect_once(port))
    finally:
        os.killpg(p.pid, signal.SIGINT)
        rest, _ = p.communicate(timeout=60)
    assert p.returncode == 0, "".join(out) + rest
    assert info["op"] == info2["op"] == "serverInfo"
    assert end["message"].startswith("run completed: completed 200 steps")
    assert any(ln.startswith("completed: completed 200 steps") for ln in out), out
    assert (tmp_path / "bag" / "metadata.yaml").is_file()


async def _connect_once(port: int):
    import websockets
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
        return await _hello(ws, set())


@pytest.mark.slow
def test_max_rate_forwards_the_newest_messages_only(tmp_path):
    """live.max_rate: a capped topic's newest message at most that often - fewer than the
    steps, in order, each the bag's message of its step."""
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_bringup.orchestration.inprocess import add_graph
    from sanm_bringup.live.live_view_node import LiveViewNode
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common.typestore import typestore
    import websockets

    params = scenario_params("group_a")
    params["sim"]["duration"] = 1.0
    out: dict = {}

    def client(url):
        async def main():
            async with websockets.connect(url, subprotocols=[SUBPROTOCOL], compression=None, max_queue=None) as ws:
                _, channels = await _hello(ws, {"/system_state"})
                subs = await _subscribe(ws, channels, ("/system_state",))
                got = await _read_until_end(ws, subs, out)
                out["got"] = [data for _t, data in got["/system_state"]], subs
        try:
            asyncio.run(main())
        except BaseException as exc:
            out["error"] = repr(exc)

    with InProcessGraph(executor="events") as g:
        lv = g.add(LiveViewNode, parameter_overrides=overrides({"live": {"port": 0, "max_rate": 20.0,
                                                                         "source": "topics"}}))
        nodes = add_graph(g, params, tmp_path / "bag", more_subscribers=1)
        th = threading.Thread(target=client, args=(lv.view.url,), daemon=True)
        th.start()
        g.spin_here_until(lambda: not th.is_alive(), timeout=300)
        nodes["recorder"].finish()
    assert "error" not in out, out["error"]
    ts = typestore()
    bag, _ = _bag(tmp_path / "bag")
    by_step = {m.step: bytes(ts.serialize_cdr(m, "sanm_msgs/msg/SystemState")) for _, m in bag["/system_state"]}
    got = [ts.deserialize_cdr(d, "sanm_msgs/msg/SystemState") for d in out["got"][0]]
    steps = [m.step for m in got]
    assert 1 <= len(steps) < len(by_step)
    assert steps == sorted(set(steps))
    for m in got:
        assert bytes(ts.serialize_cdr(m, "sanm_msgs/msg/SystemState")) == by_step[m.step]


@pytest.mark.slow
def test_by_default_the_view_reads_the_taps_at_their_rate(tmp_path):
    """live.source taps (the shipped default): /system_state and /quad1/command come from
    their /_live taps - at most sim.live_tap_rate a wall second, in order, each the bag's
    message of its step with the bag's log time. A real-time run, so that the wall time
    (and with it the taps' count) does not depend on the machine's speed."""
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_bringup.orchestration.inprocess import add_graph
    from sanm_bringup.live.live_view_node import LiveViewNode
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common import live_tap
    from sanm_common.typestore import typestore
    import websockets

    params = scenario_params("group_a")
    params["sim"]["duration"], params["sim"]["mode"] = 3.0, "realtime"
    params["recorder"]["exclude_regex"] = ""
    rate = params["sim"]["live_tap_rate"]
    out: dict = {}

    def client(url):
        async def main():
            async with websockets.connect(url, subprotocols=[SUBPROTOCOL], compression=None, max_queue=None) as ws:
                _, channels = await _hello(ws, set(READ))
                subs = await _subscribe(ws, channels, READ)

                def snapshot():       # what the view reads, while this client still subscribes
                    out["read"] = {t: r for t, (r, _sub, _f) in list(lv.subs.items())}
                got = await _read_until_end(ws, subs, out, snapshot)
                out["got"] = got
        try:
            asyncio.run(main())
        except BaseException as exc:
            out["error"] = repr(exc)

    t0 = time.monotonic()
    with InProcessGraph(executor="events") as g:
        lv = g.add(LiveViewNode, parameter_overrides=overrides({"live": {"port": 0}}))
        nodes = add_graph(g, params, tmp_path / "bag")
        th = threading.Thread(target=client, args=(lv.view.url,), daemon=True)
        th.start()
        g.spin_here_until(lambda: not th.is_alive(), timeout=300)
        wall = time.monotonic() - t0
        nodes["recorder"].finish()
        done = nodes["plant"].done and not nodes["plant"].failed
    assert "error" not in out, out["error"]
    assert done and out.get("end")
    assert all(out["read"].get(t) == live_tap.tap_topic(t) for t in READ), out["read"]
    ts = typestore()
    bag, _ = _bag(tmp_path / "bag")
    assert not any(t.startswith(live_tap.PREFIX) for t in bag)         # hidden: not recorded
    for topic in READ:
        ros_type = {"/system_state": "sanm_msgs/msg/SystemState", "/quad1/command": "sanm_msgs/msg/QuadrotorCommand"}[topic]
        by_step = {m.step: (t, bytes(ts.serialize_cdr(m, ros_type))) for t, m in bag[topic]}
        got = [(t, ts.deserialize_cdr(d, ros_type)) for t, d in out["got"][topic]]
        steps = [m.step for _, m in got]
        assert 5 <= len(steps) <= rate * wall + 1, (topic, len(steps), wall)
        assert len(steps) < len(by_step) / 5
        assert steps == sorted(set(steps)), topic
        for t, m in got:
            assert (t, bytes(ts.serialize_cdr(m, ros_type))) == by_step[m.step], (topic, m.step)
