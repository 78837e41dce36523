#!/usr/bin/env python3
"""Is a checkout's closed loop bit-identical to another's? (behaviour unchanged,
docs/performance.md §7.)

    python scripts/compare_loops.py ROOT OUT.npz [--cases SET]  # run the ROS-free loop of ROOT, save
    python scripts/compare_loops.py --diff A.npz B.npz           # the arrays that differ

Both controllers in each case: the final plant state and every trace array of
sanm_bringup.analysis.numpy_loop (with the ground station's prediction also its force/moment
estimate and the step count), imported from ROOT/src. SET (default ``plain``):

* ``plain``  Groups B and C, 2 s;
* ``link``   Groups B and C, 2 s, with the ground station's prediction (correction none,
  force, wrench) over the lossy, jittered link of tests/integration/test_link_graph.py and
  over a fixed 10 ms round trip;
* ``more``   Groups A, D, E, F (2 s), slack_recovery through its slack phase and impacts
  (6.5 s), team_n6 with a link and prediction (1 s), Group B on the rk4 plant integrator (2 s);
* ``all``    the three.
"""
import sys

import numpy as np

LOSSY = {"seed": 4, "uplink": {"latency": 0.005, "jitter": 0.002, "loss": 0.1},
         "downlink": {"latency": 0.0075, "model": "gilbert_elliott", "p_gb": 0.05, "p_bg": 0.3,
                      "loss_good": 0.02, "loss_bad": 0.8}}
FIXED = {"uplink": {"latency": 0.005}, "downlink": {"latency": 0.005}}
TEAM_LINK = {"uplink": {"latency": 0.005}, "downlink": {"latency": 0.0025, "loss": 0.1}, "seed": 3}


def _pred(corr: str) -> dict:
    return {"ground_station": {"prediction": "model", "correction": corr}}


#: set -> [(name, scenario, overrides, duration [s])]
CASES = {
    "plain": [(g, g, {}, 2.0) for g in ("group_b", "group_c")],
    "link": [(f"{g}_{lname}_{corr}", g, {"link": link, **_pred(corr)}, 2.0)
             for g in ("group_b", "group_c") for lname, link in (("lossy", LOSSY), ("fixed", FIXED))
             for corr in ("none", "force", "wrench")],
    "more": [(g, g, {}, 2.0) for g in ("group_a", "group_d", "group_e", "group_f")]
    + [("slack_recovery", "slack_recovery", {}, 6.5),
       ("team_n6", "team_n6", {"link": TEAM_LINK, **_pred("wrench")}, 1.0),
       ("group_b_rk4", "group_b", {"plant": {"integrator": "rk4"}}, 2.0)],
}
CASES["all"] = CASES["plain"] + CASES["link"] + CASES["more"]


def main(argv: list[str]) -> int:
    if len(argv) == 3 and argv[0] == "--diff":
        a, b = np.load(argv[1]), np.load(argv[2])
        bad = [k for k in a.files if k not in b.files or not np.array_equal(a[k], b[k])]
        print(f"{len(a.files)} arrays; differ: {bad}")
        return 1 if bad else 0
    which = "plain"
    if len(argv) == 4 and argv[2] == "--cases" and argv[3] in CASES:
        which = argv[3]
    elif len(argv) != 2:
        print(__doc__.strip().split("\n\n")[1], file=sys.stderr)
        return 2
    root, out_path = argv[0], argv[1]
    for p in ("sanm_common", "sanm_payload_controller", "cable_sim", "sanm_bringup"):
        sys.path.insert(0, f"{root}/src/{p}")
    import cable_sim.dynamics as dyn
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    if not dyn.__file__.startswith(root):
        print(f"compare_loops: imported {dyn.__file__}, not from {root}", file=sys.stderr)
        return 2
    out = {}
    for name, scenario, over, duration in CASES[which]:
        for sanm in (False, True):
            loop = NumpyLoop(scenario_params(scenario, {**over, "sanm": {"enabled": sanm}}))
            tr = loop.run(duration)
            key = f"{name}_{sanm}"
            out[f"{key}_y"] = loop.plant.state_vector
            out[f"{key}_k"] = np.array(loop.k)
            if loop.predictor is not None:
                out[f"{key}_bias"] = loop.predictor.bias
            for k, v in tr.items():
                out[f"{key}_{k}"] = v
    np.savez(out_path, **out)
    print(f"{out_path}: {len(out)} arrays of {len(CASES[which])} cases x 2 controllers")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
