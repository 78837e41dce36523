#!/usr/bin/env python3
"""CPU per thread of running node processes (docs/performance.md §8).

    python bench/thread_cpu.py PID [PID ...] [--seconds S]

Samples /proc/<pid>/task/*/stat twice, S s apart (default 4), and prints per
process the share of one core each thread name used (user + system), e.g. the
Python main thread against Fast DDS's dds.shm.* / dds.ev.* threads. Divide by
the run's step rate (its `step wall median`) for CPU per step. py-spy cannot
stand in for this here: at SCHED_FIFO the sampler is starved.
"""
import argparse
import os
import time


def snap(pid: int) -> dict:
    out = {}
    for t in os.listdir(f"/proc/{pid}/task"):
        try:
            s = open(f"/proc/{pid}/task/{t}/stat").read()
        except OSError:
            continue
        f = s.rsplit(")", 1)[1].split()
        out[t] = (s[s.index("(") + 1:s.rindex(")")], int(f[11]) + int(f[12]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pids", type=int, nargs="+")
    ap.add_argument("--seconds", type=float, default=4.0)
    a = ap.parse_args()
    tck = os.sysconf("SC_CLK_TCK")
    before = {p: snap(p) for p in a.pids}
    time.sleep(a.seconds)
    for p in a.pids:
        after, per = snap(p), {}
        for t, (name, ticks) in after.items():
            if t in before[p]:
                per[name] = per.get(name, 0) + ticks - before[p][t][1]
        cmd = open(f"/proc/{p}/cmdline").read().split("\0")
        shares = ", ".join(f"{n} {100 * v / tck / a.seconds:.0f} %" for n, v in sorted(per.items(), key=lambda x: -x[1]) if v)
        print(f"{p} {' '.join(cmd[1:3])}: {shares}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
