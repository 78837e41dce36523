"""config/foxglove/layout.json, the layout docs/usage.md has the user open in Foxglove
(Layouts -> Import from file): every panel in the arrangement is configured, the 3D
panel shows the markers in the frame /tf publishes, and every plotted series names a
topic of the graph and a numeric field its type has (the project's typestore)."""
from __future__ import annotations

import json
import re

from tests.conftest import CONFIG

LAYOUT = CONFIG / "foxglove" / "layout.json"
NUMERIC = {"float64", "float32", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64"}


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def _field_kind(ts, type_name: str, path: str) -> str:
    """The primitive type at ``path`` (``a.b[2].c``) of ``type_name``; AssertionError if none."""
    from rosbags.interfaces import Nodetype
    kind, arg = Nodetype.NAME, type_name
    for name, index in re.findall(r"(\w+)(?:\[(\d+)\])?", path):
        assert kind == Nodetype.NAME, (type_name, path)
        fields = dict(ts.fielddefs[arg][1])
        assert name in fields, f"{type_name} has no field {name!r} ({path})"
        kind, arg = fields[name]
        if index:
            assert kind in (Nodetype.ARRAY, Nodetype.SEQUENCE), (type_name, path)
            if kind == Nodetype.ARRAY:
                assert int(index) < arg[1], (type_name, path)
            kind, arg = arg[0]
    assert kind == Nodetype.BASE, (type_name, path)
    return arg[0]


def test_every_panel_of_the_arrangement_is_configured():
    d = json.loads(LAYOUT.read_text())
    assert sorted(_leaves(d["layout"])) == sorted(d["configById"])
    kinds = sorted(k.split("!")[0] for k in d["configById"])
    assert kinds == ["3D", "Plot", "Plot", "Plot", "Plot"]


def test_3d_panel_shows_the_markers_in_a_published_frame():
    from cable_sim.tf_frames import WORLD, frames
    from sanm_common.topics import MARKERS
    d = json.loads(LAYOUT.read_text())
    three = d["configById"]["3D!sanm"]
    assert three["followTf"] == WORLD
    assert three["topics"] == {MARKERS: {"visible": True}}
    assert {k.removeprefix("frame:") for k in three["transforms"]} <= set(frames(3))


def test_every_series_is_a_numeric_field_of_a_graph_topic():
    from sanm_common.topics import graph_topic_types
    from sanm_common.typestore import typestore
    ts, types = typestore(), graph_topic_types(3)
    d = json.loads(LAYOUT.read_text())
    plotted = set()
    for pid, cfg in d["configById"].items():
        if not pid.startswith("Plot!"):
            continue
        assert cfg["paths"], pid
        for s in cfg["paths"]:
            topic, _, path = s["value"].partition(".")
            assert topic in types, s["value"]
            assert _field_kind(ts, types[topic], path) in NUMERIC, s["value"]
            assert s["timestampMethod"] == "headerStamp"        # simulation time, live and from a bag alike
            plotted.add(s["value"])
    # what the issue asks for: position error, tensions, m0_hat, thrust per vehicle
    assert {"/payload/wrench_command.e_x.x", "/system_state.cables[0].tension", "/sanm/diagnostics.m0_hat[0]",
            "/quad1/command.thrust", "/quad3/command.thrust"} <= plotted
