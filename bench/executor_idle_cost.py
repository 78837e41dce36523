#!/usr/bin/env python3
"""What an idle rclpy node costs its process on the EventsExecutor: the drive loop's
period and a periodic timer (docs/performance.md section 8, session 8).

    python bench/executor_idle_cost.py [--seconds S]

One bare node on a private domain, nothing published. For each drive period P
(the loop of sanm_common.ros_spin: spin_until_future_complete with timeout P),
and for a no-op timer of 0, 2, 20 and 100 Hz under a 0.5 s drive period, the
process CPU (user + system, all threads) per second of wall time over S s:

    drive_period_<P>s_cpu: <v> ms/s
    timer_<f>hz_cpu: <v> ms/s
    timer_fire_cpu: <v> us          (100 Hz against 0 Hz, per fire)

A node of the graph pays these every second whatever it steps; at a step of
3.4 ms (n = 12, `processes`) 1 ms/s is 3.4 us of CPU per step and process.
"""
from __future__ import annotations

import argparse
import os
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    a = ap.parse_args()
    from sanm_bringup.orchestration.domain import DomainLease
    lease = DomainLease()
    os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    rclpy.init()
    never = Future()

    def cpu_per_s(node, period: float) -> float:
        ex = EventsExecutor()
        ex.add_node(node)
        ex.spin_until_future_complete(never, timeout_sec=0.5)       # settle
        t0, w0 = time.process_time(), time.monotonic()
        while time.monotonic() - w0 < a.seconds:
            ex.spin_until_future_complete(never, timeout_sec=period)
        c = (time.process_time() - t0) / (time.monotonic() - w0) * 1e3
        ex.remove_node(node)
        ex.shutdown()
        return c

    for period in (0.005, 0.05, 0.5):
        node = Node(f"idle_{int(period * 1000)}ms")
        print(f"drive_period_{period:g}s_cpu: {cpu_per_s(node, period):.2f} ms/s", flush=True)
        node.destroy_node()
    per_hz = {}
    for hz in (0, 2, 20, 100):
        node = Node(f"timer_{hz}hz")
        if hz:
            node.create_timer(1.0 / hz, lambda: None)
        per_hz[hz] = cpu_per_s(node, 0.5)
        print(f"timer_{hz}hz_cpu: {per_hz[hz]:.2f} ms/s", flush=True)
        node.destroy_node()
    print(f"timer_fire_cpu: {(per_hz[100] - per_hz[0]) / 100 * 1e3:.0f} us")
    rclpy.shutdown()
    lease.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
