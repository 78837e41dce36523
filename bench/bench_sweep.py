"""Speed of the sweep engine (issues #12, #25). One figure a line:

numpy_loop_us_per_step          the ROS-free closed loop (a sweep's run), Group B, SANM on, its
                                compiled path (sanm_bringup.analysis.loop_kernel): wall time per
                                control step, median of REPEATS runs of LOOP_S s (one process: one core)
numpy_loop_rtf                  its real-time factor: the control period / numpy_loop_us_per_step
                                (issue 25: goal >= 40, must >= 20)
numpy_loop_python_us_per_step   the same runs on the readable Python loop (NumpyLoop(engine="python"),
                                the fallback for what the compiled path does not cover)
sweep_runs_per_min_<W>w         a grid sweep of 32 runs of SWEEP_S s each (Group B family,
                                both controllers) on a LocalCluster of W worker processes,
                                started and with the kernels loaded on every worker (one short
                                run of each controller there) before the clock starts; median
                                of ROUNDS rounds, 1 and <cores> workers alternating
sweep_scaling                   the median of the rounds' ratios sweep_runs_per_min_<cores>w /
                                sweep_runs_per_min_1w (goal >= 1.8 on 2 cores)
monte_carlo_1000_min            the shipped Monte Carlo (config/sweeps/monte_carlo.yaml) at 1000
                                draws, both controllers, projected from this machine's measured
                                rate: its first MC_SAMPLE runs (MC_SAMPLE / 2 draws, as the sweep
                                makes them, early ends included) on <cores> warm workers; 1000
                                draws x 2 controllers / that rate [min] (goal <= 15)

W in 1 and the machine's cores. The machine is shared and noisy: compare the
figures of one run. ``python bench/bench_sweep.py --loop``: the numpy_loop_* lines only.
"""
from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

LOOP_S = 2.0
REPEATS = 5
SWEEP_S = 10.0         # [s] simulated per run of the grid sweep
#: 4 x 4 points x 2 controllers = 32 runs
AXES = {"disturbances.payload_force.scale": {"grid": [0.5, 0.75, 1.0, 1.25]},
        "plant.m0": {"grid": [4.0, 4.5, 5.0, 5.5]}}
ROUNDS = 3             # alternating 1-worker / all-worker rounds of the grid sweep
MC_SAMPLE = 32         # runs of the shipped Monte Carlo timed for its projection
MC_DRAWS = 1000


def timed_loop(params: dict, engine: str = "auto"):
    """(wall time per control step [us], the loop) of one LOOP_S s run of the ROS-free loop
    on ``engine`` (bench_plugin's runs too); SystemExit when the run ended early."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    loop = NumpyLoop(params, engine=engine)
    t0 = time.perf_counter()
    tr = loop.run(LOOP_S)
    wall = time.perf_counter() - t0
    if loop.ending is not None:
        raise SystemExit(f"{Path(sys.argv[0]).stem}: the run ended early ({loop.ending})")
    return wall / len(tr["t"]) * 1e6, loop


def loop_us_per_step(engine: str = "auto") -> tuple[float, float]:
    """(wall time per control step [us], the control period [s]) of the loop on ``engine``."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_b", {"sanm": {"enabled": True}})
    NumpyLoop(p, engine=engine).run(0.05)         # compile / load the kernels
    out = []
    for _ in range(REPEATS):
        us, loop = timed_loop(p, engine)
        out.append(us)
        assert loop.path == ("python" if engine == "python" else "compiled"), loop.fallback
    return statistics.median(out), loop.dt


def _warm() -> bool:
    """On a worker: import the loop and load its compiled kernels (both controllers)."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    for sanm in (False, True):
        NumpyLoop(scenario_params("group_b", {"sanm": {"enabled": sanm}})).run(0.05)
    return True


def timed_sweep(sw, workers: int, limit: int | None = None) -> tuple[int, float]:
    """(runs made, wall [s]) of ``sw`` on ``workers`` warm worker processes."""
    from distributed import Client, LocalCluster
    from sanm_bringup.sweeps import sweep as sm
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    try:
        client.wait_for_workers(workers)
        assert all(client.run(_warm).values())          # every worker warm before the clock
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rows = sm.run_sweep(sw, Path(tmp) / "runs.parquet", client=client, quiet=True, limit=limit,
                                force=True)
            wall = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    return len(rows), wall


def grid_sweep():
    from sanm_bringup.sweeps import sweep_def as sd
    d = {"name": "bench", "base": "group_b", "duration": SWEEP_S, "axes": AXES}
    return sd.parse(d, yaml.safe_dump(d))


def sweep_rate(workers: int) -> float:
    runs, wall = timed_sweep(grid_sweep(), workers)
    return runs / wall * 60.0


def monte_carlo_minutes(workers: int) -> float:
    """The shipped Monte Carlo at MC_DRAWS draws, projected from its first MC_SAMPLE runs [min]."""
    import dataclasses

    from sanm_bringup.sweeps import sweep_def as sd
    sw = sd.load("monte_carlo")
    sw = dataclasses.replace(sw, draws=MC_DRAWS)
    runs, wall = timed_sweep(sw, workers, limit=MC_SAMPLE)
    return MC_DRAWS * len(sw.controllers) * wall / runs / 60.0


def main(argv: list[str] | None = None) -> int:
    import argparse
    import logging
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--loop", action="store_true", help="the numpy_loop_* figures only (no sweeps)")
    args = ap.parse_args(argv)
    logging.getLogger("distributed").setLevel(logging.WARNING)
    us, dt = loop_us_per_step("compiled")
    print(f"numpy_loop_us_per_step: {us:.1f} us", flush=True)
    print(f"numpy_loop_rtf: {dt * 1e6 / us:.1f} x", flush=True)
    print(f"numpy_loop_python_us_per_step: {loop_us_per_step('python')[0]:.1f} us", flush=True)
    if args.loop:
        return 0
    cores = os.cpu_count() or 1
    ones, manys = [], []
    for _ in range(ROUNDS if cores > 1 else 1):       # alternating: the machine is shared
        ones.append(sweep_rate(1))
        if cores > 1:
            manys.append(sweep_rate(cores))
    print(f"sweep_runs_per_min_1w: {statistics.median(ones):.1f} runs/min", flush=True)
    if cores > 1:
        print(f"sweep_runs_per_min_{cores}w: {statistics.median(manys):.1f} runs/min", flush=True)
        print(f"sweep_scaling: {statistics.median(m / o for m, o in zip(manys, ones)):.2f} x", flush=True)
    print(f"monte_carlo_1000_min: {monte_carlo_minutes(cores):.1f} min", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
