"""params.py: the base file loads; every bad value names its key."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError
from sanm_payload_controller.params import ControllerParams, Params

from spc_testkit import base_params


def test_base_file_loads_with_paper_values():
    p = Params.from_dict(base_params())
    c, s = p.controller, p.sanm
    assert c.n == 3 and s.l == 5
    np.testing.assert_array_equal(c.kp, [20, 20, 1000])
    np.testing.assert_array_equal(c.kd, [10, 10, 200])
    np.testing.assert_allclose(c.J0_ref, [1 / 8, 1 / 8, 1 / 6])
    np.testing.assert_allclose(c.J_ref, np.tile([0.04, 0.04, 0.08], (3, 1)))
    assert (c.kR0, c.kOmega0, c.kR, c.kOmega) == (20, 10, 1, 1)
    assert (c.cq, c.h_x0, c.h_R0, c.h_xi) == (0.01, 1, 0.1, 0.1)
    np.testing.assert_array_equal(s.gamma_x, [5000, 5000, 1000])
    np.testing.assert_array_equal(s.gamma_R, [1500, 1500, 100])
    np.testing.assert_array_equal(s.s_m, [0.01, 0.01, 0.1])
    np.testing.assert_allclose(s.J0_max, [0.75, 0.75, 1 / 3])
    assert s.m0_max == 6.0 and s.enabled
    np.testing.assert_array_equal(s.Q, [[0.05, 0.05], [0.05, 0.05], [1, 1]])
    np.testing.assert_array_equal(s.x_centres[2], [[-1, -.5, 0, .5, 1]] * 2)
    np.testing.assert_array_equal(s.x_widths, [[1] * 5, [1] * 5, [2] * 5])
    np.testing.assert_array_equal(s.R_widths, np.ones((3, 5)))
    assert not c.rho.flags.writeable


@pytest.mark.parametrize("section,key,value,message", [
    ("controller", "kq", -1.0, "controller.kq must be > 0"),
    ("controller", "kp", [1.0, 2.0], "controller.kp must have 3 values"),
    ("controller", "rho", [1.0] * 8, "controller.rho must have 9 values"),
    ("controller", "l", [1.0, 0.0, 1.0], "controller.l[1] must be > 0"),
    ("controller", "cable_feedforward", "raw", "controller.cable_feedforward must be one of"),
    ("controller", "accel_estimate", "magic", "controller.accel_estimate must be one of"),
    ("controller", "b1d", [0.0, 0.0, 0.0], "controller.b1d must be a non-zero"),
    ("controller", "cq", 30.0, "controller.cq = 30.0 too large"),
    ("controller", "kOmega", "1", "controller.kOmega must be numeric"),
    ("sanm", "c_R", 2.0, "sanm.c_R = 2.0 must be <"),
    ("sanm", "eta_m", [0.01, -0.01, 0.01], "sanm.eta_m[1] must be > 0"),
    ("sanm", "m0_max", 0.5, "sanm.m0_max/m0_min must bracket"),
    ("sanm", "rbf_neurons", 4, "sanm.rbf_x_centres must have 8 or 24 values"),
    ("sanm", "rbf_x_widths", [1.0, 1.0], "sanm.rbf_x_widths must have 3 or 15 values"),
    ("sanm", "Q3", [1.0, 0.0], "sanm.Q3[1] must be > 0"),
    ("sanm", "enabled", "yes", "sanm.enabled must be true or false"),
    ("sanm", "W_x_init", 100.0, "sanm.W_x_init slice 0 has norm"),
    # a key no parser reads (a typo) is named, never silently ignored
    ("controller", "kww", 40.0, "unknown parameter controller.kww"),
    ("sanm", "gama_x", [1.0, 1.0, 1.0], "unknown parameter sanm.gama_x"),
])
def test_bad_values_name_the_key(section, key, value, message):
    d = base_params()
    d[section][key] = value
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        Params.from_dict(d)


def test_missing_key_and_section_named():
    d = base_params()
    del d["controller"]["kw"]
    with pytest.raises(ConfigError, match="missing parameter controller.kw"):
        Params.from_dict(d)
    d = base_params()
    del d["sanm"]
    with pytest.raises(ConfigError, match="missing parameter section 'sanm'"):
        Params.from_dict(d)


def test_broadcast_and_per_slice_forms():
    d = base_params()
    d["sanm"]["eta_m"] = 0.02                              # scalar -> 3 axes
    d["sanm"]["rbf_R_centres"] = list(np.arange(30) / 30)  # 6*l: per slice
    d["sanm"]["rbf_R_widths"] = [1.5] * 15                 # 3*l: per slice, per neuron
    d["controller"]["J_ref"] = [0.04, 0.04, 0.08, 0.05, 0.05, 0.09, 0.04, 0.04, 0.08]
    p = Params.from_dict(d)
    np.testing.assert_array_equal(p.sanm.eta_m, [0.02] * 3)
    np.testing.assert_array_equal(p.sanm.R_centres[1, 0], np.arange(10, 15) / 30)
    np.testing.assert_array_equal(p.controller.J_ref[1], [0.05, 0.05, 0.09])


def test_ros_integer_values_accepted():
    d = base_params()
    d["controller"]["kq"] = 100          # ROS keeps ints as ints
    assert ControllerParams.from_dict(d["controller"]).kq == 100.0


def test_every_numeric_parameter_reaches_the_kernels_constants():
    """The kernels' constants are generated from the typed params (records.params_fields):
    a new gain is its params field, its YAML value and the kernel line that reads it; here
    every numeric field is in the constants record of each controller, with its value."""
    import dataclasses

    from sanm_payload_controller import AttitudeController, CableController, PayloadController
    p = Params.from_dict(base_params())
    c, s = p.controller, p.sanm
    pc, cc, ac = PayloadController(p), CableController(p.controller), AttitudeController(p.controller, 0)
    sources = [(pc, c, ()), (pc, s, ("l",)), (pc, s.robust, ()), (cc, c, ()), (ac, c, ())]
    for ctrl, params, skipped in sources:
        names = ctrl.constants.dtype.names
        for f in dataclasses.fields(params):
            v = getattr(params, f.name)
            if f.name in skipped or isinstance(v, (str, dict)) or dataclasses.is_dataclass(v):
                continue
            assert f.name in names, f"{type(params).__name__}.{f.name} is not in {type(ctrl).__name__}'s constants"
            np.testing.assert_array_equal(ctrl.constants[0][f.name], v)
