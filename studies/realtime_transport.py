#!/usr/bin/env python3
"""Real-time mode in the `processes` layout over UDP and over shared memory.

    source scripts/env.sh && python studies/realtime_transport.py [--runs 3] [--transport udp shm]
        [--out docs/results/realtime_transport.txt]

bench/bench_realtime.py's runs of the `processes` layout (Group B, the baseline, 60 s,
``sim.mode: realtime``, SCHED_FIFO 10), the transports alternating: ``udp`` is the project's
transport on one host (config/fastdds/localhost_udp.xml), ``shm`` rmw_fastrtps's LOCALHOST
setup with shared memory (``SANM_FASTDDS_SHM=1``). Per run one line: how it ended and the
held command's age (p99, max [control steps]); then per transport the runs that ended early.
docs/status.md (session 17) quotes it (``--out docs/results/realtime_transport.txt``; by
default reports/studies/realtime_transport.txt).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path


def parser():
    from _study import TRANSPORTS, add_out, parser as study_parser
    ap = study_parser("realtime_transport", __doc__)
    ap.add_argument("--runs", type=int, default=3, bounds=(1, 1000), help="runs per transport (default 3)")
    ap.add_argument("--transport", nargs="+", choices=TRANSPORTS, default=list(TRANSPORTS))
    add_out(ap, "docs/results/realtime_transport.txt")
    return ap


def _table(a) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import bench_realtime as B
    from sanm_bringup.orchestration.run import run_scenario
    print(f"# {B.SCENARIO} ({B.CONTROLLER}), {B.SIM_S:g} s, sim.mode realtime, layout processes, "
          f"SCHED_FIFO {B.RT_PRIORITY}; held command age [control steps]", flush=True)
    from _study import transport
    ended: dict[str, list[int]] = {t: [0, 0] for t in a.transport}
    for k in range(a.runs):
        for t in a.transport:
            with transport(t), tempfile.TemporaryDirectory() as tmp:
                res = run_scenario(B.SCENARIO, B.CONTROLLER, Path(tmp) / "bag", Path(tmp) / "logs",
                                   extra={"sim.duration": B.SIM_S, "sim.mode": "realtime"},
                                   layout="processes", timeout=1200.0, rt_priority=B.RT_PRIORITY)
            m = B._AGE.search(res.message)
            age = f"p99 {m.group(2)}, max {m.group(3)}" if m else "not reported"
            ended[t][0] += 1
            ended[t][1] += not res.ok
            how = "completed" if res.ok else f"ENDED: {res.message.split('; held')[0]}"
            print(f"{t} run {k + 1}: age {age}; {how}", flush=True)
    for t, (n, bad) in ended.items():
        print(f"{t}: {bad} of {n} runs ended early")


def main(argv=None) -> int:
    from _study import run_table
    return run_table("realtime_transport", parser, _table, argv)


if __name__ == "__main__":
    sys.exit(main())
