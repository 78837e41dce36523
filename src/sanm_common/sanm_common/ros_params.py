"""ROS 2 parameters <-> the nested scenario dict the math libraries take.

Nodes are created with ``automatically_declare_parameters_from_overrides``
so that every parameter of the scenario files given with ``--params-file``
(or ``parameter_overrides=`` in tests) is declared, then read back as one
nested dict (``plant.m0`` -> ``{'plant': {'m0': ...}}``).
"""
from __future__ import annotations

from typing import Mapping

from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from .config import flatten, nest


def overrides(nested: Mapping) -> list[Parameter]:
    """Nested scenario dict -> rclpy parameter overrides."""
    out = []
    for name, value in flatten(nested).items():
        if isinstance(value, (list, tuple)):
            if all(isinstance(v, bool) for v in value):
                value = [bool(v) for v in value]
            elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                value = [float(v) for v in value]   # ROS arrays must be homogeneous
        out.append(Parameter(name, value=value))
    return out


def node_params(node) -> dict:
    """Every parameter of ``node`` as a nested dict (arrays as lists)."""
    flat = {}
    for name, p in node.get_parameters_by_prefix("").items():
        if name == "use_sim_time":
            continue
        v = p.value
        if hasattr(v, "tolist"):
            v = v.tolist()
        elif isinstance(v, (list, tuple)):
            v = list(v)
        flat[name] = v
    return nest(flat)


def data_qos(depth: int) -> QoSProfile:
    """QoS of every data topic of the graph: RELIABLE, KEEP_LAST(depth) with a
    deep history (``sim.qos_depth``), so a slow recorder never loses a message."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
