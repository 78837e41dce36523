#!/usr/bin/env python3
"""Is a checkout's closed loop bit-identical to another's? (behaviour unchanged,
docs/performance.md §7.)

    python scripts/compare_loops.py ROOT OUT.npz        # run the ROS-free loop of ROOT, save
    python scripts/compare_loops.py --diff A.npz B.npz  # the arrays that differ

Groups B and C, both controllers, DURATION s each: the final plant state and every
trace array of sanm_bringup.analysis.numpy_loop, imported from ROOT/src.
"""
import sys

import numpy as np

DURATION = 2.0

if sys.argv[1] == "--diff":
    a, b = np.load(sys.argv[2]), np.load(sys.argv[3])
    bad = [k for k in a.files if k not in b.files or not np.array_equal(a[k], b[k])]
    print(f"{len(a.files)} arrays; differ: {bad}")
    sys.exit(1 if bad else 0)
root = sys.argv[1]
for p in ("sanm_common", "sanm_payload_controller", "cable_sim", "sanm_bringup"):
    sys.path.insert(0, f"{root}/src/{p}")
from sanm_bringup.analysis.numpy_loop import NumpyLoop  # noqa: E402
from sanm_bringup.common.scenarios import scenario_params  # noqa: E402

out = {}
for g in ("group_b", "group_c"):
    for sanm in (False, True):
        loop = NumpyLoop(scenario_params(g, {"sanm": {"enabled": sanm}}))
        tr = loop.run(DURATION)
        out[f"{g}_{sanm}_y"] = loop.plant.state_vector
        for k, v in tr.items():
            out[f"{g}_{sanm}_{k}"] = v
np.savez(sys.argv[2], **out)
