"""The shipped SANM configuration's margins (issue 20, docs/closed_loop.md §10):
at every linearisation point every oscillatory mode has zeta >= 0.1 and no mode a
positive real part (the mass / inertia drift modes included); the configuration
before issue 20 (stable_v1) fails both, so the test can fail."""
from __future__ import annotations

import pytest

from sanm_bringup.analysis import margins as M


@pytest.mark.slow
@pytest.mark.parametrize("point", M.POINTS, ids=[p[0] for p in M.POINTS])
def test_the_default_overlay_meets_the_margins(point):
    m = M.margin(M.params_at(point, M.config("stable")), point[3])
    assert m.t_div is None
    assert m.min_zeta >= 0.1, (m.min_zeta, m.zeta_mode, m.zeta_parts)
    assert m.max_re <= 0.0, (m.max_re, m.re_mode, m.re_parts)


@pytest.mark.slow
def test_stable_v1_does_not():
    pts = {p[0]: p for p in M.POINTS}
    m = M.margin(M.params_at(pts["B"], M.config("stable_v1")), pts["B"][3])
    assert m.min_zeta < 0.05 and m.max_re > 0.0, (m.min_zeta, m.max_re)      # 0.027, +0.07 1/s
