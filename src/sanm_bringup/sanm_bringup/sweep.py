"""Robustness sweeps of SANM against the baseline on Dask distributed.

    ros2 run sanm_bringup sweep <definition> [--out FILE.parquet] [--scheduler tcp://host:8786]
                                              [--workers N] [--limit K]
    ros2 run sanm_bringup sweep report <FILE.parquet> [--out DIR]
    (or python -m sanm_bringup.sweep ...)

``<definition>``: a name in config/sweeps/ or a YAML path (sanm_bringup.sweep_def).
Every (point, controller) is one run of the ROS-free closed loop
(sanm_bringup.numpy_loop, which the tests hold equal to the node graph) on a
Dask cluster: a LocalCluster of ``--workers`` processes on this machine by
default (one thread each: a run is single-threaded numpy/numba), or the
scheduler at ``--scheduler``. A run ends early, and is marked, when the
position error passes the definition's ``stop_err``, the state goes
non-finite, a controller rejects its input, two vehicles collide, a tension
passes its maximum or a thrust stays out of its range (a slack cable does not
end it: the plant models it): NumpyLoop.run's
:class:`~sanm_bringup.numpy_loop.Ending`, with its time.

Results: one Parquet row per run (default reports/sweeps/<name>/runs.parquet):
the point's parameters (by dotted name), ``point``, ``controller``, the
definition's metrics, ``completed``, ``ending`` (kind or ""), ``ending_t`` [s],
``slack_episodes``, ``slack_time`` [s], ``max_impulse`` [N s] (NumpyLoop.cable_summary),
``wall_s``, ``git_revision``, ``sweep_hash`` (of the definition's text), and
``run_key``. The file's schema metadata holds the definition itself. A sweep
stopped and started again does only the runs missing from the file (the file
is rewritten every few results, atomically); a file of another definition is
refused. A worker that dies has its runs redone by Dask (``retries``).
"""
from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time
from pathlib import Path

from sanm_common.errors import ConfigError

from . import sweep_def as sd

CHECKPOINT_EVERY = 10        # rows between rewrites of the Parquet file
RETRIES = 2                  # Dask retries of a run whose task failed (a dead worker's tasks are rescheduled)


def run_one(base: str, overrides: dict, controller: str, duration: float, stop_err: float) -> dict:
    """One run (on a worker): the metrics of the closed loop of ``base`` with
    ``overrides`` and ``controller`` for ``duration`` [s]."""
    from .metrics import trace_metrics
    from .numpy_loop import NumpyLoop
    from .scenarios import scenario_params
    params = scenario_params(base, _with_controller(overrides, controller))
    t0 = time.perf_counter()
    loop = NumpyLoop(params)
    tr = loop.run(duration, stop_err=stop_err)
    end = loop.ending
    return {**trace_metrics(tr, loop.dt), **loop.cable_summary(), "completed": end is None,
            "ending": "" if end is None else end.kind, "ending_t": float("nan") if end is None else end.t,
            "ending_detail": "" if end is None else end.detail, "wall_s": time.perf_counter() - t0}


def _with_controller(overrides: dict, controller: str) -> dict:
    """A copy of a point's overrides with the controller switch (``sanm.enabled``)."""
    import copy
    from sanm_common.config import _deep_merge
    return _deep_merge(copy.deepcopy(overrides), {"sanm": {"enabled": controller == "sanm"}})


def run_key(sw: sd.Sweep, point: int, controller: str) -> str:
    return hashlib.sha256(f"{sw.digest}/{point}/{controller}".encode()).hexdigest()[:16]


def read_rows(path: Path) -> tuple[list[dict], str | None]:
    """(rows, the definition's hash) of an existing results file; ([], None) if none."""
    if not path.exists():
        return [], None
    import pyarrow.parquet as pq
    t = pq.read_table(path)
    meta = t.schema.metadata or {}
    return t.to_pylist(), (meta.get(b"sanm.sweep_hash") or b"").decode() or None


def write_rows(path: Path, rows: list[dict], sw: sd.Sweep) -> None:
    """All rows to ``path`` (a temporary file renamed over it: never a half-written file)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    t = pa.Table.from_pylist(rows)
    t = t.replace_schema_metadata({b"sanm.sweep": sw.text.encode(), b"sanm.sweep_hash": sw.digest.encode(),
                                   b"sanm.sweep_name": sw.name.encode()})
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(t, tmp)
    os.replace(tmp, path)


def _progress(done: int, total: int, t0: float, start_done: int) -> str:
    el = time.monotonic() - t0
    rate = (done - start_done) / el * 60.0 if el > 0 else 0.0
    eta = (total - done) / rate * 60.0 if rate > 0 else float("nan")
    eta_txt = f"{int(eta // 60)}:{int(eta % 60):02d}" if eta == eta else "-"
    return f"\r  {done}/{total} runs  {rate:5.1f} runs/min  ETA {eta_txt}   "


def run_sweep(sw: sd.Sweep, out: Path, client=None, workers: int | None = None, limit: int | None = None,
              quiet: bool = False) -> list[dict]:
    """Every missing run of ``sw`` into ``out`` (Parquet); returns all rows. ``client``: a
    distributed.Client (default: a LocalCluster of ``workers`` processes, closed after)."""
    from .recording import git_revision
    from .scenarios import scenario_params
    rows, digest = read_rows(out)
    if digest is not None and digest != sw.digest:
        raise ConfigError(f"{out} holds the results of another definition (hash {digest}, this one "
                          f"{sw.digest}); choose another --out")
    have = {r["run_key"] for r in rows}
    base_params = scenario_params(sw.base)
    sd.check_names(sw, base_params)
    pts = sd.points(sw)
    todo = []
    for i, p in enumerate(pts):
        ov = sd.overrides(sw, p, base_params)
        for c in sw.controllers:
            k = run_key(sw, i, c)
            if k not in have:
                todo.append((i, p, ov, c, k))
    if limit is not None:
        todo = todo[:limit]
    total = len(rows) + len(todo)
    if not todo:
        return rows
    # one point checked here first: a bad parameter name is one line, not a cluster of tracebacks
    from .numpy_loop import NumpyLoop
    NumpyLoop(scenario_params(sw.base, _with_controller(todo[0][2], todo[0][3])))
    out.parent.mkdir(parents=True, exist_ok=True)
    rev = git_revision()
    own = client is None
    if own:
        from distributed import Client, LocalCluster
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        from distributed import as_completed
        futs = {client.submit(run_one, sw.base, ov, c, sw.duration, sw.stop_err, key=f"sanm-run-{k}",
                              pure=False, retries=RETRIES): (i, p, c, k) for i, p, ov, c, k in todo}
        t0, start = time.monotonic(), len(rows)
        since = 0
        for fut in as_completed(futs):
            i, p, c, k = futs[fut]
            res = fut.result()
            row = {**{name: float(v) for name, v in p.items()}, "point": i, "controller": c}
            row.update({m: res[m] for m in sw.metrics})
            row.update({key: res[key] for key in ("completed", "ending", "ending_t", "ending_detail", "wall_s",
                                                  "slack_episodes", "slack_time", "max_impulse")})
            row.update({"git_revision": rev, "sweep_hash": sw.digest, "run_key": k})
            rows.append(row)
            since += 1
            if since >= CHECKPOINT_EVERY:
                write_rows(out, rows, sw)
                since = 0
            if not quiet:
                print(_progress(len(rows), total, t0, start), end="", flush=True)
    finally:
        write_rows(out, rows, sw)      # what is done is kept, also on Ctrl-C or a failure
        if own:
            client.close()
            cluster.close()
    if not quiet:
        print()
    return rows


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "report":
        from .sweep_report import main as report_main
        return report_main(argv[1:])
    ap = argparse.ArgumentParser(prog="sweep", description=__doc__.split("\n\n")[0],
                                 epilog="`sweep report FILE.parquet` draws the maps")
    ap.add_argument("definition", help="config/sweeps/<name>.yaml by name, or a path")
    ap.add_argument("--out", type=Path, default=None, help="results (default reports/sweeps/<name>/runs.parquet)")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address (default: a LocalCluster here)")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--limit", type=int, default=None, help="do at most this many of the missing runs")
    a = ap.parse_args(argv)
    try:
        sw = sd.load(a.definition)
        out = a.out or sd.ROOT / "reports" / "sweeps" / sw.name / "runs.parquet"
        client = None
        if a.scheduler:
            from distributed import Client
            try:
                client = Client(a.scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise ConfigError(f"--scheduler {a.scheduler}: cannot connect ({exc})") from None
        print(f"sweep {sw.name}: {len(sd.points(sw))} points x {len(sw.controllers)} controllers, "
              f"{sw.duration:g} s each -> {out}")
        rows = run_sweep(sw, out, client=client, workers=a.workers, limit=a.limit)
        if client is not None:
            client.close()
    except ConfigError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nsweep: interrupted; the runs done are in the results file (start again to go on)",
              file=sys.stderr)
        return 130
    done = sum(r["completed"] for r in rows)
    print(f"{len(rows)} runs in {out} ({done} completed, {len(rows) - done} ended early)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
