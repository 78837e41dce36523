"""Several nodes of the graph in one process: a composed deployment.

    ros2 run sanm_bringup container vehicles       --ros-args --params-file ...
    ros2 run sanm_bringup container ground_station --ros-args --params-file ...
    ros2 run sanm_bringup container all            --ros-args --params-file ... -p recorder.output:=bags/x

The nodes stay the separate rclpy Nodes they are under ``ros2 run`` (same
classes, names, namespaces and topics; they talk only over topics) - as a
ROS 2 component container composes C++ nodes, this process holds several
Python nodes on one executor, so that DDS delivers between them inside the
process instead of through shared memory and another process's wake-up.
Results do not depend on the grouping (tests/integration/test_layouts.py
compares the bags of every layout).

Parts (positional arguments, any mix):

* ``plant`` (cable_sim), ``payload_controller``, ``cable_controller``,
  ``recorder``;
* ``attitude_controller`` (all n, namespaces /quad<i>, vehicle_id i) or
  ``attitude_controller:<i>`` (one);
* ``vehicles`` = plant + every attitude controller;
  ``ground_station`` = payload + cable controller;
  ``all`` = every node of the graph including the recorder.

Parameters come from ``--ros-args`` as for any node (``vehicle_id`` and the
namespace of each attitude controller are set per node here). The process
ends when every node that can finish has (the plant, the recorder), or on
SIGINT/SIGTERM; exit code: the highest of its nodes' (0 = the run
completed). The layouts that ``run``/``demo --layout`` start are in
:mod:`sanm_bringup.orchestration.layouts`.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable

from sanm_common import topics
from sanm_common.errors import ConfigError

NODES = ("plant", "payload_controller", "cable_controller", "attitude_controller", "recorder")
GROUPS = {
    "vehicles": ("plant", "attitude_controller"),
    "ground_station": ("payload_controller", "cable_controller"),
    "all": ("plant", "payload_controller", "cable_controller", "attitude_controller", "recorder"),
}


def expand(parts: list[str], n: int) -> list[tuple[str, int | None]]:
    """Parts -> [(node kind, vehicle id or None)], in start order (recorder
    first, plant last: the plant waits for the others anyway)."""
    if not parts:
        raise ConfigError("container: name the nodes to compose (e.g. 'vehicles', 'ground_station', 'all'; "
                          f"parts: {', '.join(NODES)}, attitude_controller:<i>)")
    out: list[tuple[str, int | None]] = []
    for part in parts:
        kinds = GROUPS.get(part, (part,))
        for kind in kinds:
            name, _, vid = kind.partition(":")
            if name not in NODES or (vid and name != "attitude_controller"):
                raise ConfigError(f"container: unknown part '{part}' (parts: {', '.join(NODES)}, "
                                  f"attitude_controller:<i>, groups: {', '.join(GROUPS)})")
            if name == "attitude_controller":
                if vid:
                    if not vid.isdigit() or not 1 <= int(vid) <= n:
                        raise ConfigError(f"container: '{part}': vehicle id must be 1..{n}")
                    ids = [int(vid)]
                else:
                    ids = list(range(1, n + 1))
                out += [(name, i) for i in ids]
            else:
                out.append((name, None))
    seen = set()
    unique = [x for x in out if not (x in seen or seen.add(x))]
    order = {"recorder": 0, "payload_controller": 1, "cable_controller": 2, "attitude_controller": 3, "plant": 4}
    return sorted(unique, key=lambda x: (order[x[0]], x[1] or 0))


def factory(kind: str, vid: int | None, **kwargs) -> Callable[[], object]:
    """A zero-argument constructor of one node (``kwargs``: e.g. ``context=``)."""
    from rclpy.parameter import Parameter

    def make():
        if kind == "plant":
            from cable_sim.plant_node import PlantNode
            return PlantNode(**kwargs)
        if kind == "payload_controller":
            from sanm_payload_controller.payload_controller_node import PayloadControllerNode
            return PayloadControllerNode(**kwargs)
        if kind == "cable_controller":
            from sanm_payload_controller.cable_controller_node import CableControllerNode
            return CableControllerNode(**kwargs)
        if kind == "attitude_controller":
            from sanm_payload_controller.attitude_controller_node import AttitudeControllerNode
            ov = list(kwargs.pop("parameter_overrides", [])) + [Parameter("vehicle_id", value=int(vid))]
            return AttitudeControllerNode(namespace=topics.vehicle_ns(vid), parameter_overrides=ov, **kwargs)
        from ..bags.recorder_node import RecorderNode
        return RecorderNode(**kwargs)
    return make


def vehicle_count() -> int:
    """n of the parameters given to this process (what the attitude controllers will read)."""
    from rclpy.node import Node
    from sanm_common.ros_params import node_params
    from sanm_payload_controller.params import as_controller_params

    probe = Node("sanm_container_probe", automatically_declare_parameters_from_overrides=True,
                 allow_undeclared_parameters=True, start_parameter_services=False)
    try:
        return as_controller_params(node_params(probe)).n
    finally:
        probe.destroy_node()


def main(argv=None) -> int:
    import rclpy
    from rclpy.utilities import remove_ros_args

    from sanm_common.ros_spin import init, run_nodes

    argv = list(sys.argv if argv is None else argv)
    parts = remove_ros_args(argv)[1:]
    if any(p in ("-h", "--help") for p in parts):
        print(__doc__)
        return 0
    try:
        init(args=argv)
    except Exception as exc:      # rcl's RCLError: a --params-file missing or not YAML
        from sanm_common.ros_spin import init_error
        print(f"{Path(argv[0]).stem if argv else 'container'}: {init_error(exc)}", file=sys.stderr)
        return 2
    try:
        needs_n = any(p.startswith("attitude_controller") or "attitude_controller" in GROUPS.get(p, ())
                      for p in parts)
        nodes = expand(parts, vehicle_count() if needs_n else 0)
    except ConfigError as exc:
        print(f"container: {str(exc).removeprefix('container: ')}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    return run_nodes([factory(kind, vid) for kind, vid in nodes], "container")


if __name__ == "__main__":
    sys.exit(main())
