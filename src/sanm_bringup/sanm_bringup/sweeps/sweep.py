"""Robustness sweeps of SANM against the baseline (and any controller plug-in) on Dask distributed.

    ros2 run sanm_bringup sweep <definition> [--out FILE.parquet] [--scheduler tcp://host:8786]
                                              [--workers N] [--limit K]
    ros2 run sanm_bringup sweep report <FILE.parquet> [--out DIR]
    (or python -m sanm_bringup.sweep ...)

``<definition>``: a name in config/sweeps/ or a YAML path (sanm_bringup.sweeps.sweep_def); its
``controllers`` may name plug-ins (``package.module:Class``, ``path/to/file.py:Class``,
docs/plugins.md), loaded on every worker: a file path relative to the directory the sweep is
started in (the workers are given it absolute), a module importable there or from the
directory the sweep is started in (a remote scheduler's workers need the same paths).
Every (point, controller) is one run of the ROS-free closed loop
(sanm_bringup.analysis.numpy_loop, which the tests hold equal to the node graph) on a
Dask cluster: a LocalCluster of ``--workers`` processes on this machine by
default (one thread each: a run is single-threaded numpy/numba), or the
scheduler at ``--scheduler``. A run ends early, and is marked, when the
position error passes the definition's ``stop_err``, the state goes
non-finite, a controller rejects its input, two vehicles collide, a tension
passes its maximum or a thrust stays out of its range (a slack cable does not
end it: the plant models it): NumpyLoop.run's
:class:`~sanm_bringup.analysis.numpy_loop.Ending`, with its time.

Results: one Parquet row per run (default reports/sweeps/<name>/runs.parquet):
the point's parameters (by dotted name), ``point``, ``controller``, the
definition's metrics, ``completed``, ``ending`` (kind or ""), ``ending_t`` [s],
``slack_episodes``, ``slack_time`` [s], ``max_impulse`` [N s] (NumpyLoop.cable_summary),
``wall_s``, ``loop_fallback`` (why the run took the Python loop, "" when it ran compiled:
NumpyLoop.fallback), ``python_periods`` (periods a compiled run handed to Python), ``git_revision``, ``sweep_hash`` (of the definition's text), and
``run_key``. The file's schema metadata holds the definition itself. A sweep
stopped and started again does only the runs missing from the file (the file
is rewritten every few results, atomically); a file of another definition is
refused, and so is a file made with another version of a plug-in it names (the hash of
the plug-in's source file is kept beside the definition). A worker that dies has its runs
redone by Dask (``retries``).
"""
from __future__ import annotations

import hashlib
import itertools
import os
import sys
import time
from pathlib import Path

from sanm_common.errors import ConfigError

from . import sweep_def as sd

CHECKPOINT_EVERY = 10        # rows between rewrites of the Parquet file
RETRIES = 2                  # Dask retries of a run whose task failed (a dead worker's tasks are rescheduled)
MAX_POINTS = 10_000          # points a sweep may have without --force (--max-points)
IN_FLIGHT = 4                # runs handed to each worker ahead of their results (the rest wait here)


def run_one(base: str, overrides: dict, controller: str, duration: float, stop_err: float,
            cwd: str | None = None) -> dict:
    """One run (on a worker): the metrics of the closed loop of ``base`` with
    ``overrides`` and ``controller`` for ``duration`` [s]. ``cwd``: the directory the sweep
    was started in, where a plug-in ``module:Class`` is looked for too (:func:`on_workers`)."""
    if cwd and cwd not in sys.path:
        sys.path.append(cwd)
    from ..analysis.metrics import trace_metrics
    from ..analysis.numpy_loop import NumpyLoop
    from ..common.scenarios import scenario_params
    params = scenario_params(base, *_with_controller(overrides, controller))
    t0 = time.perf_counter()
    loop = NumpyLoop(params)
    tr = loop.run(duration, stop_err=stop_err)
    end = loop.ending
    return {**trace_metrics(tr, loop.dt), **loop.cable_summary(), "completed": end is None,
            "ending": "" if end is None else end.kind, "ending_t": float("nan") if end is None else end.t,
            "ending_detail": "" if end is None else end.detail, "wall_s": time.perf_counter() - t0,
            "loop_fallback": loop.fallback, "python_periods": loop.python_periods}


def _with_controller(overrides: dict, controller: str) -> tuple[dict, tuple]:
    """(a copy of a point's overrides with the controller's, the controller's overlays):
    ``baseline``, ``sanm``, ``sanm:<overlay>[+...]`` or a plug-in (sanm_bringup.common.scenarios.controller_config)."""
    import copy
    from sanm_common.config import _deep_merge
    from ..common.scenarios import controller_config
    over, overlays = controller_config(controller)
    return _deep_merge(copy.deepcopy(overrides), over), overlays


def on_workers(controller: str, cwd: str) -> str:
    """The controller label a worker is given: a plug-in file's relative path made absolute
    from ``cwd`` (the directory the sweep was started in; a worker's may be another). The
    rows keep the label as the definition gives it."""
    from sanm_common.run_params import label_of, plugin_parts, split_label

    def absolute(name: str) -> str:
        parts = plugin_parts(name)
        if parts is None or not parts[0].endswith(".py"):
            return name
        path = Path(parts[0]).expanduser()
        return f"{path if path.is_absolute() else Path(cwd) / path}:{parts[1]}"
    return label_of(*(absolute(k) if k else k for k in split_label(controller)))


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


def plugin_sources(controllers) -> dict[str, str]:
    """{plug-in name: the hash of its class's source file} of every plug-in the
    ``controllers`` name (payload and cable stage; sanm_payload_controller.plugins.source_digest);
    {} for built-in controllers only."""
    from sanm_common.run_params import is_plugin, split_label
    names = sorted({k for c in controllers for k in split_label(c) if is_plugin(k)})
    if not names:
        return {}
    from sanm_payload_controller.plugins import source_digest
    return {k: source_digest(k, "controllers") for k in names}


def read_plugin_sources(path: Path) -> dict[str, str]:
    """The plug-in sources (:func:`plugin_sources`) a results file was made with ({} for none
    or a file of before they were kept)."""
    import json

    import pyarrow.parquet as pq
    raw = (pq.read_schema(path).metadata or {}).get(b"sanm.plugin_sources")
    return json.loads(raw.decode()) if raw else {}


def check_plugin_sources(out: Path, rows: list, sources: dict) -> None:
    """A results file holding runs of a plug-in whose source has changed since is refused
    (ConfigError naming the plug-in): resuming would mix two versions of it in one map."""
    if not rows or not sources:
        return
    old = read_plugin_sources(out)
    changed = sorted(k for k, v in sources.items() if k in old and old[k] != v)
    if changed:
        raise ConfigError(f"{out} holds runs of another version of {', '.join(changed)} (its source file changed "
                          f"since); choose another --out, or delete {out} to run the sweep again")


def write_rows(path: Path, rows: list[dict], sw: sd.Sweep, sources: dict | None = None) -> None:
    """All rows to ``path`` (a temporary file renamed over it: never a half-written file), with
    the definition and the plug-in ``sources`` (:func:`plugin_sources`) in its metadata."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq
    t = pa.Table.from_pylist(rows)
    meta = {b"sanm.sweep": sw.text.encode(), b"sanm.sweep_hash": sw.digest.encode(),
            b"sanm.sweep_name": sw.name.encode()}
    if sources:
        meta[b"sanm.plugin_sources"] = json.dumps(sources, sort_keys=True).encode()
    t = t.replace_schema_metadata(meta)
    tmp = path.with_suffix(".parquet.tmp")
    try:
        pq.write_table(t, tmp)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)        # (the file of the last checkpoint stays as it was)
        raise


def check_writable(out: Path) -> None:
    """The results file can be written (its directory made, a file made there): a
    read-only or full file system is one line before any run starts."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        probe = out.with_suffix(".parquet.tmp")
        with open(probe, "wb") as f:
            f.write(b"\0" * 4096)
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None


def plan(sw: sd.Sweep, have: set, base_params: dict, limit: int | None):
    """The missing runs (point index, point, overrides, controller, run key) in order, made
    one at a time (a sweep of millions of points starts at once), at most ``limit``."""
    n = 0
    for i, p in enumerate(sd.iter_points(sw)):
        ov = None
        for c in sw.controllers:
            k = run_key(sw, i, c)
            if k in have:
                continue
            if limit is not None and n >= limit:
                return
            if ov is None:
                ov = sd.overrides(sw, p, base_params)
            yield i, p, ov, c, k
            n += 1


def _progress(done: int, total: int, t0: float, start_done: int) -> str:
    el = time.monotonic() - t0
    rate = (done - start_done) / el * 60.0 if el > 0 else 0.0
    eta = (total - done) / rate * 60.0 if rate > 0 else float("nan")
    eta_txt = f"{int(eta // 60)}:{int(eta % 60):02d}" if eta == eta else "-"
    return f"  {done}/{total} runs  {rate:5.1f} runs/min  ETA {eta_txt}"


def run_sweep(sw: sd.Sweep, out: Path, client=None, workers: int | None = None, limit: int | None = None,
              quiet: bool = False, force: bool = False, max_points: int = MAX_POINTS) -> list[dict]:
    """Every missing run of ``sw`` into ``out`` (Parquet); returns all rows. ``client``: a
    distributed.Client (default: a LocalCluster of ``workers`` processes, closed after). A
    sweep of more than ``max_points`` points needs ``force``; runs are made and handed to
    the workers as they free up (:data:`IN_FLIGHT` each), so the first result comes within
    seconds whatever the grid."""
    from ..bags.recording import git_revision
    from ..common.scenarios import scenario_params
    npts = sd.count(sw)
    if npts > max_points and not force:
        raise ConfigError(f"{sw.name}: {npts} points x {len(sw.controllers)} controllers = "
                          f"{npts * len(sw.controllers)} runs, more than --max-points {max_points}: "
                          "give --force to run it anyway")
    rows, digest = read_rows(out)
    if digest is not None and digest != sw.digest:
        raise ConfigError(f"{out} holds the results of another definition (hash {digest}, this one "
                          f"{sw.digest}); choose another --out")
    sources = plugin_sources(sw.controllers)
    check_plugin_sources(out, rows, sources)
    have = {r["run_key"] for r in rows}
    base_params = scenario_params(sw.base)
    sd.check_names(sw, base_params)
    missing = npts * len(sw.controllers) - len(have)
    todo = plan(sw, have, base_params, limit)
    first = next(todo, None)
    if first is None:
        return rows
    total = len(rows) + (missing if limit is None else min(limit, missing))
    # one point checked here first, with every controller: a bad parameter name or a plug-in that
    # cannot be loaded (sanm_payload_controller.plugins) is one line, not a cluster of tracebacks
    from ..analysis.numpy_loop import NumpyLoop
    for c in sw.controllers:
        NumpyLoop(scenario_params(sw.base, *_with_controller(first[2], c)))
    check_writable(out)
    rev = git_revision()
    own = client is None
    if own:
        from distributed import Client, LocalCluster
        # (the scheduler's HTTP server on a free port: on its default 8787 a second cluster here
        # warned, in several lines, that the port was taken)
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
    try:
        from distributed import as_completed
        futs: dict = {}
        pending = as_completed()

        cwd = os.getcwd()

        def submit(item) -> None:
            i, p, ov, c, k = item
            f = client.submit(run_one, sw.base, ov, on_workers(c, cwd), sw.duration, sw.stop_err, cwd,
                              key=f"sanm-run-{k}", pure=False, retries=RETRIES)
            futs[f] = (i, p, c, k)
            pending.add(f)
        ahead = IN_FLIGHT * max(1, len(client.scheduler_info().get("workers", {})))
        submit(first)
        for item in itertools.islice(todo, ahead - 1):
            submit(item)
        t0, start = time.monotonic(), len(rows)
        from ..common.cli import Progress
        shown = Progress()
        since = 0
        for fut in pending:
            i, p, c, k = futs.pop(fut)
            res = fut.result()
            nxt = next(todo, None)
            if nxt is not None:
                submit(nxt)
            row = {**{name: float(v) for name, v in p.items()}, "point": i, "controller": c}
            row.update({m: res[m] for m in sw.metrics})
            row.update({key: res[key] for key in ("completed", "ending", "ending_t", "ending_detail", "wall_s",
                                                  "slack_episodes", "slack_time", "max_impulse",
                                                  "loop_fallback", "python_periods")})
            row.update({"git_revision": rev, "sweep_hash": sw.digest, "run_key": k})
            rows.append(row)
            since += 1
            if since >= CHECKPOINT_EVERY:
                write_rows(out, rows, sw, sources)
                since = 0
            if not quiet:
                shown.update(_progress(len(rows), total, t0, start))
    finally:
        try:
            write_rows(out, rows, sw, sources)      # what is done is kept, also on Ctrl-C or a failure
        finally:
            if own:
                client.close()
                cluster.close()
    if not quiet:
        shown.end()
    return rows


def parser():
    from ..common.cli import ArgumentParser
    ap = ArgumentParser(prog="sweep", description=__doc__.split("\n\n")[0],
                        epilog="`sweep report FILE.parquet` draws the maps")
    ap.add_argument("definition", help="config/sweeps/<name>.yaml by name, or a path")
    ap.add_argument("--out", type=Path, default=None, help="results (default reports/sweeps/<name>/runs.parquet)")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address (default: a LocalCluster here)")
    ap.add_argument("--workers", type=int, default=None, bounds=(1, 4096),
                    help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--limit", type=int, default=None, bounds=(1, 10**12),
                    help="do at most this many of the missing runs")
    ap.add_argument("--max-points", type=int, default=MAX_POINTS, bounds=(1, 10**12),
                    help=f"a sweep with more points than this needs --force (default {MAX_POINTS})")
    ap.add_argument("--force", action="store_true", help="run a sweep beyond --max-points")
    return ap


def main(argv=None) -> int:
    from ..common.cli import guard
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "report":
        from .sweep_report import main as report_main
        return report_main(argv[1:])
    return guard("sweep", lambda: _main(parser().parse_args(argv)))


def _main(a) -> int:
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
        print(f"sweep {sw.name}: {sd.count(sw)} points x {len(sw.controllers)} controllers, "
              f"{sw.duration:g} s each -> {out}")
        try:
            rows = run_sweep(sw, out, client=client, workers=a.workers, limit=a.limit, force=a.force,
                             max_points=a.max_points)
        finally:
            if client is not None:
                client.close()
    except ConfigError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nsweep: interrupted; the runs done are in the results file (start again to go on)",
              file=sys.stderr)
        return 130
    except OSError as exc:
        from sanm_common.errors import os_error_line
        print(f"\nsweep: cannot write the results: {os_error_line(exc)} (the runs of the last checkpoint "
              "are kept)", file=sys.stderr)
        return 1
    done = sum(r["completed"] for r in rows)
    print(f"{len(rows)} runs in {out} ({done} completed, {len(rows) - done} ended early)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
