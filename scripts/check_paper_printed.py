"""The paper's printed SANM rates on top of the shipped configuration
(overlays stable + paper_printed: the printed rates, no remedy), Groups A-C,
ROS-free loop: when and how each run ends. One line per group, quoted in
README.md (docs/results/paper_printed.txt).

    source scripts/env.sh && python scripts/check_paper_printed.py
"""
from sanm_bringup.analysis.numpy_loop import NumpyLoop
from sanm_bringup.common.scenarios import scenario_params

STOP_ERR = 3.0   # [m] a run counts as diverged past this position error (as the sweeps)

for g in ["group_a", "group_b", "group_c"]:
    p = scenario_params(g, {"sanm": {"enabled": True}}, overlays=("stable", "paper_printed"))
    loop = NumpyLoop(p)
    loop.run(30.0, stop_err=STOP_ERR)
    end = loop.ending
    rej = loop.cable_summary()["rejected_commands"]
    print(f"{g}: " + ("completed 30 s" if end is None else f"{end.kind} at t = {end.t:.3f} s ({end.detail})")
          + f"; commands the plant rejected: {rej}")
