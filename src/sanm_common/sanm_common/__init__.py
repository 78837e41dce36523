"""Shared pure-Python pieces of sanm-transport: SO(3)/S² algebra, config
loading, message<->array conversion. Nothing here imports rclpy except
``conversions`` (which needs the message types)."""

import os as _os

# every node is a single-threaded real-time loop: BLAS worker threads (OpenBLAS spins
# them after each call) only burn the cores the other nodes need (measured: a third
# of a core per controller process). A value the user set is kept.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_v, "1")

# DDS discovery stays on this host unless the user opens it (docs/deployment.md):
# a run's graph is not announced to the network by default
_os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def localhost_over_udp(env=None) -> None:
    """LOCALHOST, as this project's processes run it: rmw_fastrtps's own LOCALHOST setup
    (unicast discovery through 127.0.0.1 initial peers, no multicast) over UDPv4 alone,
    from config/fastdds/localhost_udp.xml with the range SYSTEM_DEFAULT. rmw's LOCALHOST
    adds Fast DDS's shared-memory transport, and a process killed while it held the mutex
    of its shared-memory port stalled each process sending to it for 1-3 s (a killed node
    was then noticed late: docs/reliability.md). Kept as rmw sets it up when the user gave
    a Fast DDS profiles file, or SANM_FASTDDS_SHM=1. Processes started from this one (the
    graph's) inherit the setting; one started with another range (``SUBNET`` for two hosts)
    or SANM_FASTDDS_SHM=1 drops the inherited profile (``env``: that process's environment,
    edited in place; default this one's)."""
    env = _os.environ if env is None else env
    ours = env.get(_OURS)
    if ours and env.get(_PROFILES) == ours and (env.get(_RANGE) != "SYSTEM_DEFAULT"
                                                 or env.get("SANM_FASTDDS_SHM") == "1"):
        env.pop(_PROFILES)
        env.pop(_OURS)
        if env.get(_RANGE) == "SYSTEM_DEFAULT":
            env[_RANGE] = "LOCALHOST"
    if (env.get(_RANGE) != "LOCALHOST" or env.get("SANM_FASTDDS_SHM") == "1"
            or env.get(_PROFILES) or env.get("FASTDDS_DEFAULT_PROFILES_FILE")):
        return
    from pathlib import Path
    roots = ([Path(env["SANM_ROOT"])] if env.get("SANM_ROOT") else []) + list(Path(__file__).resolve().parents)
    for root in roots:
        xml = root / "config" / "fastdds" / "localhost_udp.xml"
        if xml.is_file():
            env[_RANGE] = "SYSTEM_DEFAULT"
            env[_PROFILES] = env[_OURS] = str(xml)
            return


_RANGE, _PROFILES, _OURS = "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE", "SANM_FASTDDS_PROFILE"
localhost_over_udp()
