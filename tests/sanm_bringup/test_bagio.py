"""sanm_bringup.bags.bagio: the run's controller and scenario come from what the nodes ran
with, and a bag written before issue 27 (no /sanm/node_params; sanm_msgs/CableSetpoint on
/quad<i>/cable_setpoint, before the downlink's VehicleSetpoint) still reads and replays.

``data/mislabelled_before_issue27.tar.gz`` (23 kB) is such a bag, made by revision acabef0
(before this change): group_b, 3 steps, the recorder and the vehicles given
``sanm.enabled: false``, the ground station not - the mislabelled run of issue 27: its
metadata says ``controller: baseline``, its /payload/wrench_command ``sanm_enabled: true``."""
from __future__ import annotations

import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

OLD = Path(__file__).parent / "data" / "mislabelled_before_issue27.tar.gz"


@pytest.fixture
def old_bag(tmp_path) -> Path:
    with tarfile.open(OLD) as tf:
        tf.extractall(tmp_path, filter="data")
    return tmp_path / "mislabelled_before_issue27"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "sanm_bringup.bag_cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def test_identity_prefers_the_nodes_then_the_payload_controllers_messages_then_the_metadata():
    from sanm_bringup.bags.bagio import identity
    from sanm_common.run_params import NodeConfig
    meta = {"sanm.controller": "baseline", "sanm.scenario": "group_b"}
    cfgs = {n: NodeConfig.of(n, {"scenario": {"name": "group_c"}}, c)
            for n, c in (("/payload_controller", "sanm"), ("/recorder", ""))}
    got = identity(meta, cfgs, "baseline")
    assert (got["controller"], got["scenario"]) == ("sanm", "group_c") and "baseline" in got["note"]
    got = identity(meta, {}, "sanm")                                   # a bag of before issue 27
    assert (got["controller"], got["scenario"], got["source"]) == ("sanm", "group_b",
                                                                  "/payload/wrench_command's sanm_enabled")
    assert got["note"] == "the bag's metadata says baseline"
    got = identity(meta, {}, None)                                     # nothing but the metadata
    assert (got["controller"], got["note"]) == ("baseline", "")
    assert identity({}, {}, None)["controller"] == "?"


def test_a_bag_of_before_issue_27_still_reads_and_says_what_its_controller_ran(old_bag, tmp_path):
    r = _cli("info", old_bag)
    assert r.returncode == 0, r.stderr
    assert ("scenario:   group_b   controller: sanm (from /payload/wrench_command's sanm_enabled; "
            "the bag's metadata says baseline)") in r.stdout, r.stdout
    assert "parameters: not recorded per node (a bag of before issue 27" in r.stdout
    assert "recording:  complete" in r.stdout and "/payload/wrench_command" in r.stdout
    out = tmp_path / "rep"
    r = _cli("report", old_bag, "--out", out)
    assert r.returncode == 0, r.stderr
    row = (out / "summary.csv").read_text().splitlines()[1].split(",")
    assert row[:3] == ["group_b", "sanm", "True"]
    from sanm_bringup.bags.bagio import load_run
    run = load_run(old_bag)
    assert run["controller"] == "sanm" and run["configs"] == {} and run["meta"]["sanm.controller"] == "baseline"
    r = _cli("params", old_bag)
    assert r.returncode == 2 and "holds no node's parameters" in r.stderr and "Traceback" not in r.stderr


def test_a_bag_of_before_the_downlink_message_replays_its_vehicle_setpoints_as_recorded(old_bag):
    """``bag play`` republishes each topic with the type the bag recorded: an old bag's
    /quad<i>/cable_setpoint as sanm_msgs/CableSetpoint (today's graph sends VehicleSetpoint),
    every message of it (on a private ROS domain)."""
    import os
    from sanm_bringup.bags.bagio import open_reader
    from sanm_bringup.orchestration.domain import DomainLease
    reader = open_reader(old_bag)
    try:
        conns = {c.topic: c for c in reader.connections}
    finally:
        reader.close()
    old = [f"/quad{i}/cable_setpoint" for i in (1, 2, 3)]
    assert {conns[t].msgtype for t in old} == {"sanm_msgs/msg/CableSetpoint"}
    lease = DomainLease()
    try:
        env = {**os.environ, "ROS_DOMAIN_ID": str(lease.domain_id)}
        r = subprocess.run([sys.executable, "-m", "sanm_bringup.bag_cli", "play", str(old_bag), "--rate", "10",
                            "--wait", "0", "--topics", *old], capture_output=True, text=True, timeout=120, env=env)
    finally:
        lease.release()
    assert r.returncode == 0, r.stderr
    assert f"played {sum(conns[t].msgcount for t in old)} messages" in r.stdout, r.stdout
