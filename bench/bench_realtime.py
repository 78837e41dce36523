"""Real-time mode of the multi-process graph (docs/performance.md §5). Group A,
baseline, n = 3, 400 Hz, sim.mode realtime, RUNS runs of SIM_S s each; one figure a line:

realtime_cmd_age_median_steps   median over runs of the plant's median held-command age
realtime_cmd_age_max_steps      largest held-command age seen in any run
realtime_max_pos_err_m          largest |e_x| (payload controller) over the second half of
                                the runs that did not diverge
realtime_diverged_runs          runs whose state went non-finite (or failed otherwise)
"""
from __future__ import annotations

import re
import statistics
import sys
import tempfile
from pathlib import Path

SIM_S = 2.0
RUNS = 3
RATE = 400.0


def one_run() -> tuple[bool, int, int, float]:
    import numpy as np
    from rosbags.highlevel import AnyReader
    from sanm_bringup.run import run_scenario
    from sanm_common.typestore import typestore
    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario("group_a", "baseline", Path(tmp) / "bag", Path(tmp) / "logs",
                           extra={"sim.mode": "realtime", "sim.duration": SIM_S}, timeout=600.0)
        m = re.search(r"held command age median (\d+), max (\d+) steps", res.message)
        if m is None:
            raise RuntimeError(f"realtime run reported no command age: {res.message}")
        err = 0.0
        with AnyReader([Path(tmp) / "bag"], default_typestore=typestore()) as r:
            for c, _t, raw in r.messages():
                if c.topic == "/payload/wrench_command":
                    w = r.deserialize(raw, c.msgtype)
                    if w.step >= SIM_S * RATE / 2:
                        err = max(err, float(np.linalg.norm([w.e_x.x, w.e_x.y, w.e_x.z])))
    return res.ok, int(m.group(1)), int(m.group(2)), err


def main() -> int:
    runs = [one_run() for _ in range(RUNS)]
    ok = [r for r in runs if r[0]]
    print(f"realtime_cmd_age_median_steps: {statistics.median(r[1] for r in runs):.0f} steps")
    print(f"realtime_cmd_age_max_steps: {max(r[2] for r in runs)} steps")
    print(f"realtime_max_pos_err_m: {max((r[3] for r in ok), default=float('nan')):.4f} m")
    print(f"realtime_diverged_runs: {len(runs) - len(ok)} of {len(runs)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
