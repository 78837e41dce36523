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


def load_run(path: str | Path, fast: bool = True) -> dict:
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
    The per-step topics are read as columns (:mod:`sanm_bringup.bags.columns`: one numpy
    table of their CDR bytes; ``fast=False``: rosbags' objects, the readable twin).
    """
    from sanm_common.run_params import NodeConfig, pick
    from sanm_common.so3 import quat_to_rot

    from .columns import columns

    big = {topics.SYSTEM_STATE: [], topics.WRENCH_COMMAND: [], topics.CABLE_SETPOINTS: [], topics.DISTURBANCES: []}
    reader = open_reader(path)
    try:
        meta = custom_data(reader)
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        status = None
        by_name: dict = {}
        link_topics = sorted(t for t in counts if t == topics.LINK_UPLINK or t.endswith("/" + topics.LINK))
        links: dict = {t: {} for t in link_topics}
        conns = [c for c in reader.connections if c.topic in big or c.topic in links
                 or c.topic in (topics.RUN_STATUS, topics.NODE_PARAMS)]
        try:
            for conn, _t, raw in reader.messages(connections=conns):
                if conn.topic in big:        # (decoded below, a topic at once: bagio.columns)
                    big[conn.topic].append(raw)
                    continue
                m = reader.deserialize(raw, conn.msgtype)
                if conn.topic == topics.NODE_PARAMS:
                    cfg = NodeConfig.of_message(m)
                    by_name.setdefault(cfg.node, {}).setdefault(cfg.token, cfg)
                elif conn.topic in links:
                    links[conn.topic][m.step] = m
                else:
                    status = m
            cols = {t: columns(types[t], raws, fast=fast) for t, raws in big.items() if t in types}
        except Exception as exc:
            raise BagError(f"bag is corrupt or truncated while reading ({type(exc).__name__}: {exc})") from None
    finally:
        reader.close()
    S_all, W_all = cols.get(topics.SYSTEM_STATE), cols.get(topics.WRENCH_COMMAND)
    steps = np.intersect1d(S_all.steps, W_all.steps) if S_all is not None and W_all is not None else []
    if not len(steps):
        raise BagError(f"{path}: bag holds no complete control step (state + wrench command)")
    configs = pick(by_name, _tokens(meta))
    ident = identity(meta, configs, "sanm" if bool(W_all.get("sanm_enabled")[0]) else "baseline")

    def rot(c, path):
        q = np.stack([c.get(f"{path}.{a}") for a in "xyzw"], axis=1)
        return np.array([quat_to_rot(v) for v in q])

    S, W = S_all.rows(steps), W_all.rows(steps)
    out = {
        "meta": meta, "params": run_parameters(meta), "counts": counts, "step": np.asarray(steps),
        # what the nodes ran with (identity): the report's group and controller
        "controller": ident["controller"], "scenario": ident["scenario"], "identity": ident, "configs": configs,
        "t": S.get("header.stamp.sec") + 1e-9 * S.get("header.stamp.nanosec"),
        "x0": S.vec3("payload_pose.position"),
        "R0": rot(S, "payload_pose.orientation"),
        "x0d": W.vec3("reference.position"),
        "R0d": rot(W, "reference.orientation"),
        "m0_hat": W.vec3("m0_hat"),
        "j0_hat": W.vec3("j0_hat"),
        "phi_x": W.vec3("phi_x"),
        "phi_r": W.vec3("phi_r"),
        "min_tension": S.get("min_tension").astype(float),
        "slack": S.get("slack").astype(bool),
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
    n = S.length("cables")
    for key, default, kind in (("tension", np.nan, float), ("length", np.nan, float), ("taut", True, bool),
                               ("impulse", 0.0, float)):
        cols_i = [S.get(f"cables[{i}].{key}") if S.has(f"cables[{i}].{key}") else np.full(len(steps), default)
                  for i in range(n)]
        out[key] = (np.stack(cols_i, axis=1) if n else np.zeros((len(steps), 0))).astype(kind)
    D = cols.get(topics.DISTURBANCES)
    have = np.isin(steps, D.steps) if D is not None else np.zeros(len(steps), dtype=bool)
    for key, field in (("dist_force", "payload_force"), ("dist_moment", "payload_moment"),
                       ("dist_phi_x", "phi_x"), ("dist_phi_r", "phi_r")):
        v = np.full((len(steps), 3), np.nan)
        if have.any():
            v[have] = D.rows(np.asarray(steps)[have]).vec3(field)
        out[key] = v
    C = cols.get(topics.CABLE_SETPOINTS)
    csteps = np.asarray(steps)[np.isin(steps, C.steps)] if C is not None else np.zeros(0, dtype=np.int64)
    out["cable_step"] = csteps
    if len(csteps):
        Cs = C.rows(csteps)
        n_c = Cs.length("cables")
        out["e_q"] = (np.stack([Cs.vec3(f"cables[{i}].e_q") for i in range(n_c)], axis=1) if n_c
                      else np.zeros((len(csteps), 0, 3)))
    else:
        out["e_q"] = np.zeros((0, 0, 3))
    return out
