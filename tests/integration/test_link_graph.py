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


@pytest.mark.parametrize("group, sanm", [("group_b", True)])
def test_the_graph_with_a_link_reproduces_the_numpy_loop_with_it(group, sanm):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_bringup.orchestration.inprocess import run_inprocess

    duration = 0.5
    p = scenario_params(group, {"sim": {"duration": duration}, "sanm": {"enabled": sanm}, "link": LINK})
    r = run_inprocess(p)
    assert r["done"] and not r["failed"], r["message"]
    loop = NumpyLoop(p)
    loop.run(duration)
    assert r["nodes"]["plant"].k == loop.k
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
