"""Slow: no negative tension and no cable longer than (1 + 1e-9) l_i in any recorded
state (docs/equations.md §P5): ``slack_recovery`` for both controllers, recorded here
through the node graph exactly as ``make demo`` records it, and every bag of the last
``make demo`` (bags/demo; skipped when there is none)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def check_bag(bag) -> dict:
    """Every recorded SystemState of ``bag``: tensions >= 0, 0 where slack, lengths <= (1 + 1e-9) l_i
    (l_i: the run's own plant.l) and = l_i where taut. Returns what the bag held."""
    from sanm_bringup.bags.bagio import load_run
    from sanm_bringup.common.scenarios import scenario_params
    run = load_run(bag)
    l = np.asarray(scenario_params(run["meta"]["sanm.scenario"])["plant"]["l"], dtype=float)
    T, d, taut = run["tension"], run["length"], run["taut"]
    assert len(T) > 0
    assert np.all(T >= 0.0), f"{bag}: a negative tension {T.min()} N"
    assert np.all(T[~taut] == 0.0), f"{bag}: a slack cable in tension"
    assert np.all(d <= l * (1 + 1e-9)), f"{bag}: a cable {np.max(d - l)} m longer than its length"
    assert np.all(d[taut] == np.broadcast_to(l, d.shape)[taut]), f"{bag}: a taut cable not at its length"
    assert np.array_equal(run["slack"], ~taut.all(axis=1))
    return {"states": len(T), "slack_states": int(np.sum(~taut.all(axis=1))), "status": run["status"]}


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["baseline", "sanm"])
def test_slack_recovery_bag_has_no_negative_tension_and_no_overstretch(tmp_path, controller):
    from sanm_bringup.orchestration.run import run_scenario
    res = run_scenario("slack_recovery", controller, tmp_path / "bag", tmp_path / "logs", timeout=900.0)
    assert res.bag is not None and Path(res.bag).exists(), res.message
    got = check_bag(res.bag)
    # the gust slackens the cables (else the check above would prove nothing about slack)
    assert got["slack_states"] >= 40, got                      # >= 0.1 s of the 400 Hz record
    st = got["status"]
    assert st["slack_episodes"] >= 1 and st["slack_time"] > 0.2, st


@pytest.mark.slow
def test_the_last_demo_bags_have_no_negative_tension_and_no_overstretch():
    bags = sorted(p.parent for p in (REPO / "bags" / "demo").glob("*/metadata.yaml"))
    if not bags:
        pytest.skip("no bags/demo: run `make demo` first")
    for bag in bags:
        check_bag(bag)
