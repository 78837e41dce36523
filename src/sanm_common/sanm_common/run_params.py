"""One run, one configuration: the controller choice, every node's effective parameters,
and the keys that must agree between the nodes of a run.

Every node of a run publishes, once at its start, the parameters it runs with on
``/sanm/node_params`` (sanm_msgs/NodeParameters: its name, its beacon's token, the
controller it runs or was told, the sha256 of the YAML, the YAML; :func:`announce`). The
writer is TRANSIENT_LOCAL with depth 1, so a reader that comes later - the plant, the
recorder, a tool - still gets every node's message. The recorder keeps them in the bag
(and ``bag info`` / ``bag report`` take the run's controller and scenario from them); the
plant compares them before it starts the run (:func:`differences`) and refuses a run
whose nodes disagree on a key of :data:`MUST_AGREE`, in one line naming the keys and the
nodes (:func:`refusal`).

**The controller choice** (:func:`controller_choice`) is ``controller.kind``: ``baseline``
(the existing geometric method, Lee 2018), ``sanm`` (:data:`CONTROLLER_KINDS`) or a
plug-in of the payload wrench stage named ``package.module:Class`` (importable) or
``path/to/file.py:Class`` (:func:`check_kind` checks the form only; the payload controller
loads it: sanm_payload_controller.plugins, docs/plugins.md). ``controller.cable_kind``
(default "": the built-in cable controller) names a plug-in of the cable stage the same
way; the cable controller runs it, and it is part of the run's controller label
(:attr:`Choice.label`: ``<kind>+cable=<cable_kind>``), so the payload and the cable
controller must agree on it (:data:`MUST_AGREE`). Only the payload controller
runs the payload stage, so it is the payload controller's to know: ``-p controller.kind:=baseline`` on
the ground station alone is enough, and a node that was told no controller has no say.
The shipped files tell none (``controller.kind: ""``); a node told none runs, as the
payload controller, :data:`DEFAULT_CONTROLLER`. ``sanm.enabled`` (true = sanm, false =
baseline) is the older spelling of the same choice and still works: a node given it was
told that controller. A node told both, differently, is refused on its own (ConfigError).
A node that was told a controller other than the one the payload controller runs makes
the run refused - the mislabelled run of issue 27 (recorder and vehicles told baseline,
the ground station not) cannot be recorded.

Pure Python except :func:`announce` and :class:`Collector` (rclpy, imported there).
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from .config import at as config_at
from .errors import ConfigError

#: the built-in controllers (controller.kind); a plug-in is ``module:Class`` (:func:`check_kind`)
CONTROLLER_KINDS = ("baseline", "sanm")
#: what the payload controller runs when it was told no controller
DEFAULT_CONTROLLER = "sanm"
#: between the payload stage and the cable stage in a run's controller label (:attr:`Choice.label`)
CABLE_TAG = "+cable="

_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_PLUGIN = re.compile(rf"(?P<where>{_IDENT}(?:\.{_IDENT})*|[^:]*\.py):(?P<cls>{_IDENT}(?:\.{_IDENT})*)")


def plugin_parts(kind: str) -> tuple[str, str] | None:
    """(module or file, class) of a plug-in name ``package.module:Class`` or
    ``path/to/file.py:Class``; None for anything else (``baseline``, ``sanm``, a typo)."""
    m = _PLUGIN.fullmatch(kind) if isinstance(kind, str) else None
    if m is None or m.group("where") == "sanm":     # (sanm:<overlay> is the sweeps' SANM with overlays)
        return None
    return m.group("where"), m.group("cls")


def is_plugin(kind: Any) -> bool:
    """``kind`` names a plug-in (:func:`plugin_parts`), not a built-in controller."""
    return plugin_parts(kind) is not None


def check_kind(kind: Any, where: str = "controller.kind") -> str:
    """``kind`` as a controller name: a built-in one or a plug-in's ``module:Class`` /
    ``file.py:Class`` (its form only: loading it is the payload controller's); ConfigError
    naming ``where`` for anything else."""
    if isinstance(kind, str) and (kind in CONTROLLER_KINDS or is_plugin(kind)):
        return kind
    if isinstance(kind, str) and ":" in kind:
        raise ConfigError(f"{where} = {kind!r} is no plug-in name: give package.module:Class (importable) "
                          "or path/to/file.py:Class")
    raise ConfigError(f"{where} must be one of {', '.join(CONTROLLER_KINDS)} or a plug-in's "
                      f"package.module:Class, got {kind!r}")


def check_cable_kind(kind: Any, where: str = "controller.cable_kind") -> str:
    """``kind`` as the cable stage: "" (the built-in cable controller) or a plug-in's
    ``module:Class`` / ``file.py:Class``; ConfigError naming ``where`` for anything else."""
    if kind in ("", None):
        return ""
    if is_plugin(kind):
        return kind
    raise ConfigError(f"{where} must be \"\" (the built-in cable controller) or a plug-in's "
                      f"package.module:Class (or path/to/file.py:Class), got {kind!r}")


def label_of(kind: str, cable: str = "") -> str:
    """A run's controller label: ``kind``, with a cable plug-in ``kind+cable=<cable>``."""
    return f"{kind}{CABLE_TAG}{cable}" if cable else kind


def split_label(label: str) -> tuple[str, str]:
    """(controller.kind, controller.cable_kind) of a controller label (:func:`label_of`)."""
    kind, _, cable = label.partition(CABLE_TAG)
    return kind, cable


def short_label(label: str) -> str:
    """A controller label for a legend, a pane's title or a file name: a plug-in by its
    class name (``pkg.mod:PDWrench`` -> ``PDWrench``), a cable plug-in after a ``+``."""
    kind, cable = split_label(label)
    parts = [plugin_parts(k)[1] if is_plugin(k) else k for k in (kind, cable) if k]
    return "+".join(parts)


@dataclass(frozen=True)
class Choice:
    """The controller a node runs or was told: ``kind``, and ``source`` the parameter that
    said so (``controller.kind`` or ``sanm.enabled``), None when it was told none (``kind``
    is then :data:`DEFAULT_CONTROLLER`)."""

    kind: str
    source: str | None
    #: controller.cable_kind: "" the built-in cable controller, else a plug-in's name
    cable: str = ""

    @property
    def stated(self) -> bool:
        return self.source is not None

    @property
    def label(self) -> str:
        """The controller label (:func:`label_of`): what NodeParameters.controller, the
        plant's status, ``bag info`` and the sweeps call the run's controller."""
        return label_of(self.kind, self.cable)


def controller_choice(params: Mapping) -> Choice:
    """The controller choice of a node's parameters (module docstring); ConfigError for a
    bad ``controller.kind``, a ``sanm.enabled`` that is not a bool, or the two disagreeing."""
    ctrl = params.get("controller") if isinstance(params.get("controller"), Mapping) else {}
    sanm = params.get("sanm") if isinstance(params.get("sanm"), Mapping) else {}
    kind = ctrl.get("kind", "")
    kind = None if kind in ("", None) else check_kind(kind)
    cable = check_cable_kind(ctrl.get("cable_kind", ""))
    enabled = sanm.get("enabled")
    if enabled is not None and not isinstance(enabled, bool):
        raise ConfigError(f"sanm.enabled must be true or false, got {enabled!r}")
    if kind is not None:
        # (a plug-in is not SANM: sanm.enabled true contradicts it, false does not)
        if enabled is not None and enabled != (kind == "sanm") and not (is_plugin(kind) and not enabled):
            raise ConfigError(f"controller.kind = {kind!r} and sanm.enabled = {str(enabled).lower()} contradict "
                              "each other: give controller.kind alone (sanm.enabled is its older spelling)")
        return Choice(kind, "controller.kind", cable)
    if enabled is not None:
        return Choice("sanm" if enabled else "baseline", "sanm.enabled", cable)
    return Choice(DEFAULT_CONTROLLER, None, cable)


# -- a node's parameters as text -------------------------------------------------------
def dump(params: Mapping) -> str:
    """The canonical YAML of a node's nested parameters (keys sorted, lists of scalars on one
    line): what NodeParameters.parameters carries and its hash is of."""
    import yaml
    return yaml.safe_dump(_plain(params), sort_keys=True, default_flow_style=None, width=120)


def _plain(v):
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def digest(text: str) -> str:
    """sha256 (hex) of ``text``'s UTF-8 bytes."""
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class NodeConfig:
    """One node's NodeParameters, its YAML read back: ``params`` (nested dict)."""

    node: str
    token: str
    controller: str
    hash: str
    params: dict

    @classmethod
    def of(cls, node: str, params: Mapping, controller: str, token: str = "") -> "NodeConfig":
        text = dump(params)
        return cls(node, token, controller, digest(text), _plain(params))

    @classmethod
    def of_message(cls, m) -> "NodeConfig":
        """From a NodeParameters message (rclpy's or rosbags'); an unreadable YAML gives {}."""
        import yaml
        try:
            params = yaml.safe_load(m.parameters) or {}
        except yaml.YAMLError:
            params = {}
        return cls(str(m.node), str(m.token), str(m.controller), str(m.hash),
                   params if isinstance(params, dict) else {})

    def fields(self) -> dict:
        """The NodeParameters fields of this config."""
        return {"node": self.node, "token": self.token, "controller": self.controller, "hash": self.hash,
                "parameters": dump(self.params)}


def told(params: Mapping, runs: bool) -> str:
    """NodeParameters.controller of a node: the controller it runs (``runs``: the payload
    controller) or was told, "" when it was told none."""
    c = controller_choice(params)
    return c.label if runs or c.stated else ""


# -- who reads what ----------------------------------------------------------------------
PLANT, PAYLOAD, CABLE, ATTITUDE, RECORDER = "plant", "payload", "cable", "attitude", "recorder"
ROLE_ORDER = (PLANT, PAYLOAD, CABLE, ATTITUDE, RECORDER)
#: the node that runs the controller (its NodeParameters.controller is the run's)
RUNNER = "/payload_controller"


def role_of(fq: str) -> str | None:
    """The role of a run's member by its fully qualified name (None: not a member)."""
    import re
    fq = fq if fq.startswith("/") else "/" + fq
    if re.fullmatch(r"/quad\d+/attitude_controller", fq):
        return ATTITUDE
    return {"/cable_sim": PLANT, "/payload_controller": PAYLOAD, "/cable_controller": CABLE,
            "/recorder": RECORDER}.get(fq)


def node_order(fq: str) -> tuple:
    """Sort key of members: the plant, payload, cable, attitude controllers by vehicle, recorder."""
    import re
    m = re.fullmatch(r"/quad(\d+)/attitude_controller", fq)
    r = role_of(fq)
    return (ROLE_ORDER.index(r) if r in ROLE_ORDER else len(ROLE_ORDER), int(m.group(1)) if m else 0, fq)


@dataclass(frozen=True)
class Agree:
    """A key (or a whole section: each of its keys) that every node of ``roles`` must have
    alike, and why."""

    key: str
    roles: tuple[str, ...]
    why: str


_ALL = ROLE_ORDER
_STEPPING = (PLANT, PAYLOAD, CABLE, ATTITUDE)
_CONTROLLERS = (PAYLOAD, CABLE, ATTITUDE)

#: The keys that must agree between the nodes of a run, each among the nodes that read it
#: (a key only one kind of node reads - an attitude gain, a plant-only mass - is not
#: compared: there is nobody to disagree with). The controller choice is compared by its
#: own rule (:func:`differences`: a node told none has no say).
MUST_AGREE: tuple[Agree, ...] = (
    Agree("scenario.name", _ALL, "the run's name: the plant's status and the bag's label"),
    Agree("scenario.overlays", _ALL, "the overlays layered on the scenario (run sets it): part of the run's name"),
    Agree("plant.n", _ALL, "the number of vehicles: every node's topics, the recorder's expected ones"),
    Agree("sim.control_rate", _STEPPING, "the control period: the step every node gives a stamp (sanm_common.sim)"),
    Agree("sim.mode", _STEPPING, "lockstep or realtime: the plant steps on the commands or on its clock, "
                                 "the controllers queue their inputs or take the newest"),
    Agree("controller.g", _CONTROLLERS, "the nominal model the control chain shares (gravity)"),
    Agree("controller.m0_ref", _CONTROLLERS, "the nominal model: payload mass m0'"),
    Agree("controller.J0_ref", _CONTROLLERS, "the nominal model: payload inertia J0'"),
    Agree("controller.m_ref", _CONTROLLERS, "the nominal model: vehicle masses m_i' (also n)"),
    Agree("controller.J_ref", _CONTROLLERS, "the nominal model: vehicle inertias J_i'"),
    Agree("controller.rho", _CONTROLLERS, "the geometry as the controllers use it: attachment points rho_i"),
    Agree("controller.l", _CONTROLLERS, "the geometry as the controllers use it: cable lengths l_i"),
    Agree("reference", (PLANT, PAYLOAD), "the payload's reference: the payload controller tracks it, the plant "
                                         "starts on it and measures the run's position-error limit against it"),
    Agree("link", (PAYLOAD, CABLE, ATTITUDE, RECORDER), "the radio link: its receiving ends, the ground "
                                                        "station's prediction of it, the recorder's expected topics"),
    Agree("ground_station", (PAYLOAD, CABLE), "the ground station's delay compensation: both its nodes predict"),
    Agree("controller.cable_kind", (PAYLOAD, CABLE), "the cable stage: the cable controller runs it, the payload "
                                                     "controller's label (the run's) names it"),
)

_MISSING = object()


def _at(params: Mapping, dotted: str):
    return config_at(params, dotted, _MISSING)


def _leaves(value, key: str) -> dict:
    """{dotted key: value} of a section (a value that is no mapping: itself)."""
    if not isinstance(value, Mapping):
        return {key: value}
    out: dict = {}
    for k, v in value.items():
        out.update(_leaves(v, f"{key}.{k}"))
    return out


def same(a, b) -> bool:
    """Equal parameter values: numbers by value (1 == 1.0, a bool is no number), lists
    element by element, mappings key by key."""
    if a is _MISSING or b is _MISSING:
        return a is b
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return float(a) == float(b)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return set(a) == set(b) and all(same(a[k], b[k]) for k in a)
    return a == b


@dataclass(frozen=True)
class Difference:
    """A key whose nodes disagree: [(value as text, [nodes])], the runner's first for the
    controller, else the most common first."""

    key: str
    values: tuple[tuple[str, tuple[str, ...]], ...]


def _text(v) -> str:
    if v is _MISSING:
        return "(unset)"
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _groups(values: Iterable[tuple[str, Any]]) -> list[tuple[Any, list[str]]]:
    groups: list[tuple[Any, list[str]]] = []
    for node, v in values:
        for g in groups:
            if same(g[0], v):
                g[1].append(node)
                break
        else:
            groups.append((v, [node]))
    return groups


def differences(configs: Mapping[str, NodeConfig]) -> list[Difference]:
    """The keys of :data:`MUST_AGREE` (and the controller choice) on which the nodes of
    ``configs`` (fully qualified name -> config; non-members are left out) disagree."""
    members = {name: c for name, c in configs.items() if role_of(name) is not None}
    names = sorted(members, key=node_order)
    out: list[Difference] = []
    # the controller: the runner's, and every node's that was told one
    said = [(name, members[name].controller) for name in names if members[name].controller]
    groups = _groups(said)
    if len(groups) > 1:
        groups.sort(key=lambda g: (RUNNER not in g[1], -len(g[1])))
        sources = {_source(members[name].params) for name, _ in said if name != RUNNER}
        key = "controller.kind / sanm.enabled" if "sanm.enabled" in sources else "controller.kind"
        out.append(Difference(key, tuple((g[0], tuple(g[1])) for g in groups)))
    for a in MUST_AGREE:
        who = [name for name in names if role_of(name) in a.roles]
        if len(who) < 2:
            continue
        leaves: dict[str, dict[str, Any]] = {}
        for name in who:
            v = _at(members[name].params, a.key)
            for k, x in (_leaves(v, a.key) if v is not _MISSING else {a.key: v}).items():
                leaves.setdefault(k, {})[name] = x
        for k in sorted(leaves):
            vals = [(name, leaves[k].get(name, _MISSING)) for name in who]
            groups = _groups(vals)
            if len(groups) > 1:
                groups.sort(key=lambda g: -len(g[1]))
                out.append(Difference(k, tuple((_text(g[0]), tuple(g[1])) for g in groups)))
    return out


def _source(params: Mapping) -> str | None:
    try:
        return controller_choice(params).source
    except ConfigError:
        return None


def _nodes(key: str, names: Iterable[str]) -> str:
    names = list(names)
    runs = key.startswith("controller.kind") and RUNNER in names
    return ", ".join(names) + (" (which runs it)" if runs else "")


def refusal(diffs: list[Difference]) -> str:
    """One line: the differing keys, each with its values and the nodes that have them."""
    parts = ["; ".join(f"{v} at {_nodes(d.key, nodes)}" for v, nodes in d.values) for d in diffs]
    body = " | ".join(f"{d.key}: {p}" for d, p in zip(diffs, parts))
    hint = (" (controller.kind is the payload controller's: set it on the ground station alone, or alike "
            "on every node)" if any(d.key.startswith("controller.kind") for d in diffs) else "")
    return (f"parameters that must agree differ between nodes: {body}{hint}; "
            "give every node the same parameter files and -p values")


def summary(configs: Mapping[str, NodeConfig]) -> tuple[str, str]:
    """(controller, scenario) of a run from its nodes' configs: the controller the payload
    controller ran (else the one every told node says, else ""), the scenario every node
    names (several: joined with ' | ', none: "")."""
    members = {name: c for name, c in configs.items() if role_of(name) is not None}
    runner = members.get(RUNNER)
    if runner is not None and runner.controller:
        controller = runner.controller
    else:
        said = sorted({c.controller for c in members.values() if c.controller})
        controller = " | ".join(said)
    names = [str(_at(c.params, "scenario.name")) for _, c in sorted(members.items(), key=lambda kv: node_order(kv[0]))
             if _at(c.params, "scenario.name") is not _MISSING]
    scenario = " | ".join(dict.fromkeys(names))
    return controller, scenario


def pick(by_name: Mapping[str, Mapping[str, NodeConfig]], tokens: Mapping[str, str]) -> dict[str, NodeConfig]:
    """One config per node name from ``by_name`` (name -> token -> config, in arrival order):
    the one whose token is the member's (``tokens``: name -> the member's beacon token,
    when known), else the only one, else the first that came. A name whose member is
    known but whose config has not come is left out."""
    out = {}
    for name, by_token in by_name.items():
        tok = tokens.get(name)
        if tok is not None:
            if tok in by_token:
                out[name] = by_token[tok]
            elif "" in by_token:
                out[name] = by_token[""]
        elif by_token:
            out[name] = next(iter(by_token.values()))
    return out


# -- ROS ---------------------------------------------------------------------------------
def qos(depth: int = 1):
    """The QoS of /sanm/node_params: the run's (sanm_common.ros_params.data_qos, durable);
    a writer keeps its one message, a reader ``depth`` (one per node and more)."""
    from .ros_params import data_qos
    return data_qos(depth)


def announce(node, params: Mapping, runs: bool = False, token: str | None = None):
    """Publish ``node``'s parameters ``params`` once, latched; returns (the publisher, its
    :class:`NodeConfig`). ``runs``: the node runs the controller (the payload controller).
    ``token``: its beacon's (default: the node's beacon's, sanm_common.liveliness, if any).
    A bad controller choice is a ConfigError (:func:`controller_choice`)."""
    from sanm_msgs.msg import NodeParameters

    from . import liveliness
    from .topics import NODE_PARAMS
    if token is None:
        b = liveliness.beacon_of(node)
        token = b.token if b is not None else ""
    cfg = NodeConfig.of(node.get_fully_qualified_name(), params, told(params, runs), token)
    pub = node.create_publisher(NodeParameters, NODE_PARAMS, qos(1))
    pub.publish(NodeParameters(**cfg.fields()))
    return pub, cfg


class Collector:
    """The NodeParameters that reach ``node`` (a durable reader: also those published
    before it came), by name and token; ``on_config(cfg)`` after each new one."""

    def __init__(self, node, on_config=None, depth: int = 256) -> None:
        from sanm_msgs.msg import NodeParameters

        from .topics import NODE_PARAMS
        self.by_name: dict[str, dict[str, NodeConfig]] = {}
        self.on_config = on_config
        self.sub = node.create_subscription(NodeParameters, NODE_PARAMS, self._on, qos(depth))

    def add(self, cfg: NodeConfig) -> bool:
        """Keep ``cfg``; False when that node's (name and token) was there already."""
        by_token = self.by_name.setdefault(cfg.node, {})
        if cfg.token in by_token:
            return False
        by_token[cfg.token] = cfg
        return True

    def _on(self, m) -> None:
        cfg = NodeConfig.of_message(m)
        if self.add(cfg) and self.on_config is not None:
            self.on_config(cfg)

    def configs(self, tokens: Mapping[str, str]) -> dict[str, NodeConfig]:
        """:func:`pick` of what came."""
        return pick(self.by_name, tokens)
