"""sanm_bringup.sweeps.long_runs: the table, the figures and the band entry time (short runs)."""
from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest


def test_band_entry_is_the_time_from_which_every_slice_stays_in_the_band():
    from sanm_bringup.sweeps.long_runs import band_entry
    t = np.arange(6.0)
    est = np.array([[1, 1, 1], [3, 1, 1], [3, 3, 3], [1, 3, 3], [3, 3, 3], [3, 3, 3]], float)
    assert band_entry(t, est, 5.0) == 4.0        # the dip at t = 3 s resets it
    assert np.isnan(band_entry(t, est[::-1], 5.0))   # out of the band at the end
    assert band_entry(t, np.full((6, 3), 4.0), 5.0) == 0.0
    assert band_entry(t, np.full((6, 3), 0.3), [0.5, 0.55, 0.58]) == 0.0
    assert np.isnan(band_entry(t, np.full((6, 3), 0.3), [0.5, 0.55, 0.7]))


def test_long_runs_writes_its_table_and_figures(tmp_path):
    from sanm_bringup.sweeps.long_runs import main
    out = tmp_path / "lr"
    assert main(["--duration", "1.5", "--settle", "0.5", "--out", str(out), "--workers", "2"]) == 0
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert [(r["scenario"], r["controller"]) for r in rows] == [
        ("long_turbulence", "baseline"), ("long_turbulence", "sanm"),
        ("long_group_b", "baseline"), ("long_group_b", "sanm")]
    assert all(r["completed"] == "True" for r in rows)
    assert float(rows[0]["ratio_last300"]) == 1.0 and 0 < float(rows[1]["ratio_last300"]) < 10
    assert rows[1]["m0_hat_min"].count("/") == 2
    for f in ("summary.md", "traces.npz", "long_turbulence.png", "long_group_b.pdf"):
        assert (out / f).stat().st_size > 0
    tr = np.load(out / "traces.npz")
    assert tr["long_group_b/sanm/m0_hat"].shape == (15, 3)


# (a number option's bounds: tests/sanm_bringup/test_cli.py, as for every tool)
@pytest.mark.parametrize("args,msg", [(["--controllers", "sanm:nothing"], "unknown overlay 'nothing'"),
                                      (["--scenarios", "group_z"], "unknown scenario 'group_z'")])
def test_bad_options_are_one_line(args, msg, tmp_path):
    r = subprocess.run([sys.executable, "-m", "sanm_bringup.long_runs", *args, "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
