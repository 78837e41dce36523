"""Bad input at the command line: one clear line naming the culprit and a
non-zero exit, never a traceback (docs/bad_input.md lists every case tried and
the test that holds it). Each case starts the real executable as a user would."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import CONFIG

FILES = ["--params-file", str(CONFIG / "base_sim.yaml"), "--params-file", str(CONFIG / "base_controller.yaml"),
         "--params-file", str(CONFIG / "scenarios" / "group_b.yaml")]
#: the controller plug-ins of the tests (tests/sanm_payload_controller/plugin_cases.py), by file
CASES = Path(__file__).resolve().parents[1] / "sanm_payload_controller" / "plugin_cases.py"


def one_line_error(cmd, phrase: str, code: int = 2, env=None, cwd=None) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env, cwd=cwd)
    out = r.stdout + r.stderr
    assert "Traceback" not in out, out[-2000:]
    assert r.returncode == code, (r.returncode, out[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("[INFO]")]
    assert lines, out
    assert phrase in lines[-1], (phrase, lines[-1])
    return lines[-1]


def node(pkg: str, exe: str, *ros_args: str) -> list[str]:
    return ["ros2", "run", pkg, exe, "--ros-args", *FILES, *ros_args]


def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


NODE_CASES = {
    # a -p of the wrong type was silently dropped (the file's value kept)
    "string for a number": (node("sanm_payload_controller", "payload_controller",
                                 "-p", "controller.kOmega0:=abc"), "controller.kOmega0"),
    "text for the duration": (node("cable_sim", "cable_sim_node", "-p", "sim.duration:=notanumber"), "sim.duration"),
    "bool for the duration": (node("cable_sim", "cable_sim_node", "-p", "sim.duration:=true"), "sim.duration"),
    "negative payload mass": (node("cable_sim", "cable_sim_node", "-p", "plant.m0:=-1.0"), "plant.m0"),
    "inertia of two values": (node("cable_sim", "cable_sim_node", "-p", "plant.J0:=[1.0, 2.0]"), "plant.J0"),
    "zero cable length": (node("cable_sim", "cable_sim_node", "-p", "plant.l:=[0.0, 1.0, 1.0]"), "plant.l"),
    "n against the geometry": (node("cable_sim", "cable_sim_node", "-p", "plant.n:=4"), "plant"),
    "negative link seed": (node("cable_sim", "cable_sim_node", "-p", "link.seed:=-1"),
                           "link.seed"),
    "zero thrust bound": (node("cable_sim", "cable_sim_node", "-p", "sim.max_thrust:=0.0"), "sim.max_thrust"),
    "vehicle id beyond n": (node("sanm_payload_controller", "attitude_controller", "-p", "vehicle_id:=9"),
                            "vehicle_id"),
    # the controller choice (sanm_common.run_params): any node refuses a bad one, the recorder
    # before it makes its bag
    "unknown controller": (node("sanm_payload_controller", "payload_controller", "-p", "controller.kind:=lqr"),
                           "controller.kind must be one of baseline, sanm or a plug-in's package.module:Class, "
                           "got 'lqr'"),
    # a controller plug-in (sanm_payload_controller.plugins) that cannot be loaded: the node that
    # runs it (the payload controller; the cable controller for controller.cable_kind) says why
    "controller plug-in not found": (node("sanm_payload_controller", "payload_controller",
                                          "-p", "controller.kind:=mypkg.mod:Ctrl"),
                                     "controller.kind = 'mypkg.mod:Ctrl': no module named 'mypkg'"),
    "controller plug-in without the class": (node("sanm_payload_controller", "payload_controller", "-p",
                                                  "controller.kind:=sanm_payload_controller.examples.pd_wrench:PD"),
                                             "pd_wrench has no 'PD'"),
    "controller plug-in returning NaN": (node("sanm_payload_controller", "payload_controller",
                                              "-p", f"controller.kind:={CASES}:ReturnsNaN"),
                                         "update returned F_d that is not finite (NaN/inf)"),
    "cable plug-in not found": (node("sanm_payload_controller", "cable_controller",
                                     "-p", "controller.cable_kind:=mypkg.cab:Cable"),
                                "controller.cable_kind = 'mypkg.cab:Cable': no module named 'mypkg'"),
    "controller plug-in name malformed": (node("cable_sim", "cable_sim_node", "-p", "controller.kind:=my-pkg:Ctrl"),
                                          "is no plug-in name"),
    "controller told twice, differently": (node("cable_sim", "cable_sim_node", "-p", "controller.kind:=baseline",
                                                "-p", "sanm.enabled:=true"), "contradict each other"),
    "recorder told an unknown controller": (node("sanm_bringup", "recorder", "-p", "controller.kind:=lqr",
                                                 "-p", "recorder.output:=/tmp/sanm-never-made"), "controller.kind"),
    "missing params file": (["ros2", "run", "cable_sim", "cable_sim_node", "--ros-args", "--params-file",
                             "/nonexistent/params.yaml"], "cannot start ROS"),
    "recorder without output": (node("sanm_bringup", "recorder"), "recorder.output"),
    "container part unknown": (["ros2", "run", "sanm_bringup", "container", "plantt", "--ros-args", *FILES],
                               "unknown part"),
    "container vehicle beyond n": (["ros2", "run", "sanm_bringup", "container", "attitude_controller:9",
                                    "--ros-args", *FILES], "vehicle id"),
}


@pytest.mark.parametrize("case", list(NODE_CASES))
def test_node_refuses_bad_parameters_in_one_line(case):
    cmd, phrase = NODE_CASES[case]
    one_line_error(cmd, phrase)


def test_a_recorder_that_cannot_make_its_bag_is_one_line():
    """Was an OSError traceback (a bag under a path that cannot be written)."""
    one_line_error(node("sanm_bringup", "recorder", "-p", "recorder.output:=/proc/sanm/bag"),
                   "cannot start: /proc/sanm: No such file or directory", code=1)


def test_params_file_that_is_not_yaml(tmp_path):
    bad = _write(tmp_path, "bad.yaml", "/**:\n  ros__parameters:\n    sim: {duration: [1, 2\n")
    one_line_error(["ros2", "run", "cable_sim", "cable_sim_node", "--ros-args", "--params-file", bad],
                   "cannot start ROS")


def test_an_unknown_section_in_a_scenario_file_is_named(tmp_path):
    """Was ignored by every node and by run: a misspelt section ('plnat') changed nothing."""
    scen = _write(tmp_path, "typo.yaml", "/**:\n  ros__parameters:\n    plnat:\n      m0: 5.0\n")
    one_line_error(RUN + [scen, "--bag", str(tmp_path / "bag"), "--logs", str(tmp_path / "logs")],
                   "unknown section 'plnat'", cwd=tmp_path)
    one_line_error(node("cable_sim", "cable_sim_node", "--params-file", scen), "unknown section 'plnat'")


def test_noise_seed_below_zero_in_a_scenario(tmp_path):
    scen = _write(tmp_path, "seed.yaml", "/**:\n  ros__parameters:\n    disturbances:\n      quad_force:\n"
                  "        {type: noise, std: [0.3, 0.3, 0.3], bandwidth_hz: 2.0, seed: -1}\n")
    one_line_error(node("cable_sim", "cable_sim_node", "--params-file", scen), "seed")


RUN = [sys.executable, "-m", "sanm_bringup.run"]
#: ``run --controller <CASES>:<class>``: a plug-in that cannot be loaded or called, refused
#: before any process starts (sanm_payload_controller.plugins) - case: (class, phrase)
PLUGIN_RUN_CASES = {
    "plug-in without the class": ("Nope", "plugin_cases.py has no 'Nope'"),
    "plug-in without update()": ("NoUpdate", "class NoUpdate has no update() method"),
    "plug-in's update of another signature": ("TwoArgs", "TwoArgs.update(t, state) cannot be called as"),
    "plug-in's __init__ raising": ("RaisesInInit", "RaisesInInit(params) raised KeyError: 'plugins.case.gain'"),
    "plug-in returning a wrong shape": ("WrongShape", "update returned M_d of shape (4,), expected (3,)"),
    "plug-in returning NaN": ("ReturnsNaN", "update returned F_d that is not finite (NaN/inf)"),
}
RUN_CASES = {
    "unknown scenario": (RUN + ["group_z"], "unknown scenario"),
    "unknown overlay": (RUN + ["group_a", "--overlay", "nope"], "unknown overlay"),
    "malformed --set": (RUN + ["group_a", "--set", "sim.duration=1"], "--set"),
    "unknown layout": (RUN + ["group_a", "--layout", "everywhere"], "invalid choice"),
    # a plug-in that cannot be loaded: before any process starts
    "plug-in not found": (RUN + ["group_a", "--controller", "mypkg.mod:Ctrl"], "no module named 'mypkg'"),
    "plug-in file not found": (RUN + ["group_a", "--controller", "mine.py:Mine"], "no such file"),
    **{case: (RUN + ["group_a", "--controller", f"{CASES}:{cls}"], phrase)
       for case, (cls, phrase) in PLUGIN_RUN_CASES.items()},
    "cable plug-in returning NaN": (RUN + ["group_a", "--controller", f"sanm+cable={CASES}:CableNaN"],
                                    "controller.cable_kind"),
    # was a wrong message naming a bag that did not exist
    "duration nan": (RUN + ["group_a", "--duration", "nan"], "--duration"),
    # was accepted: 4e14 steps, no bound, the disk filled
    "duration 1e12": (RUN + ["group_a", "--duration", "1e12"], "longer than sim.max_duration 3600 s"),
    "duration beyond a raised bound": (RUN + ["group_a", "--duration", "7200", "--set", "sim.max_duration:=7000"],
                                       "longer than sim.max_duration 7000 s"),
    "rt priority absurd": (RUN + ["group_a", "--rt-priority", "1000"], "--rt-priority"),
}


@pytest.mark.parametrize("case", list(RUN_CASES))
def test_run_refuses_bad_arguments_in_one_line(case, tmp_path):
    cmd, phrase = RUN_CASES[case]
    one_line_error(cmd + ["--bag", str(tmp_path / "bag"), "--logs", str(tmp_path / "logs")], phrase, cwd=tmp_path)


@pytest.mark.slow
def test_run_with_a_bad_scenario_value_names_the_node_and_its_reason(tmp_path):
    """The failing node's own reason on the one summary line, a true wall time, no empty bag."""
    r = subprocess.run(RUN + ["group_a", "--set", "plant.m0:=-1.0", "--bag", str(tmp_path / "bag"),
                              "--logs", str(tmp_path / "logs"), "--duration", "1"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "Traceback" not in r.stdout + r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("FAILED:") and "plant.m0 must be > 0" in last, last
    assert "nothing was recorded (no bag kept)" in last and not (tmp_path / "bag").exists(), last
    wall = float(last.split("(wall ")[1].split(" s")[0])
    assert 0.0 < wall < 120.0


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory):
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_bringup.common.scenarios import scenario_params
    bag = tmp_path_factory.mktemp("bags") / "good"
    r = run_inprocess(scenario_params("group_a", {"sim": {"duration": 0.1}}), bag=bag)
    assert r["done"] and not r["failed"], r["message"]
    return bag


BAG = [sys.executable, "-m", "sanm_bringup.bag_cli"]


@pytest.mark.parametrize("args, phrase", [
    (["play", "{bag}", "--rate", "nan"], "--rate"),
    (["play", "{bag}", "--rate", "0"], "--rate"),
    (["play", "{bag}", "--wait", "-1"], "--wait"),
    (["play", "{bag}", "--topics", "/no_such_topic"], "no topic /no_such_topic"),
    (["info", "{tmp}"], "not a rosbag2 bag"),
    (["info", "{tmp}/nothing_here"], "no such bag"),
    (["reindex", "{tmp}"], "expected one .mcap"),
    (["play", "{bag}", "--rate", "1e-300"], "--rate"),        # was an OverflowError traceback
    (["play", "{bag}", "--wait", "1e20"], "--wait"),          # was an OverflowError traceback
])
def test_bag_tools_refuse_bad_input_in_one_line(args, phrase, good_bag, tmp_path):
    args = [a.format(bag=good_bag, tmp=tmp_path) for a in args]
    one_line_error(BAG + args, phrase)


def test_bag_report_reports_the_good_bags_and_names_the_bad_one(good_bag, tmp_path):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("not: [a bag\n")
    out = tmp_path / "report"
    r = subprocess.run(BAG + ["report", str(good_bag), str(broken), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "Traceback" not in r.stdout + r.stderr, r.stderr
    assert (out / "summary.csv").read_text().count("\n") == 2          # header + the good run
    assert "left out" in r.stderr and "broken" in r.stderr


def test_bad_rt_priority_environment_is_one_line_and_the_default_scheduler(capsys, monkeypatch):
    import os
    from sanm_common import ros_spin
    monkeypatch.setenv(ros_spin.RT_PRIORITY_ENV, "high")
    ros_spin.apply_rt_priority("node")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "SANM_RT_PRIORITY" in err[0]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
