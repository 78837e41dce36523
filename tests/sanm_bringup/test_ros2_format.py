"""What the ros2 verbs print, without ROS (sanm_bringup.verbs.ros2_format): ros2cli's YAML and
CSV of a message, `ros2 topic hz`'s statistics, rosbag2's sizes and time points."""
from __future__ import annotations

import time

from geometry_msgs.msg import Vector3
from sanm_msgs.msg import CableSetpoints

from sanm_bringup.verbs import ros2_format as fmt


def _setpoints():
    m = CableSetpoints()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 1, 2500, "world"
    m.step = 7
    return m


def test_yaml_as_ros2_topic_echo_prints_it():
    m = Vector3(x=1.0, y=-0.5, z=1e-05)
    assert fmt.to_yaml(m) == "x: 1.0\ny: -0.5\nz: 1.0e-05\n"
    text = fmt.to_yaml(_setpoints())
    assert text.startswith("header:\n  stamp:\n    sec: 1\n    nanosec: 2500\n  frame_id: world\nstep: 7\n")


def test_yaml_keeps_field_order_and_truncates_long_sequences():
    from sanm_msgs.msg import CableSetpoint
    m = _setpoints()
    m.cables = [CableSetpoint(vehicle_id=i) for i in range(1, 4)]
    d = fmt.to_ordereddict(m, truncate=2)
    assert list(d) == list(CableSetpoints.get_fields_and_field_types())
    assert len(d["cables"]) == 3 and d["cables"][-1] == "..."
    assert [c["vehicle_id"] for c in d["cables"][:2]] == [1, 2]
    # a sequence of messages as PyYAML's block style writes it under ros2cli: "- header:"
    assert "\ncables:\n- header:\n    stamp:\n" in fmt.to_yaml(m)


def test_csv_flattens_every_leaf_in_order():
    assert fmt.to_csv(Vector3(x=1.0, y=2.0, z=3.5)) == "1.0,2.0,3.5"
    assert fmt.to_csv(_setpoints()).startswith("1,2500,world,7")


def test_rate_statistics():
    r = fmt.Rate(window=3)
    assert r.line() is None
    for t in (0.0, 0.1, 0.3, 0.4, 0.5):
        r.add(t)
    # the last 3 gaps: 0.2, 0.1, 0.1 -> mean 0.1333 s, 7.5 Hz
    assert r.line() == "average rate: 7.500\n\tmin: 0.100s max: 0.200s std dev: 0.04714s window: 4"


def test_bag_sizes_and_time_points():
    assert fmt.file_size(512) == "512 B"
    assert fmt.file_size(1536) == "1.5 KiB"
    assert fmt.file_size(3 * 1024 ** 2) == "3.0 MiB"
    ns = 1_500_000_123
    tm = time.localtime(1)
    assert fmt.time_point(ns).endswith(f"{time.strftime('%H:%M:%S', tm)}.500000123 (1.500000123)")
    assert fmt.time_point(ns).startswith(f"{time.strftime('%b', tm)} {tm.tm_mday:2d} {tm.tm_year} ")
