"""Where the ROS-free loop's control step goes (issue 25 item 1; docs/performance.md §10).

    python bench/profile_numpy_loop.py [seconds]      (default 10 s of Group B, SANM)

Runs NumpyLoop's Python path (the readable twin) period by period, timing each part
of NumpyLoop.step / checked_step as the loop calls it (perf_counter_ns around each
part, the same calls and order), and prints per part the median and the mean [us] per
period and its share of the measured total; then the whole step of the plain loop
(no timers) and the compiled path's, median of three runs each. Medians: the machine
is shared and noisy; compare the figures of one run.
"""
from __future__ import annotations

import statistics
import sys
import time

import numpy as np


def _parts(loop, steps: int) -> dict[str, list[float]]:
    """Per part, its wall time [us] in each of ``steps`` periods (the Python path's calls)."""
    from sanm_bringup.analysis.numpy_loop import Ending
    clock = time.perf_counter_ns
    parts: dict[str, list[float]] = {}

    def add(name, t0, t1):
        parts.setdefault(name, []).append((t1 - t0) * 1e-3)

    for _ in range(steps):
        a = clock()
        t = loop.k * loop.dt
        s = loop.state_dict()
        b = clock()
        add("state copies (PlantState.from_hybrid)", a, b)
        ref = loop.ref.evaluate(t)
        c = clock()
        add("reference (Reference.evaluate)", b, c)
        po = loop.pc.update(t, loop.dt, s, ref, loop.cable_errors)
        d = clock()
        add("payload controller (update: wrapper + kernel)", c, d)
        co = loop.cc.update(t, loop.dt, s, po["F_d"], po["M_d"], po["delta_xi"], payload=po)
        loop.cable_errors = (co["e_q"], co["e_w"])
        e = clock()
        add("cable controller (update: wrapper + kernel)", d, e)
        st = loop.plant.state
        loop.errors = (po["e_x"], po["e_R"])
        f = np.empty(loop.n)
        M = np.empty((loop.n, 3))
        for i, ac in enumerate(loop.ac):
            ao = ac.update(t, loop.dt, st.R[i], st.W[i], co["u"][i])
            f[i], M[i] = ao["f"], ao["M"]
        g = clock()
        add("attitude controllers (n updates + a state copy)", e, g)
        for i in range(loop.n):
            loop.hold.accept(i, {"vehicle_id": i + 1, "thrust": f[i], "moment": M[i], "step": loop.k})
        f, M = loop.hold.f.copy(), loop.hold.M.copy()
        h = clock()
        add("command hold (CommandHold.accept)", g, h)
        loop.plant.step(loop.plant.t, f, M)
        loop.applied_f = f
        i_ = clock()
        add("plant step (Plant.step: 5 substeps + its Python)", h, i_)
        loop.record(t, po, co)
        j = clock()
        add("trace (record: Plant.outputs + appends)", i_, j)
        loop.k += 1
        err = float(np.linalg.norm(loop.trace.e_x[-1]))
        hit = loop.limits.check(loop.outputs, loop.applied_f)
        k_ = clock()
        add("ending checks (||e_x||, LimitMonitor.check)", j, k_)
        if hit is not None or not err <= 50.0:
            print("the run ended:", Ending(hit.kind if hit else "diverged", t))
            break
    return parts


def _whole(params, seconds: float, engine: str) -> float:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    out = []
    for _ in range(3):
        loop = NumpyLoop(params, engine=engine)
        t0 = time.perf_counter()
        tr = loop.run(seconds)
        out.append((time.perf_counter() - t0) / len(tr["t"]) * 1e6)
    return statistics.median(out)


def main() -> int:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    params = scenario_params("group_b", {"sanm": {"enabled": True}})
    NumpyLoop(params, engine="python").run(0.05)              # compile / load the kernels
    NumpyLoop(params).run(0.05)
    loop = NumpyLoop(params, engine="python")
    steps = loop.clock.steps(seconds)
    parts = _parts(loop, steps)
    t0 = time.perf_counter()
    loop.trace.arrays()
    arrays_us = (time.perf_counter() - t0) * 1e6 / steps
    total = sum(statistics.fmean(v) for v in parts.values()) + arrays_us
    print(f"Group B, SANM, {seconds:g} s ({steps} periods), Python path, per period [us]:")
    for name, v in parts.items():
        m = statistics.fmean(v)
        print(f"  {name:<52s} median {statistics.median(v):7.1f}  mean {m:7.1f}  {100 * m / total:5.1f} %")
    print(f"  {'trace lists -> arrays (Trace.arrays, at the end)':<52s} {'':14s} mean {arrays_us:7.1f}  "
          f"{100 * arrays_us / total:5.1f} %")
    print(f"  {'sum of the parts':<52s} {'':14s} mean {total:7.1f}")
    print(f"whole step, Python path (no timers): {_whole(params, seconds, 'python'):.1f} us")
    print(f"whole step, compiled path:           {_whole(params, seconds, 'auto'):.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
