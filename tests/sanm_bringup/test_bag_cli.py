"""Bag tools and run/demo entry points: bad input gets one clear line on
stderr and a non-zero exit, never a traceback."""
from __future__ import annotations

import subprocess
import sys

import pytest


def write_bag(path, project=True, n=5):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as _H  # noqa: F401
    from sanm_common.typestore import typestore
    ts = typestore()
    RunStatus = ts.types["sanm_msgs/msg/RunStatus"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if project:
        w.set_custom_data("sanm.project", "sanm-transport")
        w.set_custom_data("sanm.scenario", "unit")
    w.open()
    c = w.add_connection("/run_status", "sanm_msgs/msg/RunStatus", typestore=ts)
    for k in range(n):
        msg = RunStatus(header=Header(stamp=Time(sec=k, nanosec=0), frame_id=""), step=k, state=1,
                        scenario="unit", controller="sanm", sim_time=float(k), duration=10.0,
                        real_time_factor=1.0, min_tension=1.0, slack_seen=False, slack_episodes=k, slack_time=0.25 * k, max_impulse=0.5,
                        rejected_commands=0, message="")
        w.write(c, k * 10 ** 9, ts.serialize_cdr(msg, "sanm_msgs/msg/RunStatus"))
    w.close()
    return path


def run(*args):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=120)


def one_line_error(r):
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def test_info_of_a_good_bag(tmp_path):
    bag = write_bag(tmp_path / "good")
    r = run("sanm_bringup.bag_cli", "info", str(bag))
    assert r.returncode == 0, r.stderr
    assert "scenario:   unit" in r.stdout and "/run_status" in r.stdout and "5  sanm_msgs/msg/RunStatus" in r.stdout
    # the cables of the run, from its last /run_status (step 4: 4 episodes, 1 s slack)
    assert "cables:     4 slack episodes, 1.000 s slack (summed over the cables), largest impact impulse 0.5 N s" \
        in r.stdout, r.stdout


def test_missing_bag(tmp_path):
    line = one_line_error(run("sanm_bringup.bag_cli", "info", str(tmp_path / "nope")))
    assert "no such bag" in line and "nope" in line


def test_bag_of_another_project(tmp_path):
    bag = write_bag(tmp_path / "foreign", project=False)
    line = one_line_error(run("sanm_bringup.bag_cli", "info", str(bag)))
    assert "not a sanm-transport bag" in line


@pytest.mark.parametrize("damage", ["truncate", "garble"])
def test_corrupt_mcap(tmp_path, damage):
    bag = write_bag(tmp_path / "bad", n=200)
    f = next(bag.glob("*.mcap"))
    data = bytearray(f.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data[8:len(data) - 8] = bytes(len(data) - 16)
    f.write_bytes(bytes(data))
    for cmd in ("info", "report"):
        line = one_line_error(run("sanm_bringup.bag_cli", cmd, str(bag), *(["--out", str(tmp_path / "r")] if cmd == "report" else [])))
        assert "bad" in line


def test_not_a_bag_directory(tmp_path):
    (tmp_path / "dir").mkdir()
    line = one_line_error(run("sanm_bringup.bag_cli", "info", str(tmp_path / "dir")))
    assert "not a rosbag2 bag" in line


def test_unknown_scenario_for_run_and_demo():
    line = one_line_error(run("sanm_bringup.run", "group_zz"))
    assert "unknown scenario 'group_zz'" in line and "group_a" in line
    line = one_line_error(run("sanm_bringup.demo", "--groups", "group_zz"))
    assert "group_zz" in line


def test_bag_info_says_which_topics_the_recorder_left_out():
    import yaml
    from sanm_bringup.bags.bag_cli import _excluded
    said = lambda rec: _excluded({"sanm.parameters": yaml.safe_dump({"recorder": rec})})
    assert said({"exclude_regex": "^/quad[0-9]+/odom$"}) == "^/quad[0-9]+/odom$"
    assert said({"exclude_regex": ""}) == "" and said({}) == ""          # every topic; a bag of before
    assert _excluded({}) == "" and _excluded({"sanm.parameters": "{not yaml"}) == ""
