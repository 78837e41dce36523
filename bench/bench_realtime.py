"""Real-time mode per process layout (issue #8): Group B, n = 3, 400 Hz,
``sim.mode: realtime``, recorder on, RUNS runs of SIM_S s per layout, the
existing geometric method (baseline: it tolerates a few steps of command delay,
so a divergence here is the graph's, not the controller's; SANM does not
tolerate even one step: studies/delay_tolerance.py,
docs/performance.md). One figure a line:

realtime_cmd_age_p99_steps_<L>   largest over the runs of the p99 held-command age
realtime_cmd_age_max_steps_<L>   largest held-command age seen in any run
realtime_diverged_runs_<L>       runs that failed (state non-finite or otherwise)
realtime_rms_ratio_<L>           median over completed runs of RMS ||x0 - x0d||
                                 divided by that of the lockstep run (same scenario)

The age of a held command: control steps between the state it answers and
the state the plant integrates from (0 = the lockstep timing).
"""
from __future__ import annotations

import re
import statistics
import sys
import tempfile
from pathlib import Path

#: SCHED_FIFO priority of every process of the runs (graph and floor alike; run --rt-priority)
RT_PRIORITY = 10

SCENARIO = "group_b"
CONTROLLER = "baseline"
SIM_S = 60.0
RUNS = 3
LAYOUTS = ("processes", "split", "composed")
_AGE = re.compile(r"held command age median (\d+), p99 (\d+), max (\d+) steps")


def rms_pos(bag: Path) -> float:
    from sanm_bringup.bags.bagio import load_run
    from sanm_bringup.analysis.metrics import run_metrics
    return run_metrics(load_run(bag))["rms_pos_err_m"]


def one_run(layout: str, realtime: bool) -> tuple[bool, int, int, float]:
    from sanm_bringup.orchestration.run import run_scenario
    extra = {"sim.duration": SIM_S}
    if realtime:
        extra["sim.mode"] = "realtime"
    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario(SCENARIO, CONTROLLER, Path(tmp) / "bag", Path(tmp) / "logs", extra=extra,
                           layout=layout, timeout=1200.0, rt_priority=RT_PRIORITY)
        if not realtime:
            if not res.ok:
                raise RuntimeError(f"lockstep reference run failed: {res.message}")
            return True, 0, 0, rms_pos(res.bag)
        m = _AGE.search(res.message)
        if m is None:
            raise RuntimeError(f"realtime run reported no command age: {res.message}")
        return res.ok, int(m.group(2)), int(m.group(3)), (rms_pos(res.bag) if res.ok else float("nan"))


def main() -> int:
    ref = one_run("composed", realtime=False)[3]
    for L in LAYOUTS:
        runs = [one_run(L, realtime=True) for _ in range(RUNS)]
        ok = [r for r in runs if r[0]]
        print(f"realtime_cmd_age_p99_steps_{L}: {max(r[1] for r in runs)} steps")
        print(f"realtime_cmd_age_max_steps_{L}: {max(r[2] for r in runs)} steps")
        print(f"realtime_diverged_runs_{L}: {len(runs) - len(ok)} of {len(runs)}")
        ratio = statistics.median(r[3] / ref for r in ok) if ok else float("nan")
        print(f"realtime_rms_ratio_{L}: {ratio:.3f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
