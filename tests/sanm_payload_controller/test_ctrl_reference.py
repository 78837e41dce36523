"""sanm_common.reference: analytic derivatives vs finite differences; paper formulas."""
import numpy as np
import pytest

from sanm_common.errors import ConfigError
from sanm_common.reference import Reference, smoothstep9

from spc_testkit import base_params

TYPES = ["paper_circle", "climbing_circle", "figure_eight", "smooth_box", "hover"]


def _ref(kind):
    d = base_params()["reference"]
    d["type"] = kind
    return Reference.from_dict(d)


@pytest.mark.parametrize("kind", TYPES)
def test_derivatives_match_finite_differences(kind):
    ref = _ref(kind)
    h = 1e-4
    for t in np.linspace(0.05, 31.7, 37):
        a, b, c = ref.evaluate(t - h), ref.evaluate(t), ref.evaluate(t + h)
        for lo, hi in (("x", "v"), ("v", "a"), ("a", "j"), ("j", "s")):
            fd = (c[lo] - a[lo]) / (2 * h)
            scale = 1.0 + np.abs(b[hi]).max()
            np.testing.assert_allclose(fd, b[hi], atol=2e-6 * scale, err_msg=f"{kind} {hi} t={t}")
        # Omega0d = (R^T R')^vee and its derivative
        S = b["R"].T @ (c["R"] - a["R"]) / (2 * h)
        np.testing.assert_allclose([S[2, 1], S[0, 2], S[1, 0]], b["W"], atol=1e-7)
        np.testing.assert_allclose((c["W"] - a["W"]) / (2 * h), b["W_dot"], atol=1e-6)
        np.testing.assert_allclose(b["R"].T @ b["R"], np.eye(3), atol=1e-14)


def test_paper_circle_is_the_printed_one():
    ref = _ref("paper_circle")
    for t in np.linspace(0, 20, 41):
        r = ref.evaluate(t)
        np.testing.assert_allclose(r["x"], [-4 + 4 * np.cos(np.pi * t / 5), 4 * np.sin(np.pi * t / 5), 1],
                                   atol=1e-14)
        v = r["v"]
        e3 = np.array([0, 0, 1.0])
        Rp = np.column_stack([v / np.linalg.norm(v), np.cross(e3, v) / np.linalg.norm(np.cross(e3, v)), e3])
        np.testing.assert_allclose(r["R"], Rp, atol=1e-14)
        np.testing.assert_allclose(r["W"], [0, 0, np.pi / 5], atol=1e-14)
        np.testing.assert_allclose(r["W_dot"], 0, atol=1e-14)


def test_fixed_attitude_and_altitude_change():
    for kind in ("climbing_circle", "figure_eight", "smooth_box"):
        ref = _ref(kind)
        zs = [ref.evaluate(t)["x"][2] for t in np.linspace(0, 30, 301)]
        assert max(zs) - min(zs) > 0.4, kind
        for t in (0.0, 7.3, 19.1):
            r = ref.evaluate(t)
            np.testing.assert_array_equal(r["W"], 0) and np.testing.assert_array_equal(r["W_dot"], 0)
            np.testing.assert_allclose(r["R"], np.eye(3), atol=1e-15)
    r = _ref("climbing_circle").evaluate(100.0)
    assert r["x"][2] == pytest.approx(3.0) and r["v"][2] == 0.0


def test_smooth_box_continuity_and_start_at_rest():
    ref = _ref("smooth_box")
    r0 = ref.evaluate(0.0)
    np.testing.assert_allclose(r0["x"][:2], [-4.0, 0.0])
    np.testing.assert_allclose(r0["v"][:2], 0, atol=1e-15)
    lap = ref.lap
    for tj in [lap, 2 * lap, ref.step, ref.step + ref.edge_time, 3 * ref.step + ref.edge_time]:
        a, b = ref.evaluate(tj - 1e-9), ref.evaluate(tj + 1e-9)
        for key in "xvajs":
            np.testing.assert_allclose(a[key], b[key], atol=1e-5 * (1 + np.abs(a[key]).max()))
    # periodic in the plane after the first lap (whose start has no previous-lap tail)
    for t in np.linspace(lap, 3 * lap, 23):
        np.testing.assert_allclose(ref.evaluate(t + lap)["x"][:2], ref.evaluate(t)["x"][:2], atol=1e-12)
    # the last edge closes the box `overlap` seconds after the lap boundary
    np.testing.assert_allclose(ref.evaluate(lap + ref.overlap)["x"][1], 0.0, atol=1e-12)


def test_smoothstep_properties():
    assert smoothstep9(0.5)[0] == pytest.approx(0.5)
    for end in (0.0, 1.0):
        assert all(v == 0 for v in smoothstep9(end)[1:])


def test_config_errors():
    with pytest.raises(ConfigError, match="reference.type must be one of"):
        Reference.from_dict({"type": "spiral"})
    with pytest.raises(ConfigError, match="missing parameter reference.paper_circle.radius"):
        Reference.from_dict({"type": "paper_circle", "paper_circle": {"centre": [0, 0], "period": 1,
                                                                     "height": 1}})
    with pytest.raises(ConfigError, match="overlap must be <"):
        d = base_params()["reference"]
        d["type"] = "smooth_box"
        d["smooth_box"]["overlap"] = 3.0
        Reference.from_dict(d)
    r = Reference.from_dict({"type": "hover", "params": {"position": [1, 2, 3]}})
    np.testing.assert_array_equal(r.evaluate(5)["x"], [1, 2, 3])


@pytest.mark.parametrize("kind", TYPES)
def test_the_compiled_twin_is_evaluate_bit_for_bit(kind):
    """reference_to (the ROS-free loop's compiled path) gives what Reference.evaluate does,
    to the bit, over three laps of every trajectory (smooth_box: both lap phases; the climb
    before, during and after it); a kind without a twin says so (None)."""
    from sanm_common.reference import reference_to
    ref = _ref(kind)
    c = ref.kernel_constants()
    P, R, W, Wd = np.empty((5, 3)), np.empty((3, 3)), np.empty(3), np.empty(3)
    for k in range(0, 14000, 13):
        t = k * 0.0025
        e = ref.evaluate(t)
        assert reference_to(t, c, P, R, W, Wd) == 0
        for name, got in (("x", P[0]), ("v", P[1]), ("a", P[2]), ("j", P[3]), ("s", P[4]),
                          ("R", R), ("W", W), ("W_dot", Wd)):
            np.testing.assert_array_equal(got, e[name], err_msg=f"{kind} {name} t={t}")
    assert Reference.kernel_constants(ref) is None          # the base class: no twin
