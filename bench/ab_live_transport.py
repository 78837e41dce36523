"""Where the live view's cost to the graph goes (issue 26): one run of the graph,
phases alternating between

  alone   no other reader of the graph's topics
  taps    another process holding best-effort, depth-1 readers of the topics the
          project's Foxglove layout shows (bench_live_view.WATCHED + /clock), never
          spun: DDS delivers every message into it, nobody reads them - the
          transport's share alone
  spun    the same readers with a callback per message that does nothing (what a
          live view forwarding every message pays before it forwards)

and prints ``ab_live_taps_overhead``, ``ab_live_spun_overhead`` (each the median
step of its phases over the median step alone). Not one of `make bench`'s
benchmarks (an A/B experiment): ``python bench/ab_live_transport.py``.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_live_view import SCENARIO, WATCHED, phase_ms_per_step  # noqa: E402

ROUNDS = 3

READER = textwrap.dedent("""
    import sys, time, signal
    import rclpy
    from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy, DurabilityPolicy
    from sanm_common import topics
    spin = sys.argv[1] == "spun"
    names = sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node("ab_reader")
    qos = QoSProfile(depth=1 if not spin else 100, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
    types = {}
    deadline = time.monotonic() + 60
    while set(types) < set(names) and time.monotonic() < deadline:
        types.update({t: ty[0] for t, ty in node.get_topic_names_and_types() if t in names})
        time.sleep(0.1)
    subs = [node.create_subscription(topics.msg_class(types[t]), t, lambda m: None, qos, raw=True)
            for t in names if t in types]
    print("ready", len(subs), flush=True)
    signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))
    try:
        if spin:
            rclpy.spin(node)
        else:
            while True:
                time.sleep(1)
    finally:
        node.destroy_node()
""")


def main() -> int:
    from sanm_bringup.orchestration.domain import DomainLease
    from sanm_bringup.orchestration.run import GraphRun

    kinds = ("alone", "taps", "spun")
    samples: dict[str, list[float]] = {k: [] for k in kinds}
    with tempfile.TemporaryDirectory() as tmp, DomainLease() as domain:
        run = GraphRun(SCENARIO, "baseline", None, Path(tmp) / "logs", extra={"sim.duration": 3600.0},
                       domain=domain)
        run.start()
        try:
            t0 = time.monotonic()
            while (run.mon.last is None or run.mon.last.step < 400) and time.monotonic() - t0 < 300:
                time.sleep(0.1)
            if run.mon.last is None:
                print("ab_live_transport: the graph did not start", file=sys.stderr)
                return 1
            env = {**os.environ, "ROS_DOMAIN_ID": str(domain.domain_id)}
            for _ in range(ROUNDS):
                for kind in kinds:
                    reader = None
                    if kind != "alone":
                        reader = subprocess.Popen([sys.executable, "-c", READER, kind, *WATCHED, "/clock"],
                                                  env=env, stdout=subprocess.PIPE, text=True)
                        line = reader.stdout.readline()
                        if not line.startswith("ready"):
                            print(f"ab_live_transport: the reader did not start ({line!r})", file=sys.stderr)
                            return 1
                    ms = phase_ms_per_step(run)
                    if reader is not None:
                        reader.terminate()
                        reader.wait(10)
                    if ms is None:
                        print(f"ab_live_transport: the graph stopped stepping ({run.mon.last.message})", file=sys.stderr)
                        return 1
                    samples[kind].append(ms)
        finally:
            run.close()
    alone = statistics.median(samples["alone"])
    for kind in kinds[1:]:
        print(f"ab_live_{kind}_overhead: {statistics.median(samples[kind]) / alone:.3f} x")
    print(f"ab_live_step_ms_alone: {alone:.3f} ms")
    print("# phases [ms/step]: " + "; ".join(f"{k} " + ", ".join(f"{v:.3f}" for v in samples[k]) for k in kinds),
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
