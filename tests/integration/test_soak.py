"""Slow end-to-end: the 60 s variant of the soak (sanm_bringup.orchestration.soak; the 10-minute
one is scripts/soak.sh, its output in docs/results/soak_10min.txt): no NaN, the
plant's invariants below 1e-9 after every step, no message lost, memory flat."""
from __future__ import annotations

import pytest


@pytest.mark.slow
def test_soak_60s(tmp_path):
    from sanm_bringup.orchestration.soak import soak
    checks = soak("group_b", 60.0, "split", tmp_path)
    failed = [text for ok, text in checks if not ok]
    assert len(checks) >= 7 and not failed, "\n".join(text for _, text in checks)
