"""The paper's printed SANM rates on top of the stable shared parts
(overlays stable + paper_printed), Groups A-C, ROS-free loop: when each run
diverges. Prints one line per group. Quoted in README.md.

    source scripts/env.sh && python scripts/check_paper_printed.py
"""
import numpy as np

from sanm_bringup.numpy_loop import NumpyLoop
from sanm_bringup.scenarios import scenario_params

STOP_ERR = 3.0   # [m] a run counts as diverged past this position error

for g in ["group_a", "group_b", "group_c"]:
    p = scenario_params(g, {"sanm": {"enabled": True}}, overlays=("stable", "paper_printed"))
    loop = NumpyLoop(p)
    try:
        tr = loop.run(30.0, stop_err=STOP_ERR)
        ex = np.linalg.norm(tr["e_x"], axis=1)
        if ex.max() > STOP_ERR:
            print(f"{g}: position error passed {STOP_ERR} m at t = {len(ex) * loop.dt:.3f} s")
        else:
            print(f"{g}: ran 30 s, max position error {ex.max():.3f} m")
    except Exception:
        print(f"{g}: plant state non-finite at t = {loop.k * loop.dt:.3f} s")
