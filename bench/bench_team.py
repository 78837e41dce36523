"""What the centralized graph costs as the team grows (issue #11). One figure a line:

graph_cpu_ms_per_step_n<k>_<L>   CPU time of all processes of layout L (all threads,
                                 recorder on) per lockstep step, steady state
graph_step_ms_n<k>_<L>           median lockstep step as the plant measures it
ground_station_us_n<k>           payload + cable controller math per step (no ROS):
                                 PayloadController.update + CableController.update,
                                 SANM on, median over CALLS calls
graph_cpu_growth_ms_per_vehicle_<L>   (cpu n12 - cpu n3) / 9
floor_cpu_ms_per_step_n<k>_<L>   the same CPU figure of the graph's floor (bench_graph.py,
                                 bench/floor.py: the same processes, topics and
                                 payloads, callbacks that only forward bytes)
floor_cpu_growth_ms_per_vehicle_<L>   (floor cpu n12 - floor cpu n3) / 9: what an added
                                 vehicle costs the transport alone
graph_step_ratio_n12_n3_<L>      graph_step_ms_n12_<L> / graph_step_ms_n3_<L>

k in 3, 6, 12: group_b (n = 3), team_n6, team_n12 (config/scenarios,
sanm_bringup.common.team_scenarios), the baseline controller, L in processes, split
(sanm_bringup.orchestration.layouts). Graph runs as bench_graph.py's (SCHED_FIFO, the same
measurement), SIM_S simulated seconds each (the floor's FLOOR_SIM_S); the graph figures of n = 3 and 12
are medians of REPEATS runs taken in rounds over both layouts (n = 6 and the
floor: one run each). The machine is shared and noisy, so compare the figures
of one run.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_graph import floor_run, graph_run  # noqa: E402

TEAMS = ((3, "group_b"), (6, "team_n6"), (12, "team_n12"))
LAYOUTS = ("processes", "split")
SIM_S = 5.0
#: [s simulated] of each floor run: the floor steps 2-3x faster than the graph, and a 5 s floor run
#: (1-2 s wall) could end before this process's monitor heard its first /run_status (a floor
#: run "not seen" three times ended a whole `make bench` in session 19); CPU per step is over
#: the steps after the first fifth, so the longer run measures the same thing
FLOOR_SIM_S = 20.0
CALLS = 2000
#: rounds of the graph runs at the growth's two ends (n = 3 and 12), interleaved with the other
#: layout's: this machine's speed drifts by up to 1.5x within minutes, and one n = 12 run in a slow
#: minute moved the growth by 0.3 ms (docs/results/ab_team_growth.txt); the figures are medians
REPEATS = 3
ENDS = (3, 12)


def ground_station_us(scenario: str) -> float:
    """Median wall time [us] of the ground station's math for one step (payload + cable)."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    loop = NumpyLoop(scenario_params(scenario, {"sanm": {"enabled": True}}))
    s = loop.state_dict()
    times = []
    for k in range(CALLS + 200):
        t = k * loop.dt
        ref = loop.ref.evaluate(t)
        t0 = time.perf_counter_ns()
        po = loop.pc.update(t, loop.dt, s, ref, loop.cable_errors)
        co = loop.cc.update(t, loop.dt, s, po["F_d"], po["M_d"], po["delta_xi"], payload=po)
        t1 = time.perf_counter_ns()
        loop.cable_errors = (co["e_q"], co["e_w"])
        if k >= 200:                       # warm-up: compilation / cache load, filter transients
            times.append(t1 - t0)
    return statistics.median(times) / 1e3


def main() -> int:
    for k, scen in TEAMS:
        print(f"ground_station_us_n{k}: {ground_station_us(scen):.1f} us", flush=True)
    runs: dict[tuple[int, str], list[dict]] = {}
    fcpu = {}
    for rep in range(REPEATS):
        for L in LAYOUTS:
            for k, scen in TEAMS:
                if rep and k not in ENDS:
                    continue
                runs.setdefault((k, L), []).append(graph_run(L, measure=True, scenario=scen, sim_s=SIM_S))
                if not rep:
                    fcpu[k, L] = floor_run(L, measure=True, scenario=scen, sim_s=FLOOR_SIM_S)["cpu_ms_per_step"]
    for L in LAYOUTS:
        cpu = {k: statistics.median(r["cpu_ms_per_step"] for r in runs[k, L]) for k, _ in TEAMS}
        step = {k: statistics.median(r["step_ms"] for r in runs[k, L]) for k, _ in TEAMS}
        for k, _ in TEAMS:
            print(f"graph_cpu_ms_per_step_n{k}_{L}: {cpu[k]:.3f} ms", flush=True)
            print(f"graph_step_ms_n{k}_{L}: {step[k]:.3f} ms", flush=True)
            print(f"floor_cpu_ms_per_step_n{k}_{L}: {fcpu[k, L]:.3f} ms", flush=True)
        print(f"graph_cpu_growth_ms_per_vehicle_{L}: {(cpu[12] - cpu[3]) / 9:.3f} ms", flush=True)
        print(f"floor_cpu_growth_ms_per_vehicle_{L}: {(fcpu[12, L] - fcpu[3, L]) / 9:.3f} ms", flush=True)
        print(f"graph_step_ratio_n12_n3_{L}: {step[12] / step[3]:.2f} x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
