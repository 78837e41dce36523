"""How every executable of the project spins.

rclpy's ``EventsExecutor`` (rclpy.experimental, in the Jazzy 7.1.6 wheel)
costs a fraction of the ``SingleThreadedExecutor``'s per-callback overhead.
Measured here: its ``spin()`` delivered nothing between processes, while a
``spin_once`` loop works (0.41 ms per cross-process round trip against
0.72 ms with SingleThreadedExecutor), so we always spin in a ``spin_once``
loop. ``SANM_EXECUTOR=single`` switches back to the SingleThreadedExecutor.
SIGTERM is turned into the same clean shutdown as Ctrl-C.
"""
from __future__ import annotations

import os
import signal
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException


def make_executor(context=None):
    kind = os.environ.get("SANM_EXECUTOR", "events")
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def spin(node, stop: Callable[[], bool] = lambda: False, period: float = 0.1) -> None:
    """Spin ``node`` until ``stop()``, Ctrl-C, SIGTERM or external shutdown."""
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    ex = make_executor()
    ex.add_node(node)
    try:
        while rclpy.ok() and not stop():
            ex.spin_once(timeout_sec=period)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            ex.remove_node(node)
            ex.shutdown(timeout_sec=1.0)
        except Exception:
            pass
