"""Disturbance library: paper formulas, signal types, noise, config errors."""
import numpy as np
import pytest

from cable_sim.disturbances import Disturbances, DisturbanceModel
from sanm_common.errors import ConfigError

TS = np.array([0.0, 0.37, 1.0, 4.99, 5.0, 5.5, 12.3, 47.0, 99.9])


def test_group_b_matches_printed_formula():
    m = DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_b"}}, 3)
    for t in TS:
        want = np.array([15 * np.sin(np.sin(0.02 * t) * t) + np.cos(0.5 * t),
                         15 * np.sin(np.cos(0.04 * t + np.pi) * t) + 5 * np.cos(0.5 * t),
                         -25 * np.sin(1.5 * t) + np.cos(0.5 * t)])
        d = m.evaluate(t)
        np.testing.assert_allclose(d.payload_force, want, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(d.payload_moment, 0.0)
        np.testing.assert_array_equal(d.quad_force, np.zeros((3, 3)))


def test_group_c_matches_printed_formula():
    m = DisturbanceModel.from_dict({"payload_moment": {"type": "paper_group_c"}}, 2)
    for t in TS:
        want = np.array([10 * np.sin(t - 5) if t >= 5 else 0.0, 0.0, 0.0])
        np.testing.assert_allclose(m.evaluate(t).payload_moment, want, rtol=0, atol=1e-12)
    assert m.evaluate(4.999).payload_moment[0] == 0.0


def test_paper_groups_only_on_their_channel():
    with pytest.raises(ConfigError, match="disturbances.quad_force.type"):
        DisturbanceModel.from_dict({"quad_force": {"type": "paper_group_b"}}, 3)
    with pytest.raises(ConfigError, match="disturbances.payload_force.type"):
        DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_c"}}, 3)


def test_constant_step_sinusoid_and_channels():
    cfg = {
        "payload_force": {"type": "constant", "value": [1, 2, 3]},
        "payload_moment": {"type": "step", "value": [0.5, 0, -0.5], "t_start": 2.0},
        "quad_force": {"type": "sinusoid", "amplitude": [1, 0, 2], "frequency_hz": [0.5, 1, 2],
                       "phase": [0.1, 0, 0.3], "offset": [0, 1, 0], "t_start": 1.0},
        "quad_moment": {"type": "constant", "value": [0.01, 0.02, 0.03]},
        "phi_x": {"type": "constant", "value": [0.1, 0, 0]},
        "phi_r": {"type": "none"},
    }
    m = DisturbanceModel.from_dict(cfg, 4)
    assert not m.is_zero
    for t in (0.0, 0.5, 1.0, 1.7, 2.0, 3.3):
        d = m.evaluate(t)
        assert isinstance(d, Disturbances)
        np.testing.assert_array_equal(d.payload_force, [1, 2, 3])
        np.testing.assert_array_equal(d.payload_moment, [0.5, 0, -0.5] if t >= 2 else [0, 0, 0])
        s = (np.array([0, 1, 0]) + np.array([1, 0, 2])
             * np.sin(2 * np.pi * np.array([0.5, 1, 2]) * (t - 1.0) + np.array([0.1, 0, 0.3])))
        want = s if t >= 1.0 else np.zeros(3)
        assert d.quad_force.shape == (4, 3)
        np.testing.assert_allclose(d.quad_force, np.tile(want, (4, 1)), atol=1e-14)
        np.testing.assert_array_equal(d.quad_moment, np.tile([0.01, 0.02, 0.03], (4, 1)))
        np.testing.assert_array_equal(d.phi_x, [0.1, 0, 0])
        np.testing.assert_array_equal(d.phi_r, 0.0)


def test_missing_section_is_none():
    for cfg in (None, {}):
        m = DisturbanceModel.from_dict(cfg, 3)
        assert m.is_zero
        d = m.evaluate(1.0)
        np.testing.assert_array_equal(d.quad_moment, np.zeros((3, 3)))


@pytest.mark.parametrize("comps", [
    [{"type": "constant", "value": [1, 0, 0]}, {"type": "paper_group_b"}],
    {"bias": {"type": "constant", "value": [1, 0, 0]}, "paper": {"type": "paper_group_b"}},
])
def test_components_are_summed(comps):
    both = DisturbanceModel.from_dict({"payload_force": {"components": comps}}, 1)
    gb = DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_b"}}, 1)
    for t in TS:
        np.testing.assert_allclose(both.evaluate(t).payload_force,
                                   gb.evaluate(t).payload_force + [1, 0, 0], atol=1e-13)


def test_tables_match_evaluate():
    m = DisturbanceModel.from_dict({
        "payload_force": {"type": "paper_group_b"},
        "quad_force": {"type": "noise", "std": [1, 2, 3], "bandwidth_hz": 2.0, "seed": 3}}, 3)
    tabs = m.tables(TS)
    for k, t in enumerate(TS):
        d = m.evaluate(t)
        np.testing.assert_array_equal(tabs[0][k], d.payload_force)
        # noise over a batch of stage times uses the angle-addition form
        # (disturbances._noise): equal to rounding, not bit for bit
        np.testing.assert_allclose(tabs[2][k], d.quad_force, rtol=0, atol=1e-12)


NOISE = {"type": "noise", "std": [0.5, 1.0, 2.0], "bandwidth_hz": 3.0, "seed": 42}


def _noise(cfg=NOISE, channel="payload_force", n=1):
    return DisturbanceModel.from_dict({channel: dict(cfg)}, n)


def test_noise_is_deterministic_per_seed_and_per_vehicle():
    t = np.linspace(0.0, 20.0, 2001)
    a = _noise().tables(t)[0]
    b = _noise().tables(t)[0]
    np.testing.assert_array_equal(a, b)
    c = _noise(NOISE | {"seed": 43}).tables(t)[0]
    assert np.max(np.abs(a - c)) > 0.1
    quads = _noise(channel="quad_force", n=3).tables(t)[2]
    for i in range(3):                      # vehicle i uses seed + i
        np.testing.assert_array_equal(quads[:, i], _noise(NOISE | {"seed": 42 + i}).tables(t)[0])


def test_noise_std_and_band_limit():
    B = NOISE["bandwidth_hz"]
    fs = 40.0 * B
    t = np.arange(0.0, 2000.0 / B, 1.0 / fs)
    x = _noise().tables(t)[0]
    np.testing.assert_allclose(np.std(x, axis=0), NOISE["std"], rtol=0.1)
    # spectrum: (almost) no power above the bandwidth
    win = np.hanning(t.size)[:, None]
    P = np.abs(np.fft.rfft((x - x.mean(axis=0)) * win, axis=0)) ** 2
    freq = np.fft.rfftfreq(t.size, 1.0 / fs)
    above = P[freq > 1.05 * B].sum(axis=0) / P.sum(axis=0)
    assert np.all(above < 1e-6), above
    # smooth: the derivative obeys the band-limit bound 2 pi B sqrt(2 N) std
    dx = np.diff(x, axis=0) * fs
    bound = 2 * np.pi * B * np.sqrt(2 * 64) * np.array(NOISE["std"])
    assert np.all(np.max(np.abs(dx), axis=0) < bound)
    # ... and in practice it is much tighter (a sum of sines below B)
    assert np.all(np.std(dx, axis=0) < 2 * np.pi * B * np.array(NOISE["std"]))


@pytest.mark.parametrize("cfg,name", [
    ({"payload_force": {"type": "gust"}}, "disturbances.payload_force.type"),
    ({"payload_force": {"value": [1, 2, 3]}}, "disturbances.payload_force.type"),
    ({"payload_force": {"type": "constant"}}, "disturbances.payload_force.value"),
    ({"payload_force": {"type": "constant", "value": [1, 2]}}, "disturbances.payload_force.value"),
    ({"payload_force": {"type": "constant", "value": [1, 2, float("nan")]}},
     "disturbances.payload_force.value"),
    ({"payload_force": {"type": "constant", "value": [1, 2, 3], "gain": 2}},
     "disturbances.payload_force.gain"),
    ({"payload_moment": {"type": "step", "value": [1, 2, 3]}}, "disturbances.payload_moment.t_start"),
    ({"quad_moment": {"type": "sinusoid", "amplitude": [1, 2, 3]}},
     "disturbances.quad_moment.frequency_hz"),
    ({"phi_x": {"type": "noise", "std": [1, 1, 1], "bandwidth_hz": 0.0, "seed": 1}},
     "disturbances.phi_x.bandwidth_hz"),
    ({"phi_x": {"type": "noise", "std": [1, 1, 1], "bandwidth_hz": 1.0}}, "disturbances.phi_x.seed"),
    ({"phi_x": {"type": "noise", "std": [1, 1, 1], "bandwidth_hz": 1.0, "seed": 1.5}},
     "disturbances.phi_x.seed"),
    ({"phi_r": {"type": "noise", "std": [-1, 1, 1], "bandwidth_hz": 1.0, "seed": 1}},
     "disturbances.phi_r.std"),
    ({"wind": {"type": "none"}}, "disturbances.wind"),
    ({"payload_force": {"components": [{"type": "constant", "value": [1, 2, 3]}, {"type": "x"}]}},
     "disturbances.payload_force.components[1].type"),
    ({"payload_force": {"components": {"a": {"type": "step", "value": [1, 2, 3]}}}},
     "disturbances.payload_force.components.a.t_start"),
    ({"payload_force": {"type": "none", "components": []}}, "disturbances.payload_force"),
    ({"payload_force": 3.0}, "disturbances.payload_force"),
])
def test_bad_configs_name_the_key(cfg, name):
    with pytest.raises(ConfigError) as exc:
        DisturbanceModel.from_dict(cfg, 3)
    assert name in str(exc.value)


def test_scale_multiplies_a_channels_signals_and_keeps_the_noise_block_form():
    import numpy as np
    from cable_sim.disturbances import DisturbanceModel
    t = np.linspace(0.0, 12.0, 97)
    base = DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_b"},
                                       "quad_force": {"type": "noise", "std": [0.3, 0.3, 0.3],
                                                      "bandwidth_hz": 2.0, "seed": 11}}, 3)
    twice = DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_b", "scale": 2.0},
                                        "quad_force": {"type": "noise", "std": [0.3, 0.3, 0.3],
                                                       "bandwidth_hz": 2.0, "seed": 11, "scale": -0.5}}, 3)
    a, b = base.tables(t), twice.tables(t)
    np.testing.assert_array_equal(b.payload_force, 2.0 * a.payload_force)
    np.testing.assert_allclose(b.quad_force, -0.5 * a.quad_force, rtol=1e-15)
    tb, off = np.arange(5) * 0.0025, np.array([0.0, 0.00125])
    np.testing.assert_allclose(twice.block_table(tb, off)["quad_force"], -0.5 * base.block_table(tb, off)["quad_force"],
                               rtol=1e-15)
    assert hasattr(twice._sig["quad_force"][0][0], "block")
    same = DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_b", "scale": 1.0}}, 3)
    np.testing.assert_array_equal(same.tables(t).payload_force, a.payload_force)


def test_a_bad_scale_names_the_key():
    import pytest
    from cable_sim.disturbances import DisturbanceModel
    from sanm_common.errors import ConfigError
    with pytest.raises(ConfigError, match=r"disturbances.payload_force.scale must be a finite number"):
        DisturbanceModel.from_dict({"payload_force": {"type": "paper_group_b", "scale": "big"}}, 3)


# ---------------------------------------------------------------- Dryden turbulence
DRYDEN = {"type": "dryden", "sigma": [3.0, 3.0, 1.5], "length": [23.0, 23.0, 3.05], "airspeed": 5.0,
          "gain": [2.0, 2.0, 2.0], "seed": 3}


def test_dryden_has_the_spectrum_and_intensity_it_is_given():
    """Band powers of a long sample against the integral of MIL-HDBK-1797's Dryden PSD
    over the same band (3x bands from 0.03 to 30 V/L), and the standard deviation:
    sigma times the synthesised band's share of the variance (98 %), times the gain."""
    from scipy.integrate import quad
    from scipy.signal import periodogram
    from cable_sim.disturbances import DisturbanceModel, dryden_psd
    m = DisturbanceModel.from_dict({"payload_force": DRYDEN}, 3)
    t = np.arange(0.0, 20000.0, 0.05)
    x = m.tables(t)[0] / 2.0                          # the gust velocity [m/s]
    for a in range(3):
        L, s = DRYDEN["length"][a], DRYDEN["sigma"][a]
        w0 = DRYDEN["airspeed"] / L
        band = quad(lambda w: dryden_psd(w, s, L, 5.0, a), 0.01 * w0, 100 * w0, limit=200)[0]
        assert np.std(x[:, a]) == pytest.approx(np.sqrt(band), rel=0.03), a
        assert band / s ** 2 == pytest.approx(0.98, abs=0.01)
        f, P = periodogram(x[:, a], fs=20.0)
        w, Pw = 2 * np.pi * f, P / (2 * np.pi)
        for lo in w0 * np.array([0.03, 0.1, 0.3, 1.0, 3.0, 10.0]):      # (below Nyquist, 63 rad/s)
            sel = (w >= lo) & (w < 3 * lo)
            got = np.sum(Pw[sel]) * (w[1] - w[0])
            exp = quad(lambda ww: dryden_psd(ww, s, L, 5.0, a), lo, 3 * lo)[0]
            assert got == pytest.approx(exp, rel=0.15), (a, lo)


def test_dryden_psd_integrates_to_sigma_squared():
    from scipy.integrate import quad
    from cable_sim.disturbances import dryden_psd
    for axis in (0, 1, 2):
        v = quad(lambda w: dryden_psd(w, 2.0, 10.0, 4.0, axis), 0, np.inf, limit=400)[0]
        assert v == pytest.approx(4.0, rel=1e-6)


def test_dryden_is_seeded_per_vehicle_and_refuses_bad_values():
    from cable_sim.disturbances import DisturbanceModel
    m = DisturbanceModel.from_dict({"quad_force": DRYDEN}, 3)
    again = DisturbanceModel.from_dict({"quad_force": DRYDEN}, 3)
    t = np.linspace(0.0, 50.0, 501)
    q, q2 = m.tables(t)[2], again.tables(t)[2]
    assert np.array_equal(q, q2)
    assert not np.allclose(q[:, 0], q[:, 1])
    for bad, msg in (({"sigma": [-1.0, 1, 1]}, "dryden needs sigma >= 0"),
                     ({"airspeed": 0.0}, "airspeed > 0"), ({"seed": 1.5}, "seed must be an integer"),
                     ({"wind": 3}, "unknown parameter")):
        with pytest.raises(ConfigError, match=msg):
            DisturbanceModel.from_dict({"payload_force": {**DRYDEN, **bad}}, 3)
