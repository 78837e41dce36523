"""What a run's bag costs: its size and the recorder's CPU, with zstd chunk compression
(the default, ``recorder.compress: true``) and without (``run --no-compress``).
One figure a line, `name: value unit`:

bag_mb_30s_<c>                 size of the bag directory (.mcap + metadata.yaml) of one
                               30 s run of Group B with SANM (the demo's group_b_sanm:
                               n = 3, 400 Hz, every topic) [MB = 1e6 bytes]. A chunk closes
                               at 1 MiB or at the recorder's flush (recorder.flush_period,
                               0.25 s wall): at a low RTF the chunks are smaller and
                               compress less, so this figure depends on the machine's load
bag_compression_ratio          bag_mb_30s_uncompressed / bag_mb_30s_zstd
bag_mb_30s_<c>_replayed        the same run's messages written again without ROS (below),
                               chunks closed at 1 MiB and by a flush every FLUSH_STEPS
                               steps (0.25 s wall at RTF ~3.5): the size on an unloaded
                               machine, whatever the load (scripts/bag_topic_sizes.py
                               --replay writes any bag this way)
bag_goal_fraction_30s_zstd     bag_mb_30s_zstd_replayed / GOAL_MB (issue 27: a 30 s bag is
                               at most a third of the 88 MB it was; <= 1 meets it)
recorder_cpu_us_per_step_<c>   CPU time of the recorder's process (all its threads: DDS'
                               receive, the write path, the chunks' compression) per
                               lockstep step, steady state (after the first fifth), in the
                               same runs (layout ``split``: the recorder is a process of
                               its own)
bag_write_cpu_us_per_step_<c>  the recorder's write path alone, without ROS: the 30 s run's
                               messages (from the uncompressed bag) through
                               BagSession's per-message callback and the close, CPU per
                               step (sanm_bringup.bags.bag_session; deterministic)

c in zstd, uncompressed. The graph runs alternate (RUNS of each); the write-path
figure is the median of REPEATS.
"""
from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

SCENARIO, CONTROLLER = "group_b", "sanm"
SIM_S = 30.0
RATE = 400.0          # [Hz] Group B's control rate
RUNS = 1              # graph runs of each kind
REPEATS = 3           # write-path replays of each kind
LAYOUT = "split"
FLUSH_STEPS = 270     # [steps] the recorder's flush (0.25 s wall) at RTF ~3.5, in the replays
GOAL_MB = 88.0 / 3    # [MB] issue 27's 30 s bag


def bag_bytes(bag: Path) -> int:
    return sum(f.stat().st_size for f in bag.iterdir() if f.is_file())


def graph_run(compress: bool, tmp: Path) -> dict:
    """One recorded 30 s run: {"bag", "mb", "recorder_us"}."""
    from bench_graph import ATTEMPTS, CpuPerStep, Unseen
    from sanm_bringup.orchestration.run import run_scenario
    for attempt in range(1, ATTEMPTS + 1):
        cpu = CpuPerStep()

        def progress(status, _wall):
            if status.state == status.STATE_RUNNING:
                cpu.sample(int(status.step))
        bag = tmp / f"bag_{'zstd' if compress else 'none'}_{attempt}_{time.monotonic_ns()}"
        extra = {"sim.duration": SIM_S, **({} if compress else {"recorder.compress": False})}
        res = run_scenario(SCENARIO, CONTROLLER, bag, tmp / "logs" / bag.name, layout=LAYOUT, extra=extra,
                           progress=progress)
        if not res.ok:
            raise RuntimeError(f"graph run failed: {res.message}")
        try:
            rec = cpu.ms_by_role().get("recorder")
        except Unseen as exc:
            print(f"bench: run {attempt} not measured: {exc}", file=sys.stderr)
            if attempt == ATTEMPTS:
                raise
            continue
        if rec is None:
            raise RuntimeError(f"no recorder process among {sorted(set(cpu.roles.values()))}")
        return {"bag": res.bag, "mb": bag_bytes(res.bag) / 1e6, "recorder_us": 1e3 * rec}


def messages(bag: Path, files: list[Path] | None = None) -> list[tuple[str, str, bytes]]:
    """[(topic, type, cdr)] of ``bag`` (its .mcap files, or ``files``) in file order (the
    order the recorder wrote them), read with the mcap library."""
    from mcap.reader import make_reader
    out = []
    for f in files if files is not None else sorted(bag.glob("*.mcap")):
        with open(f, "rb") as fh:
            for schema, channel, m in make_reader(fh).iter_messages(log_time_order=False):
                out.append((channel.topic, schema.name, bytes(m.data)))
    return out


def write_path(msgs, compress: bool, tmp: Path, steps: float = SIM_S * RATE) -> tuple[float, float]:
    """(CPU [us] per step (of ``steps``) of BagSession's per-message path and close for
    ``msgs`` (:func:`messages`), the bag's size [MB]); a flush after every FLUSH_STEPS-th
    /system_state, as the recorder's timer would at RTF ~3.5."""
    from sanm_bringup.bags.bag_session import BagSession
    from sanm_bringup.bags.recording import RecorderSettings
    from sanm_common.topics import SYSTEM_STATE
    from sanm_common.typestore import typestore
    ts = typestore()
    params = {"recorder": {"output": str(tmp / f"w_{compress}_{time.monotonic_ns()}"), "compress": compress},
              "plant": {"n": 3}, "scenario": {"name": SCENARIO}, "sanm": {"enabled": True}}
    bag = BagSession(RecorderSettings.from_params(params), params, ts)
    on = {}
    for topic, ros_type, _ in msgs:
        if topic not in on:
            on[topic] = bag.add(topic, ros_type)
    calls = [(on[t], d, t == SYSTEM_STATE) for t, _, d in msgs]
    states = 0
    t0 = time.process_time()
    for f, d, state in calls:
        f(d)
        if state:
            states += 1
            if states % FLUSH_STEPS == 0:
                bag.flush()
    bag.close(None, None)
    cpu = time.process_time() - t0
    return 1e6 * cpu / steps, bag_bytes(bag.out) / 1e6


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        runs = {True: [], False: []}
        for _ in range(RUNS):
            for compress in (False, True):
                runs[compress].append(graph_run(compress, tmp))
        z = statistics.median(r["mb"] for r in runs[True])
        u = statistics.median(r["mb"] for r in runs[False])
        print(f"bag_mb_30s_zstd: {z:.1f} MB")
        print(f"bag_mb_30s_uncompressed: {u:.1f} MB")
        print(f"bag_compression_ratio: {u / z:.2f} x")
        for compress, name in ((True, "zstd"), (False, "uncompressed")):
            us = statistics.median(r["recorder_us"] for r in runs[compress])
            print(f"recorder_cpu_us_per_step_{name}: {us:.0f} us")
        msgs = messages(runs[False][0]["bag"])
        for compress, name in ((True, "zstd"), (False, "uncompressed")):
            got = [write_path(msgs, compress, tmp) for _ in range(REPEATS)]
            print(f"bag_mb_30s_{name}_replayed: {got[0][1]:.1f} MB")
            print(f"bag_write_cpu_us_per_step_{name}: {statistics.median(us for us, _ in got):.1f} us")
            if compress:
                print(f"bag_goal_fraction_30s_zstd: {got[0][1] / GOAL_MB:.3f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
