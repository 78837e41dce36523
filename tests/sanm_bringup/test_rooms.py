"""sanm_bringup's rooms (docs/architecture.md, "The floors: packages, and the rooms
of sanm_bringup"): every module lives in a room, a room imports only the rooms below
it (no import points back up a floor, none sideways on the top floor), the ROS-free
rooms never import rclpy, and the top level holds only thin entry points."""
from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[2] / "src" / "sanm_bringup" / "sanm_bringup"

#: each room and the rooms it may import (the floors: common, analysis, bags, then the rest)
MAY_IMPORT = {
    "common": set(),
    "analysis": {"common"},
    "bags": {"analysis", "common"},
    "live": {"bags", "analysis", "common"},
    "verbs": {"bags", "analysis", "common"},
    "sweeps": {"bags", "analysis", "common"},
    "orchestration": {"bags", "analysis", "common"},
}
ROS_FREE = {"common", "analysis", "sweeps"}
#: the top level: the package's __init__ and the commands users type (python -m sanm_bringup.<tool>)
ENTRY_POINTS = {"__init__", "run", "demo", "sweep", "long_runs", "soak", "team_scenarios", "bag_cli"}


def _imports(path: Path, room: str) -> set[str]:
    """The modules ``path`` imports, absolute (relative ones resolved from sanm_bringup.<room>)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ["sanm_bringup", room][:max(0, 3 - node.level)]
                mod = ".".join(base + ([node.module] if node.module else []))
                out |= {mod} if node.module else {f"{mod}.{a.name}" for a in node.names}
            else:
                out.add(node.module)
    return out


def test_every_module_is_in_a_room_or_an_entry_point():
    assert {p.name for p in PKG.iterdir() if p.is_dir() and not p.name.startswith("__")} == set(MAY_IMPORT)
    assert {p.stem for p in PKG.glob("*.py")} == ENTRY_POINTS
    for room in MAY_IMPORT:
        assert (PKG / room / "__init__.py").read_text().strip(), f"{room}/__init__.py says what the room holds"


def test_no_import_points_back_up_a_floor():
    bad = []
    for room, allowed in MAY_IMPORT.items():
        for path in sorted((PKG / room).glob("*.py")):
            for mod in _imports(path, room):
                parts = mod.split(".")
                if parts[0] != "sanm_bringup":
                    continue
                target = parts[1] if len(parts) > 1 else ""
                if target != room and target not in allowed:
                    bad.append(f"{room}/{path.name} imports {mod}")
    assert not bad, bad


def test_the_ros_free_rooms_never_import_rclpy():
    bad = [f"{room}/{p.name}" for room in ROS_FREE for p in sorted((PKG / room).glob("*.py"))
           if any(m.split(".")[0] in ("rclpy", "rosidl_runtime_py") for m in _imports(p, room))]
    assert not bad, bad


def test_the_entry_points_are_thin():
    for name in ENTRY_POINTS - {"__init__"}:
        text = (PKG / f"{name}.py").read_text()
        assert len(text.splitlines()) <= 10, name
        assert "def " not in text and "class " not in text, name
