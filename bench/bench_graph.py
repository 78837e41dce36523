"""Speed of the node graph (issue #5). One figure a line, `name: value unit`:

graph_step_ms   median wall time of one lockstep step of the multi-process
                graph (Group A, baseline, n = 3, 400 Hz, recorder on), from
                the wall-clock arrival times of /clock at an observer node
graph_rtf       simulated seconds per wall second of that run (after start-up)
dds_floor_ms    the same 4 sequential hops (state -> wrench -> cable setpoint
                -> command -> plant) as a ring of 4 processes passing bare
                std_msgs/UInt8MultiArray of the same serialized sizes, median
                (raw take + pre-serialized publish: rclpy's cheapest path)
hop_cpu_us      CPU time (all threads) one ring process spends per hop: one
                take + one publish, the fixed rclpy + DDS cost of a message
graph_cpu_ms_per_step   CPU time of all graph processes (all threads) per
                lockstep step: on 2 cores the step cannot be shorter than half
                of it, whatever the latency
graph_msgs_per_step     messages published per step (from the recorded bag)
graph_deliveries_per_step   messages taken per step by all subscribers
inprocess_rtf   real-time factor with every node in one process (as the tests run it)
"""
from __future__ import annotations

import os
import statistics
import sys
import tempfile
from pathlib import Path

SIM_S = 5.0
RATE = 400.0       # [Hz] Group A control rate


def message_sizes(n: int = 3) -> list[int]:
    """Serialized sizes [bytes] of the four messages of one lockstep cycle."""
    from geometry_msgs.msg import Vector3
    from rclpy.serialization import serialize_message
    from sanm_msgs.msg import (CableSetpoint, CableState, PayloadWrenchCommand, QuadrotorCommand,
                               QuadrotorState, SystemState)
    st = SystemState(cables=[CableState() for _ in range(n)], quadrotors=[QuadrotorState() for _ in range(n)])
    wr = PayloadWrenchCommand(delta_xi=[Vector3() for _ in range(n)])
    return [len(serialize_message(m)) for m in (st, wr, CableSetpoint(), QuadrotorCommand())]


def descendants_cpu_s() -> dict[int, float]:
    """CPU time [s] (user + system, all threads) of every descendant process of this one."""
    parent, cpu = {}, {}
    tck = os.sysconf("SC_CLK_TCK")
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            f = open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parent[int(d)] = int(f[1])
        cpu[int(d)] = (int(f[11]) + int(f[12])) / tck
    me, out = os.getpid(), {}
    for pid in cpu:
        p = parent.get(pid)
        while p is not None and p != me and p > 1:
            p = parent.get(p)
        if p == me:
            out[pid] = cpu[pid]
    return out


def dds_floor_ms(sizes: list[int], cycles: int = 400) -> tuple[float, float]:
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
    vals = {line.split(":")[0]: float(line.split()[1]) for line in out.splitlines() if ":" in line}
    if "median_ms" not in vals or "cpu_us_per_hop" not in vals:
        raise RuntimeError(f"dds ring failed: {out[-500:]}")
    return vals["median_ms"], vals["cpu_us_per_hop"]


def graph_run() -> dict:
    from rosbags.highlevel import AnyReader
    from sanm_bringup.run import run_scenario
    mons: list = []
    snaps: list[tuple[int, dict]] = []      # (step, CPU per process) while the plant runs
    subs: dict[str, int] = {}                # subscribers per topic (graph + recorder), seen mid-run

    def progress(status, _wall):
        if status.state == status.STATE_RUNNING:
            snaps.append((int(status.step), descendants_cpu_s()))
            if not subs and mons:
                node = mons[0].node
                own = {"/run_status", "/clock"}     # the monitor's own subscriptions
                subs.update({t: node.count_subscribers(t) - (t in own)
                             for t, _ in node.get_topic_names_and_types()})

    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario("group_a", "baseline", Path(tmp) / "bag", Path(tmp) / "logs",
                           extra={"sim.duration": SIM_S}, monitor=mons, progress=progress)
        if not res.ok:
            raise RuntimeError(f"graph run failed: {res.message}")
        with AnyReader([res.bag]) as r:
            counts = {c.topic: c.msgcount for c in r.connections}
    n_steps = SIM_S * RATE
    published = sum(counts.values())
    delivered = sum(v * subs.get(t, 0) for t, v in counts.items())
    (k0, c0), (k1, c1) = snaps[len(snaps) // 5], snaps[-1]   # skip the first fifth (start-up)
    cpu = sum(c1[p] - c0[p] for p in c1 if p in c0)
    clk = mons[0].clock
    walls = [w for w, _ in clk]
    steps = [b - a for a, b in zip(walls, walls[1:])]
    rtf = (clk[-1][1] - clk[0][1]) / (clk[-1][0] - clk[0][0])
    return {"step_ms": 1e3 * statistics.median(steps), "rtf": rtf, "cpu_ms_per_step": 1e3 * cpu / max(1, k1 - k0),
            "msgs_per_step": published / n_steps, "deliveries_per_step": delivered / n_steps}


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
    floor, hop_cpu = dds_floor_ms(sizes)
    g = graph_run()
    print(f"graph_step_ms: {g['step_ms']:.3f} ms")
    print(f"dds_floor_ms: {floor:.3f} ms")
    print(f"graph_rtf: {g['rtf']:.3f} x")
    print(f"hop_cpu_us: {hop_cpu:.1f} us")
    print(f"graph_cpu_ms_per_step: {g['cpu_ms_per_step']:.3f} ms")
    print(f"graph_msgs_per_step: {g['msgs_per_step']:.1f} msgs")
    print(f"graph_deliveries_per_step: {g['deliveries_per_step']:.1f} msgs")
    print(f"inprocess_rtf: {inprocess_rtf():.3f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
