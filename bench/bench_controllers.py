#!/usr/bin/env python3
"""Per-call cost of the ground-station control chain (math only, no ROS).

    python bench/bench_controllers.py [--calls N] [--config FILE]

Prints the median wall time of one call (time.perf_counter_ns around each
call, after a warm-up that also triggers the numba compilation / cache load):

    payload_controller_us: <v> us     PayloadController.update, SANM enabled
    cable_controller_us: <v> us       CableController.update (tension planner + all n cables)
    attitude_controller_us: <v> us    AttitudeController.update (one vehicle)

Goals on the project machine (2 cores): <= 50, <= 50, <= 30 us. The inputs
are a representative paper-circle state slightly off the reference, fed
through the real chain (payload -> cable -> attitude) every call so the
adaptive / filter states evolve as in a run. Each call includes input
validation and building the fresh output dict, i.e. what a node pays.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for sub in ("src/sanm_payload_controller", "src/sanm_common"):
    if str(ROOT / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / sub))

import numpy as np  # noqa: E402

from sanm_common.config import load_params_file  # noqa: E402
from sanm_common.reference import Reference  # noqa: E402
from sanm_common.so3 import expm_so3  # noqa: E402
from sanm_payload_controller import (AttitudeController, CableController,  # noqa: E402
                                     PayloadController)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000, help="timed calls per controller")
    ap.add_argument("--config", default=str(ROOT / "config" / "base_controller.yaml"))
    args = ap.parse_args()

    params = load_params_file(args.config)
    params["sanm"]["enabled"] = True
    ref = Reference.from_dict(params["reference"])
    pc, cc = PayloadController(params), CableController(params)
    ac = AttitudeController(params, 0)
    n, dt = pc.n, 1.0 / 400.0
    rng = np.random.default_rng(0)

    r0 = ref.evaluate(0.0)
    q = np.tile([0.0, 0.0, -1.0], (n, 1)) + rng.normal(scale=0.05, size=(n, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    state = {"x0": r0["x"] + 0.01, "v0": r0["v"] + 0.02, "R0": r0["R"] @ expm_so3([0.01, -0.02, 0.01]),
             "W0": r0["W"] + 0.01, "q": q, "w": 0.01 * rng.normal(size=(n, 3)),
             "R": np.tile(np.eye(3), (n, 1, 1)), "W": np.zeros((n, 3))}
    refs = [ref.evaluate(k * dt) for k in range(400)]

    cable_err = None
    tp, tc, ta = [], [], []
    total = args.calls + 2000
    for k in range(total):
        r = refs[k % len(refs)]
        t = k * dt
        t0 = time.perf_counter_ns()
        o = pc.update(t, dt, state, r, cable_err)
        t1 = time.perf_counter_ns()
        c = cc.update(t, dt, state, o["F_d"], o["M_d"], o["delta_xi"], payload=o)
        t2 = time.perf_counter_ns()
        a = ac.update(t, dt, state["R"][0], state["W"][0], c["u"][0])
        t3 = time.perf_counter_ns()
        cable_err = (c["e_q"], c["e_w"])
        if k >= 2000:                       # warm-up: compilation, caches, filter transients
            tp.append(t1 - t0)
            tc.append(t2 - t1)
            ta.append(t3 - t2)
        if k % 400 == 399:                  # keep the SANM states from drifting far
            pc.reset()
            cc.reset()
            ac.reset()
            cable_err = None
    assert np.isfinite(a["f"]) and np.all(np.isfinite(o["F_d"]))
    print(f"payload_controller_us: {statistics.median(tp) / 1e3:.1f} us")
    print(f"cable_controller_us: {statistics.median(tc) / 1e3:.1f} us")
    print(f"attitude_controller_us: {statistics.median(ta) / 1e3:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
