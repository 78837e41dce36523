"""How every executable of the project spins.

rclpy's ``EventsExecutor`` (rclpy.experimental, in the Jazzy 7.1.6 wheel)
costs a fraction of the ``SingleThreadedExecutor``'s per-callback overhead.
Measured here: its ``spin()`` delivered nothing between processes, while a
``spin_once`` loop works (0.41 ms per cross-process round trip against
0.72 ms with SingleThreadedExecutor), so we always spin in a ``spin_once``
loop. ``SANM_EXECUTOR=single`` switches back to the SingleThreadedExecutor.
SIGINT and SIGTERM only raise a flag that ends the loop: no callback runs on
an invalidated context, and the caller's ``finally`` (closing a bag,
destroying the node, ``rclpy.try_shutdown()``) does the rest.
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


_signalled = []


def _on_signal(signum, _frame) -> None:
    _signalled.append(signum)


def signalled() -> bool:
    """True once SIGINT or SIGTERM arrived (the process should wind down)."""
    return bool(_signalled)


def spin(node, stop: Callable[[], bool] = lambda: False, period: float = 0.1) -> None:
    """Spin ``node`` until ``stop()``, SIGINT/SIGTERM, or external shutdown.

    rclpy must have been initialised with ``signal_handler_options=NO`` (see
    :func:`init`) for SIGINT to reach our handler."""
    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    ex = make_executor()
    ex.add_node(node)
    try:
        while rclpy.ok() and not stop() and not _signalled:
            ex.spin_once(timeout_sec=period)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            ex.remove_node(node)
            ex.shutdown(timeout_sec=1.0)
        except Exception:
            pass


def init(args=None) -> None:
    """``rclpy.init`` without rclpy's own SIGINT handler (ours ends the spin)."""
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


def run(factory: Callable[[], object], prog: str,
        stop: Callable[[object], bool] = lambda node: False,
        finish: Callable[[object], int] = lambda node: 0) -> int:
    """The ``main()`` of every executable: init, build the node (a
    ConfigError is one line on stderr and exit code 2), spin until
    ``stop(node)`` or a signal, then ``finish(node)`` (its return value is the
    exit code), destroy the node and shut down - whatever happened."""
    import sys

    from .errors import ConfigError

    init()
    try:
        node = factory()
    except ConfigError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        spin(node, stop=lambda: stop(node))
        return finish(node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
