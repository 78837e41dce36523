"""Closed loop with the true plant, 30 s, the comparison's configuration
(config/overlays/stable.yaml, docs/closed_loop.md). The ROS-free loop is the
node graph's loop exactly (test_graph_matches_numpy_loop.py), so these run
without DDS.

Claims (measured by this test when written; see docs/status.md):
* Group A (model matched, undisturbed): both controllers keep the payload
  RMS position error below 2 cm (measured 9.1 mm baseline, 7.5 mm SANM with
  issue 20's stable.yaml) and the maximum below 3 cm, for the whole 30 s.
* Group B (5 kg payload, printed disturbance force): SANM's RMS position
  error is below the baseline's (measured 0.231 m vs 0.317 m,
  docs/results/sanm_tuning.md); no cable goes slack.
"""
from __future__ import annotations

import numpy as np
import pytest

DURATION = 30.0


def run(group: str, sanm: bool) -> dict:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    loop = NumpyLoop(scenario_params(group, {"sanm": {"enabled": sanm}}))
    tr = loop.run(DURATION, stop_err=3.0)
    ex = np.linalg.norm(tr["e_x"], axis=1)
    return {"steps": len(ex), "rms": float(np.sqrt(np.mean(ex ** 2))), "max": float(ex.max()),
            "min_T": float(np.min(tr["min_T"]))}


@pytest.mark.slow
@pytest.mark.parametrize("sanm", [False, True], ids=["baseline", "sanm"])
def test_group_a_small_and_bounded(sanm):
    r = run("group_a", sanm)
    assert r["steps"] == int(DURATION * 400)
    assert r["rms"] < 0.02 and r["max"] < 0.03, r
    assert r["min_T"] > 0, r


@pytest.mark.slow
def test_group_b_sanm_below_baseline():
    base, sanm = run("group_b", False), run("group_b", True)
    assert base["steps"] == sanm["steps"] == int(DURATION * 400), (base, sanm)
    assert base["min_T"] > 0 and sanm["min_T"] > 0, (base, sanm)
    assert sanm["rms"] < base["rms"], (base, sanm)
