"""Bag tools of sanm-transport (ros2cli's `ros2 bag` is not on PyPI):

    ros2 run sanm_bringup bag info   BAG
    ros2 run sanm_bringup bag play   BAG [--rate R] [--topics T ...]
    ros2 run sanm_bringup bag report BAG [BAG ...] [--out DIR]
    ros2 run sanm_bringup bag reindex BAG [--no-compress]   (a bag whose recorder was killed)
    ros2 run sanm_bringup bag params BAG [--node NAME]   (each node's parameters)

(also ``python -m sanm_bringup.bag_cli ...``). Bad input - a missing bag, a
bag of another project, a corrupt .mcap - gets one line on stderr and exit
code 2; never a traceback (:func:`sanm_bringup.common.cli.guard`: also a closed pipe, a
full or read-only disk).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .bagio import BagError, custom_data, last_status, open_reader, run_identity, run_parameters


def _agreement(configs: dict) -> str:
    """What ``bag info`` says of the nodes' parameters."""
    from sanm_common import topics
    from sanm_common.run_params import differences, refusal
    if not configs:
        return "not recorded per node (a bag of before issue 27: the recorder's own are in its metadata)"
    diffs = differences(configs)
    verdict = "the keys that must agree do" if not diffs else refusal(diffs)
    return f"{len(configs)} nodes on {topics.NODE_PARAMS} (`bag params` prints them): {verdict}"


def cmd_info(a) -> int:
    reader = open_reader(a.bag)
    try:
        meta = custom_data(reader)
        who = run_identity(reader)
        dur = (reader.end_time - reader.start_time) * 1e-9 if reader.message_count else 0.0
        print(f"bag:        {a.bag}")
        # the controller and scenario the nodes ran with (bagio.identity), never one node's word
        said = ([] if who["configs"] or who["source"] == "metadata" else [f"from {who['source']}"]) \
            + ([who["note"]] if who["note"] else [])
        tail = f" ({'; '.join(said)})" if said else ""
        print(f"scenario:   {who['scenario']}   controller: {who['controller']}{tail}")
        print(f"parameters: {_agreement(who['configs'])}")
        print(f"revision:   {meta.get('sanm.git_revision', '?')}")
        print(f"duration:   {dur:.3f} s (simulation time)   messages: {reader.message_count}")
        if "sanm.run_end" in meta:
            print(f"run end:    {meta['sanm.run_end']}")
        if "sanm.recording" in meta:       # (bags of earlier revisions lack it)
            print(f"recording:  {meta['sanm.recording']}")
        st = last_status(reader)
        if st is not None:
            print(f"cables:     {st['slack_episodes']} slack episodes, {st['slack_time']:.3f} s slack "
                  f"(summed over the cables), largest impact impulse {st['max_impulse']:.3g} N s, "
                  f"min tension {st['min_tension']:.3g} N")
        print("topics:")
        w = max((len(c.topic) for c in reader.connections), default=10)
        for c in sorted(reader.connections, key=lambda c: c.topic):
            print(f"  {c.topic:<{w}}  {c.msgcount:>8}  {c.msgtype}")
        left_out = _excluded(meta)
        if left_out:
            print(f"not recorded: topics matching {left_out!r} (recorder.exclude_regex)")
    finally:
        reader.close()
    return 0


def _excluded(meta: dict) -> str:
    """The recorder's ``exclude_regex`` as its parameters in the bag's metadata say ('' for none,
    or a bag of before it)."""
    rec = run_parameters(meta).get("recorder") or {}
    return str(rec.get("exclude_regex") or "") if isinstance(rec, dict) else ""


def cmd_play(a) -> int:
    """Republish the bag's messages (serialized, as recorded) on their topics,
    paced by their log times (simulation time) divided by ``--rate``. /clock
    comes from the bag, so nodes with use_sim_time follow the replay."""
    import importlib

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    reader = open_reader(a.bag)
    have = {c.topic for c in reader.connections}
    unknown = [t for t in a.topics if t not in have]
    if unknown:
        reader.close()
        raise BagError(f"{a.bag} has no topic {', '.join(unknown)} (it has: {', '.join(sorted(have))})")
    rclpy.init()
    node = Node("sanm_bag_play")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {}
    conns = [c for c in reader.connections if not a.topics or c.topic in a.topics]
    for c in conns:
        pkg, _, name = c.msgtype.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        pubs[c.topic] = node.create_publisher(cls, c.topic, qos)
    time.sleep(a.wait)   # let subscribers discover us
    sent = 0
    try:
        t_bag0, t_wall0 = None, time.monotonic()
        for conn, t, raw in reader.messages(connections=conns):
            if t_bag0 is None:
                t_bag0 = t
            due = t_wall0 + (t - t_bag0) * 1e-9 / a.rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            pubs[conn.topic].publish(bytes(raw))
            sent += 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"played {sent} messages from {a.bag} at rate {a.rate}")
    return 0


def cmd_report(a) -> int:
    from .report import build_report

    bags: list[Path] = []
    for b in a.bags:
        p = Path(b)
        if p.is_dir() and not (p / "metadata.yaml").exists():
            bags += sorted(q.parent for q in p.glob("*/metadata.yaml"))
        else:
            bags.append(p)
    if not bags:
        raise BagError(f"no bags found in {' '.join(a.bags)}")
    skipped: list = []
    rows = build_report(bags, Path(a.out), skipped=skipped)
    if not rows:            # nothing to report: the reasons are the one line
        raise BagError("; ".join(why for _, why in skipped) or f"no runs in {' '.join(a.bags)}")
    for bag, why in skipped:
        print(f"bag report: left out {why}", file=sys.stderr)
    print(f"report of {len(rows)} run(s) written to {a.out}/summary.md"
          + (f" ({len(skipped)} bag(s) left out)" if skipped else ""))
    return 1 if skipped else 0


def cmd_params(a) -> int:
    """Each node's parameters as recorded (/sanm/node_params): one line per node (name,
    controller, hash), then whether the keys that must agree do; ``--node``: that node's YAML."""
    from sanm_common.run_params import differences, node_order, refusal
    reader = open_reader(a.bag)
    try:
        configs = run_identity(reader)["configs"]
    finally:
        reader.close()
    if not configs:
        raise BagError(f"{a.bag}: holds no node's parameters (a bag of before issue 27; `bag info` shows "
                       "what its metadata says)")
    if a.node:
        name = a.node if a.node.startswith("/") else "/" + a.node
        if name not in configs:
            raise BagError(f"{a.bag}: no parameters of {name} (it has: {', '.join(sorted(configs, key=node_order))})")
        print(configs[name].fields()["parameters"], end="")
        return 0
    w = max(len(n) for n in configs)
    for name in sorted(configs, key=node_order):
        c = configs[name]
        print(f"{name:<{w}}  controller {c.controller or '-':<8}  sha256 {c.hash[:16]}")
    diffs = differences(configs)
    print("the keys that must agree do" if not diffs else refusal(diffs))
    return 0


def cmd_reindex(a) -> int:
    from .reindex import reindex
    r = reindex(a.bag, compress=not a.no_compress)
    tail = " (its last record was incomplete and is left out)" if r["truncated"] else ""
    skipped = f"; not rebuilt (unknown type): {', '.join(r['skipped_topics'])}" if r["skipped_topics"] else ""
    print(f"rebuilt {a.bag}: {r['messages']} messages on {r['topics']} topics{tail}{skipped}")
    return 0


def parser():
    from ..common.cli import ArgumentParser
    ap = ArgumentParser(prog="bag", description="sanm-transport bag tools")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("info", help="topics, types, counts, duration, scenario")
    p.add_argument("bag")
    p.set_defaults(fn=cmd_info)
    p = sub.add_parser("play", help="republish a bag with its /clock")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, bounds=PLAY_RATE,
                   help=f"playback speed, {PLAY_RATE[0]:g}..{PLAY_RATE[1]:g} (1 = real time)")
    p.add_argument("--topics", nargs="*", default=[])
    p.add_argument("--wait", type=float, default=1.0, bounds=PLAY_WAIT,
                   help="[s] discovery wait before the first message")
    p.set_defaults(fn=cmd_play)
    p = sub.add_parser("report", help="metrics and figures from bags")
    p.add_argument("bags", nargs="+", help="bag directories, or directories holding bags")
    p.add_argument("--out", default="reports/latest")
    p.set_defaults(fn=cmd_report)
    p = sub.add_parser("reindex", help="rebuild a bag whose recorder did not close it")
    p.add_argument("bag")
    p.add_argument("--no-compress", action="store_true",
                   help="write the rebuilt .mcap's chunks uncompressed (default: zstd, as the recorder)")
    p.set_defaults(fn=cmd_reindex)
    p = sub.add_parser("params", help="each node's parameters (/sanm/node_params), and whether they agree")
    p.add_argument("bag")
    p.add_argument("--node", default=None, help="print this node's parameters (YAML), e.g. /payload_controller")
    p.set_defaults(fn=cmd_params)
    return ap


#: bounds of ``bag play --rate`` [-] and ``--wait`` [s]
PLAY_RATE = (1e-3, 1e3)
PLAY_WAIT = (0.0, 3600.0)


def main(argv=None) -> int:
    from ..common.cli import guard

    def body(a) -> int:
        try:
            return a.fn(a)
        except BagError as exc:
            print(f"bag {a.cmd}: {exc}", file=sys.stderr)
            return 2

    def parse_and_run() -> int:       # (the parsing under the guard too: `bag --help | head`)
        a = parser().parse_args(argv)
        return guard(f"bag {a.cmd}", lambda: body(a))
    return guard("bag", parse_and_run)


if __name__ == "__main__":
    sys.exit(main())
