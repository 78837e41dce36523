"""Speed of the node graph (issue #5). One figure a line, `name: value unit`:

graph_step_ms   median wall time of one lockstep step of the multi-process
                graph (Group A, baseline, n = 3, 400 Hz, recorder on), from
                the wall-clock arrival times of /clock at an observer node
graph_rtf       simulated seconds per wall second of that run (after start-up)
dds_floor_ms    the same 4 sequential hops (state -> wrench -> cable setpoint
                -> command -> plant) as a ring of 4 processes passing bare
                std_msgs/UInt8MultiArray of the same serialized sizes, median
inprocess_rtf   real-time factor with every node in one process (as the tests run it)
"""
from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

SIM_S = 5.0


def message_sizes(n: int = 3) -> list[int]:
    """Serialized sizes [bytes] of the four messages of one lockstep cycle."""
    from geometry_msgs.msg import Vector3
    from rclpy.serialization import serialize_message
    from sanm_msgs.msg import (CableSetpoint, CableState, PayloadWrenchCommand, QuadrotorCommand,
                               QuadrotorState, SystemState)
    st = SystemState(cables=[CableState() for _ in range(n)], quadrotors=[QuadrotorState() for _ in range(n)])
    wr = PayloadWrenchCommand(delta_xi=[Vector3() for _ in range(n)])
    return [len(serialize_message(m)) for m in (st, wr, CableSetpoint(), QuadrotorCommand())]


def dds_floor_ms(sizes: list[int], cycles: int = 400) -> float:
    from sanm_bringup.graph import ProcessGraph
    m = len(sizes)
    with tempfile.TemporaryDirectory() as tmp, ProcessGraph(tmp) as g:
        for k in range(1, m):
            g.popen([sys.executable, "-m", "sanm_bringup.dds_ring", "member", str(k), str(m),
                     str(sizes[(k + 1) % m])], f"ring{k}")
        lead = g.popen([sys.executable, "-m", "sanm_bringup.dds_ring", "leader", str(m), str(sizes[1]),
                        str(cycles)], "leader")
        lead.popen.wait(timeout=300)
        out = lead.output()
    for line in out.splitlines():
        if line.startswith("median_ms:"):
            return float(line.split()[1])
    raise RuntimeError(f"dds ring failed: {out[-500:]}")


def graph_run() -> tuple[float, float]:
    from sanm_bringup.run import run_scenario
    mons: list = []
    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario("group_a", "baseline", Path(tmp) / "bag", Path(tmp) / "logs",
                           extra={"sim.duration": SIM_S}, monitor=mons)
    if not res.ok:
        raise RuntimeError(f"graph run failed: {res.message}")
    clk = mons[0].clock
    walls = [w for w, _ in clk]
    steps = [b - a for a, b in zip(walls, walls[1:])]
    rtf = (clk[-1][1] - clk[0][1]) / (clk[-1][0] - clk[0][0])
    return 1e3 * statistics.median(steps), rtf


def inprocess_rtf() -> float:
    from sanm_bringup.inprocess import run_inprocess
    from sanm_bringup.scenarios import scenario_params
    p = scenario_params("group_a", {"sim": {"duration": 1.0}, "sanm": {"enabled": False}})
    run_inprocess(p)                       # warm-up (JIT caches, imports)
    p["sim"]["duration"] = SIM_S
    r = run_inprocess(p)
    return r["sim_s"] / r["wall_s"]


def main() -> int:
    sizes = message_sizes()
    floor = dds_floor_ms(sizes)
    step, rtf = graph_run()
    print(f"graph_step_ms: {step:.3f} ms")
    print(f"dds_floor_ms: {floor:.3f} ms")
    print(f"graph_rtf: {rtf:.3f} x")
    print(f"inprocess_rtf: {inprocess_rtf():.3f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
