"""Speed of the node graph against its own transport floor, per process layout
(issue #8). One figure a line, `name: value unit`:

graph_floor_ms_<L>      median lockstep step of the bare-bytes copy of the graph
                        (bench/floor.py: the same nodes, topics, fan-out,
                        payload sizes, QoS and drive loop, callbacks that only
                        forward bytes) in layout L, recorder stand-in on
graph_step_ms_<L>       median lockstep step of the real graph in layout L
                        (Group A, baseline, n = 3, 400 Hz, recorder on), as the
                        plant measures it (after the first fifth of the run)
graph_floor_ratio_<L>   graph_step_ms_<L> / graph_floor_ms_<L> (runs interleaved)
graph_cpu_ms_per_step   CPU time of all processes of the `processes` layout (all
                        threads, recorder on) per lockstep step, in steady state
graph_msgs_per_step     messages published per step (from the recorded bag)
graph_deliveries_per_step   messages taken per step by all subscribers
inprocess_rtf           real-time factor of the whole graph in one process with the
                        recorder (composed, as the tests run it): simulated over
                        wall time of the steps after the first fifth, as the plant
                        measures it; each graph in a fresh Python process, median
                        of REPEATS

L in processes, split, composed (sanm_bringup.orchestration.layouts). Floor and graph runs
alternate, REPEATS of each; the machine is shared and noisy, so the ratios
(same run) are the figures to compare.
"""
from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

#: SCHED_FIFO priority of every process of the runs (graph and floor alike; run --rt-priority)
RT_PRIORITY = 10

SCENARIO = "group_a"
SIM_S = 10.0
RATE = 400.0       # [Hz] Group A control rate
REPEATS = 3
START_TIMEOUT = 60.0   # [s wall] a floor whose graph has not come together by then is run again
LAYOUTS = ("processes", "split", "composed")
_STEP = re.compile(r"step wall median ([0-9.]+) ms")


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


class Unseen(RuntimeError):
    """The run's /run_status never reached this process's monitor while the plant ran."""


ATTEMPTS = 3      # runs of a measurement before giving up (see floor_run)


def process_role(pid: int) -> str:
    """What a node process is, from its command line: the executable (a graph's node,
    ``container`` with its groups) or the floor's stand-in part; attitude controllers
    (and their stand-ins) are one role, ``attitude_controller``."""
    try:
        argv = open(f"/proc/{pid}/cmdline").read().split("\0")
    except OSError:
        return "?"
    floor = next((i for i, a in enumerate(argv) if os.path.basename(a) == "floor.py"), None)
    if floor is not None:
        parts = argv[floor + 1:]
        parts = parts[:parts.index("--ros-args")] if "--ros-args" in parts else parts
        return "floor:" + "+".join(q.split(":")[0] for q in parts)
    exe = next((os.path.basename(a) for a in argv[:2] if a and not a.endswith(("python", "python3"))), "?")
    if exe == "container":
        groups = argv[argv.index(next(a for a in argv if os.path.basename(a) == "container")) + 1:]
        return "container:" + "+".join(groups[:groups.index("--ros-args")] if "--ros-args" in groups else groups)
    return exe


class CpuPerStep:
    """CPU of this process's descendants per step, from (step, CPU) snapshots taken
    while the plant runs, skipping the first fifth (start-up)."""

    def __init__(self) -> None:
        self.snaps: list[tuple[int, dict]] = []
        self.roles: dict[int, str] = {}

    def sample(self, step: int) -> None:
        self.snaps.append((step, descendants_cpu_s()))
        for pid in self.snaps[-1][1]:
            if pid not in self.roles:
                self.roles[pid] = process_role(pid)

    def _window(self):
        if len(self.snaps) < 2:
            raise Unseen(f"{len(self.snaps)} CPU samples while the plant ran: its /run_status was not seen")
        (k0, c0), (k1, c1) = self.snaps[len(self.snaps) // 5], self.snaps[-1]
        return c0, c1, max(1, k1 - k0)

    def ms(self) -> float:
        c0, c1, steps = self._window()
        return 1e3 * sum(c1[p] - c0[p] for p in c1 if p in c0) / steps

    def ms_by_role(self) -> dict[str, float]:
        """{process_role: CPU ms per step}, the processes of one role summed."""
        c0, c1, steps = self._window()
        out: dict[str, float] = {}
        for p in c1:
            if p in c0:
                role = self.roles.get(p, "?")
                out[role] = out.get(role, 0.0) + 1e3 * (c1[p] - c0[p]) / steps
        return out


def graph_run(layout: str, measure: bool = False, scenario: str = SCENARIO, sim_s: float = SIM_S) -> dict:
    """One recorded lockstep run (baseline) of ``scenario`` for ``sim_s`` simulated s; with
    ``measure`` also CPU per step and message counts (run again when the monitor saw
    none of the plant's progress, see floor_run)."""
    for attempt in range(1, ATTEMPTS + 1):
        try:
            return _graph_run(layout, measure, scenario, sim_s)
        except Unseen as exc:
            print(f"bench: graph run {attempt} not measured: {exc}", file=sys.stderr)
            if attempt == ATTEMPTS:
                raise


#: the recorder takes every topic of the graph, as the floor's recorder stand-in does
#: (bench/floor.py), and the bag's counts are then the graph's messages (the shipped
#: recorder.exclude_regex leaves out /quad<i>/odom and /quad<i>/cable_setpoint)
EVERY_TOPIC = {"recorder.exclude_regex": "''"}


def _graph_run(layout: str, measure: bool, scenario: str, sim_s: float) -> dict:
    from rosbags.highlevel import AnyReader
    from sanm_bringup.orchestration.run import run_scenario
    mons: list = []
    cpu = CpuPerStep()
    subs: dict[str, int] = {}                # subscribers per topic (graph + recorder), seen mid-run

    def progress(status, _wall):
        if measure and status.state == status.STATE_RUNNING:
            cpu.sample(int(status.step))
            if not subs and mons:
                node = mons[0].node
                own = {"/run_status"}     # the monitor's own subscription
                subs.update({t: node.count_subscribers(t) - (t in own)
                             for t, _ in node.get_topic_names_and_types()})

    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario(scenario, "baseline", Path(tmp) / "bag", Path(tmp) / "logs", layout=layout,
                           extra={"sim.duration": sim_s, **EVERY_TOPIC}, monitor=mons, progress=progress,
                           rt_priority=RT_PRIORITY)
        if not res.ok:
            raise RuntimeError(f"graph run failed ({layout}): {res.message}")
        m = _STEP.search(res.message)
        if m is None:
            raise RuntimeError(f"the plant reported no step time: {res.message}")
        out = {"step_ms": float(m.group(1))}
        if measure:
            with AnyReader([res.bag]) as r:
                counts = {c.topic: c.msgcount for c in r.connections}
            n_steps = sim_s * RATE
            out["msgs_per_step"] = sum(counts.values()) / n_steps
            out["deliveries_per_step"] = sum(v * subs.get(t, 0) for t, v in counts.items()) / n_steps
            out["cpu_ms_per_step"] = cpu.ms()
            out["cpu_ms_by_role"] = cpu.ms_by_role()
    return out


def floor_run(layout: str, measure: bool = False, scenario: str = SCENARIO, sim_s: float = SIM_S) -> dict:
    """One run of the floor (bench/floor.py) of ``scenario``: {"step_ms"}, with
    ``measure`` also "cpu_ms_per_step" and "cpu_ms_by_role" (as graph_run's)."""
    from floor import FloorFailed, run_floor
    for attempt in range(1, ATTEMPTS + 1):
        cpu = CpuPerStep()
        try:
            with tempfile.TemporaryDirectory() as tmp:
                r = run_floor(scenario, layout, Path(tmp) / "logs", sim_s, rt_priority=RT_PRIORITY,
                              progress=cpu.sample if measure else None, start_timeout=START_TIMEOUT)
            out = {"step_ms": r["step_ms"]}
            if measure:
                out["cpu_ms_per_step"] = cpu.ms()
                out["cpu_ms_by_role"] = cpu.ms_by_role()
            return out
        except (FloorFailed, Unseen) as exc:
            # seen on this machine: the domain's first participants (this process's monitor,
            # the recorder) left undiscovered for seconds to minutes (docs/status.md, session 6);
            # a benchmark then says so and runs again
            print(f"bench: floor run {attempt} failed: {str(exc).splitlines()[0][:300]}", file=sys.stderr)
            if attempt == ATTEMPTS:
                raise


def inprocess_rtf() -> float:
    """RTF of one composed in-process run with the recorder, in a fresh interpreter."""
    code = (
        "import sys, tempfile, pathlib\n"
        "from sanm_bringup.orchestration.inprocess import run_inprocess\n"
        "from sanm_bringup.common.scenarios import scenario_params\n"
        f"p = scenario_params({SCENARIO!r}, {{'sim': {{'duration': {SIM_S}}}, 'sanm': {{'enabled': False}}}})\n"
        "r = run_inprocess(p, bag=pathlib.Path(tempfile.mkdtemp()) / 'bag')\n"
        "print(r['message'])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    m = re.search(r"real-time factor ([0-9.]+)", out.stdout)
    if m is None:
        raise RuntimeError(f"in-process run failed: {out.stdout[-400:]} {out.stderr[-800:]}")
    return float(m.group(1))


def main() -> int:
    floors = {L: [] for L in LAYOUTS}
    steps = {L: [] for L in LAYOUTS}
    measured = None
    for rep in range(REPEATS):
        for L in LAYOUTS:
            floors[L].append(floor_run(L)["step_ms"])
            g = graph_run(L, measure=(L == "processes" and rep == 0))
            steps[L].append(g["step_ms"])
            if "cpu_ms_per_step" in g:
                measured = g
    for L in LAYOUTS:
        f, s = statistics.median(floors[L]), statistics.median(steps[L])
        print(f"graph_floor_ms_{L}: {f:.3f} ms")
        print(f"graph_step_ms_{L}: {s:.3f} ms")
        print(f"graph_floor_ratio_{L}: {s / f:.2f} x")
    print(f"graph_cpu_ms_per_step: {measured['cpu_ms_per_step']:.3f} ms")
    print(f"graph_msgs_per_step: {measured['msgs_per_step']:.1f} msgs")
    print(f"graph_deliveries_per_step: {measured['deliveries_per_step']:.1f} msgs")
    print(f"inprocess_rtf: {statistics.median(inprocess_rtf() for _ in range(REPEATS)):.3f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
