"""ROS 2 parameters <-> the nested scenario dict the math libraries take.

Nodes are created with ``automatically_declare_parameters_from_overrides``
so that every parameter of the scenario files given with ``--params-file``
(or ``parameter_overrides=`` in tests) is declared, then read back as one
nested dict (``plant.m0`` -> ``{'plant': {'m0': ...}}``).
"""
from __future__ import annotations

from typing import Mapping

from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from .config import NODE_PARAMETERS, check_sections, flatten, nest
from .errors import ConfigError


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


def command_line_overrides(argv=None) -> dict[str, str]:
    """The ``-p name:=value`` / ``--param name:=value`` items of the ROS arguments of
    ``argv`` (default sys.argv), as given (values unparsed)."""
    import sys
    argv = list(sys.argv if argv is None else argv)
    out, in_ros = {}, False
    for i, a in enumerate(argv):
        if a == "--ros-args":
            in_ros = True
        elif a == "--":
            in_ros = False
        elif in_ros and a in ("-p", "--param") and i + 1 < len(argv):
            name, sep, value = argv[i + 1].partition(":=")
            if sep and name and ":" not in name:      # (node-qualified overrides are not ours to check)
                out[name] = value
    return out


def _yaml_value(text: str):
    import yaml
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _same(given, got) -> bool:
    """Did the parameter take the command line's value (``given``, YAML-parsed)?"""
    if isinstance(given, str) and not isinstance(got, str):
        try:                          # PyYAML reads '1e-3' as text, rcl as a number
            given = float(given)
        except ValueError:
            return False
    if isinstance(given, bool) or isinstance(got, bool):
        return type(given) is type(got) and given == got
    if isinstance(given, (int, float)) and isinstance(got, (int, float)):
        return given == got
    if isinstance(given, (list, tuple)) and isinstance(got, (list, tuple)):
        return len(given) == len(got) and all(_same(x, y) for x, y in zip(given, got))
    return given == got


def check_command_line(flat: Mapping, argv=None) -> None:
    """A ``-p`` override that the parameter did not take is a ConfigError naming it.

    rcl drops a string given with -p for a parameter a params file gave a number
    (``-p controller.kOmega0:=abc``) without a word, and the node would run with the
    file's value."""
    for name, text in command_line_overrides(argv).items():
        if name in flat and not _same(_yaml_value(text), flat[name]):
            got = flat[name]
            raise ConfigError(f"-p {name}:={text}: not taken, the parameter is still {got!r} "
                              f"({type(got).__name__}); give a value of that type")


def node_params(node) -> dict:
    """Every parameter of ``node`` as a nested dict (arrays as lists); a ``-p``
    override the parameter did not take is a ConfigError (:func:`check_command_line`)."""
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
    check_command_line(flat)
    nested = nest(flat)
    check_sections(nested, "parameters", NODE_PARAMETERS)
    return nested


#: the run's liveliness kind: its members' writers offer it and their readers ask for it
RUN_LIVELINESS = LivelinessPolicy.MANUAL_BY_TOPIC


def data_qos(depth: int, durable: bool = True) -> QoSProfile:
    """QoS of every data topic of the graph: RELIABLE, KEEP_LAST(depth) with a
    deep history (``sim.qos_depth``), so a slow recorder never loses a message.

    ``durable`` (default): TRANSIENT_LOCAL, the writers' and the recorder's (a durable
    reader connects only to durable writers); ``durable=False``: VOLATILE, the
    controllers' and the plant's inputs.
    A reader matches a writer when it has the writer's announcement, the writer the
    reader when it has the reader's: the two happen apart, and until the writer has
    matched, what it publishes does not reach that reader. The recorder opened its
    gate on its own side's match, and a plant that then started lost the recorder
    the first steps of the topics whose writers had not matched it yet (142-185
    steps of a 60 s split-layout run; every step of a 0.25 s one). A durable writer
    gives a reader it matches late its history (up to ``depth`` samples), so the bag
    holds every step from the first; the controllers' readers stay VOLATILE (a
    durable writer serves them as a volatile one: a lockstep join never gets old steps).

    Liveliness MANUAL_BY_TOPIC (lease infinite: nothing is asserted but the messages
    themselves) is the run's admission: DDS connects a reader that asks for it only to
    writers that offer it, so a publisher of the default QoS (AUTOMATIC) on a graph
    topic - ``ros2 topic pub``, a replayed bag, a stray script - never reaches a member
    of the run or its bag (the recorder names it: :func:`is_run_qos`); any reader of
    the default QoS still takes the run's messages (a viewer, ``ros2 topic echo``)."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      liveliness=RUN_LIVELINESS,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE)


def is_run_qos(qos) -> bool:
    """An endpoint's QoS (TopicEndpointInfo.qos_profile) is the run's (:func:`data_qos`)."""
    return getattr(qos, "liveliness", None) == RUN_LIVELINESS
