#!/usr/bin/env python3
"""Where one in-process (`composed`) step goes: rclpy's native transport against the Python of the nodes.

    python bench/profile_inprocess.py [--seconds S] [--scenario NAME] [--top K]

Runs the whole graph in one process (sanm_bringup.orchestration.inprocess, recorder on, the
baseline) under py-spy (a sampling profiler: unlike cProfile it does not
inflate the Python it measures; in one process nothing runs at SCHED_FIFO, so
it is not starved as in the `processes` layout) and splits the samples of the
drive loop by what is on top of the stack:

  transport   rclpy's native calls: the executor's spin (taking messages,
              dispatching events; the DDS delivery of one process happens
              inside publish) and publish_raw
  python      everything else: the nodes' callbacks, decoding, joins, the
              math's Python wrappers, the compiled kernels (called from Python,
              so counted there), the recorder's writes

and prints the heaviest functions by own time. Figures are shares of the
samples, one ``name: value unit`` line each, then the table.
"""
from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

RUN = """
import pathlib, sys, tempfile
from sanm_bringup.orchestration.inprocess import run_inprocess
from sanm_bringup.common.scenarios import scenario_params
p = scenario_params(sys.argv[1], {'sim': {'duration': float(sys.argv[2])}, 'sanm': {'enabled': False}})
r = run_inprocess(p, bag=pathlib.Path(tempfile.mkdtemp()) / 'bag')
print(r['message'])
"""
#: frames whose own time is rclpy's native transport (py-spy shows a native call's time
#: as the own time of the Python frame that made it)
TRANSPORT = ("drive (", "Outgoing.publish (")
LOOP = "spin_here_until"


def frame_name(f: str) -> str:
    return re.sub(r" \(.*?([^/]+\.py):\d+\)", r" (\1)", f)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--scenario", default="group_a")
    ap.add_argument("--top", type=int, default=15)
    a = ap.parse_args()
    spy = shutil.which("py-spy")
    if spy is None:
        print("profile_inprocess: py-spy is not installed (pip install py-spy)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "samples.txt"
        out = subprocess.run([spy, "record", "-r", "1000", "-f", "raw", "-o", str(raw), "--",
                              sys.executable, "-c", RUN, a.scenario, str(a.seconds)],
                             capture_output=True, text=True, env=os.environ)
        if out.returncode != 0 or not raw.exists():
            print(f"profile_inprocess: py-spy failed: {out.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
            return 1
        own, total = collections.Counter(), 0
        for line in raw.read_text().splitlines():
            stack, _, n = line.rpartition(" ")
            if LOOP not in stack:
                continue            # start-up, JIT warm-up, shut-down
            total += int(n)
            own[frame_name(stack.split(";")[-1])] += int(n)
    run_line = [ln for ln in out.stdout.splitlines() if "step wall median" in ln]
    if not total or not run_line:
        print("profile_inprocess: no samples of the stepping graph", file=sys.stderr)
        return 1
    transport = sum(v for k, v in own.items() if k.startswith(TRANSPORT))
    step = re.search(r"step wall median ([0-9.]+) ms", run_line[0])
    print(f"inprocess_step_ms: {float(step.group(1)):.3f} ms")
    print(f"transport_share: {100 * transport / total:.1f} %")
    print(f"python_share: {100 * (total - transport) / total:.1f} %")
    print(f"samples: {total} samples")
    for k, v in own.most_common(a.top):
        print(f"  {100 * v / total:5.1f} %  {k}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
