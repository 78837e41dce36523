"""Run one scenario as a multi-process node graph, as a user's terminals would.

    python -m sanm_bringup.run group_b --controller sanm --bag bags/group_b_sanm

starts (each with ``ros2 run ... --ros-args --params-file ...``) the plant,
the payload controller, the cable controller, one attitude controller per
quadrotor (namespace /quad<i>) and the recorder, on a private ROS domain;
shows progress from /run_status; ends when the plant ends; reaps every
process. Exit code 0 when the run completed, 1 when it failed, 2 on bad
input (one line on stderr).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from sanm_common import topics
from sanm_common.errors import ConfigError

from . import live_process
from .layouts import DEFAULT_RT_PRIORITY, LAYOUTS, Proc, processes, rt_env
from ..common.scenarios import DEFAULT_OVERLAYS, scenario_files, scenario_params

#: the layout of ``run`` and ``demo`` unless --layout says otherwise (the fastest here:
#: docs/performance.md)
DEFAULT_LAYOUT = "composed"


@dataclass
class RunResult:
    scenario: str
    controller: str
    bag: Path
    ok: bool
    message: str
    wall_s: float
    sim_s: float


def _p(name: str, value) -> list[str]:
    if isinstance(value, bool):
        value = "true" if value else "false"
    return ["-p", f"{name}:={value}"]


def controller_sections(controller: str) -> dict:
    """The ``controller`` parameters of a controller label (sanm_common.run_params.label_of:
    ``kind`` or ``kind+cable=<cable plug-in>``): kind, and cable_kind when it names one."""
    from sanm_common.run_params import split_label
    kind, cable = split_label(controller)
    return {"kind": kind, **({"cable_kind": cable} if cable else {})}


def _controller_args(controller: str) -> list[str]:
    return [a for k, v in controller_sections(controller).items() for a in _p(f"controller.{k}", v)]


def controller_arg(value: str) -> str:
    """``--controller``: baseline, sanm or a plug-in (``package.module:Class`` or
    ``path/to/file.py:Class``, optionally ``+cable=<package.module:Class>``); its form checked
    here (loading it is :func:`check_plugins`')."""
    import argparse

    from sanm_common.run_params import check_cable_kind, check_kind, split_label
    kind, cable = split_label(value)
    try:
        check_kind(kind, "--controller")
        if cable:
            check_cable_kind(cable, "--controller (+cable=)")
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def check_plugins(scenario: str, controller: str, extra: dict | None = None, overlays=DEFAULT_OVERLAYS) -> None:
    """Load and probe the controller's plug-ins (sanm_payload_controller.plugins) here, with
    the run's parameters, as its payload (cable) controller will: a plug-in that cannot be
    imported, constructed or called is one ConfigError line before any process starts, not
    a node's exit in the middle of the graph's start-up. Nothing for a built-in controller."""
    from sanm_common.config import _deep_merge
    from sanm_common.run_params import is_plugin, split_label
    kind, cable = split_label(controller)
    if not (is_plugin(kind) or cable):
        return
    from sanm_payload_controller.plugins import cable_controller, payload_controller
    params: dict = {}
    for _source, layer in parameter_layers(scenario, controller, extra, overlays):
        _deep_merge(params, layer)
    if is_plugin(kind):
        payload_controller(params)
    if cable:
        cable_controller(params)


def scenario_args(scenario: str, controller: str, recorder: bool, extra: dict | None = None,
                  overlays=DEFAULT_OVERLAYS) -> tuple[list[str], list[str], int]:
    """(every node's ros args, the plant's extra ones, n) of one run."""
    params = scenario_params(scenario, overlays=overlays)
    n = int(params["plant"]["n"])
    files = []
    for f in scenario_files(scenario, overlays):
        files += ["--params-file", str(f)]
    # the controller: every node is told it (one would do: sanm_common.run_params), so each
    # node's parameters and the bag say it alike
    common = files + _controller_args(controller) + _p("scenario.overlays", ",".join(overlays) or "none")
    for k, v in (extra or {}).items():
        common += _p(k, v)
    # the plant starts stepping once payload + cable controller + recorder subscribe
    # /system_state and every attitude controller its /quad<i>/odom
    plant = _p("sim.min_state_subscribers", 3 if recorder else 2) + _p("sim.wait_for_vehicles", True)
    return common, plant, n


def parameter_layers(scenario: str, controller: str, extra: dict | None = None,
                     overlays=DEFAULT_OVERLAYS) -> list[tuple[str, dict]]:
    """[(source, nested parameters)] of a run, in the order its nodes layer them
    (:func:`scenario_args`): base -> scenario -> overlays (each file, named relative to
    the repository when it is inside it) -> what ``run`` itself sets (``--controller``,
    the overlays' names) -> ``--set`` / ``--duration``."""
    from sanm_common.config import load_params_file, nest

    from ..common.scenarios import repo_root
    root = repo_root().resolve()
    out = []
    for f in scenario_files(scenario, overlays):
        f = Path(f).resolve()
        out.append((str(f.relative_to(root)) if f.is_relative_to(root) else str(f), load_params_file(f)))
    out.append((f"--controller {controller}", {"controller": controller_sections(controller),
                                               "scenario": {"overlays": ",".join(overlays) or "none"}}))
    if extra:
        import yaml
        values = {}
        for k, v in extra.items():
            try:
                values[k] = yaml.safe_load(v) if isinstance(v, str) else v
            except yaml.YAMLError:
                raise ConfigError(f"--set {k}:={v}: the value is not YAML (as ros2's -p reads it)") from None
        out.append(("--set", nest(values)))
    return out


def node_commands(scenario: str, controller: str, bag: Path | None,
                  extra: dict | None = None, overlays=DEFAULT_OVERLAYS,
                  layout: str = DEFAULT_LAYOUT) -> list[Proc]:
    """The processes of one run (no recorder when ``bag`` is None; ``extra``:
    more ``-p name:=value`` for every node) in ``layout`` (:mod:`.layouts`)."""
    common, plant, n = scenario_args(scenario, controller, bag is not None, extra, overlays)
    return processes(layout, n, common, plant, None if bag is None else _p("recorder.output", str(bag)))


class Monitor:
    """An in-process node on the run's domain that follows /run_status (the
    plant's progress and final message)."""

    def __init__(self, domain):
        from rclpy.node import Node
        from sanm_common.ros_params import data_qos
        from sanm_msgs.msg import RunStatus
        from .graph import InProcessGraph

        self.graph = InProcessGraph(domain=domain, executor="events")
        self.last = None
        self._plant: str | None = None
        node = self.node = self.graph.add(Node, f"sanm_run_monitor_{domain.domain_id}")
        node.create_subscription(RunStatus, topics.RUN_STATUS, self._on, data_qos(50))   # the run's QoS only
        self.graph.start()

    def _on(self, msg) -> None:
        # one plant's statuses: the first seen (another plant on the domain has another token)
        if self._plant is None:
            self._plant = msg.header.frame_id
        if msg.header.frame_id == self._plant:
            self.last = msg

    def close(self) -> None:
        self.graph.close()


def run_scenario(scenario: str, controller: str, bag: Path | None, logdir: Path,
                 progress=None, timeout: float = 1800.0, extra: dict | None = None,
                 monitor: list | None = None, overlays=DEFAULT_OVERLAYS,
                 layout: str = DEFAULT_LAYOUT, rt_priority: int = DEFAULT_RT_PRIORITY,
                 domain=None) -> RunResult:
    """Run one scenario; ``progress(status_msg, wall_s)`` is called while it
    runs. ``monitor``: a list that receives the :class:`Monitor` (benchmarks ask it for the graph).
    ``domain``: a :class:`sanm_bringup.orchestration.domain.DomainLease` to run on (default: one of its own)."""
    run = GraphRun(scenario, controller, bag, logdir, extra, overlays, layout, rt_priority, domain)
    run.start()
    if monitor is not None:
        monitor.append(run.mon)
    return run.wait(timeout, progress)


def _signal_name(code: int) -> str:
    import signal
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


#: the signal that asked this process (``run``, ``demo``) to stop its runs, if one did
_stop: list[int] = []


def request_stop(signum: int, _frame=None) -> None:
    """SIGINT/SIGTERM handler of ``run`` and ``demo``: every :meth:`GraphRun.wait` stops
    its graph (the same signal to each of its processes) and reports the run stopped."""
    _stop.append(signum)


def install_stop_handlers() -> None:
    import signal
    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)


def stopped_by() -> int | None:
    """The signal that stopped this process's runs, or None."""
    return _stop[0] if _stop else None


class GraphRun:
    """One run's processes: :meth:`start`, :meth:`wait` (always reaps them);
    tests may :meth:`kill` one in between."""

    def __init__(self, scenario, controller, bag, logdir, extra=None, overlays=DEFAULT_OVERLAYS,
                 layout=DEFAULT_LAYOUT, rt_priority=DEFAULT_RT_PRIORITY, domain=None,
                 wrap: dict | None = None):
        """``domain``: a :class:`sanm_bringup.orchestration.domain.DomainLease` to run on (default: one of
        its own); ``wrap``: process name -> a command to start that process under (tests: the
        recorder in a mount namespace of its own)."""
        from .graph import ProcessGraph
        if bag is not None:
            bag = Path(bag)
            if bag.exists():
                raise ConfigError(f"bag {bag} exists already (choose another --bag or remove it)")
        self.scenario, self.controller, self.bag = scenario, controller, bag
        self.cmds = node_commands(scenario, controller, bag, extra, overlays, layout)
        self.graph = ProcessGraph(logdir, domain=domain, env=rt_env(rt_priority))
        self.plant_name = next(c.name for c in self.cmds if c.has_plant)
        self.procs: dict = {}
        self.mon = None
        self.wrap = dict(wrap or {})

    def start(self) -> "GraphRun":
        self.t0 = time.monotonic()
        self.mon = Monitor(self.graph.domain)
        self.procs = {c.name: self.graph.run(c.package, c.executable, ros_args=c.ros_args, args=c.args,
                                             name=c.name, prefix=self.wrap.get(c.name, ()))
                      for c in self.cmds}
        return self

    def wait_until(self, sim_time: float, timeout: float = 120.0):
        """Block until the plant's status reports ``sim_time`` [s] simulated (or ``timeout``
        [s wall] passes); returns the last status seen (None if none)."""
        t0 = time.monotonic()
        while (self.mon.last is None or self.mon.last.sim_time < sim_time) and time.monotonic() - t0 < timeout:
            time.sleep(0.05)
        return self.mon.last

    def kill(self, name: str, sig: int = 9) -> None:
        """Send ``sig`` to one process (its whole group: the ``ros2 run`` wrapper and the node)."""
        import os
        os.killpg(self.procs[name].popen.pid, sig)

    def close(self, first: int | None = None) -> None:
        """Reap every process (``first``: the first signal each gets, default SIGINT) and
        the monitor (idempotent; :meth:`wait` does it)."""
        import signal
        self.graph.close(first=first or signal.SIGINT)
        if self.mon is not None:
            self.mon.close()
            self.mon_last, self.mon = self.mon.last, None

    def _plant_final_line(self) -> str:
        """The plant's own last log line (its final message), without the log prefix."""
        import re
        lines = re.findall(r"\[(?:INFO|ERROR)\] \[[0-9.]+\] \[cable_sim\]: (.*)", self.procs[self.plant_name].output())
        return lines[-1].strip() if lines else ""

    def _last_line(self, name: str) -> str:
        """The process's own last word: its one-line error, else its last log line."""
        lines = [ln.strip() for ln in self.procs[name].output().splitlines() if ln.strip()]
        own = [ln for ln in lines if ln.startswith(("[ERROR]", "cable_sim:", "payload_controller:",
                                                     "cable_controller:", "attitude_controller:", "recorder:",
                                                     "container:"))]
        return (own or lines or ["(no output)"])[-1]

    def wait(self, timeout: float = 1800.0, progress=None) -> RunResult:
        mon, procs, plant = self.mon, self.procs, self.procs[self.plant_name]
        failed_other = None           # (name, exit code) of another process that ended badly
        stop = None                   # the signal that stopped this run
        try:
            while plant.poll() is None and time.monotonic() - self.t0 < timeout:
                if _stop:
                    stop = _stop[0]
                    break
                bad = [(n, p.poll()) for n, p in procs.items() if n != self.plant_name and p.poll() not in (None, 0)]
                if bad and failed_other is None:
                    failed_other, t_bad = bad[0], time.monotonic()
                if failed_other is not None and time.monotonic() - t_bad > 3.0:
                    break     # the plant did not end the run by itself: it waits for a dead node
                if progress and mon.last is not None:
                    progress(mon.last, time.monotonic() - self.t0)
                time.sleep(0.1)
            wall = time.monotonic() - self.t0
            if stop is not None:
                # every process gets the same signal and ends the run as it says (the plant
                # FAILED "stopped by signal ...", the recorder closes the bag with it)
                self.close(first=stop)
                last = self.mon_last
                at = f" at t = {last.sim_time:.3f} s (simulated)" if last is not None else ""
                note = self._bag_note()
                return RunResult(self.scenario, self.controller, self.bag, False,
                                 f"stopped by signal {_signal_name(-stop)}{at}" + note, wall,
                                 last.sim_time if last is not None else 0.0)
            code = plant.poll()
            t_end = time.monotonic() + 2.0       # the final status may still be on its way
            while (mon.last is None or mon.last.state not in (mon.last.STATE_DONE, mon.last.STATE_FAILED)) \
                    and time.monotonic() < t_end and code is not None:
                time.sleep(0.05)
            last = mon.last
            final = last is not None and last.state in (last.STATE_DONE, last.STATE_FAILED)
            ok = code == 0
            if code is None:
                message = (f"{failed_other[0]} exited with code {failed_other[1]}: {self._last_line(failed_other[0])}"
                           if failed_other else f"timeout after {timeout:.0f} s")
            elif code < 0:
                at = f" at t = {last.sim_time:.3f} s (simulated)" if last is not None else ""
                message = f"{self.plant_name} ended by {_signal_name(code)}{at}"
            elif final and code in (0, 1):
                message = last.message
            elif code in (0, 1) and self._plant_final_line():
                message = self._plant_final_line()      # the monitor missed the final status
            else:
                message = f"{self.plant_name} exited with code {code}: {self._last_line(self.plant_name)}"
            # the recorder closes the bag itself at the run's end; give it time
            rec = procs.get("recorder") or (procs.get(self.plant_name) if "recorder" not in procs else None)
            t_rec = time.monotonic() + 30.0
            while rec is not None and rec.poll() is None and time.monotonic() < t_rec and not _stop:
                time.sleep(0.1)
        finally:
            self.close(first=_stop[0] if _stop else None)
        note = self._bag_note(completed=ok)
        if note:
            ok = False          # recorded data was lost: the run's result cannot stand on it
        message += note
        sim = last.sim_time if last is not None else 0.0
        return RunResult(self.scenario, self.controller, self.bag, ok, message, wall, sim)

    def _bag_note(self, completed: bool = False) -> str:
        """What became of the bag, when it is not a complete one (for a ``completed``
        run also a bag that lacks steps - metadata's ``sanm.recording`` - or whose
        recorder did not see the run complete - ``sanm.run_end``; a failed run's nodes
        end at different steps by nature). Empty when the bag is whole."""
        import shutil
        b = self.bag
        if b is None or not b.exists():
            return ""
        if (b / "metadata.yaml").is_file():
            from ..bags.bagio import BagError, custom_data, open_reader
            try:
                r = open_reader(b)
            except BagError:
                return ""
            try:
                n = sum(c.msgcount for c in r.connections)
                meta = custom_data(r)
                recording = meta.get("sanm.recording", "complete")
                run_end = meta.get("sanm.run_end", "")
            finally:
                r.close()
            if n == 0:
                shutil.rmtree(b)
                self.bag = None
                return "; nothing was recorded (no bag kept)"
            if recording.startswith("incomplete") and completed:
                return f"; the bag is {recording}"
            if completed and not run_end.startswith("completed"):
                return f"; the bag does not hold the whole run (its recorder saw: {run_end or 'no end'})"
            return ""
        if not any(b.glob("*.mcap")) or all(f.stat().st_size == 0 for f in b.glob("*.mcap")):
            shutil.rmtree(b)
            self.bag = None
            return "; nothing was recorded (no bag kept)"
        return (f"; the recorder did not close {b}: `ros2 run sanm_bringup bag reindex {b}` "
                "rebuilds it from the .mcap")


def parse_sets(items) -> dict:
    """``["name:=value", ...]`` -> {name: value} (values as ros2 -p takes them)."""
    out = {}
    for it in items:
        name, sep, value = it.partition(":=")
        if not sep or not name:
            raise ConfigError(f"--set {it!r}: expected NAME:=VALUE (e.g. sim.mode:=realtime)")
        out[name] = value
    return out


#: [s] what --duration may be at all (the configurable maximum is ``sim.max_duration``)
DURATION_BOUNDS = (0.0, 1e15)


def parser():
    from ..common.cli import ArgumentParser
    ap = ArgumentParser(prog="sanm-run", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario name (config/scenarios/<name>.yaml) or a yaml path")
    ap.add_argument("--controller", type=controller_arg, default="sanm", metavar="CONTROLLER",
                    help="sanm (default), baseline, or a plug-in: package.module:Class or path/to/file.py:Class "
                         "(docs/plugins.md), optionally +cable=package.module:Class (a cable-stage plug-in)")
    ap.add_argument("--bag", type=Path, default=None, help="bag directory to create")
    ap.add_argument("--logs", type=Path, default=Path("bags/logs"))
    ap.add_argument("--overlay", nargs="*", default=list(DEFAULT_OVERLAYS),
                    help="config/overlays/<name>.yaml layered last (default: stable; "
                         "'stable paper_printed' = the paper's printed SANM rates)")
    ap.add_argument("--duration", type=float, default=None, bounds=DURATION_BOUNDS, open_low=True,
                    help="[s] override sim.duration (at most sim.max_duration)")
    ap.add_argument("--layout", choices=LAYOUTS, default=DEFAULT_LAYOUT,
                    help=f"process layout (default {DEFAULT_LAYOUT}; see sanm_bringup.orchestration.layouts)")
    ap.add_argument("--rt-priority", type=int, default=DEFAULT_RT_PRIORITY, metavar="P", bounds=(0, 99),
                    help=f"SCHED_FIFO priority of the run's processes once their nodes are built "
                         f"(default {DEFAULT_RT_PRIORITY} = the default scheduler; needs root or CAP_SYS_NICE)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME:=VALUE",
                    help="one more parameter for every node, as ros2's -p (repeatable), "
                         "e.g. --set sim.mode:=realtime")
    ap.add_argument("--no-compress", action="store_true",
                    help="write the bag's chunks uncompressed (default: zstd chunk compression, "
                         "recorder.compress)")
    ap.add_argument("--print", action="store_true",
                    help="print the run's commands (one process a line, as `ros2 run`; paths in the "
                         "checkout as \"$SANM_ROOT\"/...) and exit: to start them by hand, e.g. on two "
                         "machines (docs/deployment.md)")
    ap.add_argument("--print-params", action="store_true",
                    help="print every parameter of the run with the file (or option) it comes from "
                         "and what it overrides (base -> scenario -> overlays -> options), and exit")
    live_process.add_arguments(ap)
    return ap


def check_length(scenario: str, extra: dict, overlays=DEFAULT_OVERLAYS) -> None:
    """A run longer than ``sim.max_duration`` (config/base_sim.yaml; ``--set
    sim.max_duration:=...`` raises it) is refused before anything starts: ConfigError."""
    import yaml

    from cable_sim.run_config import check_duration
    sim = dict(scenario_params(scenario, overlays=overlays).get("sim", {}))
    for key in ("duration", "max_duration"):
        if f"sim.{key}" in extra:
            v = extra[f"sim.{key}"]
            sim[key] = yaml.safe_load(v) if isinstance(v, str) else v
    check_duration(sim)


def main(argv=None) -> int:
    from ..common.cli import guard
    return guard("sanm-run", lambda: _main(parser().parse_args(argv)))


def _main(a) -> int:
    install_stop_handlers()
    live = None
    try:
        extra = parse_sets(a.set)
        if a.duration is not None:
            extra["sim.duration"] = a.duration
        if a.no_compress:
            extra["recorder.compress"] = False
        check_length(a.scenario, extra, a.overlay)
        check_plugins(a.scenario, a.controller, extra, a.overlay)
        from sanm_common.run_params import short_label
        bag = a.bag or Path("bags") / f"{Path(a.scenario).stem}_{short_label(a.controller)}_{time.strftime('%Y%m%d-%H%M%S')}"
        if a.print_params:
            from sanm_common.config import format_layers, layer_sources
            layers = parameter_layers(a.scenario, a.controller, extra, a.overlay)
            print(f"# the parameters of {a.scenario} ({a.controller}), layered: "
                  + " -> ".join(s for s, _ in layers))
            print("\n".join(format_layers(layer_sources(layers))))
            return 0
        if a.print:
            from .graph import portable_cmd, ros2_run_cmd
            print("# paths in the checkout as \"$SANM_ROOT\"/... (scripts/env.sh sets it on each machine)")
            for c in node_commands(a.scenario, a.controller, bag, extra, a.overlay, a.layout):
                print(f"# {c.name}\n{portable_cmd(ros2_run_cmd(c.package, c.executable, c.args, c.ros_args))}")
            if a.live:
                print(live_process.print_command(a.live_host, a.live_port))
            return 0
        if a.live:
            live = live_process.LiveProcess(a.logs / bag.name, a.live_host, a.live_port)
            print(f"live view: {live.wait_ready()} (Foxglove: Open connection -> Foxglove WebSocket); the run's "
                  f"ROS domain: {live.domain.domain_id} (ROS_DOMAIN_ID={live.domain.domain_id} ros2 topic list)",
                  flush=True)
        from ..common.cli import Progress
        shown = Progress()
        res = run_scenario(a.scenario, a.controller, bag, a.logs / bag.name, overlays=a.overlay, layout=a.layout,
                           rt_priority=a.rt_priority, domain=live.domain if live else None,
                           extra=extra,
                           progress=lambda s, w: shown.update(f"  sim {s.sim_time:6.2f}/{s.duration:.0f} s  "
                                                              f"RTF {s.real_time_factor:5.2f}x"))
        shown.end()
    except ConfigError as exc:
        if live is not None:
            live.close()
        print(f"sanm-run: {exc}", file=sys.stderr)
        return 2
    bag_txt = f"; bag: {res.bag}" if res.bag is not None else ""
    print(f"{'completed' if res.ok else 'FAILED'}: {res.message} (wall {res.wall_s:.1f} s){bag_txt}", flush=True)
    if live is not None and stopped_by() is None:
        print(f"live view: still serving {live.url} (the run's end announced); Ctrl-C ends it", flush=True)
        try:
            live.linger()
        finally:
            live.close()
    elif live is not None:
        live.close()
    if stopped_by() is not None:
        return 128 + stopped_by()          # as a shell reports a process ended by that signal
    return 0 if res.ok else 1


if __name__ == "__main__":
    sys.exit(main())
