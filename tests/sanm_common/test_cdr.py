"""sanm_common.cdr: fixed layouts are byte-identical to rosbags and rclpy.

Every message type the graph publishes, with random contents, for n = 3 and
n = 12 vehicles: the template is rosbags' (and rclpy's) serialization; writing
every leaf into a buffer of another prototype of the same shape reproduces
the bytes; reading every leaf from rosbags', rclpy's and DDS-padded bytes
gives the message's values; bytes of another shape never match; an empty
float64[] sequence is refused.

What rclpy's bytes differ in (measured with rmw_fastrtps_cpp):
``rclpy.serialization.serialize_message`` returns as many bytes as rosbags
(no trailing padding), equal except in the alignment padding bytes, which Fast
CDR leaves uninitialized (stale heap bytes, e.g. b"lpy") where rosbags writes
zeros: the comparison is on ``Layout.data_mask``. Bytes received from another
process over DDS are zero-padded to a multiple of 4 (encapsulation options
stay 00 00): emulated by ``pad4``.
"""
from __future__ import annotations

import copy
import importlib
import re
import struct
import zlib
from functools import lru_cache

import numpy as np
import pytest
from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError

from sanm_common.cdr import Layout
from sanm_common.typestore import typestore

TYPES = [
    "rosgraph_msgs/msg/Clock",
    "sanm_msgs/msg/SystemState",
    "sanm_msgs/msg/Disturbances",
    "sanm_msgs/msg/PayloadWrenchCommand",
    "sanm_msgs/msg/SanmDiagnostics",
    "sanm_msgs/msg/CableSetpoints",
    "sanm_msgs/msg/CableSetpoint",
    "sanm_msgs/msg/VehicleSetpoint",
    "sanm_msgs/msg/QuadrotorCommand",
    "sanm_msgs/msg/RunStatus",
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/WrenchStamped",
    "visualization_msgs/msg/MarkerArray",
]
NS = (3, 12)
NEURONS = {3: 5, 12: 9}          # l of SanmDiagnostics (float64[] of length 3 l)
CASES = [(name, n) for name in TYPES for n in NS]
IDS = [f"{name.rsplit('/', 1)[1]}-n{n}" for name, n in CASES]

INT_RANGE = {k: (-(1 << (b - 1)), (1 << (b - 1)) - 1) for k, b in
             [("int8", 8), ("byte", 8), ("int16", 16), ("int32", 32), ("int64", 64)]}
INT_RANGE.update({k: (0, (1 << b) - 1) for k, b in
                  [("uint8", 8), ("char", 8), ("uint16", 16), ("uint32", 32), ("uint64", 64)]})
NP_DTYPE = {"float64": np.float64, "float32": np.float32, "bool": np.bool_, "int8": np.int8,
            "byte": np.int8, "uint8": np.uint8, "char": np.uint8, "int16": np.int16,
            "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
            "uint64": np.uint64}
ALPHABET = list("abcxyz_/ 019") + ["é", "π", "→"]       # multi-byte UTF-8 too
SMALL_SEQ = {"points", "colors", "uv_coordinates"}      # Marker's own sequences


def ts():
    return typestore()


# ----------------------------------------------------------------- messages
class Gen:
    """Random rosbags messages of a given shape family (n vehicles)."""

    def __init__(self, n: int, seed: int):
        self.n = n
        self.rng = np.random.default_rng(seed)

    def message(self, name: str):
        kw = {f: self.value(desc, f) for f, desc in ts().fielddefs[name][1]}
        return ts().types[name](**kw)

    def value(self, desc, field: str):
        nt, args = desc
        if nt == Nodetype.NAME:
            return self.message(args)
        if nt == Nodetype.BASE:
            return self.base(args[0])
        sub, length = args
        if nt == Nodetype.SEQUENCE:
            if sub[0] == Nodetype.NAME:
                length = int(self.rng.integers(0, 5)) if field in SMALL_SEQ else self.n
            elif sub[1][0] == "float64":
                length = 3 * NEURONS[self.n]
            else:
                length = int(self.rng.integers(0, 8))          # uint8[] data, incl. empty
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            return np.array([self.base(sub[1][0]) for _ in range(length)],
                            dtype=NP_DTYPE[sub[1][0]]).reshape(length)
        return [self.value(sub, field) for _ in range(length)]

    def base(self, kind: str):
        rng = self.rng
        if kind == "float64":
            if rng.integers(8) == 0:
                return float(rng.choice([0.0, -0.0, np.inf, -np.inf, 5e-324, -1.79e308]))
            return float(rng.standard_normal() * 10.0 ** rng.uniform(-300, 300))
        if kind == "float32":
            return float(np.float32(rng.standard_normal() * 10.0 ** rng.uniform(-30, 30)))
        if kind == "bool":
            return bool(rng.integers(2))
        if kind == "string":
            if rng.integers(4) == 0:
                return ""
            return "".join(rng.choice(ALPHABET, size=int(rng.integers(1, 12))))
        lo, hi = INT_RANGE[kind]
        if rng.integers(6) == 0:
            return hi if rng.integers(2) else lo
        return int(rng.integers(lo, hi, endpoint=True, dtype=np.int64 if lo < 0 else np.uint64))


def zeros_like(name: str, obj):
    """A message of the same shape as ``obj``: zeros, and strings of the same byte length."""
    kw = {}
    for f, (nt, args) in ts().fielddefs[name][1]:
        v = getattr(obj, f)
        if nt == Nodetype.NAME:
            v = zeros_like(args, v)
        elif nt == Nodetype.BASE:
            v = "-" * len(v.encode()) if args[0] == "string" else type(v)(0)
        elif args[0][0] == Nodetype.NAME:
            v = [zeros_like(args[0][1], e) for e in v]
        elif args[0][1][0] == "string":
            v = ["-" * len(e.encode()) for e in v]
        else:
            v = np.zeros_like(v)
        kw[f] = v
    return ts().types[name](**kw)


def to_rclpy(name: str, obj):
    """The equivalent rclpy message of a rosbags message (field by field)."""
    pkg, _, cls = name.split("/")
    msg = getattr(importlib.import_module(f"{pkg}.msg"), cls)()
    for f, (nt, args) in ts().fielddefs[name][1]:
        v = getattr(obj, f)
        if nt == Nodetype.NAME:
            v = to_rclpy(args, v)
        elif nt != Nodetype.BASE:
            if args[0][0] == Nodetype.NAME:
                v = [to_rclpy(args[0][1], e) for e in v]
            elif args[0][1][0] == "string":
                v = list(v)
            else:
                v = v.tolist()
        setattr(msg, f, v)
    return msg


_PATH = re.compile(r"(\w+)|\[(\d+)\]|\.")


def get(obj, path: str):
    for m in _PATH.finditer(path):
        if m.group(1):
            obj = getattr(obj, m.group(1))
        elif m.group(2):
            obj = obj[int(m.group(2))]
    return obj


def set_path(obj, path: str, value) -> None:
    head, _, last = path.rpartition(".")
    setattr(get(obj, head) if head else obj, last, value)


def pad4(raw: bytes) -> bytes:
    return raw + b"\0" * (-len(raw) % 4)


def f64(x) -> bytes:
    return np.asarray(x, dtype="<f8").tobytes()


@lru_cache(maxsize=None)
def case(name: str, n: int):
    """(rosbags message, its rosbags bytes, the rclpy message, its rclpy bytes)."""
    from rclpy.serialization import serialize_message
    msg = Gen(n, zlib.crc32(f"{name}/{n}".encode())).message(name)
    raw = bytes(ts().serialize_cdr(msg, name))
    rmsg = to_rclpy(name, msg)
    return msg, raw, rmsg, bytes(serialize_message(rmsg))


def expected_flat(msg, leaves) -> list:
    out: list = []
    for leaf in leaves:
        v = get(msg, leaf.path)
        out.extend(v.tolist() if leaf.array else [v])
    return out


def assert_same_values(got, want, leaves):
    kinds = [leaf.kind for leaf in leaves for _ in range(leaf.count if leaf.array else 1)]
    assert len(got) == len(want) == len(kinds)
    for g, w, k in zip(got, want, kinds):
        if k.startswith("float"):
            assert f64(g) == f64(w)
        else:
            assert g == w and type(g) is type(w)


# -------------------------------------------------------------------- tests
@pytest.mark.parametrize("name,n", CASES, ids=IDS)
def test_template_is_rosbags_and_rclpy_bytes(name, n):
    from rclpy.serialization import deserialize_message
    msg, raw, rmsg, rraw = case(name, n)
    layout = Layout.of(name, msg)
    assert layout.template == raw
    assert layout.size == len(raw)
    # rclpy's serialize_message: same length (no trailing padding), same bytes
    # except the alignment padding (uninitialized in rclpy's, zeros in rosbags')
    assert len(rraw) == len(raw)
    mask = layout.data_mask
    assert mask.shape == (len(raw),) and mask[:4].all()
    assert np.array_equal(np.frombuffer(rraw, np.uint8)[mask], np.frombuffer(raw, np.uint8)[mask])
    assert not np.frombuffer(raw, np.uint8)[~mask].any()          # rosbags: zero padding
    # ... and rclpy reads rosbags' bytes as the same message
    assert deserialize_message(raw, type(rmsg)) == rmsg
    # an rclpy prototype gives the same layout
    assert Layout.of(name, rmsg).template == raw
    # every float64 sits at 4 + 8 m
    assert all((leaf.offset - 4) % 8 == 0 for leaf in layout.leaves if leaf.kind == "float64")


@pytest.mark.parametrize("name,n", CASES, ids=IDS)
def test_writing_every_leaf_reproduces_the_bytes(name, n):
    msg, raw, _rmsg, _rraw = case(name, n)
    layout = Layout.of(name, msg)
    zero = Layout.of(name, zeros_like(name, msg))
    assert zero.size == layout.size and zero.prefixes == layout.prefixes
    assert zero.template != raw or not any(leaf.kind != "string" for leaf in layout.leaves)
    strings = [leaf for leaf in zero.leaves if leaf.kind == "string"]
    floats = [leaf for leaf in zero.leaves if leaf.kind == "float64"]
    others = [leaf for leaf in zero.leaves if leaf.kind not in ("string", "float64")]
    nonstr = [leaf for leaf in zero.leaves if leaf.kind != "string"]

    # a) float64 leaves through Floats, the rest through Scalars
    buf = zero.new_buffer()
    for leaf in strings:                                    # strings first: Scalars must not clobber them
        zero.set_string(buf, leaf.path, get(msg, leaf.path))
    if floats:
        acc = zero.floats(**{leaf.path: leaf.path for leaf in floats})
        acc.write_all(buf, {leaf.path: get(msg, leaf.path) for leaf in floats})
    if others:
        zero.scalars(*[leaf.path for leaf in others]).write(buf, *expected_flat(msg, others))
    assert bytes(buf) == raw

    # b) every non-string leaf through one Scalars (float64 too), in reverse order
    buf = zero.new_buffer()
    for leaf in strings:
        zero.set_string(buf, leaf.path, get(msg, leaf.path))
    rev = nonstr[::-1]
    zero.scalars(*[leaf.path for leaf in rev]).write(buf, *expected_flat(msg, rev))
    assert bytes(buf) == raw

    # c) Floats.write field by field (no one-go scatter)
    if floats:
        buf = bytearray(raw)
        acc = zero.floats(**{f"f{i}": leaf.path for i, leaf in enumerate(floats)})
        acc.write_flat(buf, np.zeros(acc.index.size))
        assert np.all(acc.read_flat(buf) == 0)
        acc.write(buf, **{f"f{i}": get(msg, leaf.path) for i, leaf in enumerate(floats)})
        assert bytes(buf) == raw


@pytest.mark.parametrize("name,n", CASES, ids=IDS)
def test_reading_every_leaf(name, n):
    msg, raw, _rmsg, rraw = case(name, n)
    layout = Layout.of(name, msg)
    floats = [leaf for leaf in layout.leaves if leaf.kind == "float64"]
    nonstr = [leaf for leaf in layout.leaves if leaf.kind != "string"]
    want = expected_flat(msg, nonstr)
    junk = np.frombuffer(raw, np.uint8).copy()
    junk[~layout.data_mask] = 0xA5                              # garbage in every pad byte
    for data in (raw, rraw, pad4(raw), raw + b"\xff\xff\xff", junk.tobytes(),
                 bytearray(raw), memoryview(raw)):
        assert layout.matches(data)
        if floats:
            got = layout.floats(**{leaf.path: leaf.path for leaf in floats}).read(data)
            for leaf in floats:
                assert f64(got[leaf.path]) == f64(get(msg, leaf.path)), leaf.path
                assert got[leaf.path].shape == ((leaf.count,) if leaf.array else ())
        if nonstr:
            assert_same_values(layout.scalars(*[leaf.path for leaf in nonstr]).read(data),
                               want, nonstr)
        rec = np.frombuffer(data, layout.dtype, count=1)[0]
        for leaf in layout.leaves:
            v = get(msg, leaf.path)
            if leaf.kind == "string":
                assert layout.string(data, leaf.path) == v
                assert rec[leaf.path] == v.encode()
            elif leaf.kind.startswith("float"):
                assert f64(rec[leaf.path]) == f64(v), leaf.path
            else:
                assert np.array_equal(rec[leaf.path], v), leaf.path


@pytest.mark.parametrize("name,n", CASES, ids=IDS)
def test_other_shapes_do_not_match(name, n):
    msg, raw, _rmsg, _rraw = case(name, n)
    layout = Layout.of(name, msg)
    bad = [raw[:-1], raw[:4], b"", raw + b"\0" * 4,
           bytes(ts().serialize_cdr(msg, name, little_endian=False))]
    for i, (_path, off, value) in enumerate(layout.prefixes):   # any one prefix changed
        corrupt = bytearray(raw)
        struct.pack_into("<I", corrupt, off, value + 1 + i % 2)
        bad.append(bytes(corrupt))
    for data in bad:
        assert not layout.matches(data)
    with pytest.raises(ValueError, match="little-endian"):
        Layout.for_bytes(name, bad[4])                      # big-endian CDR: rosbags reads it, we do not

    others = []
    other_n = case(name, NS[1 - NS.index(n)])[0]
    others.append(other_n)
    strings = [leaf.path for leaf in layout.leaves if leaf.kind == "string"]
    if strings:                                             # e.g. frame_id one character longer
        longer = copy.deepcopy(msg)
        set_path(longer, strings[0], get(msg, strings[0]) + "é")
        others.append(longer)
    changed = 0
    for other in others:
        oraw = bytes(ts().serialize_cdr(other, name))
        got = Layout.for_bytes(name, pad4(oraw))
        assert got.matches(oraw) and got.size == len(oraw)     # (template: first bytes of the shape)
        if Layout.of(name, other).prefixes != layout.prefixes:
            changed += 1
            assert not layout.matches(oraw) and not layout.matches(pad4(oraw))
            assert got.prefixes != layout.prefixes      # (the size may be equal: padding absorbs it)
        for leaf in got.leaves:
            if leaf.kind == "float64":
                assert f64(got.floats(v=leaf.path).read(oraw)["v"]) == f64(get(other, leaf.path))
            elif leaf.kind == "string":
                assert got.string(oraw, leaf.path) == get(other, leaf.path)
    assert changed >= 1 or not layout.prefixes


def test_for_bytes_caches_and_rejects_garbage():
    name = "sanm_msgs/msg/SystemState"
    msg, raw, _rmsg, _rraw = case(name, 3)
    a = Layout.for_bytes(name, raw)
    same_shape = bytes(ts().serialize_cdr(zeros_like(name, msg), name))
    assert Layout.for_bytes(name, same_shape) is a
    assert Layout.for_bytes(name, pad4(raw)) is a
    with pytest.raises((SerdeError, ValueError)):
        Layout.for_bytes(name, b"\x00\x01\x00\x00" + b"\xff" * 40)
    with pytest.raises((SerdeError, ValueError)):
        Layout.for_bytes(name, raw[:-9])


def test_empty_float64_sequence_is_refused():
    from rclpy.serialization import serialize_message
    name = "sanm_msgs/msg/SanmDiagnostics"
    msg = copy.deepcopy(case(name, 3)[0])
    msg.h_x = np.zeros(0)
    with pytest.raises(ValueError, match="empty sequence of float64"):
        Layout.of(name, msg)
    # the reason: rclpy (Fast CDR) aligns the empty payload to 8 bytes, rosbags does not
    assert bytes(serialize_message(to_rclpy(name, msg))) != bytes(ts().serialize_cdr(msg, name))
    # empty sequences of structs or of 1-byte elements are fine
    marker = case("visualization_msgs/msg/MarkerArray", 3)[0]
    empty = copy.deepcopy(marker)
    empty.markers[0].points = []
    empty.markers[0].texture.data = np.zeros(0, np.uint8)
    assert Layout.of("visualization_msgs/msg/MarkerArray", empty).template == \
        bytes(ts().serialize_cdr(empty, "visualization_msgs/msg/MarkerArray"))


@pytest.mark.parametrize("n", NS)
def test_system_state_patterns(n):
    name = "sanm_msgs/msg/SystemState"
    msg, raw, _rmsg, _rraw = case(name, n)
    layout = Layout.of(name, msg)
    paths = [leaf.path for leaf in layout.leaves]
    assert {"header.stamp.sec", "header.frame_id", "payload_pose.position.x",
            "cables[1].q.x", f"quadrotors[{n - 1}].angular_velocity.z"} <= set(paths)
    acc = layout.floats(x0="payload_pose.position", quat="payload_pose.orientation",
                        v0="payload_twist.linear", q="cables[*].q", omega="cables[*].omega",
                        T="cables[*].tension", xq="quadrotors[*].position",
                        Rq="quadrotors[*].orientation", mt="min_tension", q1y="cables[1].q.y")
    buf = bytearray(raw)
    got = acc.read(buf)
    pos = msg.payload_pose.position
    ori = msg.payload_pose.orientation
    assert f64(got["x0"]) == f64([pos.x, pos.y, pos.z])
    assert f64(got["quat"]) == f64([ori.x, ori.y, ori.z, ori.w])
    assert got["q"].shape == (n, 3) and got["T"].shape == (n,) and got["Rq"].shape == (n, 4)
    assert f64(got["q"]) == f64([[c.q.x, c.q.y, c.q.z] for c in msg.cables])
    assert f64(got["T"]) == f64([c.tension for c in msg.cables])
    assert f64(got["xq"]) == f64([[s.position.x, s.position.y, s.position.z]
                                  for s in msg.quadrotors])
    assert got["mt"].shape == () and f64(got["mt"]) == f64(msg.min_tension)
    assert f64(got["q1y"]) == f64(msg.cables[1].q.y)
    # one flat gather = the concatenated fields
    assert f64(acc.read_flat(buf)) == f64(np.concatenate([got[k].reshape(-1) for k in acc.names]))
    assert acc.index.size == sum(int(np.prod(acc.shapes[k])) for k in acc.names)
    # copies, not views of the bytes
    for v in got.values():
        assert not np.shares_memory(v, np.frombuffer(buf, np.uint8))
    got["q"][:] = 7.0
    assert bytes(buf) == raw
    # QuadrotorState (uint32 then float64s): element 0 has no padding, the others 4 bytes
    off = {leaf.path: leaf.offset for leaf in layout.leaves}
    assert off["quadrotors[0].position.x"] - off["quadrotors[0].vehicle_id"] == 4
    assert off["quadrotors[1].position.x"] - off["quadrotors[1].vehicle_id"] == 8
    # scalars: one struct, any order; writing them leaves everything else alone
    sc = layout.scalars("step", "header.stamp.sec", "header.stamp.nanosec", "slack",
                        "quadrotors[1].vehicle_id")
    assert sc.read(raw) == (msg.step, msg.header.stamp.sec, msg.header.stamp.nanosec,
                            msg.slack, msg.quadrotors[1].vehicle_id)
    buf = layout.new_buffer()
    sc.write(buf, 1, 2, 3, not msg.slack, 4)
    assert sc.read(buf) == (1, 2, 3, not msg.slack, 4)
    changed = [i for i in range(len(raw)) if buf[i] != raw[i]]
    allowed = set()
    for p, size in [("step", 8), ("header.stamp.sec", 4), ("header.stamp.nanosec", 4),
                    ("slack", 1), ("quadrotors[1].vehicle_id", 4)]:
        allowed |= set(range(off[p], off[p] + size))
    assert set(changed) <= allowed
    assert layout.string(buf, "header.frame_id") == msg.header.frame_id
    # errors
    for bad in ("header.stamp", "header", "cables", "quadrotors[*]", "nope", "cables[99].q",
                "header.frame_id", "cables[*].q.w"):
        with pytest.raises(ValueError):
            layout.floats(x=bad)
    for bad in ("header.frame_id", "payload_pose", "cables[*].tension", "nope"):
        with pytest.raises(ValueError):
            layout.scalars(bad)
    with pytest.raises(ValueError):
        acc.write(layout.new_buffer(), q=np.zeros((n + 1, 3)))
    with pytest.raises(ValueError):
        layout.set_string(layout.new_buffer(), "header.frame_id", msg.header.frame_id + "x")


@pytest.mark.parametrize("n", NS)
def test_payload_wrench_command_encode(n):
    name = "sanm_msgs/msg/PayloadWrenchCommand"
    msg, raw, _rmsg, _rraw = case(name, n)
    layout = Layout.of(name, zeros_like(name, msg))
    acc = layout.floats(force="wrench.force", torque="wrench.torque", delta_xi="delta_xi[*]",
                        ref="reference", phi_x="phi_x")
    sc = layout.scalars("header.stamp.sec", "header.stamp.nanosec", "step", "sanm_enabled",
                        "status")
    vals = {"force": [msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z],
            "torque": [msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z],
            "delta_xi": [[d.x, d.y, d.z] for d in msg.delta_xi],
            "ref": [msg.reference.position.x, msg.reference.position.y,
                    msg.reference.position.z, msg.reference.orientation.x,
                    msg.reference.orientation.y, msg.reference.orientation.z,
                    msg.reference.orientation.w],
            "phi_x": [msg.phi_x.x, msg.phi_x.y, msg.phi_x.z]}
    buf = bytearray(raw)
    acc.write(buf, **{k: np.zeros(np.shape(v)) for k, v in vals.items()})
    assert bytes(buf) != raw
    acc.write_all(buf, vals)
    assert bytes(buf) == raw
    assert acc.read(raw)["delta_xi"].shape == (n, 3)
    assert sc.read(raw) == (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.step,
                            msg.sanm_enabled, msg.status)


def test_sanm_diagnostics_arrays():
    name = "sanm_msgs/msg/SanmDiagnostics"
    for n in NS:
        msg, raw, _rmsg, _rraw = case(name, n)
        layout = Layout.of(name, msg)
        l3 = 3 * NEURONS[n]
        leaf = layout.leaf("w_x")
        assert leaf.kind == "float64" and leaf.count == l3 and leaf.array
        acc = layout.floats(w_x="w_x", h_r="h_r", norm="w_x_norm", m0="m0_hat", w2="w_x[2]")
        got = acc.read(raw)
        assert got["w_x"].shape == (l3,) and got["norm"].shape == (3,) and got["w2"].shape == ()
        assert f64(got["w_x"]) == f64(msg.w_x) and f64(got["h_r"]) == f64(msg.h_r)
        assert f64(got["w2"]) == f64(msg.w_x[2])
        sc = layout.scalars("m_case", "j_case[1]", "neurons")
        assert sc.read(raw) == (*msg.m_case.tolist(), int(msg.j_case[1]), msg.neurons)
        assert layout.dtype["m_case"].shape == (3,)


def test_marker_array_layout():
    name = "visualization_msgs/msg/MarkerArray"
    msg, raw, _rmsg, _rraw = case(name, 3)
    layout = Layout.of(name, msg)
    acc = layout.floats(p="markers[*].pose.position", s="markers[*].scale")
    assert acc.read(raw)["p"].shape == (3, 3)
    assert f64(acc.read(raw)["s"]) == f64([[m.scale.x, m.scale.y, m.scale.z] for m in msg.markers])
    with pytest.raises(ValueError):
        layout.floats(c="markers[*].color")                 # float32
    lens = {len(m.points) for m in msg.markers}
    if len(lens) > 1:
        with pytest.raises(ValueError, match="different shapes"):
            layout.floats(pts="markers[*].points[*]")
    # an empty sequence of structs still gives the per-element shape
    empty = copy.deepcopy(msg)
    empty.markers = []
    assert Layout.of(name, empty).floats(p="markers[*].pose").read(
        bytes(ts().serialize_cdr(empty, name)))["p"].shape == (0, 7)


def test_leaf_paths_of_odometry():
    name = "nav_msgs/msg/Odometry"
    msg, raw, _rmsg, _rraw = case(name, 3)
    layout = Layout.of(name, msg)
    cov = layout.leaf("pose.covariance")
    assert cov.kind == "float64" and cov.count == 36 and cov.array
    assert layout.leaf("header.frame_id").kind == "string"
    assert layout.leaf("child_frame_id").count == len(msg.child_frame_id.encode())
    got = layout.floats(cov="pose.covariance", twist="twist.twist").read(raw)
    assert f64(got["cov"]) == f64(msg.pose.covariance) and got["twist"].shape == (6,)
