"""How every executable of the project spins its node(s).

The drive loop: rclpy's ``EventsExecutor`` (rclpy.experimental, in the Jazzy
7.1.6 wheel) costs a fraction of the ``SingleThreadedExecutor``'s
per-callback overhead. Its ``spin()``, and ``spin_until_future_complete``
without a timeout, never run events that arrive from other threads here
(nothing crosses processes, timers never fire); with a finite timeout they
do. ``spin_until_future_complete(never, timeout_sec=period)`` in a loop is
also cheaper per event than a ``spin_once`` loop (measured: 0.25 against
0.31 ms per lockstep step of the bare graph in one process), so that is the
loop, with the stop condition and the signal flag checked every ``period``.
``SANM_EXECUTOR=single`` switches to the SingleThreadedExecutor (spin_once).

One process may hold several nodes (a composed deployment:
:mod:`sanm_bringup.orchestration.container`); they share one executor. A node takes part
in the end of a run through two optional methods:

* ``finished() -> bool``: the node has done its job (the plant: the run
  ended and its final status had time to go out; the recorder: the bag
  saw the end of the run and went quiet). Nodes without it (the
  controllers) serve until the process ends.
* ``close() -> int | None``: called once after spinning, before the node is
  destroyed (the recorder closes its bag); returns the node's exit code.

* ``leave(why)``: called once when the process leaves before its nodes
  finished (``why``: ``stopped by signal SIGTERM``, ``its launcher (pid N)
  is gone``, an error's one line), before ``close``: the plant ends the run
  FAILED with that reason and says so on /run_status.

The process ends when every node that has ``finished`` says so, on
SIGINT/SIGTERM (which only raise a flag: no callback runs on an invalidated
context), when its launcher is gone, or on external shutdown; then ``close``
runs for every node, whatever happened, and each node's beacon says that it
leaves and why (:func:`sanm_common.liveliness.leave`: the others notice a
departure at once, a crash by its lost liveliness). Why the process leaves
is :func:`departing` from then on (:class:`sanm_common.run_end.RunEnd` reads
it: a node that leaves before its run ended exits 1).

However busy the executor is, a signal or the launcher's end stops the spin
within one callback: rclpy's EventsExecutor runs queued events past its
``timeout_sec`` for as long as the queue is not empty (a lockstep graph in
one process keeps it so), so a thread (:class:`_Waker`) woken by the signal
(``signal.set_wakeup_fd``) or by the launcher's exit (a pidfd) completes the
future the spin waits for.

Garbage collection: after the nodes are built, every object alive is moved
out of the collector's reach (``gc.freeze``): a full collection over the
import-heavy heap (numpy, numba, rclpy) otherwise stalls a step for tens of
ms now and then.
"""
from __future__ import annotations

import gc
import os
import select
import signal
import sys
import threading
import time
from typing import Callable, Iterable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException

#: [s] longest time between two looks at the stop condition / the signal flag
PERIOD = 0.05


def make_executor(context=None):
    kind = os.environ.get("SANM_EXECUTOR", "events")
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


#: environment variable: the PID of the process that started this one
#: (sanm_bringup.orchestration.graph.ProcessGraph sets it). When that process is gone - killed
#: before it could stop its graph - the drive loop ends as on SIGTERM, so the node
#: winds down (the recorder closes its bag) instead of running on as an orphan.
LAUNCHER_ENV = "SANM_LAUNCHER_PID"


def launcher_gone() -> bool:
    """True when ``$SANM_LAUNCHER_PID`` names a process that no longer exists."""
    pid = os.environ.get(LAUNCHER_ENV)
    if not pid:
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except (PermissionError, ValueError, OverflowError):
        return False
    return False


class _Wakes:
    """The futures the drive loops of this process spin on: completing them
    (from any thread) ends each loop's current spin at once, however busy its
    executor is (module docstring)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._futures: set = set()

    def new(self):
        from rclpy.task import Future
        f = Future()
        with self._lock:
            self._futures.add(f)
        return f

    def drop(self, f) -> None:
        with self._lock:
            self._futures.discard(f)

    def __call__(self) -> None:
        with self._lock:
            futures = list(self._futures)
        for f in futures:
            if not f.done():
                f.set_result(None)


#: wake every drive loop of this process (InProcessGraph.close, the waker thread)
wake_all = _Wakes()


class _Waker(threading.Thread):
    """Blocks on the signal wakeup pipe and on the launcher's pidfd; records what
    woke it and ends the drive loops' spins (:data:`wake_all`). Also runs the
    teardown guard's hard exit, which the main thread cannot run while it is
    stuck in a C call."""

    def __init__(self) -> None:
        super().__init__(name="sanm-waker", daemon=True)
        self.r, w = os.pipe()
        os.set_blocking(w, False)
        self.w = w
        self.pidfd = None
        pid = os.environ.get(LAUNCHER_ENV)
        if pid:
            try:
                self.pidfd = os.pidfd_open(int(pid))
            except ProcessLookupError:
                _launcher_lost.append(int(pid))
            except (OSError, ValueError, OverflowError, AttributeError):
                pass           # (no pidfd here: the drive loop polls launcher_gone())
        self.on_signal: Callable[[int], None] | None = None

    def run(self) -> None:
        poll = select.poll()
        poll.register(self.r, select.POLLIN)
        if self.pidfd is not None:
            poll.register(self.pidfd, select.POLLIN)
        while True:
            for fd, _ev in poll.poll():
                if fd == self.r:
                    for signum in os.read(self.r, 64):
                        _signalled.append(signum)
                        if self.on_signal is not None:
                            self.on_signal(signum)
                else:
                    poll.unregister(fd)
                    _launcher_lost.append(int(os.environ[LAUNCHER_ENV]))
            wake_all()


_waker: _Waker | None = None
_launcher_lost: list[int] = []
_exit_request: list[tuple[str, int]] = []


def request_exit(why: str, code: int = 1) -> None:
    """End the drive loops of this process with ``why`` (a node that must leave,
    e.g. its role is taken by another process: :mod:`sanm_common.liveliness`)."""
    _exit_request.append((why, code))
    wake_all()


def interrupted() -> str | None:
    """Why this process must stop now, or None: a signal, its launcher gone, an
    exit request."""
    if _signalled:
        return f"stopped by signal {_signal_name(_signalled[0])}"
    if _exit_request:
        return _exit_request[0][0]
    if not _launcher_lost and (_waker is None or _waker.pidfd is None) and launcher_gone():
        _launcher_lost.append(int(os.environ[LAUNCHER_ENV]))      # (no pidfd: polled every period)
    if _launcher_lost:
        return f"its launcher (pid {_launcher_lost[0]}) is gone"
    return None


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def drive(executor, stop: Callable[[], bool], period: float = PERIOD,
          ok: Callable[[], bool] = rclpy.ok, nodes: Sequence = ()) -> str | None:
    """Run ``executor`` until ``stop()`` (checked every ``period`` s, returns None),
    a signal, the launcher's end, an exit request (returns :func:`interrupted`'s
    reason), ``not ok()`` (the context's) or external shutdown (returns ``ROS was
    shut down``): the one drive loop of the project (module docstring). Every
    ``period`` the subscriptions of ``nodes`` are swept (:class:`Sweep`)."""
    from rclpy.executors import Executor

    events = not isinstance(executor, Executor)      # EventsExecutor is a C++ object
    sweep = Sweep(nodes) if events else None
    wake = wake_all.new()
    try:
        while True:
            why = interrupted()
            if why is not None:
                return why
            if not ok():
                return "ROS was shut down"
            if stop():
                return None
            if events:
                if wake.done():
                    wake_all.drop(wake)
                    wake = wake_all.new()
                executor.spin_until_future_complete(wake, timeout_sec=period)
                sweep()
            else:
                executor.spin_once(timeout_sec=period)
    except (KeyboardInterrupt, ExternalShutdownException):
        return interrupted() or "ROS was shut down"
    finally:
        wake_all.drop(wake)


class Sweep:
    """The level-triggered safety net under the EventsExecutor.

    The EventsExecutor takes a subscription's messages only when the
    middleware announces them (``on_new_message`` with a count); a message
    whose announcement is lost would sit in the reader's cache for ever, and
    every later one behind it. Once per drive period each subscription of the
    process's nodes is taken from until it is empty, through the
    subscription's own callback (in order: a take is FIFO), as the wait-set
    executors do every time. A message the sweep took first is simply not
    there when the executor comes to its announcement (the take returns
    nothing and it moves on). Most of what a sweep finds is only announced
    and not yet run when the period ended; what it found is counted per topic
    in ``node.swept`` (the recorder logs it at the end). Cost: one empty take
    per subscription and period (a few microseconds)."""

    def __init__(self, nodes: Sequence) -> None:
        self.nodes = nodes          # (a live list: the in-process graph adds nodes to it)

    def __call__(self) -> None:
        from rclpy.exceptions import InvalidHandle

        from .rclpy_internals import deliver, take
        for node in self.nodes:
            for sub in list(node.subscriptions):
                n = 0
                try:
                    while True:
                        info = take(sub)
                        if info is None:
                            break
                        n += 1
                        deliver(sub, info)
                except InvalidHandle:
                    continue            # destroyed meanwhile
                if n:
                    swept = node.__dict__.setdefault("swept", {})
                    swept[sub.topic_name] = swept.get(sub.topic_name, 0) + n


_signalled: list[int] = []


def _on_signal(signum, _frame) -> None:
    _signalled.append(signum)


def signalled() -> bool:
    """True once SIGINT or SIGTERM arrived (the process should wind down)."""
    return bool(_signalled)


def install_signal_handlers() -> None:
    """SIGINT/SIGTERM raise the flag; in the main thread the waker thread is started
    too (the signal's wakeup pipe, the launcher's pidfd)."""
    global _waker
    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    if _waker is None and threading.current_thread() is threading.main_thread():
        _waker = _Waker()
        signal.set_wakeup_fd(_waker.w, warn_on_full_buffer=False)
        _waker.start()


def all_finished(nodes: Sequence) -> bool:
    """True when at least one node can finish and every such node has."""
    enders = [n for n in nodes if hasattr(n, "finished")]
    return bool(enders) and all(n.finished() for n in enders)


def spin(nodes, stop: Callable[[], bool] | None = None, period: float = PERIOD) -> str | None:
    """Spin one node or a list of nodes on one executor until ``stop()``
    (default: :func:`all_finished`; returns None), SIGINT/SIGTERM, the
    launcher's end or external shutdown (returns why: :func:`drive`).

    rclpy must have been initialised with ``signal_handler_options=NO`` (see
    :func:`init`) for SIGINT to reach our handler."""
    nodes = list(nodes) if isinstance(nodes, (list, tuple)) else [nodes]
    stop = stop or (lambda: all_finished(nodes))
    install_signal_handlers()
    ex = make_executor()
    for node in nodes:
        ex.add_node(node)
    try:
        return drive(ex, stop, period, nodes=nodes)
    finally:
        try:
            for node in nodes:
                ex.remove_node(node)
            ex.shutdown(timeout_sec=1.0)
        except Exception:
            pass


def init(args=None) -> None:
    """``rclpy.init`` without rclpy's own SIGINT handler (ours ends the spin)."""
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


#: environment variable: SCHED_FIFO priority this process switches to once its
#: nodes are built (unset or 0: the default scheduler)
RT_PRIORITY_ENV = "SANM_RT_PRIORITY"


def apply_rt_priority(prog: str) -> None:
    """Switch every thread of this process (the Python one, DDS's, the executor's)
    to SCHED_FIFO ``$SANM_RT_PRIORITY``, all at the one priority: each then runs to
    its next wait instead of being time-sliced against the other processes
    (docs/performance.md; DDS threads one step above the Python one were slower,
    2.2 against 1.5 ms a step). Done after the nodes are built, not at exec
    (``chrt``): under FIFO a cold start's compiles and imports had a Fast DDS
    thread spinning and starving the machine's kernel workers. Not permitted
    (no root / CAP_SYS_NICE): one line, and the default scheduler."""
    try:
        prio = int(os.environ.get(RT_PRIORITY_ENV, "0") or 0)
    except ValueError:
        print(f"{prog}: {RT_PRIORITY_ENV} must be an integer, got {os.environ[RT_PRIORITY_ENV]!r}; "
              "default scheduler", file=sys.stderr)
        return
    if prio <= 0:
        return
    prio = min(prio, os.sched_get_priority_max(os.SCHED_FIFO))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except OSError as exc:
        print(f"{prog}: SCHED_FIFO {prio} not permitted ({exc.strerror}); default scheduler", file=sys.stderr)
        return
    for t in os.listdir("/proc/self/task"):
        try:
            os.sched_setscheduler(int(t), os.SCHED_FIFO, os.sched_param(prio))
        except OSError:
            pass


#: [s wall] longest a process may take to tear down DDS after its nodes closed (a normal
#: teardown takes 0.1-0.4 s, also with both cores busy)
TEARDOWN_LIMIT = 3.0
#: [s wall] after TEARDOWN_LIMIT, how much longer a teardown stuck in a C call that holds the
#: GIL (where the Python timer cannot fire) may take before faulthandler's thread ends it
GIL_FREE_MARGIN = 0.5
#: [s wall] longest a process may take from the end of its spin to its exit, whatever hangs
LEAVE_LIMIT = TEARDOWN_LIMIT + 7.0


_leave_deadline: list[float] = []    # [s, monotonic] when faulthandler ends a leaving process


def _guard_teardown(prog: str, code: int) -> None:
    """Shutdown never hangs: from here on a second SIGINT/SIGTERM, or TEARDOWN_LIMIT s
    (Fast DDS participant teardown has been seen to spin for minutes), end the process
    at once. What had to be saved (the recorder's bag) was closed before.

    A C call that hangs holding the GIL (rcl_node_fini was seen to, for over 10 s, in
    ``destroy_node``) keeps the Python timer from firing: faulthandler's own thread is
    re-armed to end the process (status 1, every thread's stack printed) GIL_FREE_MARGIN
    s after it, never later than LEAVE_LIMIT from the end of the spin."""
    import faulthandler
    import threading

    left = _leave_deadline[0] - time.monotonic() if _leave_deadline else LEAVE_LIMIT
    faulthandler.dump_traceback_later(max(0.1, min(left, TEARDOWN_LIMIT + GIL_FREE_MARGIN)), exit=True)

    def hard_exit(why: str) -> None:
        print(f"{prog}: {why}; exiting without finishing the ROS teardown", file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(code or 3)

    def on_signal(signum: int) -> None:
        hard_exit("interrupted again during shutdown" if signum == signal.SIGINT else "terminated during shutdown")

    signal.signal(signal.SIGINT, lambda signum, _f: on_signal(signum))
    signal.signal(signal.SIGTERM, lambda signum, _f: on_signal(signum))
    if _waker is not None:          # (the main thread may be stuck in a C call: the waker thread is not)
        _waker.on_signal = on_signal
    t = threading.Timer(TEARDOWN_LIMIT, hard_exit, (f"shutdown took longer than {TEARDOWN_LIMIT:.0f} s",))
    t.daemon = True
    t.start()


def init_error(exc: BaseException) -> str:
    """One line for rclpy.init's failure (rcl's messages run over several lines and
    name C sources)."""
    text = " ".join(str(exc).split())
    for cut in (", at /", " at /"):
        if cut in text:
            text = text.split(cut)[0]
    return f"cannot start ROS with these arguments: {text[:300]}"


def settle_heap() -> None:
    """Collect once, then freeze what is alive (module docstring)."""
    gc.collect()
    gc.freeze()


_departing: list[str] = []


def departing() -> str | None:
    """Why this process leaves before its nodes finished (:func:`run_nodes`), or None."""
    return _departing[0] if _departing else None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or "(no message)"
    return f"{type(exc).__name__}: {text[:300]}"


def run_nodes(factories: Iterable[Callable[[], object]], prog: str) -> int:
    """The ``main()`` of every executable: init, build the node(s) (a
    ConfigError is one line on stderr and exit code 2), spin until they are
    finished, a signal, the launcher's end or an error (one line, never a
    traceback); then ``leave(why)`` and ``close()`` each node (the highest exit
    code a ``close`` returns is the process's), say on each beacon that it
    leaves, destroy them and shut down - whatever happened."""
    import faulthandler

    from . import liveliness, rclpy_internals
    from .errors import ConfigError, os_error_line

    # SIGUSR1 prints every thread's Python stack to stderr (the node's log), even when the
    # main thread is stuck in a C call: how a hang is looked at
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    if not rclpy.ok():       # (a caller may have initialised already, e.g. to read parameters)
        try:
            init()
        except Exception as exc:   # rcl's RCLError: a --params-file missing or not YAML, bad --ros-args
            print(f"{prog}: {init_error(exc)}", file=sys.stderr)
            return 2
    nodes: list = []
    code = 0
    why = None
    try:
        try:
            rclpy_internals.check_version()     # another rclpy: one line here, not a failure later
            for factory in factories:
                nodes.append(factory())
        except ConfigError as exc:
            print(f"{prog}: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:               # e.g. the recorder's bag on a read-only or full disk
            print(f"{prog}: cannot start: {os_error_line(exc)}", file=sys.stderr)
            return 1
        settle_heap()
        apply_rt_priority(prog)
        try:
            why = spin(nodes)
        except Exception as exc:            # a callback raised: one line, and every node still closes
            why = f"error: {_one_line(exc)}"
    finally:
        # a GIL-free backstop behind the teardown guard below (a Python timer cannot fire
        # while the main thread holds the GIL in a stuck C call): faulthandler's own thread
        # prints every thread's stack and exits 1 if leaving takes longer than LEAVE_LIMIT
        faulthandler.dump_traceback_later(LEAVE_LIMIT, exit=True)
        _leave_deadline[:] = [time.monotonic() + LEAVE_LIMIT]
        if why is not None:
            _departing.append(why)
            # a refusal's own code; an error's 1; a signal or the launcher's end: as the nodes
            # say (a node that served a run that had not ended exits 1: RunEnd, the plant)
            code = (_exit_request[0][1] if _exit_request and why == _exit_request[0][0]
                    else 1 if why.startswith("error: ") else 0)
            print(f"{prog}: {why}; leaving", file=sys.stderr, flush=True)
            for node in nodes:
                try:
                    if hasattr(node, "leave"):
                        node.leave(why)
                except Exception as exc:
                    print(f"{prog}: {node.get_name()} could not say why it leaves: {_one_line(exc)}",
                          file=sys.stderr)
        for node in nodes:
            try:
                if hasattr(node, "close"):
                    code = max(code, int(node.close() or 0))
            except Exception as exc:   # one line, and the other nodes still close
                print(f"{prog}: closing {node.get_name()} failed: {_one_line(exc)}", file=sys.stderr)
                code = max(code, 1)
        for node in nodes:
            try:
                liveliness.leave(node, why or "finished")
            except Exception:
                pass
        _guard_teardown(prog, code)
        for node in nodes:
            try:
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    return code


def run(factory: Callable[[], object], prog: str) -> int:
    """:func:`run_nodes` for one node."""
    return run_nodes([factory], prog)
