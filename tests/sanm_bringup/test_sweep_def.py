"""sanm_bringup.sweeps.sweep_def: sweep definitions, their points and overrides."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from sanm_bringup.sweeps import sweep_def as sd
from sanm_common.errors import ConfigError


#: every definition under config/sweeps/
SHIPPED = sorted(p.stem for p in (sd.path_of("monte_carlo").parent).glob("*.yaml"))


def test_the_shipped_list_is_complete():
    assert {"force_x_mass", "moment_x_inertia", "radius_x_length", "monte_carlo", "time_to_failure"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_definitions_load_and_expand(name):
    from sanm_bringup.common.scenarios import scenario_params
    sw = sd.load(name)
    pts = sd.points(sw)
    assert len(pts) == (sw.draws if sw.random else int(np.prod([len(a.args) for a in sw.axes])))
    base = scenario_params(sw.base)
    ov = sd.overrides(sw, pts[0], base)
    assert ov                                    # every point changes something
    assert sd.points(sw) == pts                  # deterministic (seeded)


def _sweep(axes, **more):
    d = {"name": "t", "base": "group_b", "axes": axes, **more}
    return sd.parse(d, yaml.safe_dump(d))


def test_grid_points_are_every_combination_and_scaled_axes_multiply_the_base():
    from sanm_bringup.common.scenarios import scenario_params
    sw = _sweep({"plant.m0": {"grid": [1.0, 2.0]}, "plant.J0": {"grid": [0.5, 2.0], "scale": True}})
    pts = sd.points(sw)
    assert pts == [{"plant.m0": 1.0, "plant.J0": 0.5}, {"plant.m0": 1.0, "plant.J0": 2.0},
                   {"plant.m0": 2.0, "plant.J0": 0.5}, {"plant.m0": 2.0, "plant.J0": 2.0}]
    base = scenario_params("group_b")
    ov = sd.overrides(sw, pts[1], base)
    assert ov["plant"]["m0"] == 1.0
    np.testing.assert_allclose(ov["plant"]["J0"], 2.0 * np.asarray(base["plant"]["J0"]))


def test_geometry_axes_set_plant_and_controller_alike():
    from sanm_bringup.common.scenarios import scenario_params
    sw = _sweep({"team.radius": {"grid": [0.5]}, "team.cable_length": {"grid": [2.0]}})
    ov = sd.overrides(sw, sd.points(sw)[0], scenario_params("group_b"))
    assert ov["plant"]["rho"] == ov["controller"]["rho"]
    np.testing.assert_allclose(np.linalg.norm(np.reshape(ov["plant"]["rho"], (3, 3)), axis=1), 0.5)
    assert ov["plant"]["l"] == ov["controller"]["l"] == [2.0] * 3


def test_random_points_are_seeded_draws_in_their_bounds():
    sw = _sweep({"plant.m0": {"uniform": [1.0, 9.0]}, "team.radius": {"normal": [1.0, 0.1]}}, draws=50, seed=3)
    pts = sd.points(sw)
    m0 = np.array([p["plant.m0"] for p in pts])
    assert len(pts) == 50 and m0.min() >= 1.0 and m0.max() < 9.0
    other = _sweep({"plant.m0": {"uniform": [1.0, 9.0]}, "team.radius": {"normal": [1.0, 0.1]}}, draws=50, seed=4)
    assert sd.points(other) != pts
    assert sw.digest != other.digest


@pytest.mark.parametrize("bad, message", [
    ({"axes": {"plant.m0": {"grid": []}}}, "plant.m0.grid: a list of finite numbers"),
    ({"axes": {"plant.m0": {"uniform": [2.0, 1.0]}}, "draws": 5}, "low < high"),
    ({"axes": {"plant.m0": {"uniform": [1.0, 2.0]}}}, "draws: a positive integer"),
    ({"axes": {"plant.m0": {"grid": [1.0]}, "plant.J0": {"uniform": [1.0, 2.0]}}, "draws": 3}, "every axis a grid"),
    ({"axes": {"plant.m0": {"grid": [1.0]}}, "controllers": ["pid"]}, "controllers: unknown controller 'pid'"),
    ({"axes": {"plant.m0": {"grid": [1.0]}}, "controllers": ["sanm:nothing"]}, "unknown overlay 'nothing'"),
    ({"axes": {"plant.m0": {"grid": [1.0]}}, "controllers": ["sanm", "sanm"]}, "distinct names"),
    ({"axes": {"plant.m0": {"grid": [1.0]}}, "metrics": ["speed"]}, "unknown 'speed'"),
    ({"axes": {"plant.m0": {"grid": [1.0]}}, "colour": 1}, "unknown key 'colour'"),
    ({"axes": {"team.radius": {"grid": [1.0], "scale": True}}}, "is set, not scaled"),
])
def test_a_bad_definition_is_one_line_naming_the_key(bad, message):
    with pytest.raises(ConfigError, match=message):
        _sweep(**{"axes": {"plant.m0": {"grid": [1.0]}}, **bad})


@pytest.mark.parametrize("axes, fixed, message", [
    ({"plant.mass": {"grid": [1.0]}}, {}, "axes.plant.mass: no such parameter in scenario 'group_b'"),
    ({"controler.kq": {"grid": [1.0]}}, {}, "axes.controler.kq: no such parameter"),
    ({"disturbances.payload_moment.scale": {"grid": [1.0]}}, {}, "needs the channel in the base or in fixed"),
    ({"plant.m0": {"grid": [1.0]}}, {"plant.nope.x": 1}, "fixed.plant.nope.x: no such parameter"),
])
def test_a_name_that_is_no_parameter_of_the_base_is_refused(axes, fixed, message):
    from sanm_bringup.common.scenarios import scenario_params
    sw = _sweep(axes, fixed=fixed)
    with pytest.raises(ConfigError, match=message):
        sd.check_names(sw, scenario_params("group_b"))


def test_names_the_base_has_pass():
    from sanm_bringup.common.scenarios import scenario_params
    for name in SHIPPED:
        sw = sd.load(name)
        sd.check_names(sw, scenario_params(sw.base))


@pytest.mark.parametrize("text, message", [
    ("name: x\nbase: group_b\naxes: {plant.mass: {grid: [1.0]}}\n", "axes.plant.mass: no such parameter"),
    ("name: x\nbase: group_b\naxes: {plant.m0: {grid: []}}\n", "plant.m0.grid: a list of finite numbers"),
    ("name: x\nbase: group_b\ndraws: 3\naxes: {plant.m0: {normal: [1.0, -1.0]}}\n", "std > 0"),
    ("name: x\nbase: group_b\ndraws: 3\naxes: {plant.m0: {gamma: [1.0, 1.0]}}\n", "exactly one of grid, uniform, normal"),
    ("name: [x\n", "not YAML"),
])
def test_the_sweep_command_refuses_a_bad_file_in_one_line(tmp_path, capsys, text, message):
    from sanm_bringup.sweeps.sweep import main
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    assert main([str(f), "--out", str(tmp_path / "runs.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sweep: ") and message in err[0], err
    assert not (tmp_path / "runs.parquet").exists()


def test_a_binary_definition_is_one_line(tmp_path, capsys):
    """Was a UnicodeDecodeError traceback."""
    from sanm_bringup.sweeps.sweep import main
    f = tmp_path / "bad.yaml"
    f.write_bytes(bytes(range(256)) * 4)
    assert main([str(f), "--out", str(tmp_path / "runs.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a text file" in err[0], err


def test_a_huge_grid_is_counted_without_making_its_points():
    """A 2000 x 2000 grid: 4 M points counted, the first ones made one at a time."""
    import itertools
    import time
    grid = [float(v) for v in range(2000)]
    d = {"name": "huge", "base": "group_b", "axes": {"plant.m0": {"grid": grid}, "sim.duration": {"grid": grid}}}
    sw = sd.parse(d, "huge")
    t0 = time.monotonic()
    assert sd.count(sw) == 4_000_000
    first = list(itertools.islice(sd.iter_points(sw), 3))
    assert first == [{"plant.m0": 0.0, "sim.duration": v} for v in (0.0, 1.0, 2.0)]
    assert time.monotonic() - t0 < 5.0      # (making the 4 M points took minutes)
