"""Opening and reading sanm-transport bags (rosbag2 directory with
metadata.yaml + .mcap) with rosbags' AnyReader.

Every failure a user can cause (no such path, not a bag, a bag of another
project, a corrupt .mcap) raises :class:`BagError` with one line naming the
bag; the CLIs print it and exit non-zero.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sanm_common import topics
from sanm_common.typestore import typestore

PROJECT_KEY = "sanm.project"


class BagError(RuntimeError):
    """A bag cannot be used; the message names it and says why."""


def _bag_dir(path: str | Path) -> Path:
    p = Path(path)
    if p.is_file() and p.suffix == ".mcap":
        p = p.parent
    if not p.exists():
        raise BagError(f"{path}: no such bag (expected a directory with metadata.yaml and a .mcap file)")
    if p.is_dir() and not (p / "metadata.yaml").is_file() and any(p.glob("*.mcap")):
        raise BagError(f"{path}: no metadata.yaml: its recorder did not close it; "
                       f"`ros2 run sanm_bringup bag reindex {path}` rebuilds it from the .mcap")
    if not p.is_dir() or not (p / "metadata.yaml").is_file():
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml)")
    return p


def open_reader(path: str | Path, require_project: bool = True):
    """An opened rosbags AnyReader for the bag at ``path`` (caller closes it)."""
    from rosbags.highlevel import AnyReader

    p = _bag_dir(path)
    try:
        reader = AnyReader([p], default_typestore=typestore())
        reader.open()
    except Exception as exc:  # rosbags raises several types for broken files
        raise BagError(f"{path}: cannot open bag ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'corrupt'})") from None
    if require_project:
        custom = custom_data(reader)
        if custom.get(PROJECT_KEY) != "sanm-transport":
            reader.close()
            raise BagError(f"{path}: not a sanm-transport bag (no '{PROJECT_KEY}' in metadata custom_data)")
    return reader


def custom_data(reader) -> dict:
    out: dict = {}
    for r in reader.readers:
        # rosbags keeps metadata.yaml's custom_data on the reader's storage
        md = getattr(getattr(r, "storage", None), "metadata", None)
        out.update(getattr(md, "custom", None) or {})
    return out


def _tokens(meta: dict) -> dict:
    """name -> the member's beacon token, from ``sanm.nodes`` (written at the close)."""
    import yaml
    try:
        nodes = yaml.safe_load(meta.get("sanm.nodes", "")) or {}
    except yaml.YAMLError:
        return {}
    return {str(k): str(v.get("token", "")) for k, v in nodes.items() if isinstance(v, dict)} \
        if isinstance(nodes, dict) else {}


def node_configs(reader, meta: dict | None = None) -> dict:
    """The nodes' parameters the bag holds (/sanm/node_params; sanm_common.run_params):
    fully qualified name -> NodeConfig, the members' own (by the tokens of ``sanm.nodes``)
    when a name has several; {} for a bag without them (one of before issue 27)."""
    from sanm_common.run_params import NodeConfig, pick
    by_name: dict = {}
    if any(c.topic == topics.NODE_PARAMS for c in reader.connections):
        for _topic, _t, m in read_messages(reader, [topics.NODE_PARAMS]):
            cfg = NodeConfig.of_message(m)
            by_name.setdefault(cfg.node, {}).setdefault(cfg.token, cfg)
    return pick(by_name, _tokens(meta if meta is not None else custom_data(reader)))


def first_wrench_controller(reader) -> str | None:
    """``sanm`` / ``baseline`` from the first /payload/wrench_command's ``sanm_enabled``
    (what the payload controller ran), None without one."""
    if not any(c.topic == topics.WRENCH_COMMAND for c in reader.connections):
        return None
    for _topic, _t, m in read_messages(reader, [topics.WRENCH_COMMAND]):
        return "sanm" if m.sanm_enabled else "baseline"
    return None


def identity(meta: dict, configs: dict, wrench: str | None) -> dict:
    """The run's controller and scenario, from what the nodes ran with: their parameters
    (``configs``: :func:`node_configs`); a bag without them (before issue 27): the
    controller from the payload controller's own messages (``wrench``:
    :func:`first_wrench_controller`), the scenario from the metadata; else the metadata.
    Returns controller, scenario, source (where from) and note (the metadata said another
    controller: the recorder's word, which bags before issue 27 took from its own parameters)."""
    from sanm_common.run_params import summary
    controller = scenario = ""
    if configs:
        controller, scenario = summary(configs)
        source = f"the nodes' parameters ({topics.NODE_PARAMS})"
    elif wrench is not None:
        controller, source = wrench, f"{topics.WRENCH_COMMAND}'s sanm_enabled"
    else:
        source = "metadata"
    controller = controller or meta.get("sanm.controller", "?")
    scenario = scenario or meta.get("sanm.scenario", "?")
    said = meta.get("sanm.controller")
    note = (f"the bag's metadata says {said}" if said and said not in (controller, "unknown") and source != "metadata"
            else "")
    return {"controller": controller, "scenario": scenario, "source": source, "note": note}


def run_identity(reader) -> dict:
    """:func:`identity` of an opened bag, with ``configs`` (its nodes' parameters)."""
    meta = custom_data(reader)
    configs = node_configs(reader, meta)
    out = identity(meta, configs, None if configs else first_wrench_controller(reader))
    out["configs"] = configs
    return out


def read_messages(reader, topics: list[str]):
    """Yield (topic, log_time_ns, msg) for ``topics`` (deserialized), in log order."""
    conns = [c for c in reader.connections if c.topic in topics]
    try:
        for conn, t, raw in reader.messages(connections=conns):
            yield conn.topic, t, reader.deserialize(raw, conn.msgtype)
    except Exception as exc:
        raise BagError(f"bag is corrupt or truncated while reading ({type(exc).__name__}: {exc})") from None


def v3(v) -> list[float]:
    return [v.x, v.y, v.z]


def status_fields(status) -> dict:
    """The fields of a RunStatus message the report and ``bag info`` use."""
    return {"state": int(status.state), "sim_time": status.sim_time, "rtf": status.real_time_factor,
            "message": status.message, "slack_seen": bool(status.slack_seen),
            "min_tension": status.min_tension, "rejected": int(status.rejected_commands),
            # (bags of the two-sided plant's revisions have none of these: 0)
            "slack_episodes": int(getattr(status, "slack_episodes", 0)),
            "slack_time": float(getattr(status, "slack_time", 0.0)),
            "max_impulse": float(getattr(status, "max_impulse", 0.0))}


def last_status(reader) -> dict | None:
    """:func:`status_fields` of the bag's last /run_status message (None without one)."""
    last = None
    for _topic, _t, m in read_messages(reader, [topics.RUN_STATUS]):
        last = m
    return None if last is None else status_fields(last)


def run_parameters(meta: dict) -> dict:
    """The run's parameters (the nested dict the nodes ran with) from a bag's custom_data
    (``sanm.parameters``, YAML); {} when the bag has none or it does not parse."""
    import yaml
    try:
        params = yaml.safe_load(meta.get("sanm.parameters", "") or "")
    except yaml.YAMLError:
        return {}
    return params if isinstance(params, dict) else {}


def load_run(path: str | Path) -> dict:
    """Everything the report needs from one run's bag, as numpy arrays by step.

    Keys: meta (custom_data), controller and scenario (what the nodes ran with:
    :func:`identity`, with identity itself and configs, the nodes' parameters), step, t [s], x0 (K,3), x0d (K,3), R0 (K,3,3),
    R0d (K,3,3), e_q (K,n,3), m0_hat (K,3), j0_hat (K,3), phi_x (K,3),
    phi_r (K,3), min_tension (K,), slack (K,) (some cable slack), per cable
    tension (K,n) [N], length (K,n) d_i [m], taut (K,n), impulse (K,n) [N s],
    status (last RunStatus fields, with the run's slack_episodes, slack_time [s] and
    max_impulse [N s]), counts {topic: messages}, link {topic: {age (K', m) [s],
    sent, lost, delivered, stale (m,) at the end}} (the radio link's diagnostic topics,
    sanm_msgs/LinkStatus; empty without a link), params (the run's parameters, from
    custom_data's sanm.parameters: :func:`run_parameters`), and the ground truth the
    plant applied (/disturbances, by step; NaN where a step has none): dist_force
    Delta_x0 (K,3) [N, inertial], dist_moment Delta_R0 (K,3) [N m, payload body],
    dist_phi_x (K,3) [m/s^2, inertial], dist_phi_r (K,3) [rad/s^2, payload body].
    """
    from sanm_common.so3 import quat_to_rot

    from sanm_common.run_params import NodeConfig, pick

    reader = open_reader(path)
    try:
        meta = custom_data(reader)
        counts = {c.topic: c.msgcount for c in reader.connections}
        states, wrenches, cables, dists, status = {}, {}, {}, {}, None
        by_name: dict = {}
        link_topics = sorted(t for t in counts if t == topics.LINK_UPLINK or t.endswith("/" + topics.LINK))
        links: dict = {t: {} for t in link_topics}
        for topic, _t, m in read_messages(reader, [topics.SYSTEM_STATE, topics.WRENCH_COMMAND,
                                                   topics.CABLE_SETPOINTS, topics.RUN_STATUS,
                                                   topics.DISTURBANCES, topics.NODE_PARAMS] + link_topics):
            if topic == topics.NODE_PARAMS:
                cfg = NodeConfig.of_message(m)
                by_name.setdefault(cfg.node, {}).setdefault(cfg.token, cfg)
            elif topic in links:
                links[topic][m.step] = m
            elif topic == topics.SYSTEM_STATE:
                states[m.step] = m
            elif topic == topics.WRENCH_COMMAND:
                wrenches[m.step] = m
            elif topic == topics.CABLE_SETPOINTS:
                cables[m.step] = m
            elif topic == topics.DISTURBANCES:
                dists[m.step] = m
            else:
                status = m
    finally:
        reader.close()
    steps = sorted(set(states) & set(wrenches))
    if not steps:
        raise BagError(f"{path}: bag holds no complete control step (state + wrench command)")
    configs = pick(by_name, _tokens(meta))
    first = wrenches[min(wrenches)]
    ident = identity(meta, configs, "sanm" if first.sanm_enabled else "baseline")

    def quat(q):
        return quat_to_rot(np.array([q.x, q.y, q.z, q.w]))

    S = [states[k] for k in steps]
    W = [wrenches[k] for k in steps]
    out = {
        "meta": meta, "params": run_parameters(meta), "counts": counts, "step": np.array(steps),
        # what the nodes ran with (identity): the report's group and controller
        "controller": ident["controller"], "scenario": ident["scenario"], "identity": ident, "configs": configs,
        "t": np.array([s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in S]),
        "x0": np.array([v3(s.payload_pose.position) for s in S]),
        "R0": np.array([quat(s.payload_pose.orientation) for s in S]),
        "x0d": np.array([v3(w.reference.position) for w in W]),
        "R0d": np.array([quat(w.reference.orientation) for w in W]),
        "m0_hat": np.array([v3(w.m0_hat) for w in W]),
        "j0_hat": np.array([v3(w.j0_hat) for w in W]),
        "phi_x": np.array([v3(w.phi_x) for w in W]),
        "phi_r": np.array([v3(w.phi_r) for w in W]),
        "min_tension": np.array([s.min_tension for s in S]),
        "slack": np.array([s.slack for s in S]),
        "status": None if status is None else status_fields(status),
        "link": {},
    }
    for topic, by_step in links.items():
        if by_step:
            ms = [by_step[k] for k in sorted(by_step)]
            last = ms[-1]
            out["link"][topic] = {"age": np.array([list(m.age) for m in ms]),
                                  **{f: np.array(list(getattr(last, f))) for f in ("sent", "lost", "delivered",
                                                                                  "stale")}}
    # per cable (bags of the two-sided plant's revisions have no taut, length, impulse:
    # taut, NaN, 0)
    for key, default, kind in (("tension", np.nan, float), ("length", np.nan, float), ("taut", True, bool),
                               ("impulse", 0.0, float)):
        out[key] = np.array([[getattr(c, key, default) for c in s.cables] for s in S], dtype=kind)
    for key, field in (("dist_force", "payload_force"), ("dist_moment", "payload_moment"),
                       ("dist_phi_x", "phi_x"), ("dist_phi_r", "phi_r")):
        out[key] = np.array([v3(getattr(dists[k], field)) if k in dists else [np.nan] * 3 for k in steps])
    csteps = [k for k in steps if k in cables]
    out["cable_step"] = np.array(csteps)
    out["e_q"] = np.array([[v3(c.e_q) for c in cables[k].cables] for k in csteps]) if csteps else np.zeros((0, 0, 3))
    return out
