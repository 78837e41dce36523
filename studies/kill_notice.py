#!/usr/bin/env python3
"""How soon the other nodes notice a SIGKILLed node, over UDP and over shared memory.

    source scripts/env.sh && python studies/kill_notice.py [--runs 35] [--transport udp shm]
        [--victim cable_controller] [--out docs/results/kill_notice.txt]

Each run: Group A with the baseline, 60 s, the ``processes`` layout (a process per node);
the victim is SIGKILLed 0.5 s [sim] in (sanm_bringup.orchestration.departures, the same
steps as tests/integration/test_faults.py). Per run one line: the latest notice among the
other nodes [s wall from the kill], the latest process end, and what went wrong if anything
(a node that never named the victim or named it after 2 s, a run whose end names another);
then per transport the count of wrong runs and the range of the notices. ``udp`` is the
project's transport on one host (config/fastdds/localhost_udp.xml), ``shm`` rmw_fastrtps's
LOCALHOST setup with shared memory (``SANM_FASTDDS_SHM=1``); the runs of the transports
alternate. docs/reliability.md §1 quotes it (``--out docs/results/kill_notice.txt``; by
default reports/studies/kill_notice.txt).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

NOTICE_S = 2.0       # [s wall] the bound tests/integration/test_faults.py holds a notice to


def parser():
    from _study import TRANSPORTS, add_out, parser as study_parser
    from sanm_bringup.orchestration.departures import KINDS
    ap = study_parser("kill_notice", __doc__)
    ap.add_argument("--runs", type=int, default=35, bounds=(1, 1000), help="runs per transport (default 35)")
    ap.add_argument("--transport", nargs="+", choices=TRANSPORTS, default=list(TRANSPORTS))
    ap.add_argument("--victim", choices=sorted(KINDS), default="cable_controller")
    add_out(ap, "docs/results/kill_notice.txt")
    return ap


def _table(a) -> None:
    from sanm_bringup.orchestration.departures import leave_once
    print(f"# {a.victim} SIGKILLed 0.5 s into group_a (baseline, 60 s, processes); notice and end "
          f"[s wall from the kill], the latest of the other nodes; wrong = named late (> {NOTICE_S:g} s), "
          "never, or the run's end names another", flush=True)
    from _study import transport
    got: dict[str, list] = {t: [] for t in a.transport}
    for k in range(a.runs):
        for t in a.transport:
            with transport(t), tempfile.TemporaryDirectory() as tmp:
                d = leave_once(a.victim, "SIGKILL", Path(tmp) / "bag", Path(tmp) / "logs")
            why = d.wrong(NOTICE_S)
            notices = [v for v in d.notice.values() if v is not None]
            got[t].append((max(notices) if notices else None, max(d.ended.values(), default=None), why))
            n, e = got[t][-1][:2]
            print(f"{t} run {k + 1:3d}: notice {'-' if n is None else f'{n:.2f}'} s, ended "
                  f"{'-' if e is None else f'{e:.2f}'} s" + (f"; WRONG: {why}" if why else ""), flush=True)
    for t, rows in got.items():
        fine = [r for r in rows if r[2] is None]
        notices = [r[0] for r in fine]
        ends = [r[1] for r in fine if r[1] is not None]
        span = f"; the others noticed within {min(notices):.2f}-{max(notices):.2f} s" if notices else ""
        print(f"{t}: {len(rows) - len(fine)} of {len(rows)} runs wrong{span}"
              + (f", every process ended within {max(ends):.2f} s" if ends else ""))


def main(argv=None) -> int:
    from _study import run_table
    return run_table("kill_notice", parser, _table, argv)


if __name__ == "__main__":
    sys.exit(main())
