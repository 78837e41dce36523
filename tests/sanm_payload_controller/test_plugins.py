"""sanm_payload_controller.plugins: loading a plug-in by name (every fault one line), the
adapters' contract (what they compute, what they pass on, what they reject), the example
PDWrench. ROS-free; the plug-ins are tests/sanm_payload_controller/plugin_cases.py."""
from __future__ import annotations

import copy

import numpy as np
import pytest

import plugin_cases as cases
from sanm_common.errors import ConfigError, InputRejected
from sanm_payload_controller import plugins as pl

PD = "sanm_payload_controller.examples.pd_wrench:PDWrench"


@pytest.fixture(scope="module")
def base():
    from sanm_bringup.common.scenarios import scenario_params
    return scenario_params("group_b")


def _with(base, kind=None, cable=None, **case):
    p = copy.deepcopy(base)
    if kind is not None:
        p["controller"]["kind"] = kind
    if cable is not None:
        p["controller"]["cable_kind"] = cable
    if case:
        p.setdefault("plugins", {})["case"] = case
    return p


def _state(n=3, dx=(0.1, -0.2, 0.05)):
    from sanm_common.reference import Reference
    from sanm_common.so3 import expm_so3
    return {"x0": np.array(dx, float), "v0": np.array([0.3, 0.0, -0.1]), "R0": expm_so3([0.02, -0.01, 0.03]),
            "W0": np.array([0.01, 0.02, -0.03]), "q": np.tile([0.0, 0.0, -1.0], (n, 1)), "w": np.zeros((n, 3))}


def _ref(base, t=0.5):
    from sanm_common.reference import Reference
    return Reference.from_dict(base["reference"]).evaluate(t)


# ---- loading: one line naming the key and the fault ----------------------------------------
LOAD_CASES = {
    "no such module": ("nopkg_sanm.mod:Ctrl", "no module named 'nopkg_sanm'"),
    "no such file": ("/nonexistent/ctrl.py:Ctrl", "no such file /nonexistent/ctrl.py"),
    "no such class": (cases.kind("Nope"), "has no 'Nope'"),
    "not a class": (cases.kind("not_a_class"), "not_a_class is a int, not a class"),
    "no update": (cases.kind("NoUpdate"), "class NoUpdate has no update() method"),
    "__init__ raises": (cases.kind("RaisesInInit"), "RaisesInInit(params) raised KeyError: 'plugins.case.gain'"),
    "update raises": (cases.kind("Raises"), "failed: controller plug-in"),
    "returns a list": (cases.kind("ReturnsList"), "update returned a list, not a dict"),
    "no M_d": (cases.kind("NoMoment"), "update returned no 'M_d'"),
    "wrong shape": (cases.kind("WrongShape"), "update returned M_d of shape (4,), expected (3,)"),
    "NaN": (cases.kind("ReturnsNaN"), "update returned F_d that is not finite (NaN/inf)"),
    "mass not > 0": (cases.kind("NegativeMass"), "update returned m0_hat that is not > 0"),
    "update's arguments": (cases.kind("TwoArgs"), "TwoArgs.update(t, state) cannot be called as "
                                                  "update(self, t, state, reference) or "
                                                  "update(self, t, dt, state, reference, cable_errors)"),
    "a module's typo": ("sanm_payload_controller.examples.pd_wrench:PDwrench", "has no 'PDwrench'"),
}


@pytest.mark.parametrize("case", list(LOAD_CASES))
def test_a_plugin_that_cannot_be_loaded_is_one_config_error_line(base, case):
    kind, phrase = LOAD_CASES[case]
    with pytest.raises(ConfigError) as e:
        pl.payload_controller(_with(base, kind))
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"controller.kind = {kind!r}: "), msg
    assert phrase in msg, msg


def test_a_module_that_raises_on_import_is_one_line(base, tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("raise RuntimeError('no gains\\nat all')\n")
    with pytest.raises(ConfigError, match=r"importing .*broken.py raised RuntimeError: no gains at all$"):
        pl.payload_controller(_with(base, f"{bad}:Ctrl"))


def test_a_plugin_name_in_the_wrong_form_is_refused_before_any_import(base):
    from sanm_payload_controller.params import Params
    for bad in ("mypkg.mod:", ":Cls", "my pkg:Cls", "sanm:stable", "a.py:Cls:More"):
        with pytest.raises(ConfigError, match="controller.kind"):
            Params.from_dict(_with(base, bad))


def test_a_relative_file_path_is_from_the_current_directory_and_module_names_too(base, tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "mine.py").write_text(
        "import numpy as np\nclass Mine:\n    def __init__(self, params): pass\n"
        "    def update(self, t, dt, state, reference, cable_errors):\n"
        "        return {'F_d': np.array([0.0, 0.0, 1.5]), 'M_d': np.zeros(3)}\n")
    (tmp_path / "mine_mod.py").write_text((tmp_path / "sub" / "mine.py").read_text())
    monkeypatch.chdir(tmp_path)
    for kind in ("sub/mine.py:Mine", "mine_mod:Mine"):
        pc = pl.payload_controller(_with(base, kind))
        out = pc.update(0.0, 0.0025, _state(), _ref(base, 0.0))
        assert out["F_d"].tolist() == [0.0, 0.0, 1.5], kind


def test_an_absolute_file_path_and_a_path_with_a_tilde_load(base, tmp_path, monkeypatch):
    (tmp_path / "abs_mine.py").write_text(
        "import numpy as np\nclass Mine:\n    def __init__(self, params): pass\n"
        "    def update(self, t, state, reference):\n"
        "        return {'F_d': np.array([0.0, 0.0, 2.5]), 'M_d': np.zeros(3)}\n")
    monkeypatch.setenv("HOME", str(tmp_path))
    for kind in (f"{tmp_path / 'abs_mine.py'}:Mine", "~/abs_mine.py:Mine"):
        pc = pl.payload_controller(_with(base, kind))
        assert pc.update(0.0, 0.0025, _state(), _ref(base, 0.0))["F_d"].tolist() == [0.0, 0.0, 2.5], kind


def test_a_module_plugin_from_the_current_directory_without_it_on_sys_path(base, tmp_path, monkeypatch):
    """A node started by `ros2 run` has no "" on sys.path: the loader puts the current
    directory there, so `controller.kind: mine_cwd:Mine` loads as `python -m` would."""
    import sys
    (tmp_path / "mine_cwd.py").write_text(
        "import numpy as np\nclass Mine:\n    def __init__(self, params): pass\n"
        "    def update(self, t, state, reference):\n"
        "        return {'F_d': np.array([0.0, 0.0, 3.5]), 'M_d': np.zeros(3)}\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    pc = pl.payload_controller(_with(base, "mine_cwd:Mine"))
    assert pc.update(0.0, 0.0025, _state(), _ref(base, 0.0))["F_d"].tolist() == [0.0, 0.0, 3.5]
    assert str(tmp_path) in sys.path


# ---- the payload adapter -----------------------------------------------------------------
def test_both_forms_of_update_are_called_with_their_arguments(base):
    """update(t, state, reference) gets t and no dt / cable errors; the full form gets all
    (test_the_plugin_gets_copies_and_no_plant_truth); both give the same outputs."""
    F, M = [1.0, -2.0, 30.0], [0.1, 0.2, -0.3]
    short = pl.payload_controller(_with(base, cases.kind("ShortForm"), F=F, M=M))
    full = pl.payload_controller(_with(base, cases.kind("Fixed"), F=F, M=M))
    assert (short.arity, full.arity) == (3, 5)
    errors = (np.zeros((3, 3)), np.ones((3, 3)))
    a = short.update(0.5, 0.0025, _state(), _ref(base), errors)
    b = full.update(0.5, 0.0025, _state(), _ref(base), errors)
    assert short.plugin.calls == [0.5]
    for k in b:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)



def test_the_adapter_computes_the_errors_and_fills_the_nominal_model(base):
    """e_x, e_v, e_R, e_W are the built-in's (the same error code); m0_hat, J0_hat the
    nominal m0', J0'; U_x = F_d, U_R = M_d; every SANM output zero; F_d, M_d the plug-in's."""
    from sanm_payload_controller.payload_control import PayloadController
    F, M = [1.0, -2.0, 30.0], [0.1, 0.2, -0.3]
    pc = pl.payload_controller(_with(base, cases.kind("Fixed"), F=F, M=M))
    assert isinstance(pc, pl.PluginPayloadController) and not pc.params.sanm.enabled
    builtin = PayloadController(_with(base, "baseline"))
    s, r = _state(), _ref(base)
    errors = (np.full((3, 3), 0.01), np.full((3, 3), -0.02))
    out = pc.update(0.5, 0.0025, s, r, errors)
    want = builtin.update(0.5, 0.0025, s, r, errors)
    for k in ("e_x", "e_v", "e_R", "e_W"):
        np.testing.assert_allclose(out[k], want[k], rtol=0, atol=1e-15, err_msg=k)
    assert np.linalg.norm(out["e_x"]) > 0.1 and np.linalg.norm(out["e_R"]) > 0.005    # (not a trivial state)
    c = pc.params.controller
    assert out["F_d"].tolist() == F and out["M_d"].tolist() == M
    assert out["U_x"].tolist() == F and out["U_R"].tolist() == M
    assert out["m0_hat"].tolist() == [c.m0_ref] * 3 and out["J0_hat"].tolist() == list(c.J0_ref)
    for k in ("delta_x0", "delta_R0", "delta_xi", "phi_x", "phi_R", "W_x", "W_R", "W_x_norm", "h_x", "y_x", "s_R"):
        assert not np.any(out[k]), k
    assert pc.cases.tolist() == [0] * 6 and pc.steps == 1
    # the node's gathers: the packed buffer holds the same values
    ix = pc.packed_index(["F_d", "M_d", "e_x"])
    np.testing.assert_array_equal(pc.packed.ravel()[ix], np.concatenate([F, M, out["e_x"]]))


def test_the_optional_outputs_replace_the_defaults(base):
    extra = {"U_x": [1.0, 2.0, 3.0], "U_R": [0.5, 0.5, 0.5], "m0_hat": [2.0, 2.0, 2.0],
             "J0_hat": [0.3, 0.3, 0.3], "delta_xi": np.arange(9.0).reshape(3, 3).tolist()}
    pc = pl.payload_controller(_with(base, cases.kind("Hover"), extra=extra))
    out = pc.update(0.5, 0.0025, _state(), _ref(base))
    for k, v in extra.items():
        np.testing.assert_array_equal(out[k], np.asarray(v), err_msg=k)


def test_runtime_faults_are_rejected_naming_the_plugin_and_the_last_output_stays(base):
    """After t_fail: raising (its message on one line), NaN, a wrong shape: InputRejected,
    and the adapter's last valid outputs are what they were (what the node holds)."""
    for how, phrase in (("raise", "update raised ZeroDivisionError: the plug-in's own bug on two lines"),
                        ("nan", "update returned F_d that is not finite (NaN/inf)"),
                        ("shape", "update returned F_d of shape (2,), expected (3,)")):
        kind = cases.kind("FailsLater")
        pc = pl.payload_controller(_with(base, kind, t_fail=0.01, how=how, F=[1.0, 2.0, 3.0]))
        pc.update(0.0, 0.0025, _state(), _ref(base, 0.0))
        before = pc.packed.copy()
        with pytest.raises(InputRejected) as e:
            pc.update(0.01, 0.0025, _state(), _ref(base, 0.01))
        assert str(e.value) == f"controller plug-in {kind}: {phrase}"
        np.testing.assert_array_equal(pc.packed, before)
        assert pc.steps == 1


def test_bad_inputs_are_rejected_before_the_plugin_is_called(base):
    pc = pl.payload_controller(_with(base, cases.kind("Records")))
    s = _state()
    s["R0"] = 2.0 * np.eye(3)
    with pytest.raises(InputRejected, match="state.R0 is not a rotation"):
        pc.update(0.0, 0.0025, s, _ref(base, 0.0))
    with pytest.raises(InputRejected, match="state.q must have shape"):
        pc.update(0.0, 0.0025, {**_state(), "q": np.zeros((2, 3))}, _ref(base, 0.0))
    assert pc.plugin.calls == []


def test_the_plugin_gets_copies_and_no_plant_truth(base):
    pc = pl.payload_controller(_with(base, cases.kind("Records")))
    assert "plant" not in pc.plugin.sections and "disturbances" not in pc.plugin.sections
    assert {"controller", "reference", "sim", "plugins"} <= set(pc.plugin.sections)
    s = _state()
    keep = copy.deepcopy(s)
    pc.update(0.25, 0.0025, s, _ref(base), (np.zeros((3, 3)), np.ones((3, 3))))
    t, dt, seen, errors = pc.plugin.calls[-1]
    assert (t, dt) == (0.25, 0.0025) and sorted(seen) == ["R0", "W0", "q", "v0", "x0"]
    np.testing.assert_array_equal(errors[1], np.ones((3, 3)))
    m = pl.payload_controller(_with(base, cases.kind("Mutates")))
    m.update(0.25, 0.0025, s, _ref(base))
    for k in keep:
        np.testing.assert_array_equal(s[k], keep[k], err_msg=k)


def test_the_probe_is_a_throwaway_instance(base):
    """Loading calls update once on an instance of its own; the one kept has seen nothing."""
    pc = pl.payload_controller(_with(base, cases.kind("Records")))
    assert pc.plugin.calls == [] and pc.steps == 0


# ---- the example ---------------------------------------------------------------------------
def test_pd_wrench_is_pd_plus_gravity_on_the_nominal_model(base):
    pc = pl.payload_controller(_with(base, PD))
    c, own = base["controller"], base["plugins"]["pd_wrench"]
    r = _ref(base)
    on_ref = {"x0": r["x"], "v0": r["v"], "R0": r["R"], "W0": r["W"], "q": np.tile([0.0, 0.0, -1.0], (3, 1))}
    out = pc.update(0.5, 0.0025, on_ref, r)
    np.testing.assert_allclose(out["F_d"], c["m0_ref"] * (r["a"] + [0.0, 0.0, c["g"]]), atol=1e-12)
    np.testing.assert_allclose(out["M_d"], 0.0, atol=1e-12)
    dx = np.array([0.1, -0.2, 0.01])
    out = pc.update(0.5, 0.0025, {**on_ref, "x0": r["x"] + dx}, r)
    np.testing.assert_allclose(out["F_d"], c["m0_ref"] * (-np.asarray(own["kp"]) * dx + r["a"] + [0, 0, c["g"]]),
                               atol=1e-9)
    assert isinstance(pc.plugin, pl.PayloadStage)


def test_pd_wrench_holds_a_heavier_payload_under_gravity_at_the_offset_its_model_predicts():
    """The example in the ROS-free closed loop (plant, cable and attitude controllers as the
    nodes run them): a 3 kg payload against the nominal m0' = 1 kg, at rest 1 cm below a
    hover reference. The PD lifts it and holds it, without integral action, at the
    steady-state offset of its nominal model: the cable stage feeds the vehicles (masses
    m_i, sum M_q) forward with the acceleration the model predicts, U_x / m0' - g, so at rest
    m0 g = F_d,z + M_q (F_d,z / m0' - g) with F_d,z = m0' (g - kp_z e_z), i.e.
    e_z = -((m0 + M_q) / (m0' + M_q) - 1) g / kp_z (-4.905 mm here); no horizontal drift,
    no attitude error, the cables taut throughout and no command refused."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    m0 = 3.0
    p = scenario_params("group_a", {"controller": {"kind": PD}, "reference": {"type": "hover"},
                                    "plant": {"m0": m0}, "initial": {"mode": "hover", "x0": [0.0, 0.0, 0.99]}})
    c, g, Mq = p["controller"], p["plant"]["g"], sum(p["plant"]["m"])
    want = -((m0 + Mq) / (c["m0_ref"] + Mq) - 1.0) * g / p["plugins"]["pd_wrench"]["kp"][2]
    loop = NumpyLoop(p)
    assert isinstance(loop.pc, pl.PluginPayloadController)
    tr = loop.run(4.0)
    assert loop.ending is None, loop.ending
    e = tr["e_x"]
    assert e[0, 2] == pytest.approx(-0.01)
    assert e[-1, 2] == pytest.approx(want, rel=1e-4), (e[-1], want)
    assert np.abs(e[:, :2]).max() < 1e-9 and np.abs(tr["e_R"]).max() < 1e-9
    assert tr["taut"].all() and tr["min_T"].min() > 5.0
    assert loop.cable_summary()["rejected_commands"] == 0
    # the payload rises monotonically to the offset (the PD's poles are real: kd^2 > 4 kp)
    assert np.all(np.diff(e[:, 2]) >= -1e-12)


def test_pd_wrench_refuses_a_bad_gain_in_one_line(base):
    p = _with(base, PD)
    p["plugins"]["pd_wrench"]["kR"] = -1.0
    with pytest.raises(ConfigError, match=r"PDWrench\(params\) raised ValueError: plugins.pd_wrench: every gain"):
        pl.payload_controller(p)


# ---- the cable stage -----------------------------------------------------------------------
def test_a_fixed_wrench_reaches_the_cable_controller_as_the_builtin_would_take_it(base):
    """In the ROS-free loop (the chain as the nodes run it): the cable controller's u is
    CableController's for that wrench (with the adapter's defaults U_x = F_d, U_R = M_d,
    m0_hat = m0', J0_hat = J0', delta_xi = 0), step after step."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_payload_controller.cable_control import CableController
    F, M = np.array([0.5, -0.4, 12.0]), np.array([0.05, -0.02, 0.01])
    loop = NumpyLoop(_with(base, cases.kind("Fixed"), F=F.tolist(), M=M.tolist()))
    seen = []
    control = loop.control

    def spy():
        st = {k: v.copy() for k, v in loop.state_dict().items()}
        out = control()
        seen.append((out[0], st, {k: v.copy() for k, v in out[2].items()}))
        return out
    loop.control = spy
    loop.run(5 * loop.dt)
    c = base["controller"]
    nominal = {"U_x": F, "U_R": M, "m0_hat": np.full(3, c["m0_ref"]), "J0_hat": np.array(c["J0_ref"])}
    ref = CableController(base)
    assert len(seen) == 5
    for t, st, co in seen:
        want = ref.update(t, loop.dt, st, F, M, np.zeros((3, 3)), payload=nominal)
        np.testing.assert_array_equal(co["u"], want["u"])
        np.testing.assert_array_equal(co["mu_d"], want["mu_d"])
    assert np.linalg.norm(seen[-1][2]["u"]) > 1.0 and not np.allclose(seen[0][2]["u"], seen[-1][2]["u"])


@pytest.mark.parametrize("cls", ["CableDelegate", "CableUOnly"])
def test_a_cable_plugin_that_is_the_builtin_gives_the_builtins_run(base, cls):
    """The cable stage as a plug-in that returns the built-in's u (and mu_d, q_d, w_d, or
    not): the adapter's derived e_q, e_w (which SANM's Delta_bar_xi law reads) and the
    whole closed loop are the built-in's, over 100 steps of Group B with SANM."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_common.run_params import controller_choice
    p = _with(base, "sanm", cable=cases.kind(cls))
    assert controller_choice(p).label == f"sanm+cable={cases.kind(cls)}"
    a, b = NumpyLoop(p), NumpyLoop(_with(base, "sanm"))
    assert isinstance(a.cc, pl.PluginCableController)
    a.run(0.25)
    b.run(0.25)
    assert a.ending is None and b.ending is None and a.k == b.k == 100
    np.testing.assert_allclose(a.plant.state_vector, b.plant.state_vector, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.cable_errors[0], b.cable_errors[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.pc.estimates["m0_bar"], b.pc.estimates["m0_bar"], rtol=0, atol=1e-12)


def test_a_cable_plugin_of_the_short_form_gives_the_builtins_run(base):
    """update(t, state, F_d, M_d): with a fixed payload wrench (the adapter's nominal model)
    the closed loop is the built-in cable controller's, over 40 steps."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    F, M = [0.5, -0.4, 12.0], [0.05, -0.02, 0.01]
    a = NumpyLoop(_with(base, cases.kind("Fixed"), cable=cases.kind("CableShortForm"), F=F, M=M))
    b = NumpyLoop(_with(base, cases.kind("Fixed"), F=F, M=M))
    assert a.cc.arity == 4
    a.run(0.1)
    b.run(0.1)
    assert a.ending is None and b.ending is None and a.k == b.k == 40
    np.testing.assert_allclose(a.plant.state_vector, b.plant.state_vector, rtol=0, atol=1e-12)
    assert np.linalg.norm(a.plant.state_vector - NumpyLoop(_with(base, cases.kind("Fixed"), F=F, M=M))
                          .plant.state_vector) > 1e-3          # (the run moved the state)


def test_a_cable_plugin_returning_nan_is_rejected_and_a_bad_one_is_one_line(base):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    kind = cases.kind("CableNaN")
    with pytest.raises(ConfigError, match=r"^controller.cable_kind = .*CableNaN.*update returned u that is not finite"):
        NumpyLoop(_with(base, cable=kind))
    with pytest.raises(ConfigError, match=r"^controller.cable_kind = 'nopkg_sanm:C': no module named"):
        pl.cable_controller(_with(base, cable="nopkg_sanm:C"))
