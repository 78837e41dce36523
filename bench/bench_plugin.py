"""What a plain-Python controller plug-in costs in the ROS-free loop (issue 27 item 2,
docs/plugins.md). One figure a line:

plugin_loop_us_per_step          the ROS-free closed loop (sanm_bringup.analysis.numpy_loop), Group B,
                                 the payload wrench stage the example plug-in
                                 sanm_payload_controller.examples.pd_wrench:PDWrench (plain numpy,
                                 called through sanm_payload_controller.plugins' adapter): wall time
                                 per control step, median of REPEATS runs of LOOP_S s
compiled_loop_us_per_step        the same loop with the built-in baseline (a law of the same kind:
                                 PD + gravity feedforward + integral terms), on the path it takes:
                                 the whole period compiled (sanm_bringup.analysis.loop_kernel)
python_loop_us_per_step          the built-in baseline on the Python loop (NumpyLoop(engine="python"):
                                 its numba kernels called per stage, the path a plug-in's run takes)
plugin_loop_ratio                the median of the repeats' ratios plugin / compiled: what a sweep of
                                 the plug-in costs against the built-in controllers' sweep
plugin_stage_ratio               the median of the ratios plugin / python: the plug-in stage's own
                                 cost on the same loop (the runs alternate, so each ratio's two
                                 sides see the same load: the machine is shared)

A plug-in run falls back to the Python loop (docs/performance.md §10), so plugin_loop_ratio is
mostly that path against the compiled one (bench/bench_sweep.py: runs per minute).
"""
from __future__ import annotations

import statistics
import sys
import time

LOOP_S = 2.0           # [s] simulated per run
REPEATS = 5
PD = "sanm_payload_controller.examples.pd_wrench:PDWrench"


def _params(kind: str) -> dict:
    from sanm_bringup.common.scenarios import scenario_params
    return scenario_params("group_b", {"controller": {"kind": kind}})


def us_per_step(params: dict, engine: str = "auto") -> float:
    """Wall time per control step [us] of one LOOP_S s run of the ROS-free loop."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    loop = NumpyLoop(params, engine=engine)
    t0 = time.perf_counter()
    tr = loop.run(LOOP_S)
    wall = time.perf_counter() - t0
    if loop.ending is not None:
        raise SystemExit(f"bench_plugin: the run ended early ({loop.ending})")
    return wall / len(tr["t"]) * 1e6


def main() -> int:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    plugin, compiled = _params(PD), _params("baseline")
    for p in (plugin, compiled):
        NumpyLoop(p).run(0.05)                    # compile / load the kernels
    pl, co, py = [], [], []
    for _ in range(REPEATS):
        pl.append(us_per_step(plugin))
        co.append(us_per_step(compiled))
        py.append(us_per_step(compiled, engine="python"))
    print(f"plugin_loop_us_per_step: {statistics.median(pl):.1f} us", flush=True)
    print(f"compiled_loop_us_per_step: {statistics.median(co):.1f} us", flush=True)
    print(f"python_loop_us_per_step: {statistics.median(py):.1f} us", flush=True)
    print(f"plugin_loop_ratio: {statistics.median(a / b for a, b in zip(pl, co)):.2f} x", flush=True)
    print(f"plugin_stage_ratio: {statistics.median(a / b for a, b in zip(pl, py)):.2f} x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
