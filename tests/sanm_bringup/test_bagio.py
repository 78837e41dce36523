"""sanm_bringup.bags.bagio: the run's controller and scenario come from what the nodes ran
with, and a bag written before issue 27 (no /sanm/node_params) still reads.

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
