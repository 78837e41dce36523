"""PlantParams parsing and validation (messages name the parameter)."""
import copy

import numpy as np
import pytest
import yaml

from cable_sim.params import PlantParams
from sanm_common.config import load_params_file, section
from sanm_common.errors import ConfigError


def good(n=3):
    return {"n": n, "g": 9.81, "m0": 1.0, "J0": [0.125, 0.125, 1 / 6],
            "rho": [1.0, 0.0, 0.0, -0.5, 0.866, 0.0, -0.5, -0.866, 0.0][: 3 * n],
            "l": [1.0] * n, "m": [1.0] * n, "J": [0.04, 0.04, 0.08] * n,
            "physics_dt": 0.0005, "integrator": "ode3"}


def test_good_dict_diag_and_full_forms_agree():
    a = PlantParams.from_dict(good())
    full = good()
    full["J0"] = np.diag([0.125, 0.125, 1 / 6]).ravel().tolist()
    full["J"] = np.concatenate([np.diag([0.04, 0.04, 0.08]).ravel()] * 3).tolist()
    b = PlantParams.from_dict(full)
    np.testing.assert_array_equal(a.J0, b.J0)
    np.testing.assert_array_equal(a.J, b.J)
    assert a.n == 3 and a.rho.shape == (3, 3) and a.J.shape == (3, 3, 3)
    np.testing.assert_allclose(a.J_inv @ a.J, np.tile(np.eye(3), (3, 1, 1)), atol=1e-12)
    assert a.total_mass == pytest.approx(4.0)
    with pytest.raises(ValueError):          # frozen arrays
        a.rho[0, 0] = 2.0


def test_integrator_defaults_to_ode3_and_accepts_rk4():
    d = good()
    del d["integrator"]
    assert PlantParams.from_dict(d).integrator == "ode3"
    d["integrator"] = "rk4"
    assert PlantParams.from_dict(d).integrator == "rk4"


@pytest.mark.parametrize("key,value,name", [
    ("m0", -1.0, "plant.m0"),
    ("m0", 0.0, "plant.m0"),
    ("m0", float("nan"), "plant.m0"),
    ("m", [1.0, -1.0, 1.0], "plant.m[1]"),
    ("m", [1.0, 1.0], "plant.m"),
    ("l", [1.0, 1.0, 0.0], "plant.l[2]"),
    ("l", [1.0, float("inf"), 1.0], "plant.l"),
    ("rho", [1.0, 0.0, 0.0], "plant.rho"),
    ("n", 0, "plant.n"),
    ("n", 2.5, "plant.n"),
    ("n", True, "plant.n"),
    ("physics_dt", 0.0, "plant.physics_dt"),
    ("physics_dt", -1e-3, "plant.physics_dt"),
    ("integrator", "euler", "plant.integrator"),
    ("g", -9.81, "plant.g"),
    ("g", "fast", "plant.g"),
    ("J0", [0.1, 0.1], "plant.J0"),
    ("J0", [0.1, -0.1, 0.1], "plant.J0"),
    ("J0", [1.0, 1.0, 3.0], "plant.J0"),                     # triangle inequality
    ("J0", [1, 2, 0, 0, 1, 0, 0, 0, 1], "plant.J0"),         # not symmetric
    ("J", [0.04, 0.04, 0.08] * 2 + [0.04, 0.04, -0.01], "plant.J[2]"),
    ("J", [0.04, 0.04, 0.08] * 2 + [0.01, 0.01, 0.05], "plant.J[2]"),  # triangle
    ("J", [0.04] * 8, "plant.J"),
    ("cable", {"restitution": 1.5}, "plant.cable.restitution"),
    ("cable", {"restitution": -0.1}, "plant.cable.restitution"),
    ("cable", {"restitution": "hard"}, "plant.cable.restitution"),
    ("cable", {"min_rebound_speed": -1.0}, "plant.cable.min_rebound_speed"),
    ("cable", {"restitutoin": 0.5}, "plant.cable.restitutoin"),
    ("cable", [0.5], "plant.cable"),
    ("thrust_range", [10.0, 5.0], "plant.thrust_range"),
    ("thrust_range", [0.0], "plant.thrust_range"),
    ("thrust_range", [0.0, float("inf")], "plant.thrust_range"),
])
def test_invalid_values_name_the_parameter(key, value, name):
    d = good()
    d[key] = value
    with pytest.raises(ConfigError) as exc:
        PlantParams.from_dict(d)
    assert name in str(exc.value)


@pytest.mark.parametrize("key,value,name", [
    ("collision_distance", -0.1, "plant.collision_distance"),
    ("saturation_time", "long", "plant.saturation_time"),
    ("cable", {"max_tension": -5.0}, "plant.cable.max_tension"),
    ("cable", {"max_tension": float("nan")}, "plant.cable.max_tension"),
    ("max_position_error", -1.0, "plant.max_position_error"),
    ("max_position_error", float("inf"), "plant.max_position_error"),
])
def test_invalid_run_limits_name_the_parameter(key, value, name):
    from cable_sim.limits import RunLimits
    d = good()
    d[key] = value
    with pytest.raises(ConfigError) as exc:
        RunLimits.from_dict(d)
    assert name in str(exc.value)


def test_cable_and_limit_defaults():
    from cable_sim.limits import DEFAULTS, RunLimits
    assert DEFAULTS == {"collision_distance": 0.3, "max_tension": 200.0, "saturation_time": 0.5,
                        "max_position_error": 3.0, "thrust_range": (0.0, 100.0)}
    assert RunLimits() == RunLimits(**DEFAULTS) == RunLimits.from_dict({})
    p = PlantParams.from_dict(good())
    assert (p.restitution, p.min_rebound_speed, p.thrust_range) == (0.0, 1e-3, (0.0, 100.0))
    L = RunLimits.from_dict(good())
    assert (L.collision_distance, L.max_tension, L.saturation_time, L.thrust_range) == (0.3, 200.0, 0.5, (0.0, 100.0))
    d = good() | {"cable": {"restitution": 0.5, "max_tension": 50.0}, "thrust_range": [1.0, 40.0],
                  "collision_distance": 0.5, "saturation_time": 0.1}
    p, L = PlantParams.from_dict(d), RunLimits.from_dict(d)
    assert (p.restitution, p.thrust_range, L.max_tension, L.collision_distance, L.saturation_time) == \
        (0.5, (1.0, 40.0), 50.0, 0.5, 0.1)


def test_triangle_inequality_violation_is_explained():
    d = good()
    d["J0"] = [1.0, 1.0, 3.0]
    with pytest.raises(ConfigError, match="triangle"):
        PlantParams.from_dict(d)


def test_thin_rod_on_the_triangle_boundary_is_accepted():
    d = good()
    d["J0"] = [0.3, 0.3, 0.6]      # planar lamina: I3 = I1 + I2 exactly
    PlantParams.from_dict(d)


@pytest.mark.parametrize("key", ["n", "g", "m0", "J0", "rho", "l", "m", "J", "physics_dt"])
def test_missing_key_is_named(key):
    d = good()
    del d[key]
    with pytest.raises(ConfigError, match=f"plant.{key}"):
        PlantParams.from_dict(d)


def test_unknown_key_is_named():
    d = good()
    d["mass"] = 2.0
    with pytest.raises(ConfigError, match="plant.mass"):
        PlantParams.from_dict(d)


def test_direct_construction_is_validated_too():
    with pytest.raises(ConfigError, match="plant.m0"):
        PlantParams(n=1, g=9.81, m0=-1.0, J0=np.eye(3), rho=[0, 0, 0], l=[1.0], m=[1.0],
                    J=np.eye(3)[None], physics_dt=1e-3)


def test_from_ros_params_file(tmp_path):
    doc = {"/**": {"ros__parameters": {"plant": copy.deepcopy(good(4) | {
        "rho": [1.0, 0, 0, 0, 1.0, 0, -1.0, 0, 0, 0, -1.0, 0]})}}}
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc))
    p = PlantParams.from_dict(section(load_params_file(path), "plant"))
    assert p.n == 4 and p.physics_dt == 0.0005


@pytest.mark.parametrize("over,name", [
    ({"sim": {"duraton": 3.0}}, "sim.duraton"),
    ({"sim": {"realtime": {"latncy": [0.0]}}}, "sim.realtime.latncy"),
    ({"initial": {"mod": "hover"}}, "initial.mod"),
])
def test_misspelt_run_parameter_is_named_not_ignored(over, name):
    from cable_sim.run_config import PlantRunConfig, initial_condition
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_a", over)
    with pytest.raises(ConfigError, match=f"unknown parameter {name}"):
        PlantRunConfig.from_params(p)
        initial_condition(p)
