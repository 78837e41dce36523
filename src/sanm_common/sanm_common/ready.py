"""Every node's one "ready" line: who it is, and for which run, once it has joined the graph.

    ready: /quad2/attitude_controller (vehicle 2, scenario group_b, controller sanm)
    ready: /cable_sim (vehicle 1-3, scenario group_b, controller sanm)
    ready: /payload_controller (vehicle -, scenario group_b, controller sanm)

logged once (INFO) by the plant, each controller and the recorder when the node
has joined the graph: its beacon admitted it (:meth:`sanm_common.liveliness.Beacon.admitted`:
no earlier node of its name on the ROS domain, ``ADMIT_WAIT`` s after its hello),
or at its first spin when it has no beacon (``sim.liveliness_lease`` 0). A node
whose role another holds never logs it (it leaves). The line reads what the node
itself runs with (its own parameters), so a by-hand graph started with different
settings per terminal shows it in the terminals.
"""
from __future__ import annotations

from typing import Mapping

#: [s wall] how often a node looks whether it has joined yet (until it has)
PERIOD = 0.1


def controller_label(params: Mapping, name: str) -> str:
    """The controller node ``name``'s parameters select (sanm_common.run_params): the one the
    payload controller runs, the one another node was told, or ``not told``."""
    from .run_params import RUNNER, told
    return told(params, name == RUNNER) or "not told"


def ready_line(name: str, params: Mapping, vehicle=None) -> str:
    """The ready line of node ``name`` (fully qualified) with ``params`` (nested);
    ``vehicle``: its vehicle id, a range (the plant), or None (``-``)."""
    scenario = (params.get("scenario", {}) or {}).get("name", "unnamed")
    return (f"ready: {name} (vehicle {'-' if vehicle in (None, '') else vehicle}, scenario {scenario}, "
            f"controller {controller_label(params, name)})")


class Ready:
    """Logs ``node``'s ready line once its ``beacon`` (None: none) admits it (module docstring)."""

    def __init__(self, node, params: Mapping, beacon, vehicle=None, period: float = PERIOD) -> None:
        self.node, self.beacon = node, beacon
        self.line = ready_line(node.get_fully_qualified_name(), params, vehicle)
        self.logged = False
        self._timer = node.create_timer(period, self.check)

    def check(self) -> bool:
        """Log the line if the node has joined now (the timer's callback); True once logged."""
        if self.logged:
            return True
        if self.beacon is not None and (self.beacon.displaced or not self.beacon.admitted()):
            return False
        self.logged = True
        self._timer.cancel()
        self.node.get_logger().info(self.line)      # (looked up now: tests capture the logger)
        return True
