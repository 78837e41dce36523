"""sanm_common.link: delivery order, ages, loss statistics against the seed, determinism."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError
from sanm_common.link import Channel, ChannelSpec, LinkSpec


def spec(m=1, **kw):
    return ChannelSpec.from_dict(kw, m, "link.downlink")


def test_ideal_channel_delivers_at_once_and_counts():
    ch = Channel(spec(2), seed=1)
    assert ch.ideal
    for k in range(5):
        assert ch.send(0, ("a", k), k) and ch.send(1, ("b", k), k)
        assert ch.poll(k) == [0, 1]
        assert ch.latest(0) == ("a", k) and ch.age(1, k) == 0
    assert ch.stats()["delivered"].tolist() == [5, 5] and ch.in_flight() == 0


def test_fixed_latency_in_periods_is_a_pure_delay():
    ch = Channel(spec(1, latency=0.0075).in_periods(0.0025), seed=1)
    got = []
    for k in range(10):
        ch.send(0, k, k)
        ch.poll(k)
        got.append(ch.latest(0))
        if k >= 3:
            assert ch.age(0, k) == 3
    assert got == [None, None, None, 0, 1, 2, 3, 4, 5, 6]


def test_fifo_never_overtakes_and_reorder_drops_the_stale():
    lat = dict(latency=0.001, jitter=0.004, jitter_dist="exponential")
    fifo, reo = Channel(spec(1, **lat), seed=5), Channel(spec(1, order="reorder", **lat), seed=5)
    t = np.arange(2000) * 0.0025
    sent_of = {"fifo": [], "reorder": []}
    for k, now in enumerate(t):
        for name, ch in (("fifo", fifo), ("reorder", reo)):
            ch.send(0, k, now)
            ch.poll(now)
            if ch.latest(0) is not None:
                sent_of[name].append(ch.latest(0))
    assert np.all(np.diff(sent_of["fifo"]) >= 0) and fifo.stale[0] == 0
    assert np.all(np.diff(sent_of["reorder"]) >= 0)          # the receiver keeps the newest
    assert reo.stale[0] > 0                                     # overtaken messages were dropped
    assert fifo.delivered[0] == 2000 - fifo.in_flight()


def test_ages_are_latency_plus_jitter():
    """Messages 10 ms apart (none overtakes another): each one's age at delivery is its
    delay, latency + U[0, 2 jitter] (polled every 0.1 ms)."""
    ch = Channel(spec(1, latency=0.003, jitter=0.002, jitter_dist="uniform", order="reorder"), seed=2)
    ages = []
    for k in range(2000):
        ch.send(0, k, k * 0.01)
        for j in range(100):
            now = k * 0.01 + j * 1e-4
            if ch.poll(now):
                ages.append(ch.age(0, now))
                break
    ages = np.array(ages)
    assert len(ages) == 2000
    assert ages.min() >= 0.003 - 1e-12 and ages.max() <= 0.007 + 1e-4 + 1e-12
    assert ages.mean() == pytest.approx(0.005 + 0.5e-4, abs=1e-4)     # + half a polling step


def test_bernoulli_loss_matches_its_probability_and_the_seed():
    a = Channel(spec(3, loss=0.2), seed=7)
    b = Channel(spec(3, loss=0.2), seed=7)
    c = Channel(spec(3, loss=0.2), seed=8)
    for k in range(20000):
        for i in range(3):
            a.send(i, k, k)
            b.send(i, k, k)
            c.send(i, k, k)
    assert np.array_equal(a.lost, b.lost) and not np.array_equal(a.lost, c.lost)
    rate = a.lost / a.sent
    se = np.sqrt(0.2 * 0.8 / 20000)
    assert np.all(np.abs(rate - 0.2) < 4 * se)


def test_gilbert_elliott_gives_bursts_with_its_mean_loss():
    s = spec(1, model="gilbert_elliott", p_gb=0.02, p_bg=0.2, loss_good=0.0, loss_bad=1.0)
    assert s.mean_loss()[0] == pytest.approx(0.02 / 0.22)
    ch = Channel(s, seed=3)
    lost = []
    for k in range(100000):
        lost.append(not ch.send(0, k, k))
    lost = np.array(lost)
    assert lost.mean() == pytest.approx(0.02 / 0.22, rel=0.1)
    # bursts: runs of losses of mean length 1 / p_bg = 5 (Bernoulli of the same rate: 1.1)
    edges = np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0]))
    runs = edges[1::2] - edges[::2]
    assert runs.mean() == pytest.approx(5.0, rel=0.15)


def test_lockstep_rounds_delays_to_periods_and_is_deterministic():
    s = spec(2, latency=0.004, jitter=0.002, loss=0.1).in_periods(0.0025)
    runs = []
    for _ in range(2):
        ch = Channel(s, seed=11)
        trace = []
        for k in range(500):
            for i in range(2):
                ch.send(i, k, k)
            ch.poll(k)
            trace.append((ch.latest(0), ch.latest(1)))
        runs.append(trace)
    assert runs[0] == runs[1]
    ages = {k - v[0] for k, v in enumerate(runs[0]) if v[0] is not None}
    assert ages <= set(range(0, 10)) and all(float(a).is_integer() for a in ages)


def test_link_spec_from_params_and_bad_values():
    p = {"link": {"seed": 4, "uplink": {"latency": 0.005}, "downlink": {"loss": [0.1, 0.0, 0.2]}}}
    ls = LinkSpec.from_params(p, 3)
    assert ls.uplink.latency.tolist() == [0.005] * 4 and ls.downlink.loss.tolist() == [0.1, 0.0, 0.2]
    assert not ls.is_ideal and LinkSpec.from_params({}, 3).is_ideal
    for bad, msg in (({"uplink": {"latency": -1}}, "link.uplink.latency must be in"),
                     ({"downlink": {"loss": 1.5}}, "link.downlink.loss must be in"),
                     ({"downlink": {"order": "random"}}, "link.downlink.order must be one of"),
                     ({"downlink": {"lag": 1}}, "unknown parameter link.downlink.lag"),
                     ({"sideways": {}}, "unknown parameter link.sideways"),
                     ({"downlink": {"model": "gilbert_elliott", "p_bg": 0.0}}, "p_bg must be > 0"),
                     ({"seed": -2}, "link.seed")):
        with pytest.raises(ConfigError, match=msg):
            LinkSpec.from_params({"link": bad}, 3)


def test_the_ground_stations_uplink_end_composes_what_each_endpoint_delivered():
    """GroundStationUplink: the view holds each endpoint's newest delivered sample (vehicle
    i's cable state, the payload's fields and stamp), the message's own step and stamp, and
    t_sample from the payload sample; before the first delivery, the first sample sent."""
    import numpy as np
    from sanm_common.link import GroundStationUplink, LinkSpec
    n = 2
    spec = LinkSpec.from_params({"link": {"uplink": {"latency": [0.0, 0.0025, 0.005]}}}, n)
    end = GroundStationUplink(spec, n, 0.0025)

    def msg(k):
        return {"x0": np.full(3, float(k)), "quat0": np.array([0, 0, 0, 1.0]), "v0": np.zeros(3),
                "W0": np.zeros(3), "q": np.array([[k, 0, -1.0], [k, 1.0, -1.0]]), "w": np.zeros((2, 3)),
                "sec": 0, "nsec": int(k * 2.5e6), "step": k}
    views = [end.view(msg(k), k) for k in range(4)]
    v, t = views[3]
    assert v["step"] == 3 and v["nsec"] == int(3 * 2.5e6)        # this step's own stamp
    assert v["q"][0, 0] == 3 and v["q"][1, 0] == 2               # vehicle 1 at once, vehicle 2 one period late
    assert v["x0"][0] == 1 and t == 1 * 2.5e-3                   # the payload two periods late
    assert views[0][0]["x0"][0] == 0 and views[1][1] == 0.0       # before: the first sample
    np.testing.assert_allclose(end.ages(3), [0.0, 0.0025, 0.005])


def test_an_aligned_uplink_view_takes_each_cable_sample_of_the_payload_samples_instant():
    """GroundStationUplink(keep > 0), ground_station.align: with the payload sample two
    periods late, each vehicle's cable sample is the one sent with it (not the fresher one
    the unaligned view holds); a cable sample lost at that instant gives its newest older
    one (Channel.sample_at)."""
    from sanm_common.link import GroundStationUplink, LinkSpec
    n = 2
    spec = LinkSpec.from_params({"link": {"uplink": {"latency": [0.0, 0.0025, 0.005]}}}, n)
    plain, aligned = GroundStationUplink(spec, n, 0.0025), GroundStationUplink(spec, n, 0.0025, keep=6)

    def msg(k):
        return {"x0": np.full(3, float(k)), "quat0": np.array([0, 0, 0, 1.0]), "v0": np.zeros(3),
                "W0": np.zeros(3), "q": np.array([[k, 0, -1.0], [k, 1.0, -1.0]]), "w": np.zeros((2, 3)),
                "sec": 0, "nsec": int(k * 2.5e6), "step": k}
    for k in range(5):
        (vp, tp), (va, ta) = plain.view(msg(k), k), aligned.view(msg(k), k)
    assert tp == ta == 2 * 2.5e-3 and va["x0"][0] == vp["x0"][0] == 2
    assert vp["q"][:, 0].tolist() == [4, 3]          # the newest of each endpoint
    assert va["q"][:, 0].tolist() == [2, 2]          # the payload sample's instant
    ch = Channel(ChannelSpec.from_dict({"latency": 0.0}, 1, "u"), 1, keep=3)
    for k, lost in ((0, False), (1, True), (2, False)):
        if not lost:
            ch.send(0, k, float(k))
        ch.poll(float(k))
    assert ch.sample_at(0, 1.0) == 0 and ch.sample_at(0, 2.0) == 2 and ch.sample_at(0, -1.0) == 0


def test_a_receiving_end_in_real_time_takes_what_is_due_by_its_nearest_tick():
    """ReceivingEnd with slack (real time): a sample due within half a period of a tick is
    taken at that tick, not one tick later (a latency of whole periods stays whole)."""
    from sanm_common.link import LinkSpec, ReceivingEnd
    spec = LinkSpec.from_params({"link": {"downlink": {"latency": 0.005}}}, 1)
    exact = ReceivingEnd(spec.channel("downlink"), None, 0.0)
    near = ReceivingEnd(spec.channel("downlink"), None, 0.00125)
    for e in (exact, near):
        e.send(0, "s", -0.01)           # (due at -0.005: held from the first take)
        e.send(0, "a", 0.0)             # due at 0.005
    assert exact.take(0, 0.00499) == "s" and near.take(0, 0.00499) == "a"
    assert exact.take(0, 0.005) == "a"
