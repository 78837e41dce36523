"""Private ROS domain leases (sanm_bringup.orchestration.domain)."""
import fcntl

import pytest

from sanm_bringup.orchestration.domain import DomainLease, _released_at


@pytest.fixture
def lockdir(tmp_path, monkeypatch):
    monkeypatch.setattr("tempfile.gettempdir", lambda: str(tmp_path))
    return tmp_path


def test_two_live_leases_never_share_an_id(lockdir):
    with DomainLease(range(10, 14)) as a, DomainLease(range(10, 14)) as b:
        assert a.domain_id != b.domain_id


def test_a_released_id_rests_before_it_is_handed_out_again(lockdir):
    """Stale DDS endpoints of a killed run stay for their lease: the next run takes another ID."""
    seen = []
    for _ in range(4):
        with DomainLease(range(10, 14), quarantine_s=60.0) as lease:
            seen.append(lease.domain_id)
    assert sorted(seen) == [10, 11, 12, 13]
    assert _released_at(open(lockdir / f"sanm-ros-domain-{seen[0]}.lock")) > 0


def test_when_every_free_id_is_resting_the_longest_rested_is_taken(lockdir):
    seen = []
    for _ in range(3):
        with DomainLease(range(10, 12), quarantine_s=60.0) as lease:
            seen.append(lease.domain_id)
    assert seen[2] == seen[0] and seen[1] != seen[0]


def test_no_free_id_is_one_clear_error(lockdir):
    with DomainLease(range(10, 11)):
        with pytest.raises(RuntimeError, match="no free ROS domain ID in 10..10"):
            DomainLease(range(10, 11))


def test_a_resting_id_skipped_is_unlocked_for_others(lockdir):
    with DomainLease(range(10, 12), quarantine_s=60.0):
        pass
    with DomainLease(range(10, 12), quarantine_s=60.0) as lease:
        other = 21 - lease.domain_id
        fh = open(lockdir / f"sanm-ros-domain-{other}.lock", "a+")
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)   # raises if the skipped one stayed locked
        fh.close()
