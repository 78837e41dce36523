#!/usr/bin/env python3
"""Per-call times of the controllers' step() and the plant's kernels in one checkout,
for A/B comparisons between revisions (docs/performance.md §7).

    git worktree add /tmp/before <rev>
    for r in 1 2 3; do python bench/ab_kernel_steps.py /tmp/before; python bench/ab_kernel_steps.py .; done

Imports the packages from ``ROOT/src`` (not the installed workspace), so two
checkouts can be timed alternately on the same machine; prints medians of 7
repeats, one line per checkout. Compare runs interleaved: the machine drifts.
"""
import statistics
import sys
import time
from pathlib import Path

root = Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
for pkg in ("sanm_common", "sanm_payload_controller", "cable_sim", "sanm_bringup"):
    sys.path.insert(0, str(root / "src" / pkg))
sys.path.insert(0, str(root / "bench"))

import numpy as np  # noqa: E402

import sanm_payload_controller.cable_control as cm  # noqa: E402
import sanm_payload_controller.payload_control as pm  # noqa: E402
from sanm_bringup.common.scenarios import scenario_params  # noqa: E402

assert Path(cm.__file__).resolve().is_relative_to(root), cm.__file__


def per_call_us(fn, n=5000, repeats=7):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(times)


p = scenario_params("group_b", {"sanm": {"enabled": True}})
cc, pc = cm.CableController(p), pm.PayloadController(p)
cc.warm_up()
pc.warm_up()
n = cc.n
s = {"x0": np.zeros(3), "v0": np.zeros(3), "R0": np.eye(3), "W0": np.zeros(3),
     "q": np.tile([0.0, 0.0, -1.0], (n, 1)), "w": np.zeros((n, 3))}
ref = {"x": np.full(3, 0.01), "v": np.zeros(3), "a": np.zeros(3), "R": np.eye(3), "W": np.zeros(3),
       "W_dot": np.zeros(3)}
F, M, d = np.array([0, 0, 50.0]), np.zeros(3), np.zeros((n, 3))
pay = {"U_x": F, "U_R": np.zeros(3), "m0_hat": np.ones(3), "J0_hat": np.ones(3)}
ce = (np.zeros((n, 3)), np.zeros((n, 3)))
cable = per_call_us(lambda: cc.step(0.0, 0.0025, s, F, M, d, pay))
payload = per_call_us(lambda: pc.step(0.0, 0.0025, s, ref, ce))

import bench_plant as bp  # noqa: E402
plant, f, Mq = bp.make_plant(3, {"payload_force": {"type": "paper_group_b"}})
for k in range(50):
    plant.step(k * 1e-3, f, Mq)
    plant.outputs()
outputs = per_call_us(plant.outputs, n=3000)
print(f"{root}: cable step {cable:.2f} us, payload step {payload:.2f} us, plant outputs() {outputs:.2f} us")
