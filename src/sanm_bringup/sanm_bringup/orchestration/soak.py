"""Soak: one long lockstep run, watched for what only time shows.

    python -m sanm_bringup.soak [--duration 600] [--scenario group_a] [--layout processes] [--out FILE]

Runs the scenario (SANM) through the node graph with the recorder, samples
every process's resident memory every ``--sample`` s of wall time, and then
checks, one line each (exit code 1 if any fails):

* the run completed;
* no NaN or inf in any numeric field of any recorded message;
* the plant's invariants: max | |q_i| - 1 | and max |R^T R - I| (payload and
  quadrotors) after every step below 1e-9 (the plant reports them);
* no message lost: every step 0..N on every per-step topic, each decimated
  view at its rate;
* every process's memory flat: RSS at the end within 5 % of its value after
  the first minute of simulated time.

The default scenario is Group A: its closed loop stays on the reference for
600 s with both controllers, whereas Group B's chirp-like disturbance makes
both diverge after 80-112 s (docs/results/long_run.txt), which would end a
soak for a reason that is not the graph's.

``scripts/soak.sh`` runs the 10-minute version and commits its output under
docs/results/; tests/integration/test_soak.py the 60 s one.
"""
from __future__ import annotations

import re
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from sanm_common import topics

INVARIANT_LIMIT = 1e-9
RSS_GROWTH_LIMIT = 0.05
WARMUP_SIM_S = 60.0        # memory is compared from here on (a minute of simulated time)


def _rss_kb(pid: int) -> int | None:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def _node_pids(run) -> dict[str, int]:
    """The node process of each of the run's processes (the child of its ``ros2 run`` wrapper)."""
    import os
    out = {}
    for name, mp in run.procs.items():
        pid = mp.popen.pid
        kids = []
        try:
            for d in os.listdir("/proc"):
                if d.isdigit():
                    try:
                        ppid = int(open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()[1])
                    except OSError:
                        continue
                    if ppid == pid:
                        kids.append(int(d))
        except OSError:
            pass
        out[name] = kids[0] if kids else pid
    return out


def soak(scenario: str, duration: float, layout: str, workdir: Path, sample: float = 2.0) -> list[tuple[bool, str]]:
    from .run import GraphRun
    rate = 400.0
    run = GraphRun(scenario, "sanm", workdir / "bag", workdir / "logs", layout=layout,
                   extra={"sim.duration": duration}).start()
    samples: list[tuple[float, dict[str, int]]] = []      # (sim time, RSS per process [kB])
    stop = threading.Event()

    def sampler():
        pids = None
        while not stop.is_set():
            last = run.mon.last if run.mon is not None else None
            if last is not None and last.sim_time > 0:
                pids = pids or _node_pids(run)
                samples.append((float(last.sim_time), {n: _rss_kb(p) for n, p in pids.items()}))
            stop.wait(sample)
    th = threading.Thread(target=sampler, daemon=True)
    th.start()
    t0 = time.monotonic()
    try:
        res = run.wait(timeout=duration * 20 + 600)
    finally:
        stop.set()
        th.join(5)
        run.close()
    wall = time.monotonic() - t0
    checks: list[tuple[bool, str]] = [(res.ok, f"run: {res.message} (wall {wall:.0f} s, layout {layout})")]
    m = re.search(r"max \|\|q_i\|-1\| ([0-9.e+-]+), max \|R\^T R - I\| ([0-9.e+-]+)", res.message)
    if m:
        eq, eR = float(m.group(1)), float(m.group(2))
        checks.append((eq < INVARIANT_LIMIT and eR < INVARIANT_LIMIT,
                       f"invariants: max ||q_i|-1| {eq:.1e}, max |R^T R - I| {eR:.1e} (limit {INVARIANT_LIMIT:.0e})"))
    else:
        checks.append((False, "invariants: the plant reported none"))
    if res.bag is None or not res.ok:
        return checks
    from ..common.scenarios import scenario_params
    params = scenario_params(scenario, {"sim": {"duration": duration}})
    checks += _bag_checks(res.bag, int(round(duration * rate)), topics.Decimations.from_sim(params["sim"]),
                          int(params["plant"]["n"]))
    # the samples while every process lived: one taken as the run's processes exit reads no
    # RSS (the last sample of a 60 s soak once held none at all)
    after = [(t, r) for t, r in samples if t >= min(WARMUP_SIM_S, duration / 2) and r and all(r.values())]
    if len(after) >= 2:
        first, last = after[0][1], after[-1][1]
        worst = max(((last[n] - first[n]) / first[n], n) for n in first)
        checks.append((worst[0] < RSS_GROWTH_LIMIT,
                       f"memory: largest RSS growth after t = {after[0][0]:.0f} s: {100 * worst[0]:+.1f} % "
                       f"({worst[1]}; {len(samples)} samples; limit {100 * RSS_GROWTH_LIMIT:.0f} %)"))
    else:
        checks.append((False, f"memory: too few samples ({len(samples)})"))
    return checks


def _bag_checks(bag: Path, steps: int, dec: "topics.Decimations", n: int) -> list[tuple[bool, str]]:
    """The bag's checks; ``dec``: the run's decimations (/sanm/diagnostics every k-th step
    and at the run's last; the views every k-th step)."""
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore

    def numbers(o, out):
        if hasattr(o, "__dataclass_fields__"):
            for k in o.__dataclass_fields__:
                numbers(getattr(o, k), out)
        elif isinstance(o, (list, tuple)):
            for v in o:
                numbers(v, out)
        elif isinstance(o, np.ndarray):
            if o.dtype.kind == "f":
                out.append(bool(np.isfinite(o).all()))
        elif isinstance(o, float):
            out.append(o == o and abs(o) != float("inf"))

    bad: dict[str, int] = {}
    seen: dict[str, set] = {}
    counts: dict[str, int] = {}
    vehicles: set[int] = set()
    n_vehicles = int(n)
    with AnyReader([bag], default_typestore=typestore()) as r:
        for c, _t, raw in r.messages():
            msg = r.deserialize(raw, c.msgtype)
            ok: list[bool] = []
            numbers(msg, ok)
            if not all(ok):
                bad[c.topic] = bad.get(c.topic, 0) + 1
            counts[c.topic] = counts.get(c.topic, 0) + 1
            if hasattr(msg, "step"):
                seen.setdefault(c.topic, set()).add(int(msg.step))
            if c.topic == topics.SYSTEM_STATE:
                vehicles.add(len(msg.quadrotors))
    out = [(not bad, "no NaN/inf in any message" if not bad else f"NaN/inf in {bad}")]
    decimated = {topics.DIAGNOSTICS: dec.diagnostics}

    def due(t: str) -> set[int]:
        return set(range(0, steps + 1, decimated.get(t, 1))) | {steps}
    missing = {t: len(due(t) - s) for t, s in seen.items() if t != topics.RUN_STATUS and due(t) - s}
    out.append((not missing, f"no message lost: every step 0..{steps} on {len(seen) - 1} per-step topics"
                if not missing else f"steps missing: {missing}"))
    # every vehicle in every state (the recorder leaves out /quad<i>/odom, which repeats it)
    out.append((vehicles == {n_vehicles} and n_vehicles > 0,
                f"every vehicle in every state ({n_vehicles})" if vehicles == {n_vehicles} and n_vehicles > 0
                else f"vehicles per state: {sorted(vehicles)}"))
    views = {t: d for t, d in dec.by_topic().items() if d > 0 and t != topics.DIAGNOSTICS}
    wrong = {t: (counts.get(t, 0), steps // d + 1) for t, d in views.items() if counts.get(t, 0) < steps // d + 1}
    out.append((not wrong, "views at their rates" if not wrong else f"views short: {wrong}"))
    return out


def parser():
    from ..common.cli import ArgumentParser
    from .run import DURATION_BOUNDS
    ap = ArgumentParser(prog="sanm-soak", description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, bounds=DURATION_BOUNDS, open_low=True,
                    help="[s] simulated (at most sim.max_duration)")
    ap.add_argument("--scenario", default="group_a")
    ap.add_argument("--layout", default="processes")
    ap.add_argument("--out", type=Path, default=None, help="also write the lines to this file")
    return ap


def main(argv=None) -> int:
    from ..common.cli import tool_main
    return tool_main("sanm-soak", parser, _main, argv)


def _main(a) -> int:
    from .run import check_length
    check_length(a.scenario, {"sim.duration": a.duration})
    with tempfile.TemporaryDirectory() as tmp:
        checks = soak(a.scenario, a.duration, a.layout, Path(tmp))
    lines = [f"{'ok  ' if ok else 'FAIL'} {text}" for ok, text in checks]
    head = f"soak: {a.scenario}, SANM, {a.duration:.0f} s simulated, {time.strftime('%Y-%m-%d')}"
    print(head)
    print("\n".join(lines))
    if a.out:
        a.out.write_text(head + "\n" + "\n".join(lines) + "\n")
    return 0 if all(ok for ok, _ in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
