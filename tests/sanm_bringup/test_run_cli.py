"""`sanm_bringup.run --print`: the run's commands, to start by hand (docs/deployment.md)."""
from __future__ import annotations

import shlex


def test_print_gives_one_ros2_run_command_per_process_and_starts_nothing(tmp_path, capsys):
    from sanm_bringup.orchestration.run import main
    bag = tmp_path / "bag"
    assert main(["group_b", "--layout", "split", "--print", "--bag", str(bag), "--set", "sim.duration:=2.0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [ln[2:] for ln in lines if ln.startswith("# ")]
    cmds = [shlex.split(ln) for ln in lines if not ln.startswith("# ")]
    assert names == ["recorder", "ground_station", "vehicles"]
    assert [c[:4] for c in cmds] == [["ros2", "run", "sanm_bringup", "recorder"],
                                     ["ros2", "run", "sanm_bringup", "container"],
                                     ["ros2", "run", "sanm_bringup", "container"]]
    assert cmds[1][4] == "ground_station" and cmds[2][4] == "vehicles"
    for c in cmds:
        assert "--ros-args" in c and "sim.duration:=2.0" in c
        assert any(a.endswith("config/scenarios/group_b.yaml") for a in c)
    assert f"recorder.output:={bag}" in cmds[0]
    assert not bag.exists()
