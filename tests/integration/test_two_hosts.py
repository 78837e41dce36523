"""Slow end-to-end: the vehicles and the ground station on two "hosts" joined by
a network only. Two network namespaces joined by one veth pair stand in for two
machines (docs/usage.md, "Two machines"): the vehicles process (plant + attitude
controllers) in one, the ground station (payload + cable controller) and the
recorder in the other, Fast DDS restricted to UDPv4 (FASTDDS_BUILTIN_TRANSPORTS)
so shared memory cannot carry the traffic, discovery opened to the subnet.

* multicast discovery (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET): a short Group A
  lockstep run completes and its bag's data equal the single-host run's;
* with the veth link down the same run cannot start (the plant's start-up
  timeout): nothing but the link carried it;
* a Fast DDS discovery server on the ground side (``fastdds discovery``,
  ROS_DISCOVERY_SERVER) with multicast routes removed: the run completes too.

Skips with the reason where namespaces cannot be made (not root, no ``ip``)."""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from tests.integration.test_layouts import PER_RUN_TOPICS, WALL_CLOCK_TOPICS, canonical

DURATION = 0.25          # [s] simulated
SUBNET = 214             # 10.<SUBNET>.<k>.0/24, k per test


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)


class TwoHosts:
    """Namespaces ``<tag>_v`` (vehicles) and ``<tag>_g`` (ground), one veth pair,
    10.<SUBNET>.<k>.1 / .2; multicast routed over the link unless ``multicast=False``."""

    def __init__(self, k: int, multicast: bool = True):
        self.tag = f"sanm{os.getpid() % 10000}k{k}"
        self.v, self.g = f"{self.tag}_v", f"{self.tag}_g"
        self.ip_v, self.ip_g = f"10.{SUBNET}.{k}.1", f"10.{SUBNET}.{k}.2"
        self.dev_v, self.dev_g = f"{self.tag}v", f"{self.tag}g"
        steps = [("netns", "add", self.v), ("netns", "add", self.g),
                 ("link", "add", self.dev_v, "type", "veth", "peer", "name", self.dev_g),
                 ("link", "set", self.dev_v, "netns", self.v), ("link", "set", self.dev_g, "netns", self.g)]
        for ns, dev, ip in ((self.v, self.dev_v, self.ip_v), (self.g, self.dev_g, self.ip_g)):
            steps += [("-n", ns, "addr", "add", f"{ip}/24", "dev", dev), ("-n", ns, "link", "set", "lo", "up"),
                      ("-n", ns, "link", "set", dev, "up")]
            if multicast:
                steps.append(("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev))
        for s in steps:
            r = _ip(*s)
            if r.returncode != 0:
                self.close()
                raise RuntimeError(f"ip {' '.join(s)}: {r.stderr.strip()}")

    def link(self, up: bool) -> None:
        _ip("-n", self.v, "link", "set", self.dev_v, "up" if up else "down")

    def prefix(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]

    def close(self) -> None:
        for ns in (self.v, self.g):
            _ip("netns", "del", ns)        # (the veth pair goes with its namespace)


def _namespaces_or_skip() -> None:
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (iproute2): network namespaces unavailable")
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    probe = f"sanmprobe{os.getpid()}"
    r = _ip("netns", "add", probe)
    if r.returncode != 0:
        pytest.skip(f"cannot create a network namespace: {r.stderr.strip()}")
    _ip("netns", "del", probe)


def _run_two_hosts(tmp: Path, hosts: TwoHosts, env_extra: dict, extra: dict, timeout: float = 240.0,
                   discovery_server: bool = False, recorder_wait: float = 30.0):
    """The split layout's three processes on the two namespaces; returns
    (the vehicles process's exit code, its log, the bag path)."""
    from sanm_bringup.orchestration.domain import DomainLease
    from sanm_bringup.orchestration.graph import ProcessGraph
    from sanm_bringup.orchestration.run import node_commands

    bag = tmp / "bag"
    procs = {p.name: p for p in node_commands("group_a", "baseline", bag, extra=extra, layout="split")}
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", **env_extra)
    lease = DomainLease()
    ground = ProcessGraph(tmp / "logs_ground", domain=lease, env=env, prefix=hosts.prefix(hosts.g))
    vehicles = ProcessGraph(tmp / "logs_vehicles", domain=lease, env=env, prefix=hosts.prefix(hosts.v))
    try:
        if discovery_server:
            ground.popen(["fastdds", "discovery", "-i", "0", "-l", hosts.ip_g, "-p", "11811"], "discovery_server")
            time.sleep(1.0)
        started = {}
        for name, graph in (("recorder", ground), ("ground_station", ground), ("vehicles", vehicles)):
            p = procs[name]
            started[name] = graph.run(p.package, p.executable, ros_args=p.ros_args, args=p.args, name=name)
        plant, rec = started["vehicles"], started["recorder"]
        t0 = time.monotonic()
        while plant.poll() is None and time.monotonic() - t0 < timeout:
            time.sleep(0.2)
        t1 = time.monotonic()
        while rec.poll() is None and time.monotonic() - t1 < recorder_wait:
            time.sleep(0.2)
        return plant.poll(), plant.output() + "\n----- recorder -----\n" + rec.output(), bag
    finally:
        vehicles.close()
        ground.close()
        lease.release()


def _data(bag: Path) -> dict:
    return {t: v for t, v in canonical(bag).items() if t not in WALL_CLOCK_TOPICS | PER_RUN_TOPICS}


@pytest.fixture(scope="module")
def single_host(tmp_path_factory):
    from sanm_bringup.orchestration.run import run_scenario
    tmp = tmp_path_factory.mktemp("one_host")
    res = run_scenario("group_a", "baseline", tmp / "bag", tmp / "logs", layout="split",
                       extra={"sim.duration": DURATION}, timeout=300.0)
    assert res.ok, res.message
    return _data(res.bag)


@pytest.mark.slow
def test_vehicles_and_ground_station_on_two_hosts_over_udp(tmp_path, single_host):
    _namespaces_or_skip()
    hosts = TwoHosts(1)
    try:
        code, log, bag = _run_two_hosts(tmp_path, hosts, {}, {"sim.duration": DURATION})
    finally:
        hosts.close()
    assert code == 0, log[-3000:]
    assert "completed 100 steps" in log, log[-3000:]
    assert _data(bag) == single_host        # every data topic, byte for byte


@pytest.mark.slow
def test_with_the_link_down_the_run_cannot_start(tmp_path):
    """Nothing but the veth link carries the graph (no shared memory, no loopback)."""
    _namespaces_or_skip()
    hosts = TwoHosts(2)
    try:
        hosts.link(up=False)
        code, log, _bag = _run_two_hosts(tmp_path, hosts, {}, {"sim.duration": DURATION,
                                                               "sim.startup_timeout": 15.0}, timeout=90.0,
                                         recorder_wait=2.0)   # (it waits for a graph it never saw)
    finally:
        hosts.close()
    assert code == 1, log[-3000:]
    assert "graph incomplete after 15.0 s: 0 of 3 subscribers of /system_state" in log, log[-3000:]


@pytest.mark.slow
def test_two_hosts_with_a_discovery_server_and_no_multicast(tmp_path, single_host):
    _namespaces_or_skip()
    if shutil.which("fastdds") is None:
        pytest.skip("no `fastdds` tool (Fast DDS discovery server) on PATH")
    hosts = TwoHosts(3, multicast=False)
    try:
        code, log, bag = _run_two_hosts(tmp_path, hosts, {"ROS_DISCOVERY_SERVER": f"{hosts.ip_g}:11811"},
                                        {"sim.duration": DURATION}, discovery_server=True)
    finally:
        hosts.close()
    assert code == 0, log[-3000:]
    assert _data(bag) == single_host
