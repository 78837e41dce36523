"""BagWriter (sanm_bringup.bags.fast_bag) writes the same bytes as rosbags' Writer,
with zstd chunk compression (its default: rosbags' CompressionMode.STORAGE) and
without (``compress=False``).

Both writers replay the same script: several connections (one of them added
mid-stream), random payload sizes (about 6 MiB, so several 1 MiB chunks and one
message bigger than a chunk), and timestamps that mostly increase but are
sometimes equal and sometimes go backwards. The script also makes a few calls
that BagWriter passes on to rosbags (a copy of a Connection, bytearray and
memoryview payloads). The bags must be byte identical. They must also read back
intact with rosbags' AnyReader and with the mcap library (Foxglove's reader),
and a compressed bag's chunks must say zstd. The errors must be rosbags' own, and
the version guard must fall back to plain rosbags.
"""
from __future__ import annotations

import random
from pathlib import Path

import pytest
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from sanm_bringup.bags import fast_bag
from sanm_bringup.bags.fast_bag import BagWriter
from sanm_common.typestore import typestore

N = 3000
CUSTOM = {"sanm.project": "sanm-transport", "sanm.scenario": "unit", "sanm.parameters": "a: 1\nb: [2, 3]\n"}
QOS = [Qos(history=QosHistory.KEEP_LAST, depth=100, reliability=QosReliability.RELIABLE,
           durability=QosDurability.VOLATILE, deadline=QosTime(0, 0), lifespan=QosTime(0, 0),
           liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=QosTime(0, 0),
           avoid_ros_namespace_conventions=False)]
CONNS = {"/clock": ("rosgraph_msgs/msg/Clock", {}),
         "/chatter": ("std_msgs/msg/String", {"offered_qos_profiles": QOS}),
         "/run_status": ("sanm_msgs/msg/RunStatus", {})}


@pytest.fixture(scope="module")
def ts():
    return typestore()


def _script(ts):
    """The ops replayed on both writers, and the messages they write in write order.

    Each op is ("conn", topic) or ("msg", topic, t, data, how)."""
    T = ts.types
    rng = random.Random(20250611)
    ops = [("conn", "/clock"), ("conn", "/chatter")]
    expected = []  # (topic, t, data, value) in write order
    t = 1_700_000_000_000_000_000
    for k in range(N):
        if k == N // 3:
            ops.append(("conn", "/run_status"))  # schema + channel records land mid-chunk
        r = rng.random()
        if r < 0.05:
            pass  # same timestamp as the previous message
        elif r < 0.10:
            t -= rng.randrange(1, 50_000_000)  # backwards
        else:
            t += rng.randrange(1, 2_500_000)
        topics = ["/clock", "/chatter"] + (["/run_status"] if k >= N // 3 else [])
        topic = rng.choice(topics)
        sec, nsec = divmod(t, 1_000_000_000)
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        if topic == "/clock":
            value = (sec, nsec)
            msg = T["rosgraph_msgs/msg/Clock"](clock=stamp)
        elif topic == "/chatter":
            n = 1_500_000 if k == N // 2 else (rng.randrange(100_000, 400_000) if rng.random() < 0.02
                                                  else rng.randrange(0, 3000))
            value = rng.randbytes((n + 1) // 2).hex()[:n]
            msg = T["std_msgs/msg/String"](data=value)
        else:
            value = k
            msg = T["sanm_msgs/msg/RunStatus"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="w" * rng.randrange(0, 40)),
                step=k, state=1, scenario="unit", controller="sanm", sim_time=k * 0.0025, duration=10.0,
                real_time_factor=1.0, min_tension=float(k), slack_seen=False, slack_episodes=0, slack_time=0.0, max_impulse=0.0, rejected_commands=0,
                message="m" * rng.randrange(0, 500))
        data = bytes(ts.serialize_cdr(msg, CONNS[topic][0]))
        how = rng.choices(["plain", "copy", "bytearray", "memoryview"], [0.97, 0.01, 0.01, 0.01])[0]
        ops.append(("msg", topic, t, data, how))
        expected.append((topic, t, data, value))
    return ops, expected


def _replay(writer, ops, ts) -> None:
    for key, value in CUSTOM.items():
        writer.set_custom_data(key, value)
    writer.open()
    conns = {}
    for op in ops:
        if op[0] == "conn":
            msgtype, kwargs = CONNS[op[1]]
            conns[op[1]] = writer.add_connection(op[1], msgtype, typestore=ts, serialization_format="cdr",
                                                 **kwargs)
            continue
        _, topic, t, data, how = op
        conn = conns[topic]
        if how == "copy":
            conn = conn._replace()  # equal, not identical: rosbags accepts it
        elif how == "bytearray":
            data = bytearray(data)
        elif how == "memoryview":
            data = memoryview(data)
        writer.write(conn, t, data)
    writer.close()


def _files(bag: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(bag.iterdir())}


def rosbags_writer(path, compress: bool) -> Writer:
    """rosbags' own Writer as BagWriter(path, compress) wraps it."""
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    return w


@pytest.fixture(scope="module", params=[True, False], ids=["zstd", "uncompressed"])
def bags(ts, tmp_path_factory, request):
    """(ops, expected, plain bag, fast bag, Writer.write calls made by BagWriter), with
    chunk compression and without."""
    compress = request.param
    ops, expected = _script(ts)
    root = tmp_path_factory.mktemp("fast_bag")
    plain, fast = root / "plain" / "bag", root / "fast" / "bag"
    _replay(rosbags_writer(plain, compress), ops, ts)

    calls = []
    orig = Writer.write
    mp = pytest.MonkeyPatch()
    mp.setattr(Writer, "write", lambda self, *a: (calls.append(1), orig(self, *a))[1])
    try:
        bw = BagWriter(fast) if compress else BagWriter(fast, compress=False)   # (compressed by default)
        assert bw.fast
        _replay(bw, ops, ts)
    finally:
        mp.undo()
    return ops, expected, plain, fast, len(calls), compress


def test_byte_identical_to_rosbags(bags):
    ops, _, plain, fast, calls, _ = bags
    a, b = _files(plain), _files(fast)
    assert sorted(a) == sorted(b) == ["bag.mcap", "metadata.yaml"]
    assert a["metadata.yaml"] == b["metadata.yaml"]
    assert a["bag.mcap"] == b["bag.mcap"]
    # The fast path really was used: only the deliberately odd calls went to Writer.write.
    assert calls == sum(1 for op in ops if op[0] == "msg" and op[4] != "plain") > 0


def test_reads_back_with_anyreader(bags, ts):
    from rosbags.highlevel import AnyReader
    from sanm_bringup.bags.bagio import custom_data

    _, expected, _, fast, _, compress = bags
    with AnyReader([fast], default_typestore=ts) as reader:
        assert reader.message_count == N
        got = [(c.topic, t, raw) for c, t, raw in reader.messages()]
        assert custom_data(reader) == CUSTOM
        conn = next(c for c in reader.connections if c.topic == "/chatter")
        assert conn.ext.offered_qos_profiles == QOS
    # AnyReader yields in timestamp order; ties keep write order.
    assert got == [(topic, t, data) for topic, t, data, _ in sorted(expected, key=lambda e: e[1])]


def test_reads_back_with_mcap(bags):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, expected, _, fast, _, compress = bags
    with (fast / "bag.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) >= 4  # several 1 MiB chunk boundaries crossed
        assert {c.compression for c in summary.chunk_indexes} == {"zstd" if compress else ""}
        if compress:     # (the payloads are hex strings: about half their bytes are redundant)
            assert sum(c.compressed_size for c in summary.chunk_indexes) < \
                0.7 * sum(c.uncompressed_size for c in summary.chunk_indexes)
        assert summary.statistics.message_count == N
        got = list(reader.iter_decoded_messages(log_time_order=False))  # file order = write order
    assert len(got) == N
    for (schema, channel, message, decoded), (topic, t, data, value) in zip(got, expected):
        assert (channel.topic, message.log_time, message.publish_time, message.sequence) == (topic, t, t, 0)
        assert message.data == data
        assert schema.name == CONNS[topic][0]
        if topic == "/clock":
            assert (decoded.clock.sec, decoded.clock.nanosec) == value
        elif topic == "/chatter":
            assert decoded.data == value
        else:
            assert decoded.step == value


def test_unknown_connection_and_closed_bag_raise(tmp_path, ts):
    bw = BagWriter(tmp_path / "bag")
    with pytest.raises(WriterError):
        bw.write(None, 1, b"")  # not open
    bw.open()
    conn = bw.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
    other = BagWriter(tmp_path / "other")
    other.open()
    foreign = other.add_connection("/foreign", "std_msgs/msg/String", typestore=ts)
    data = bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    with pytest.raises(WriterError, match="unknown connection"):
        bw.write(foreign, 1, data)
    with pytest.raises(WriterError, match="unknown connection"):
        bw.write(conn._replace(id=7), 1, data)
    bw.write(conn, 5, data)
    bw.close()
    other.close()
    with pytest.raises(WriterError):
        bw.write(conn, 6, data)

    from rosbags.highlevel import AnyReader
    with AnyReader([tmp_path / "bag"], default_typestore=ts) as reader:
        assert [(c.topic, t, raw) for c, t, raw in reader.messages()] == [("/chatter", 5, data)]


def test_version_mismatch_falls_back_to_rosbags(bags, ts, tmp_path, monkeypatch):
    ops, _, plain, _, _, compress = bags
    monkeypatch.setattr(fast_bag, "_installed_version", lambda: "0.12.0")
    calls = []
    orig = Writer.write
    monkeypatch.setattr(Writer, "write", lambda self, *a: (calls.append(1), orig(self, *a))[1])
    bw = BagWriter(tmp_path / "bag", compress=compress)  # same directory name as the reference bag
    assert not bw.fast
    _replay(bw, ops, ts)
    assert len(calls) == N  # every message went through rosbags' Writer.write
    assert _files(tmp_path / "bag") == _files(plain)
