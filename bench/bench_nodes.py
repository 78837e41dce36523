"""Per-step Python cost of each node (no DDS delivery): the node's own
subscription callbacks fed the raw CDR inputs a recorded run gave it, step by
step - decode, join, math, encode and publish (to no subscribers). Group B,
SANM, n = 3; median over the steps after the first fifth, median of REPEATS fresh nodes:

    plant_msg_us: <v> us                  cable_sim: n commands in, the step, its 4 + n (+ views) messages out
    payload_controller_msg_us: <v> us     /system_state + /cable_setpoints in, 2-3 messages out
    cable_controller_msg_us: <v> us       /system_state + /payload/wrench_command in, n + 1 out
    attitude_controller_msg_us: <v> us    /quad1/odom + /quad1/cable_setpoint in, /quad1/command out

and the same of the plant, payload and cable nodes on their readable paths (the numpy
twins of their one-call compiled steps: cable_sim.plant_node.WIRE, step_messages.FILL_COMPILED
and the limits' compiled check off, sanm_payload_controller's *_node.WIRE False), in the same run:

    plant_msg_us_readable, payload_controller_msg_us_readable, cable_controller_msg_us_readable

and what no Python around them could go below, in the same run (the plant's goal,
issue 25, is <= 25 us):

    plant_msg_floor_us      plant_physics_us + plant_publish_us
    plant_physics_us        the period's physics alone (cable_sim.period_kernel.taut_period on
                            the node's plant: 5 physics substeps and the outputs' evaluation)
    plant_publish_us        the step's every-step publishes alone (/system_state, the n
                            /quad<i>/odom, /disturbances: Outgoing.publish, to no subscriber)

(the math alone: bench/bench_controllers.py, bench/bench_plant.py).
"""
from __future__ import annotations

import contextlib
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SIM_S = 2.0
#: each node is built and fed this many times; its figure is the median of the runs' medians
REPEATS = 3


def recorded_inputs(tmp: Path) -> dict[str, list[bytes]]:
    from rosbags.highlevel import AnyReader
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_bringup.common.scenarios import scenario_params
    # every topic recorded: the attitude controller's inputs are the per-vehicle views
    p = scenario_params("group_b", {"sim": {"duration": SIM_S}, "sanm": {"enabled": True},
                                    "recorder": {"exclude_regex": ""}})
    r = run_inprocess(p, bag=tmp / "bag")
    if not r["done"] or r["failed"]:
        raise RuntimeError(f"recording run failed: {r['message']}")
    msgs: dict[str, list[bytes]] = {}
    with AnyReader([tmp / "bag"]) as rd:
        for c, _t, raw in rd.messages():
            msgs.setdefault(c.topic, []).append(bytes(raw))
    return msgs


def per_step_us(node, feeds) -> float:
    subs = {s.topic_name: s.callback for s in node.subscriptions}
    cbs = [(subs[t], seq) for t, seq in feeds]
    n = min(len(seq) for _, seq in feeds) - 1
    ts = []
    for k in range(n):
        t0 = time.perf_counter_ns()
        for cb, seq in cbs:
            if seq[k] is not None:
                cb(seq[k])
        ts.append(time.perf_counter_ns() - t0)
    return statistics.median(ts[n // 5:]) / 1e3


def plant_floor_us(node, steps: int = 400) -> tuple[float, float]:
    """(physics, publishes) [us]: medians over ``steps`` periods on ``node``'s plant, each
    period's physics (taut_period, the held command, the plant's disturbance schedule) and
    the publishes of its every-step messages, as they are (their buffers unchanged)."""
    from cable_sim.period_kernel import taut_period
    pl, msgs = node.plant, node.msgs
    f, M = (a.copy() for a in pl.outputs()["command"])
    h, rng = pl.params.physics_dt, np.array(pl.params.thrust_range, dtype=float)
    nsub = pl.substeps
    phys, pubs = [], []
    every = [msgs.o_state, *msgs.o_odom, msgs.o_dist]
    for _ in range(steps):
        p = pl.period_arrays()
        if p is None:
            break                         # a cable went slack under the held command: enough
        tab, _dist = pl.next_period_table()         # (the table the node's compiled step takes)
        t0 = time.perf_counter_ns()
        code = taut_period(f, M, tab, h, nsub, rng, p)
        t1 = time.perf_counter_ns()
        pl.end_periods(p)
        if code != 0:
            break
        for o in every:
            o.publish()
        t2 = time.perf_counter_ns()
        phys.append(t1 - t0)
        pubs.append(t2 - t1)
    if len(phys) < 50:
        raise RuntimeError(f"plant floor: only {len(phys)} periods measured")
    return statistics.median(phys) / 1e3, statistics.median(pubs) / 1e3


def _count_answers(node):
    """A function returning how many steps ``node`` answered since now: a controller's
    published outputs, the plant's steps taken."""
    if hasattr(node, "publish_outputs"):
        calls = [0]
        inner = node.publish_outputs

        def counted(out):
            calls[0] += 1
            return inner(out)
        node.publish_outputs = counted
        return lambda: calls[0]
    k0 = node.k
    return lambda: node.k - k0


@contextlib.contextmanager
def _readable_paths(on: bool):
    """The nodes built inside take their readable paths (``on``), or their compiled ones."""
    from cable_sim import plant_node, step_messages
    from sanm_payload_controller import cable_controller_node, payload_controller_node
    flags = [(plant_node, "WIRE"), (step_messages, "FILL_COMPILED"), (payload_controller_node, "WIRE"),
             (cable_controller_node, "WIRE")]
    old = [getattr(m, a) for m, a in flags]
    for m, a in flags:
        setattr(m, a, not on)
    try:
        yield
    finally:
        for (m, a), v in zip(flags, old):
            setattr(m, a, v)


def main() -> int:
    from cable_sim.plant_node import PlantNode
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common import topics
    from sanm_common.ros_params import overrides
    from sanm_payload_controller.attitude_controller_node import AttitudeControllerNode
    from sanm_payload_controller.cable_controller_node import CableControllerNode
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode

    with tempfile.TemporaryDirectory() as tmp:
        m = recorded_inputs(Path(tmp))
    p = scenario_params("group_b", {"sanm": {"enabled": True}, "sim": {"duration": 100.0}})
    ov = overrides(p)
    T = topics
    cases = {
        "plant": (PlantNode, {}, [(T.quad_command(i), m[T.quad_command(i)]) for i in (1, 2, 3)]),
        "payload_controller": (PayloadControllerNode, {}, [(T.SYSTEM_STATE, m[T.SYSTEM_STATE]),
                                                           (T.CABLE_SETPOINTS, [None] + m[T.CABLE_SETPOINTS])]),
        "cable_controller": (CableControllerNode, {}, [(T.SYSTEM_STATE, m[T.SYSTEM_STATE]),
                                                       (T.WRENCH_COMMAND, m[T.WRENCH_COMMAND])]),
        "attitude_controller": (AttitudeControllerNode, {"vehicle_id": 1},
                                [(T.quad_odom(1), m[T.quad_odom(1)]),
                                 (T.quad_cable_setpoint(1), m[T.quad_cable_setpoint(1)])]),
    }
    out: dict[str, list] = {}
    runs = [(name, case, False) for name, case in cases.items()]
    runs += [(name, cases[name], True) for name in ("plant", "payload_controller", "cable_controller")]
    for name, (cls, extra, feeds), readable in runs * REPEATS:       # (the kinds alternate)
        # each node alone on its own context: nothing else in the process takes its outputs
        with InProcessGraph(executor="events") as g, _readable_paths(readable):
            kw = {"namespace": T.vehicle_ns(1)} if extra else {}
            node = g.add(cls, parameter_overrides=ov + overrides(extra), **kw)
            if readable and name == "plant":
                node.limits._compiled = None        # LimitMonitor.readable_check alone
            name = f"{name}_readable" if readable else name
            # a controller answers nothing before its admission (sanm_common.liveliness,
            # ADMIT_WAIT after its hello): inputs before it would be dropped unmeasured
            run_end = getattr(node, "run_end", None)
            if run_end is not None and not g.spin_here_until(run_end.admitted, timeout=10.0):
                raise RuntimeError(f"{name}: not admitted within 10 s")
            answered = _count_answers(node)
            out.setdefault(name, []).append(per_step_us(node, feeds))
            if answered() < min(len(seq) for _, seq in feeds) // 2:
                raise RuntimeError(f"{name}: answered {answered()} of the steps fed: not measured")
            if name == "plant":
                phys, pubs = plant_floor_us(node)
                out.setdefault("plant_physics", []).append(phys)
                out.setdefault("plant_publish", []).append(pubs)
                out.setdefault("plant_msg_floor", []).append(phys + pubs)
    for name, us in out.items():
        base, readable, _ = name.partition("_readable")
        label = f"{name}_us" if name.startswith(("plant_physics", "plant_publish", "plant_msg_floor")) \
            else f"{base}_msg_us{readable}"
        print(f"{label}: {statistics.median(us):.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
