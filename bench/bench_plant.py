"""Plant simulator benchmark. Prints (median over repeats, `name: value unit`):

    plant_step_us_n3: <v> us    one ode3 physics step via Plant.step (command
    plant_step_us_n6: <v> us    validation, disturbance table, 3 derivative
    plant_step_us_n12: <v> us   evaluations, re-projection, Python overhead)
    plant_rtf_1khz_n3: <v> x    simulated s per wall s at 1 kHz ode3 physics,
                                a Plant.step per physics step with the paper's
                                Group B force active and outputs() every step
    plant_slack_step_us_n3: <v> us  one ode3 physics step (as plant_step_us_n3)
                                while a cable is slack, its events included:
                                the mean over every step of 2 s of slack flight
                                (no thrust, every cable slack at the start, the
                                vehicles drifting: cable 2 comes taut in an impact
                                at 0.78 s, the others stay slack); issue 24 asks
                                for <= 3x plant_step_us_n3

Setup: paper Sec. 5 values (m0 = m_i = 1 kg, J0 = diag(1/8,1/8,1/6),
J_i = 1e-2 diag(4,4,8), l = 1 m, attachments on a 1 m circle), exact hover
thrusts. The first run in a fresh checkout JIT-compiles the kernels (not
timed: a warm-up precedes every measurement).

Run: ``python bench/bench_plant.py`` (finds src/ relative to this file).
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _p in ("src/cable_sim", "src/sanm_common"):
    sys.path.insert(0, str(_ROOT / _p))

import numpy as np  # noqa: E402

from cable_sim import DisturbanceModel, Plant, PlantParams, hover_thrusts  # noqa: E402
from cable_sim import state_on_reference  # noqa: E402

PHYSICS_DT = 1e-3   # [s], 1 kHz
REPEATS = 7
STEPS = 2000        # physics steps per repeat


def paper_params(n: int) -> PlantParams:
    a = 2 * np.pi * np.arange(n) / n
    return PlantParams(n=n, g=9.81, m0=1.0, J0=np.diag([1 / 8, 1 / 8, 1 / 6]),
                       rho=np.c_[np.cos(a), np.sin(a), np.zeros(n)].ravel(),
                       l=np.ones(n), m=np.ones(n), J=np.tile(np.diag([0.04, 0.04, 0.08]), (n, 1, 1)),
                       physics_dt=PHYSICS_DT, integrator="ode3")


def make_plant(n: int, dist_cfg: dict | None = None):
    p = paper_params(n)
    z = np.zeros(3)
    s = state_on_reference(p, np.array([0.0, 0.0, 1.0]), z, z, np.eye(3), z, z)
    f, M = hover_thrusts(p, s)
    return Plant(p, s, DisturbanceModel.from_dict(dist_cfg, n)), f, M


def step_us(n: int) -> float:
    plant, f, M = make_plant(n)
    for k in range(50):                       # warm-up (JIT / cache load)
        plant.step(k * PHYSICS_DT, f, M)
    times = []
    for _ in range(REPEATS):
        t = plant.t
        t0 = time.perf_counter()
        for k in range(STEPS):
            plant.step(t + k * PHYSICS_DT, f, M)
        times.append((time.perf_counter() - t0) / STEPS * 1e6)
    return statistics.median(times)


def rtf_1khz(n: int) -> float:
    # each step from the plant's own time, as the node steps it: on the control grid, so
    # the disturbances come from the plant's schedule (a time off the grid by a rounding,
    # e.g. t0 + k * dt, would have them evaluated afresh every step)
    plant, f, M = make_plant(n, {"payload_force": {"type": "paper_group_b"}})
    for k in range(50):
        plant.step(plant.t, f, M)
        plant.outputs()
    rates = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for k in range(STEPS):
            plant.step(plant.t, f, M)
            plant.outputs()
        rates.append(STEPS * PHYSICS_DT / (time.perf_counter() - t0))
    return statistics.median(rates)


def slack_state(p: PlantParams, seed: int = 3):
    """Every cable slack: each vehicle at 0.7-0.9 l_i from its attachment point, the
    payload and the vehicles moving at random (0.3 m/s, 0.3 rad/s)."""
    from cable_sim import PlantState
    from sanm_common.so3 import expm_so3
    rng = np.random.default_rng(seed)
    n = p.n
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return PlantState(np.zeros(3), rng.normal(size=3) * 0.3, expm_so3(rng.normal(size=3)), rng.normal(size=3) * 0.3,
                      q, np.cross(q, rng.normal(size=(n, 3))) * 0.3,
                      np.array([expm_so3(rng.normal(size=3)) for _ in range(n)]), rng.normal(size=(n, 3)) * 0.3,
                      taut=np.zeros(n, dtype=bool), d=rng.uniform(0.7, 0.9, n) * p.l, d_dot=rng.normal(size=n) * 0.3)


def slack_step_us(n: int) -> float:
    p = paper_params(n)
    f, M = np.zeros(n), np.zeros((n, 3))
    warm = Plant(p, slack_state(p))
    for _ in range(2000):                     # warm-up: JIT / cache, the event path included
        warm.step(warm.t, f, M)
    means = []
    for _ in range(REPEATS):
        plant = Plant(p, slack_state(p))
        spent, steps = 0.0, 0
        for k in range(STEPS):
            slack = not plant.taut.all()
            t0 = time.perf_counter()
            plant.step(plant.t, f, M)
            dt = time.perf_counter() - t0
            if slack or not plant.taut.all():
                spent += dt
                steps += 1
        means.append(spent / steps * 1e6)
    return statistics.median(means)


def main() -> None:
    for n in (3, 6, 12):
        print(f"plant_step_us_n{n}: {step_us(n):.2f} us")
    print(f"plant_rtf_1khz_n3: {rtf_1khz(3):.2f} x")
    print(f"plant_slack_step_us_n3: {slack_step_us(3):.2f} us")


if __name__ == "__main__":
    main()
