"""`sanm_bringup.run --print`: the run's commands, to start by hand (docs/deployment.md)."""
from __future__ import annotations

import os
import shlex
from pathlib import Path


def test_print_gives_one_ros2_run_command_per_process_and_starts_nothing(tmp_path, capsys):
    from sanm_bringup.orchestration.run import main
    bag = tmp_path / "bag"
    assert main(["group_b", "--layout", "split", "--print", "--bag", str(bag), "--set", "sim.duration:=2.0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith('# paths in the checkout as "$SANM_ROOT"/...')
    lines = lines[1:]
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


def test_print_names_the_checkout_by_sanm_root_so_another_machine_can_run_it(tmp_path, capsys, monkeypatch):
    """`run --print`'s commands hold no path of this machine's checkout: each file in it is
    "$SANM_ROOT"/<path in the checkout>, which a shell on another machine (its checkout
    elsewhere, scripts/env.sh sourced) expands to its own copy of that file."""
    import subprocess
    from sanm_bringup.common.scenarios import repo_root
    from sanm_bringup.orchestration.run import main
    root = repo_root().resolve()
    assert main(["group_b", "--layout", "split", "--print", "--live", "--bag", "bags/x"]) == 0
    out = capsys.readouterr().out
    assert str(root) not in out and os.environ["SANM_ROOT"] not in out, out
    cmds = [ln for ln in out.splitlines() if not ln.startswith("#")]
    files = [w for c in cmds for w in shlex.split(c) if w.startswith("$SANM_ROOT/")]
    assert len(files) == 3 * 4 + 1 and all(f.endswith(".yaml") for f in files), files
    # "another machine": a copy of the checkout's config/ elsewhere; the shell finds every file there
    other = tmp_path / "elsewhere"
    import shutil
    shutil.copytree(root / "config", other / "config")
    for c in cmds:
        argv = subprocess.run(["bash", "-c", f'printf "%s\\n" {c}'], env=dict(os.environ, SANM_ROOT=str(other)),
                              capture_output=True, text=True, check=True).stdout.splitlines()
        given = [a for a in argv if a.endswith(".yaml")]
        assert given and all(a.startswith(str(other) + "/config/") and Path(a).is_file() for a in given), given
    assert "-p recorder.output:=bags/x" in cmds[0]         # a relative bag path stays as it was given


def test_print_params_names_each_values_file_and_what_it_overrides(capsys):
    """`run --print-params`: base_controller.yaml's sanm.gamma_x is overridden by the stable
    overlay, and the line says so; a --set names itself over both."""
    from sanm_bringup.run import main
    assert main(["group_b", "--print-params"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("# the parameters of group_b (sanm), layered: config/base_sim.yaml -> "
                             "config/base_controller.yaml -> config/scenarios/group_b.yaml -> "
                             "config/overlays/stable.yaml -> --controller sanm")
    line = next(ln for ln in out if ln.startswith("sanm.gamma_x = "))
    assert line == ("sanm.gamma_x = [800.0, 800.0, 100.0]  # config/overlays/stable.yaml  "
                    "(overrides [5000.0, 5000.0, 1000.0] from config/base_controller.yaml)")
    assert "sim.control_rate = 400.0  # config/base_sim.yaml" in out     # not overridden: no clause
    assert main(["group_b", "--print-params", "--set", "sanm.gamma_x:=[1.0, 2.0, 3.0]"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("sanm.gamma_x = "))
    assert line == ("sanm.gamma_x = [1.0, 2.0, 3.0]  # --set  (overrides [800.0, 800.0, 100.0] from "
                    "config/overlays/stable.yaml, [5000.0, 5000.0, 1000.0] from config/base_controller.yaml)")


def test_print_params_layers_give_what_the_run_gets():
    """The printed layering's last values are the run's parameters (scenario_params and the
    options run adds), for every parameter."""
    from sanm_bringup.orchestration.run import parameter_layers
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common.config import flatten, layer_sources
    for controller, overlays in (("sanm", ("stable",)), ("baseline", ("stable", "no_remedy"))):
        got = {k: v[-1][1] for k, v in layer_sources(parameter_layers("group_c", controller, {"sim.duration": 2.0},
                                                                        overlays)).items()}
        want = flatten(scenario_params("group_c", {"controller": {"kind": controller},
                                                   "scenario": {"overlays": ",".join(overlays)},
                                                   "sim": {"duration": 2.0}}, overlays))
        assert got == want


def test_print_params_bad_set_value_is_one_line(capsys):
    from sanm_bringup.run import main
    assert main(["group_b", "--print-params", "--set", "sanm.gamma_x:=[1, 2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["sanm-run: --set sanm.gamma_x:=[1, 2: the value is not YAML (as ros2's -p reads it)"]
