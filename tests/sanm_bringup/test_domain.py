"""Private ROS domain leases (sanm_bringup.orchestration.domain)."""
import fcntl

import pytest

from sanm_bringup.orchestration.domain import DomainLease, _released_at, occupied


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


def test_an_id_a_live_participant_holds_is_passed_over(lockdir):
    """A process on the domain without a lease (a leftover node, a `ros2 run` by hand):
    its participant's metatraffic port is bound, and the lease takes another ID."""
    import socket
    d = 20
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("0.0.0.0", 7400 + 250 * d + 10 + 2 * 3))    # participant 3 of domain 20
        assert occupied(d) and not occupied(d + 1)
        with DomainLease(range(d, d + 2)) as lease:
            assert lease.domain_id == d + 1


def test_a_real_node_occupies_its_domain(lockdir):
    import subprocess
    import sys
    import time
    code = ("import rclpy, sys, time; from rclpy.node import Node; rclpy.init(domain_id=21); n = Node('x'); "
            "print('up', flush=True); sys.stdin.read()")
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "up"
        assert occupied(21)
    finally:
        p.stdin.close()
        p.wait(30)
    t0 = time.monotonic()
    while occupied(21) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not occupied(21)
