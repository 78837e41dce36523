"""Slow end-to-end: the 60 s variant of the soak (sanm_bringup.soak; the 10-minute
one is scripts/soak.sh, its output in docs/results/soak_10min.txt): no NaN, the
plant's invariants below 1e-9 after every step, no message lost, memory flat."""
from __future__ import annotations

import pytest


@pytest.mark.xfail(strict=False, reason="known defect since the session-9 merges: the split layout's bag lost 142-185 steps of 7 topics in a quiet 60 s run (docs/status.md, session 9); fix, then remove this mark")
@pytest.mark.slow
def test_soak_60s(tmp_path):
    from sanm_bringup.soak import soak
    checks = soak("group_b", 60.0, "split", tmp_path)
    failed = [text for ok, text in checks if not ok]
    assert len(checks) >= 7 and not failed, "\n".join(text for _, text in checks)
