"""Slow-ish: the sweep engine on a Dask LocalCluster - results, resume, a worker
that dies, the report, and one point through the node graph."""
from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from sanm_bringup.sweeps import sweep as sweep_mod
from sanm_bringup.sweeps import sweep_def as sd

AXES = {"disturbances.payload_force.scale": {"grid": [0.0, 1.0]}, "plant.m0": {"grid": [1.0, 5.0]}}


def _def(duration=0.25, **more):
    d = {"name": "unit", "base": "group_b", "duration": duration, "axes": AXES, **more}
    return sd.parse(d, yaml.safe_dump(d))


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_every_run_once_into_parquet_and_a_restart_does_only_what_is_missing(client, tmp_path):
    sw = _def()
    out = tmp_path / "runs.parquet"
    rows = sweep_mod.run_sweep(sw, out, client=client, limit=3, quiet=True)
    assert len(rows) == 3 and len(sweep_mod.read_rows(out)[0]) == 3
    rows = sweep_mod.run_sweep(sw, out, client=client, quiet=True)       # a restart: the 5 missing
    assert len(rows) == 8
    assert sorted((r["point"], r["controller"]) for r in rows) == sorted(
        (i, c) for i in range(4) for c in ("baseline", "sanm"))
    assert len({r["run_key"] for r in rows}) == 8
    again = sweep_mod.run_sweep(sw, out, client=client, quiet=True)       # nothing left to do
    assert [(r["run_key"], r["rms_pos_err_m"]) for r in again] == [(r["run_key"], r["rms_pos_err_m"]) for r in rows]
    r = next(r for r in rows if r["point"] == 3 and r["controller"] == "sanm")
    assert r["disturbances.payload_force.scale"] == 1.0 and r["plant.m0"] == 5.0
    assert r["completed"] and r["ending"] == "" and r["sweep_hash"] == sw.digest and r["wall_s"] > 0
    assert r["loop_fallback"] == "" and r["python_periods"] == 0       # Group B, all taut: compiled whole
    # the same run directly: the engine adds nothing to the numbers
    ov = sd.overrides(sw, sd.points(sw)[3], __import__("sanm_bringup.common.scenarios").common.scenarios.scenario_params("group_b"))
    assert sweep_mod.run_one("group_b", ov, "sanm", 0.25, 3.0)["rms_pos_err_m"] == r["rms_pos_err_m"]
    other = _def(duration=0.5)
    with pytest.raises(Exception, match="another definition"):
        sweep_mod.run_sweep(other, out, client=client, quiet=True)


def test_a_worker_that_dies_has_its_runs_redone(client, tmp_path):
    """SIGKILL of a worker process mid-sweep: its nanny starts a new one and Dask
    reschedules the runs it held; the sweep ends with every run."""
    sw = _def(duration=3.0)
    out = tmp_path / "runs.parquet"
    done: list = []
    th = threading.Thread(target=lambda: done.append(sweep_mod.run_sweep(sw, out, client=client, quiet=True)))
    th.start()
    deadline = time.monotonic() + 120
    busy = {}
    while time.monotonic() < deadline and not busy:
        busy = {w: p for w, p in client.processing().items() if p}
        time.sleep(0.05)
    assert busy, "no run started"
    pids = client.run(os.getpid)
    victim = next(iter(busy))
    os.kill(pids[victim], signal.SIGKILL)
    th.join(timeout=300)
    assert done, "the sweep did not finish"
    rows = done[0]
    assert len(rows) == 8 and len({r["run_key"] for r in rows}) == 8


def test_report_draws_the_maps_from_the_parquet_alone(client, tmp_path):
    from sanm_bringup.sweeps import sweep_report
    sw = _def()
    out = tmp_path / "runs.parquet"
    rows = sweep_mod.run_sweep(sw, out, client=client, quiet=True)
    summary = sweep_report.report(out, tmp_path / "maps")
    text = summary.read_text()
    for c in ("baseline", "sanm"):
        mine = [r for r in rows if r["controller"] == c]
        assert f"{c}: {sum(r['completed'] for r in mine)} of 4 runs completed" in text
    # the printed Group B force on a 1 kg payload (it is made for 5 kg) lifts it off its cables:
    # they go slack (counted per run), which no longer ends a run; the others stay taut
    assert all(r["ending"] != "slack" for r in rows)
    lifted = [r for r in rows if r["slack_episodes"] > 0]
    assert lifted and all(r["plant.m0"] == 1.0 and r["disturbances.payload_force.scale"] == 1.0 for r in lifted)
    assert all(r["slack_time"] > 0.0 for r in lifted)
    # every map as PNG, PDF and SVG (tests/sanm_bringup/test_figures.py: their dpi, scales, labels)
    figs = sorted(p.name for p in (tmp_path / "maps").iterdir() if p.suffix in (".png", ".pdf", ".svg"))
    assert figs == [f"disturbances_payload_force_scale__plant_m0__{m}.{e}"
                    for m in ("rms_att_err", "rms_pos_err_m") for e in ("pdf", "png", "svg")]
    assert sweep_report.main([str(tmp_path / "nothing.parquet")]) == 2


def test_a_one_axis_sweep_reports_time_to_failure_and_takes_overlay_controllers(client, tmp_path):
    """controllers may be ``sanm:<overlay>[+...]`` (scenarios.controller_config); a
    one-axis grid's report is the time to failure per controller."""
    from sanm_bringup.sweeps import sweep_report
    from sanm_bringup.common.scenarios import scenario_params
    # a force 40 x the printed one loses the payload within the run, the printed one does not
    sw = _def(duration=1.0, stop_err=1.0, axes={"disturbances.payload_force.scale": {"grid": [0.0, 40.0]}},
              controllers=["baseline", "sanm", "sanm:stable+no_remedy"])
    out = tmp_path / "runs.parquet"
    rows = sweep_mod.run_sweep(sw, out, client=client, quiet=True)
    assert sorted({r["controller"] for r in rows}) == ["baseline", "sanm", "sanm:stable+no_remedy"]
    # the overlay reaches the run: the remedy is off in the third controller's parameters
    over, ovl = sweep_mod._with_controller({}, "sanm:stable+no_remedy")
    assert scenario_params("group_b", over, ovl)["sanm"]["robust"]["kind"] == "none"
    assert scenario_params("group_b", *sweep_mod._with_controller({}, "sanm"))["sanm"]["robust"]["kind"] != "none"
    text = sweep_report.report(out, tmp_path / "maps").read_text()
    for c in ("baseline", "sanm", "sanm:stable+no_remedy"):
        calm = next(r for r in rows if r["controller"] == c and r["disturbances.payload_force.scale"] == 0.0)
        hard = next(r for r in rows if r["controller"] == c and r["disturbances.payload_force.scale"] == 40.0)
        assert calm["completed"] and not hard["completed"] and 0 < hard["ending_t"] < 1.0
        assert sweep_report.time_to_failure(calm, sw.duration) == 1.0
        assert sweep_report.time_to_failure(hard, sw.duration) == hard["ending_t"]
    line = next(ln for ln in text.splitlines() if ln.startswith("| 40 |"))
    assert line.count("(div)") == 3, line
    assert "| 0 | completed | completed | completed |" in text
    assert all((tmp_path / "maps" / f"time_to_failure.{e}").stat().st_size > 0 for e in ("png", "pdf", "svg"))
    with pytest.raises(Exception, match="unknown overlay 'nothing'"):
        _def(controllers=["sanm:nothing"])


#: a user's plug-in in a file of its own (the example PD with a gain of its own), as docs/plugins.md has one
MINE = """import numpy as np
from sanm_payload_controller.examples.pd_wrench import PDWrench


class Mine(PDWrench):
    def update(self, t, state, reference):
        out = super().update(t, state, reference)
        return {"F_d": out["F_d"] * GAIN, "M_d": out["M_d"]}


GAIN = {gain}
"""


def test_a_plugin_file_is_swept_with_the_baseline_and_sanm_and_its_edit_is_not_mixed_in(client, tmp_path,
                                                                                        monkeypatch):
    """``controllers: [baseline, sanm, mine.py:Mine]`` started in the plug-in's directory (the
    workers' own is another): each (point, controller) once, labelled as the definition gives
    it; the plug-in's numbers are the ROS-free loop's; the report's ratios name all three
    pairs; after an edit of mine.py the results file is refused, not resumed."""
    from sanm_bringup.sweeps import sweep_report
    (tmp_path / "mine.py").write_text(MINE.replace("{gain}", "1.0"))
    monkeypatch.chdir(tmp_path)
    sw = _def(controllers=["baseline", "sanm", "mine.py:Mine"])
    out = tmp_path / "runs.parquet"
    rows = sweep_mod.run_sweep(sw, out, client=client, quiet=True)
    assert sorted((r["point"], r["controller"]) for r in rows) == sorted(
        (i, c) for i in range(4) for c in ("baseline", "sanm", "mine.py:Mine"))
    assert sweep_mod.read_plugin_sources(out).keys() == {"mine.py:Mine"}
    mine = {r["point"]: r for r in rows if r["controller"] == "mine.py:Mine"}
    base = {r["point"]: r for r in rows if r["controller"] == "baseline"}
    assert all(r["completed"] for r in mine.values())
    # the example PD is the baseline without its integral terms: close to it, not it
    assert all(r["rms_pos_err_m"] != base[i]["rms_pos_err_m"] for i, r in mine.items())
    ov = sd.overrides(sw, sd.points(sw)[3], __import__("sanm_bringup.common.scenarios").common.scenarios.scenario_params("group_b"))
    assert sweep_mod.run_one("group_b", ov, "mine.py:Mine", 0.25, 3.0)["rms_pos_err_m"] == mine[3]["rms_pos_err_m"]
    text = sweep_report.report(out, tmp_path / "maps").read_text()
    for num, den in (("sanm", "baseline"), ("mine.py:Mine", "baseline"), ("mine.py:Mine", "sanm")):
        assert f"Ratio {num} / {den} of the RMS position error over the 4 points both completed" in text, text
    assert "- mine.py:Mine: 4 of 4 runs completed" in text
    (tmp_path / "mine.py").write_text(MINE.replace("{gain}", "1.01"))
    with pytest.raises(Exception, match=r"holds runs of another version of mine.py:Mine \(its source file changed"):
        sweep_mod.run_sweep(sw, out, client=client, quiet=True)


def test_a_plugin_that_fails_in_a_sweep_is_a_rejected_run_not_a_failed_sweep(client, tmp_path):
    """The plug-in raises from t = 0.1 s: each of its runs ends ``rejected`` there, naming it;
    the other controllers' runs are whole."""
    cases = str(Path(__file__).resolve().parents[1] / "sanm_payload_controller" / "plugin_cases.py")
    sw = _def(controllers=["baseline", f"{cases}:FailsLater"],
              fixed={"plugins.case.t_fail": 0.1, "plugins.case.how": "nan"})
    rows = sweep_mod.run_sweep(sw, tmp_path / "runs.parquet", client=client, quiet=True)
    bad = [r for r in rows if r["controller"] != "baseline"]
    assert len(bad) == 4 and all(r["ending"] == "rejected" and r["ending_t"] == pytest.approx(0.1) for r in bad)
    assert all("FailsLater: update returned F_d that is not finite" in r["ending_detail"] for r in bad)
    assert all(r["completed"] for r in rows if r["controller"] == "baseline")


def test_a_point_through_the_node_graph_gives_the_same_metrics():
    """The sweep's engine is the ROS-free loop; the node graph (in-process) at one
    point of force_x_mass gives the same closed loop (state to 1e-8)."""
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common.config import _deep_merge
    sw = sd.load("force_x_mass")
    point = {"disturbances.payload_force.scale": 2.0, "plant.m0": 3.0}
    ov = sd.overrides(sw, point, scenario_params(sw.base))
    p = scenario_params(sw.base, _deep_merge(ov, {"sim": {"duration": 0.5}, "sanm": {"enabled": True}}))
    r = run_inprocess(p)
    assert r["done"] and not r["failed"], r["message"]
    loop = NumpyLoop(p)
    loop.run(0.5)
    np.testing.assert_allclose(r["nodes"]["plant"].plant.state_vector, loop.plant.state_vector, rtol=0, atol=1e-8)


HUGE = {"disturbances.payload_force.scale": {"grid": [float(v) for v in range(2000)]},
        "plant.m0": {"grid": [1.0 + v / 1000 for v in range(2000)]}}


def test_a_sweep_beyond_the_bound_asks_for_force(client, tmp_path):
    sw = _def(axes=HUGE)
    with pytest.raises(Exception, match=r"4000000 points x 2 controllers = 8000000 runs, more than "
                                        r"--max-points 10000: give --force"):
        sweep_mod.run_sweep(sw, tmp_path / "runs.parquet", client=client, quiet=True)
    assert not (tmp_path / "runs.parquet").exists()


def test_the_first_result_of_a_huge_grid_comes_within_seconds(client, tmp_path):
    """A 2000 x 2000 grid with --force --limit 1: was no result in 120 s (every point and its
    overrides were made, and every run submitted, before the first one started)."""
    sw = _def(axes=HUGE)
    t0 = time.monotonic()
    rows = sweep_mod.run_sweep(sw, tmp_path / "runs.parquet", client=client, quiet=True, force=True, limit=1)
    assert len(rows) == 1 and rows[0]["point"] == 0
    assert time.monotonic() - t0 < 60.0


def test_a_results_file_that_cannot_be_written_mid_sweep_is_one_line(client, tmp_path, monkeypatch, capsys):
    """The disk fills after the first checkpoint: one line, exit 1, the checkpoint kept."""
    import errno
    import pyarrow.parquet as pq
    sw = _def()
    out = tmp_path / "runs.parquet"
    real = pq.write_table
    writes = []

    def write_table(table, where, *a, **k):
        if writes:
            raise OSError(errno.ENOSPC, "No space left on device", str(where))
        writes.append(where)
        return real(table, where, *a, **k)
    monkeypatch.setattr(pq, "write_table", write_table)
    monkeypatch.setattr(sweep_mod, "CHECKPOINT_EVERY", 2)
    monkeypatch.setattr(sweep_mod.sd, "load", lambda _name: sw)
    monkeypatch.setattr(sweep_mod, "run_sweep", lambda *a, **k: _real_run_sweep(*a, client=client, **{
        key: v for key, v in k.items() if key != "client"}))
    assert sweep_mod.main(["unit", "--out", str(out), "--limit", "5"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0] and "Traceback" not in err[0], err
    assert len(sweep_mod.read_rows(out)[0]) == 2          # the checkpoint before the disk filled
    assert not out.with_suffix(".parquet.tmp").exists()


_real_run_sweep = sweep_mod.run_sweep


def _namespaced(tmp_path, opts: str, *cmd: str):
    """``cmd`` with ``tmp_path/fs`` a tmpfs mounted with ``opts`` in a user and mount
    namespace of its own (a read-only or full file system without root)."""
    import shutil
    import subprocess
    if shutil.which("unshare") is None:
        pytest.skip("no unshare here")
    fs = tmp_path / "fs"
    fs.mkdir()
    probe = subprocess.run(["unshare", "-rm", "mount", "-t", "tmpfs", "tmpfs", str(fs)], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"user namespaces not allowed here: {probe.stderr.decode().strip()}")
    script = 'mount -t tmpfs -o "$1" tmpfs "$2" && shift 2 && exec "$@"'
    return subprocess.run(["unshare", "-rm", "sh", "-c", script, "sh", opts, str(fs), *cmd],
                          capture_output=True, text=True, timeout=300), fs


@pytest.mark.parametrize("opts, code, start, cause", [
    ("ro", 2, "sweep: --out ", "Read-only file system"),            # refused before any run starts
    ("size=4k", 1, "sweep: cannot write the results", "No space left on device")])  # full at the end
def test_sweep_out_on_a_read_only_or_full_file_system_is_one_line(tmp_path, opts, code, start, cause):
    """Was an OSError traceback."""
    import sys
    r, fs = _namespaced(tmp_path, opts, sys.executable, "-m", "sanm_bringup.sweep", "force_x_mass",
                        "--out", str(tmp_path / "fs" / "runs.parquet"), "--limit", "1")
    assert r.returncode == code and "Traceback" not in r.stderr, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(start) and cause in err[0], err
