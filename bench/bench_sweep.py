"""Speed of the sweep engine (issue #12). One figure a line:

numpy_loop_us_per_step          the ROS-free closed loop (a sweep's run), Group B, SANM on:
                                wall time per control step, median of REPEATS runs of SIM_S s
sweep_runs_per_min_<W>w         a grid sweep of RUNS runs of SIM_S s each (Group B family,
                                both controllers) on a LocalCluster of W worker processes,
                                cluster start-up excluded
sweep_speedup_<W>w              sweep_runs_per_min_<W>w / sweep_runs_per_min_1w

W in 1 and the machine's cores. The machine is shared and noisy: compare the
figures of one run.
"""
from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

SIM_S = 2.0
REPEATS = 3
AXES = {"disturbances.payload_force.scale": {"grid": [0.5, 1.0]}, "plant.m0": {"grid": [4.0, 5.0]}}


def loop_us_per_step() -> float:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_b", {"sanm": {"enabled": True}})
    NumpyLoop(p).run(0.05)                        # compile / load the kernels
    out = []
    for _ in range(REPEATS):
        loop = NumpyLoop(p)
        t0 = time.perf_counter()
        tr = loop.run(SIM_S)
        out.append((time.perf_counter() - t0) / len(tr["t"]) * 1e6)
    return statistics.median(out)


def sweep_rate(workers: int) -> float:
    from distributed import Client, LocalCluster
    from sanm_bringup.sweeps import sweep as sm
    from sanm_bringup.sweeps import sweep_def as sd
    d = {"name": "bench", "base": "group_b", "duration": SIM_S, "axes": AXES}
    sw = sd.parse(d, yaml.safe_dump(d))
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    try:
        client.run(lambda: __import__("sanm_bringup.analysis.numpy_loop"))      # imports on every worker first
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rows = sm.run_sweep(sw, Path(tmp) / "runs.parquet", client=client, quiet=True)
            wall = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    return len(rows) / wall * 60.0


def main() -> int:
    import logging
    logging.getLogger("distributed").setLevel(logging.WARNING)
    print(f"numpy_loop_us_per_step: {loop_us_per_step():.1f} us", flush=True)
    cores = os.cpu_count() or 1
    one = sweep_rate(1)
    print(f"sweep_runs_per_min_1w: {one:.1f} runs/min", flush=True)
    if cores > 1:
        many = sweep_rate(cores)
        print(f"sweep_runs_per_min_{cores}w: {many:.1f} runs/min", flush=True)
        print(f"sweep_speedup_{cores}w: {many / one:.2f} x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
