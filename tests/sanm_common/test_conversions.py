import numpy as np

from sanm_common import conversions as cv
from sanm_common.so3 import expm_so3


def test_state_roundtrip_through_message():
    rng = np.random.default_rng(3)
    n = 4
    q = rng.normal(size=(n, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    s = {"t": 12.3425, "step": 4937, "x0": rng.normal(size=3), "v0": rng.normal(size=3),
         "R0": expm_so3(rng.normal(size=3)), "W0": rng.normal(size=3), "q": q,
         "w": rng.normal(size=(n, 3)), "T": rng.normal(size=n), "xq": rng.normal(size=(n, 3)),
         "vq": rng.normal(size=(n, 3)), "R": np.array([expm_so3(rng.normal(size=3)) for _ in range(n)]),
         "W": rng.normal(size=(n, 3))}
    back = cv.state_from_msg(cv.state_to_msg(s))
    assert back["step"] == s["step"] and abs(back["t"] - s["t"]) < 1e-9
    for k in ("x0", "v0", "W0", "q", "w", "T", "xq", "vq", "W"):
        np.testing.assert_array_equal(back[k], s[k])
    for k in ("R0", "R"):
        np.testing.assert_allclose(back[k], s[k], atol=1e-14)


def test_stamp_exact_on_control_grid():
    for k in (0, 1, 399, 400, 11999, 12000):
        t = k / 400.0
        assert abs(cv.to_sec(cv.stamp(t)) - t) < 1e-12
