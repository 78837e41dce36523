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
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import REPEATS, timed_loop  # noqa: E402  (the same LOOP_S s runs)

PD = "sanm_payload_controller.examples.pd_wrench:PDWrench"


def _params(kind: str) -> dict:
    from sanm_bringup.common.scenarios import scenario_params
    return scenario_params("group_b", {"controller": {"kind": kind}})


def us_per_step(params: dict, engine: str = "auto") -> float:
    """Wall time per control step [us] of one LOOP_S s run of the ROS-free loop."""
    return timed_loop(params, engine)[0]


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
    for name, v in (("plugin", pl), ("compiled", co), ("python", py)):
        print(f"{name}_loop_us_per_step: {statistics.median(v):.1f} us", flush=True)
    for name, v in (("loop", co), ("stage", py)):
        print(f"plugin_{name}_ratio: {statistics.median(a / b for a, b in zip(pl, v)):.2f} x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
