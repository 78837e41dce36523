"""A/B: what the live taps cost a graph nobody watches (issue 26; sanm_common.live_tap).

    python bench/ab_live_taps.py <scenario> <layout> <sim_s> <pairs>

Alternating lockstep runs of ``scenario`` (baseline) with ``sim.live_tap_rate`` 0 (no
taps) and 30 (the shipped rate), ``pairs`` of each; per run the plant's median step
[ms wall] and the graph's CPU per step [ms] (bench_graph.CpuPerStep); then the medians.
"""
import sys, statistics, tempfile, time
import os
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pathlib import Path
import bench_graph as bg
from sanm_bringup.orchestration.run import run_scenario
scen, layout, sim_s = sys.argv[1], sys.argv[2], float(sys.argv[3])
res = {0.0: [], 30.0: []}
for rep in range(int(sys.argv[4])):
    for rate in (0.0, 30.0):
        cpu = bg.CpuPerStep()
        def progress(status, _wall):
            if status.state == status.STATE_RUNNING:
                cpu.sample(int(status.step))
        with tempfile.TemporaryDirectory() as tmp:
            r = run_scenario(scen, "baseline", Path(tmp) / "bag", Path(tmp) / "logs", layout=layout,
                             extra={"sim.duration": sim_s, "sim.live_tap_rate": rate}, progress=progress)
        m = bg._STEP.search(r.message)
        try:
            c = cpu.ms()
        except Exception as e:
            c = float("nan")
        res[rate].append((float(m.group(1)) if m else float("nan"), c))
        print(f"rate {rate}: step {res[rate][-1][0]:.3f} ms, cpu {c:.3f} ms/step", flush=True)
for rate, v in res.items():
    print(f"rate {rate}: median step {statistics.median(x[0] for x in v):.3f} ms, cpu {statistics.median(x[1] for x in v):.3f} ms")
