"""sanm_common.run_params: the controller choice, each node's parameters as text and hash,
and which keys must agree between the nodes of a run (ROS-free)."""
from __future__ import annotations

import copy

import pytest

from sanm_common import run_params as rp
from sanm_common.errors import ConfigError

N = 3
MEMBERS = ["/cable_sim", "/payload_controller", "/cable_controller",
           *[f"/quad{i}/attitude_controller" for i in range(1, N + 1)], "/recorder"]


@pytest.fixture(scope="module")
def base():
    from sanm_bringup.common.scenarios import scenario_params
    return scenario_params("group_b")


def _with(params, **flat):
    """``params`` with dotted keys set (``controller__kind="baseline"`` -> controller.kind)."""
    p = copy.deepcopy(params)
    for dotted, v in flat.items():
        cur = p
        *head, last = dotted.split("__")
        for k in head:
            cur = cur.setdefault(k, {})
        cur[last] = v
    return p


def _run(base, per_node=None):
    """Every member's config: ``per_node`` name -> its parameters (default ``base``)."""
    per_node = per_node or {}
    out = {}
    for name in MEMBERS:
        p = per_node.get(name, base)
        if rp.role_of(name) == rp.ATTITUDE:
            p = {**p, "vehicle_id": int(name[5])}
        out[name] = rp.NodeConfig.of(name, p, rp.told(p, runs=name == rp.RUNNER))
    return out


# -- the controller choice -----------------------------------------------------------------
def test_the_shipped_files_tell_no_controller_and_the_runner_runs_sanm(base):
    c = rp.controller_choice(base)
    assert c == rp.Choice("sanm", None) and not c.stated
    assert rp.told(base, runs=True) == "sanm" and rp.told(base, runs=False) == ""


@pytest.mark.parametrize("flat, want", [
    ({"controller__kind": "baseline"}, rp.Choice("baseline", "controller.kind")),
    ({"controller__kind": "sanm"}, rp.Choice("sanm", "controller.kind")),
    ({"sanm__enabled": False}, rp.Choice("baseline", "sanm.enabled")),
    ({"sanm__enabled": True}, rp.Choice("sanm", "sanm.enabled")),
    ({"controller__kind": "baseline", "sanm__enabled": False}, rp.Choice("baseline", "controller.kind")),
])
def test_controller_kind_and_its_older_spelling(base, flat, want):
    assert rp.controller_choice(_with(base, **flat)) == want


@pytest.mark.parametrize("flat, phrase", [
    ({"controller__kind": "lqr"}, "controller.kind must be one of baseline, sanm or a plug-in's "
                                  "package.module:Class, got 'lqr'"),
    ({"controller__kind": "mypkg.mod:"}, "controller.kind = 'mypkg.mod:' is no plug-in name"),
    ({"controller__kind": "my pkg:Ctrl"}, "is no plug-in name"),
    ({"controller__kind": "mypkg.mod:Ctrl", "sanm__enabled": True}, "contradict each other"),
    ({"controller__cable_kind": "lqr"}, "controller.cable_kind must be"),
    ({"controller__kind": "baseline", "sanm__enabled": True}, "contradict each other"),
    ({"sanm__enabled": "yes"}, "sanm.enabled must be true or false"),
])
def test_a_bad_choice_is_a_config_error_naming_it(base, flat, phrase):
    with pytest.raises(ConfigError, match=phrase.replace("(", r"\(").replace(")", r"\)")):
        rp.controller_choice(_with(base, **flat))


@pytest.mark.parametrize("kind, parts", [
    ("mypkg.mod:Ctrl", ("mypkg.mod", "Ctrl")),
    ("mine:Outer.Inner", ("mine", "Outer.Inner")),
    ("plugins/my_pd.py:MyPD", ("plugins/my_pd.py", "MyPD")),
    ("/abs/path/to/x.py:X", ("/abs/path/to/x.py", "X")),
])
def test_a_plugin_is_named_by_module_or_file_and_class(base, kind, parts):
    """The form only (loading it is the payload controller's: sanm_payload_controller.plugins);
    the label a plug-in run carries is its name, and with a cable plug-in both."""
    assert rp.plugin_parts(kind) == parts and rp.is_plugin(kind)
    c = rp.controller_choice(_with(base, controller__kind=kind))
    assert c == rp.Choice(kind, "controller.kind") and c.label == kind
    assert rp.told(_with(base, controller__kind=kind), runs=False) == kind
    with_cable = _with(base, controller__kind=kind, controller__cable_kind="cab.les:Mine")
    assert rp.told(with_cable, runs=True) == f"{kind}+cable=cab.les:Mine"
    assert rp.split_label(rp.told(with_cable, runs=True)) == (kind, "cab.les:Mine")
    assert rp.controller_choice(_with(base, controller__kind=kind, sanm__enabled=False)).kind == kind
    assert rp.short_label(rp.told(with_cable, runs=True)) == f"{parts[1]}+Mine"


def test_sanm_colon_overlay_and_the_builtins_are_no_plugins():
    for name in ("sanm", "baseline", "sanm:stable", "sanm:stable+no_remedy", ""):
        assert not rp.is_plugin(name) and rp.short_label(name) == name


def test_the_cable_stage_must_agree_between_the_ground_station_nodes(base):
    """controller.cable_kind on the cable controller alone: the payload controller's label
    (the run's) would not name the cable stage that ran - refused; on both, the run's label
    names it and nothing differs."""
    cab = _with(base, controller__cable_kind="cab.les:Mine")
    diffs = rp.differences(_run(base, {"/cable_controller": cab}))
    assert [d.key for d in diffs] == ["controller.cable_kind"]
    assert dict((n, v) for v, ns in diffs[0].values for n in ns) == {"/payload_controller": "''",
                                                                        "/cable_controller": "'cab.les:Mine'"}
    both = _run(base, {"/cable_controller": cab, "/payload_controller": cab})
    assert rp.differences(both) == [] and rp.summary(both) == ("sanm+cable=cab.les:Mine", "group_b")


def test_a_plugin_on_the_ground_station_alone_is_the_runs_and_a_node_told_otherwise_refuses(base):
    kind = "mypkg.mod:Ctrl"
    gs = _with(base, controller__kind=kind)
    configs = _run(base, {"/payload_controller": gs, "/cable_controller": gs})
    assert rp.differences(configs) == [] and rp.summary(configs) == (kind, "group_b")
    told = _with(base, controller__kind="sanm")
    d, = rp.differences(_run(base, {"/payload_controller": gs, "/recorder": told}))
    assert d.key == "controller.kind" and d.values == ((kind, ("/payload_controller",)), ("sanm", ("/recorder",)))


def test_the_payload_controllers_params_run_what_the_choice_says(base):
    from sanm_payload_controller.params import Params
    for flat, kind in (({}, "sanm"), ({"controller__kind": "baseline"}, "baseline"),
                       ({"sanm__enabled": False}, "baseline"), ({"controller__kind": "mypkg.mod:Ctrl"}, "mypkg.mod:Ctrl")):
        p = Params.from_dict(_with(base, **flat))
        assert p.kind == kind and p.sanm.enabled == (kind == "sanm")


# -- a node's parameters as text -------------------------------------------------------------
def test_the_message_carries_the_yaml_and_its_hash_and_reads_back(base):
    from types import SimpleNamespace
    cfg = rp.NodeConfig.of("/payload_controller", base, "sanm", token="ab12cd34")
    f = cfg.fields()
    assert f["hash"] == rp.digest(f["parameters"]) and len(f["hash"]) == 64
    back = rp.NodeConfig.of_message(SimpleNamespace(**f))
    assert back == cfg and back.params["plant"]["n"] == 3
    # the same parameters, the same text and hash (keys sorted); another value, another hash
    assert rp.dump(dict(reversed(list(base.items())))) == f["parameters"]
    assert rp.NodeConfig.of("/x", _with(base, plant__m0=4.0), "").hash != cfg.hash


# -- what must agree -------------------------------------------------------------------------
def test_a_consistent_run_has_no_difference(base):
    assert rp.differences(_run(base)) == []
    assert rp.summary(_run(base)) == ("sanm", "group_b")


def test_the_motivating_mismatch_names_the_nodes_and_the_key(base):
    """Issue 27: the recorder and the vehicles told sanm.enabled false, the ground station
    not: the payload controller runs SANM, and the bag used to say baseline."""
    told = _with(base, sanm__enabled=False)
    configs = _run(base, {n: told for n in MEMBERS if n not in ("/payload_controller", "/cable_controller")})
    diffs = rp.differences(configs)
    assert [d.key for d in diffs] == ["controller.kind / sanm.enabled"]
    assert diffs[0].values == (("sanm", ("/payload_controller",)),
                               ("baseline", ("/cable_sim", "/quad1/attitude_controller", "/quad2/attitude_controller",
                                             "/quad3/attitude_controller", "/recorder")))
    line = rp.refusal(diffs)
    assert "\n" not in line
    assert ("controller.kind / sanm.enabled: sanm at /payload_controller (which runs it); baseline at /cable_sim, "
            "/quad1/attitude_controller, /quad2/attitude_controller, /quad3/attitude_controller, /recorder") in line


def test_controller_kind_on_the_ground_station_alone_is_enough(base):
    gs = _with(base, controller__kind="baseline")
    configs = _run(base, {"/payload_controller": gs, "/cable_controller": gs})
    assert rp.differences(configs) == []
    assert rp.summary(configs) == ("baseline", "group_b")
    # ... and on the payload controller alone; a node told what it runs agrees
    configs = _run(base, {"/payload_controller": gs, "/recorder": gs})
    assert rp.differences(configs) == [] and rp.summary(configs)[0] == "baseline"


def test_a_node_told_a_controller_the_runner_does_not_run(base):
    configs = _run(base, {"/cable_controller": _with(base, controller__kind="baseline")})
    d, = rp.differences(configs)
    assert d.key == "controller.kind" and d.values == (("sanm", ("/payload_controller",)),
                                                       ("baseline", ("/cable_controller",)))


@pytest.mark.parametrize("node, flat, key", [
    ("/recorder", {"scenario__name": "group_c"}, "scenario.name"),
    ("/quad2/attitude_controller", {"sim__control_rate": 200.0}, "sim.control_rate"),
    ("/cable_sim", {"sim__mode": "realtime"}, "sim.mode"),
    ("/cable_controller", {"controller__l": [1.0, 1.2, 1.0]}, "controller.l"),
    ("/quad1/attitude_controller", {"controller__m_ref": [1.0, 2.0, 1.0]}, "controller.m_ref"),
    ("/payload_controller", {"reference__paper_circle__radius": 3.0}, "reference.paper_circle.radius"),
    ("/quad3/attitude_controller", {"link__downlink__latency": 0.01}, "link.downlink.latency"),
])
def test_each_key_that_must_agree_is_named_where_it_differs(base, node, flat, key):
    d, = rp.differences(_run(base, {node: _with(base, **flat)}))
    assert d.key == key and node in dict((n, v) for v, ns in d.values for n in ns)


@pytest.mark.parametrize("node, flat", [
    ("/quad1/attitude_controller", {"controller__kR": 2.0}),       # an attitude gain: its nodes alike
    ("/cable_sim", {"plant__m0": 7.0}),                            # the plant's truth: the plant's alone
    ("/recorder", {"sim__control_rate": 200.0}),                   # a rate the recorder does not read
    ("/recorder", {"reference__paper_circle__radius": 3.0}),
    ("/payload_controller", {"sanm__gamma_x": [1.0, 1.0, 1.0]}),   # SANM's rates: only the runner reads them
])
def test_a_key_no_other_node_reads_is_not_compared(base, node, flat):
    assert rp.differences(_run(base, {node: _with(base, **flat)})) == []


def test_numbers_are_compared_by_value():
    assert rp.same(400, 400.0) and rp.same([1, 2.0], [1.0, 2]) and not rp.same(True, 1)
    assert not rp.same([1.0], [1.0, 1.0]) and rp.same({"a": [1]}, {"a": [1.0]})


def test_strangers_are_left_out_and_tokens_pick_the_members_config(base):
    configs = _run(base)
    configs["/live_view"] = rp.NodeConfig.of("/live_view", _with(base, plant__n=4), "baseline")
    assert rp.differences(configs) == []
    a = rp.NodeConfig.of("/payload_controller", base, "sanm", token="a")
    b = rp.NodeConfig.of("/payload_controller", base, "baseline", token="b")
    by_name = {"/payload_controller": {"b": b, "a": a}}
    assert rp.pick(by_name, {"/payload_controller": "a"})["/payload_controller"] is a
    assert rp.pick(by_name, {})["/payload_controller"] is b                 # unknown member: the first
    assert rp.pick(by_name, {"/payload_controller": "c"}) == {}             # the member's has not come
