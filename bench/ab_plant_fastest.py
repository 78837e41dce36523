#!/usr/bin/env python3
"""The plant's per-physics-step cost in one checkout, robust to a noisy machine:
the fastest of BLOCKS blocks of STEPS ``Plant.step`` + ``Plant.outputs()`` at 1 kHz
with the Group B force (docs/performance.md §7, session 5).

    for r in 1 2 3 4; do python bench/ab_plant_fastest.py /tmp/before; python bench/ab_plant_fastest.py .; done
    python bench/ab_plant_fastest.py ROOT --off-grid     # step at t0 + k dt (off the plant's grid)

Imports ROOT/src (and ROOT/bench/bench_plant.py's setup), so two checkouts can
be timed alternately; prints one line ``ROOT grid|off-grid: <us> us``.
"""
import sys
import time
from pathlib import Path

BLOCKS, STEPS = 60, 200

root = Path(sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else ".").resolve()
off_grid = "--off-grid" in sys.argv
for p in ("src/cable_sim", "src/sanm_common", "bench"):
    sys.path.insert(0, str(root / p))
import bench_plant as bp  # noqa: E402

plant, f, M = bp.make_plant(3, {"payload_force": {"type": "paper_group_b"}})
dt = bp.PHYSICS_DT
for k in range(50):
    plant.step(k * dt if off_grid else plant.t, f, M)
    plant.outputs()
best, t = float("inf"), plant.t
for _ in range(BLOCKS):
    t0 = time.perf_counter()
    for k in range(STEPS):
        plant.step(t + k * dt if off_grid else plant.t, f, M)
        plant.outputs()
    best = min(best, (time.perf_counter() - t0) / STEPS * 1e6)
    t = plant.t
print(f"{root} {'off-grid' if off_grid else 'grid'}: {best:.2f} us")
