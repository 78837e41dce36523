"""scripts/bag_topic_sizes.py: per-topic counts and bytes of a bag, largest first."""
from __future__ import annotations

import importlib.util
from pathlib import Path

from sanm_bringup.bags.fast_bag import BagWriter
from sanm_common.typestore import typestore

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bag_topic_sizes.py"


def _tool():
    spec = importlib.util.spec_from_file_location("bag_topic_sizes", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_counts_and_bytes_per_topic_largest_first(tmp_path, capsys):
    ts = typestore()
    bw = BagWriter(tmp_path / "bag")
    bw.open()
    big = bw.add_connection("/big", "std_msgs/msg/String", typestore=ts)
    small = bw.add_connection("/small", "std_msgs/msg/String", typestore=ts)
    ser = lambda s: bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=s), "std_msgs/msg/String"))
    raw_big = [ser(f"{k * 7919:x}" * 40) for k in range(30)]
    raw_small = [ser("a") for _ in range(5)]
    for k, d in enumerate(raw_big):
        bw.write(big, k + 1, d)
    for k, d in enumerate(raw_small):
        bw.write(small, k + 1, d)
    bw.close()
    assert _tool().main([str(tmp_path / "bag")]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [ln.split() for ln in lines[1:3]]
    assert [r[0] for r in rows] == ["/big", "/small"]
    assert [int(r[1]) for r in rows] == [30, 5]
    assert [int(r[2]) for r in rows] == [sum(map(len, raw_big)), sum(map(len, raw_small))]
    assert lines[3].split()[:2] == ["total", "35"]


def test_a_missing_bag_is_one_line_and_exit_2(tmp_path, capsys):
    assert _tool().main([str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no .mcap file" in err[0]


def _setpoint_bag(path, steps: int):
    """A bag of /quad1/cable_setpoint (steps 0..steps-1) and /other (one message a step)."""
    ts = typestore()
    T, name = ts.types, "sanm_msgs/msg/VehicleSetpoint"
    bw = BagWriter(path)
    bw.open()
    sp = bw.add_connection("/quad1/cable_setpoint", name, typestore=ts)
    other = bw.add_connection("/other", "std_msgs/msg/String", typestore=ts)
    for k in range(steps):
        msg = ts.types[name](header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=k),
                                                             frame_id="world"),
                             step=k, vehicle_id=1, u=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.81 * k), status=0)
        bw.write(sp, k + 1, bytes(ts.serialize_cdr(msg, name)))
        bw.write(other, k + 1, bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="x" * k),
                                                      "std_msgs/msg/String")))
    bw.close()


def _counts(out: str) -> dict[str, int]:
    return {r[0]: int(r[1]) for r in (ln.split() for ln in out.splitlines()[1:]) if r and r[0].startswith("/")}


def test_every_keeps_each_kth_step_and_the_last_and_drop_leaves_a_topic_out(tmp_path, capsys):
    _setpoint_bag(tmp_path / "bag", 10)
    assert _tool().main([str(tmp_path / "bag"), "--every", "/quad1/cable_setpoint=4"]) == 0
    assert _counts(capsys.readouterr().out) == {"/quad1/cable_setpoint": 4, "/other": 10}   # 0, 4, 8, 9
    assert _tool().main([str(tmp_path / "bag"), "--drop", "/other", "--replay"]) == 0
    out = capsys.readouterr().out
    assert _counts(out) == {"/quad1/cable_setpoint": 10}
    assert "replayed (zstd, chunks as at RTF ~3.5): " in out.splitlines()[-1]


def test_every_needs_topic_equals_a_positive_k(tmp_path, capsys):
    _setpoint_bag(tmp_path / "bag", 2)
    assert _tool().main([str(tmp_path / "bag"), "--every", "/quad1/cable_setpoint=0"]) == 2
    assert "--every takes TOPIC=K with K >= 1" in capsys.readouterr().err


def test_zero_sets_the_named_float_fields_to_zero(tmp_path):
    _setpoint_bag(tmp_path / "bag", 3)
    tool, ts = _tool(), typestore()
    name = "sanm_msgs/msg/VehicleSetpoint"
    order = [("/quad1/cable_setpoint", name, bytes(ts.serialize_cdr(ts.types[name](
        header=ts.types["std_msgs/msg/Header"](stamp=ts.types["builtin_interfaces/msg/Time"](sec=1, nanosec=2),
                                               frame_id="world"),
        step=7, vehicle_id=2, u=ts.types["geometry_msgs/msg/Vector3"](x=1.0, y=2.0, z=3.0), status=1), name)))]
    (_t, _ty, d), = tool.zeroed(order, {"/quad1/cable_setpoint": ["u.y", "u.z"]})
    m = ts.deserialize_cdr(d, name)
    assert (m.u.x, m.u.y, m.u.z, m.step, m.vehicle_id, m.status) == (1.0, 0.0, 0.0, 7, 2, 1)
