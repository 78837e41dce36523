"""The radio link in the node graph (sanm_common.link's receiving ends in the controller
nodes) is the ROS-free loop's: in lockstep, delays in whole periods and every draw from
``link.seed``, so the graph's run equals NumpyLoop's with the same link."""
from __future__ import annotations

import numpy as np
import pytest

#: latency on both sides, jitter and Bernoulli loss up, bursty loss down
LINK = {"seed": 4,
        "uplink": {"latency": 0.005, "jitter": 0.002, "loss": 0.1},
        "downlink": {"latency": 0.0075, "model": "gilbert_elliott", "p_gb": 0.05, "p_bg": 0.3,
                     "loss_good": 0.02, "loss_bad": 0.8}}


@pytest.mark.parametrize("group, sanm, prediction", [("group_b", True, "none"), ("group_b", False, "model")])
def test_the_graph_with_a_link_reproduces_the_numpy_loop_with_it(group, sanm, prediction):
    """... with the ground station's delay compensation on or off."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_bringup.orchestration.inprocess import run_inprocess

    duration = 0.5
    p = scenario_params(group, {"sim": {"duration": duration}, "sanm": {"enabled": sanm}, "link": LINK,
                                "ground_station": {"prediction": prediction}})
    r = run_inprocess(p)
    assert r["done"] and not r["failed"], r["message"]
    loop = NumpyLoop(p)
    loop.run(duration)
    assert r["nodes"]["plant"].k == loop.k
    assert (loop.predictor is not None) == (prediction == "model") == (r["nodes"]["cable"].predictor is not None)
    # the link did something: samples were lost on both sides and the run differs from an ideal one
    assert loop.up.lost.sum() > 0 and loop.down.lost.sum() > 0
    ideal = NumpyLoop(scenario_params(group, {"sim": {"duration": duration}, "sanm": {"enabled": sanm}}))
    ideal.run(duration)
    assert np.abs(ideal.plant.state_vector - loop.plant.state_vector).max() > 1e-6
    np.testing.assert_allclose(r["nodes"]["plant"].plant.state_vector, loop.plant.state_vector, rtol=0, atol=1e-8)
    # each node's end drew what the loop's did (a node may have answered the plant's final
    # state too: one sample more per endpoint)
    for name in ("payload", "cable"):
        ch = r["nodes"][name].uplink.end.ch
        extra = ch.sent - loop.up.sent
        assert set(extra.tolist()) <= {0, 1} and np.all(0 <= ch.lost - loop.up.lost) \
            and np.all(ch.lost - loop.up.lost <= extra), (name, ch.lost, loop.up.lost, extra)


def test_a_bag_of_a_run_with_a_link_holds_its_ages_and_the_report_shows_them(tmp_path):
    """Every step's sanm_msgs/LinkStatus on /link/uplink (the ground station's end: n + 1
    endpoints) and /quad<i>/link (each vehicle's end), ages in whole periods in lockstep and
    counts that match the loop's draws; `bag report`'s summary has the link's section."""
    from sanm_bringup.bags.bagio import load_run
    from sanm_bringup.bags.report import build_report
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_common import topics

    p = scenario_params("group_b", {"sim": {"duration": 0.25}, "sanm": {"enabled": False},
                                    "link": {"seed": 2, "uplink": {"latency": 0.005},
                                             "downlink": {"latency": 0.0025, "loss": 0.2}}})
    bag = tmp_path / "bag"
    r = run_inprocess(p, bag=bag)
    assert r["done"] and not r["failed"], r["message"]
    run = load_run(bag)
    assert sorted(run["link"]) == sorted(topics.link_topics(3, True))
    up = run["link"][topics.LINK_UPLINK]
    steps = len(run["step"])
    assert up["age"].shape[1] == 4 and up["age"].shape[0] >= steps
    # 5 ms = 2 periods once the first samples arrived; the start's seed counts 0
    np.testing.assert_allclose(up["age"][:2], 0.0)
    np.testing.assert_allclose(up["age"][2:steps], 0.005, rtol=1e-12)
    assert up["lost"].sum() == 0 and np.all(up["sent"] >= steps)
    for i in (1, 2, 3):
        d = run["link"][topics.quad_link(i)]
        a = d["age"][:, 0]
        first = int(np.argmax(a > 0))                                    # (before: the start's seed)
        assert d["lost"][0] > 0 and first <= 5 and np.all(a[first:] >= 0.0025 - 1e-12)
        assert a.max() >= 0.005                                           # a lost one ages the held one
        assert np.all(np.isclose(a / 0.0025, np.round(a / 0.0025)))       # whole periods
    build_report([bag], tmp_path / "report")
    md = (tmp_path / "report" / "summary.md").read_text()
    assert "## The radio link" in md and "/quad2/link" in md and "/link/uplink" in md


# A wall-clock run depends on the machine: 11 of 12 passed here (the one failure's line was
# not kept); a real defect (the link not applied, or applied otherwise than the loop's) fails
# all three tries.
@pytest.mark.flaky(reruns=2, reruns_delay=2)
@pytest.mark.slow
def test_the_graph_in_real_time_with_a_link_ends_as_the_loop_does(tmp_path):
    """The node graph in real time (split: the vehicles' side and the ground station's, the
    link's two ends) with a lossy round trip applied at the nodes' receiving ends on the wall
    clock: the same ending as the ROS-free loop's run of that link (delays in whole periods,
    draws from the seed) and the RMS position error within 10 % (issue 23; the study's graph
    part: studies/link_study.py --part graph)."""
    from sanm_bringup.analysis.metrics import run_metrics, trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.bags.bagio import load_run
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_bringup.orchestration.run import run_scenario
    from sanm_common import topics

    duration = 5.0
    link = {"uplink": {"latency": 0.0025, "loss": 0.1}, "downlink": {"latency": 0.0025, "loss": 0.1}}
    extra = {"sim.mode": "realtime", "sim.duration": duration,
             **{f"link.{d}.{k}": v for d, kv in link.items() for k, v in kv.items()}}
    res = run_scenario("group_b", "baseline", tmp_path / "bag", tmp_path / "logs", layout="split",
                       extra=extra, timeout=600.0)
    assert res.ok, res.message
    run = load_run(res.bag)
    graph_rms = run_metrics(run)["rms_pos_err_m"]
    # the link did its work at the nodes: about 10 % lost on each side, ages of the latency and more
    up = run["link"][topics.LINK_UPLINK]
    assert 0.05 < up["lost"].sum() / up["sent"].sum() < 0.15
    assert np.median(up["age"]) >= 0.0025 - 1e-4
    loop = NumpyLoop(scenario_params("group_b", {"sanm": {"enabled": False}, "link": link}))
    loop_rms = trace_metrics(loop.run(duration, stop_err=3.0), loop.dt)["rms_pos_err_m"]
    assert loop.ending is None
    assert abs(graph_rms / loop_rms - 1.0) <= 0.10, (graph_rms, loop_rms)
