"""Where the ROS-free loop's control step goes (issue 25 item 1; docs/performance.md §10).

    python bench/profile_numpy_loop.py [seconds]      (default 10 s of Group B, SANM)

Two profiles of the same run, then the whole step of each path:

* the Python path (NumpyLoop(engine="python"), the readable twin), period by period,
  timing each part of NumpyLoop.step / checked_step as the loop calls it
  (perf_counter_ns around each part, the same calls and order): per part the median
  and the mean [us] per period and its share of the measured total;
* the compiled path (sanm_bringup.analysis.loop_kernel): each kernel that
  run_periods calls, called alone in a compiled loop on the state and commands of
  the run's last period (CPU time, no dispatch), the disturbance schedule's blocks
  (Python, once per 100 periods) per period, and the rest of the whole step (the hold,
  the trace row, the limits, the hand-over per block) as the difference;
* the whole step of each path, wall and CPU time, median of three runs each.

Medians: the machine is shared and noisy; compare the figures of one run.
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


def _whole(params, seconds: float, engine: str) -> tuple[float, float]:
    """(wall, CPU) time per period [us] of the whole run on ``engine``, median of three."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    wall, cpu = [], []
    for _ in range(3):
        loop = NumpyLoop(params, engine=engine)
        t0, c0 = time.perf_counter(), time.process_time()
        tr = loop.run(seconds)
        wall.append((time.perf_counter() - t0) / len(tr["t"]) * 1e6)
        cpu.append((time.process_time() - c0) / len(tr["t"]) * 1e6)
    return statistics.median(wall), statistics.median(cpu)


def _harnesses():
    """Compiled loops calling one kernel ``N`` times (numba, cached beside this script)."""
    import numba
    from cable_sim.period_kernel import taut_period
    from sanm_common.reference import reference_to
    from sanm_payload_controller.attitude_control import _attitude_step
    from sanm_payload_controller.cable_control import _cable_step
    from sanm_payload_controller.payload_control import _payload_step
    jit = numba.njit(cache=True)

    @jit
    def reference(N, t, ref, P, R, W, Wd):
        for _ in range(N):
            reference_to(t, ref, P, R, W, Wd)

    @jit
    def payload(N, dt, inputs, c, m, o):
        for _ in range(N):
            _payload_step(dt, inputs, c, m, o)

    @jit
    def cable(N, dt, inputs, c, m, o):
        for _ in range(N):
            _cable_step(dt, inputs, c, m, o)

    @jit
    def attitude(N, dt, R, W, u, c, m, o):
        for _ in range(N):
            _attitude_step(dt, R, W, u, c, m, o)

    @jit
    def plant(N, z0, f, M, tab, h, nsub, thrust_range, p):
        for _ in range(N):
            p.z[:] = z0
            taut_period(f, M, tab, h, nsub, thrust_range, p)
    return reference, payload, cable, attitude, plant


def _cpu_us(fn, *args, n: int = 2000) -> float:
    """CPU time [us] per call of the kernel a harness ``fn`` loops over, median of five."""
    fn(1, *args)
    out = []
    for _ in range(5):
        c0 = time.process_time()
        fn(n, *args)
        out.append((time.process_time() - c0) / n * 1e6)
    return statistics.median(out)


def _compiled_parts(params, seconds: float) -> dict[str, float]:
    """Per part of the compiled path, its CPU time per period [us] (module docstring)."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_common import records
    from sanm_payload_controller.cable_control import CableInputs
    from sanm_payload_controller.payload_control import PayloadInputs
    reference, payload, cable, attitude, plant = _harnesses()
    loop = NumpyLoop(params)
    loop.run(seconds)
    n, dt, s = loop.n, loop.dt, loop.state_dict()
    P, R, W, Wd = np.empty((5, 3)), np.empty((3, 3)), np.empty(3), np.empty(3)
    ref = loop.ref.kernel_constants()
    parts = {"reference (reference_to)": _cpu_us(reference, loop.k * dt, ref, P, R, W, Wd)}
    e_q, e_w = loop.cable_errors
    pin = PayloadInputs(s["x0"], s["v0"], s["R0"], s["W0"], s["q"], P[0], P[1], P[2], R, W, Wd, e_q, e_w, True)
    po = records.record(loop.pc._out_dtype)
    parts["payload controller (_payload_step)"] = _cpu_us(payload, dt, pin, loop.pc.constants,
                                                          loop.pc.memory.copy(), po)
    o = records.views(po)
    cin = CableInputs(s["v0"], s["R0"], s["W0"], s["q"], s["w"], *(o[k].copy() for k in (
        "F_d", "M_d", "delta_xi", "U_x", "U_R", "m0_hat", "J0_hat")))
    co = records.record(loop.cc._out_dtype)
    parts["cable controller (_cable_step)"] = _cpu_us(cable, dt, cin, loop.cc.constants,
                                                      loop.cc.memory.copy(), co)
    parts[f"attitude controllers ({n} x _attitude_step)"] = sum(
        _cpu_us(attitude, dt, s["R"][i].copy(), s["W"][i].copy(), co["u"][0][i].copy(), a.constants,
                a.memory.copy(), records.record(a._out_dtype)) for i, a in enumerate(loop.ac))
    pl = loop.plant
    pa = pl.period_arrays()
    table, first, stride, _ = pl.period_tables(pl.k)
    a, rows = (pl.k - first) * stride, pl._nsub * pa.constants[0]["tab_b"].size
    parts[f"plant period (taut_period: {pl._nsub} substeps + outputs)"] = _cpu_us(
        plant, pa.z.copy(), loop.hold.f.copy(), loop.hold.M.copy(), table[a:a + rows + 1],
        pl.params.physics_dt, pl._nsub, np.array(pl.params.thrust_range, dtype=float), pa, n=500)
    sch = NumpyLoop(params).plant._schedule
    if sch is not None:
        blocks = []
        for b in range(1, 6):
            c0 = time.process_time()
            sch.tables(b * sch.block)
            blocks.append((time.process_time() - c0) / sch.block * 1e6)
        parts["disturbance schedule (its blocks, Python)"] = statistics.median(blocks)
    return parts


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
    wall_c, cpu_c = _whole(params, seconds, "compiled")
    cparts = _compiled_parts(params, seconds)
    cparts["the rest (hold, trace row, limits, hand-over per block)"] = cpu_c - sum(cparts.values())
    print("compiled path, CPU time per period [us]:")
    for name, v in cparts.items():
        print(f"  {name:<58s} {v:7.1f}  {100 * v / cpu_c:5.1f} %")
    wall_p, cpu_p = _whole(params, seconds, "python")
    print(f"whole step, Python path (no timers): {wall_p:.1f} us wall, {cpu_p:.1f} us CPU")
    print(f"whole step, compiled path:           {wall_c:.1f} us wall, {cpu_c:.1f} us CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
