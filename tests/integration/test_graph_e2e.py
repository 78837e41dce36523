"""Slow end-to-end: one short run of the multi-process graph (every node its
own `ros2 run` process, as a user's terminals) recorded to a bag; the bag
holds every step of state, wrench, cable setpoints and commands, the SANM
diagnostics every sim.diagnostics_decimation steps and at the last, and every
message decodes with rosbags' AnyReader and with the mcap ros2 decoder."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

DURATION = 1.0025   # [s] simulated: 401 steps, the last not a sim.diagnostics_decimation-th
RATE = 400.0


def recorded_per_step_topics() -> list[str]:
    """The per-step topics of a 3-vehicle run the shipped recorder records (it leaves out
    the per-vehicle views recorder.exclude_regex names)."""
    import re

    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common.topics import per_step_topics
    left_out = re.compile(scenario_params("group_b")["recorder"]["exclude_regex"])
    return [t for t in per_step_topics(3) if not left_out.search(t)]


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    from sanm_bringup.orchestration.run import run_scenario
    tmp = tmp_path_factory.mktemp("e2e")
    res = run_scenario("group_b", "sanm", tmp / "bag", tmp / "logs", extra={"sim.duration": DURATION},
                       timeout=600.0)
    logs = {p.name: p.read_text() for p in (tmp / "logs").glob("*.log")}
    return res, logs


@pytest.mark.slow
def test_run_completes_and_no_step_is_lost(recorded_run):
    res, logs = recorded_run
    assert res.ok, (res.message, {k: v[-3000:] for k, v in logs.items()})
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    steps = int(round(DURATION * RATE))
    per_topic: dict[str, Counter] = {}
    with AnyReader([res.bag], default_typestore=typestore()) as r:
        for c, t, raw in r.messages():
            m = r.deserialize(raw, c.msgtype)        # every message decodes
            if hasattr(m, "step"):
                per_topic.setdefault(c.topic, Counter())[m.step] += 1
    want = recorded_per_step_topics()
    assert set(want) == {"/system_state", "/payload/wrench_command", "/sanm/diagnostics", "/cable_setpoints",
                         "/disturbances"} | {f"/quad{i}/command" for i in (1, 2, 3)}
    assert not set(per_topic) & {f"/quad{i}/{v}" for i in (1, 2, 3) for v in ("odom", "cable_setpoint")}
    from sanm_bringup.common.scenarios import scenario_params
    k_diag = int(scenario_params("group_b", {})["sim"]["diagnostics_decimation"])
    assert steps % k_diag != 0          # (DURATION: the last step is not a k-th one)
    for topic in want:
        got = per_topic.get(topic, Counter())
        # states k = 0..steps, and the controllers answer every one of them (also the
        # final state, after which the plant stops); a step is recorded twice only if
        # the plant resent it while the graph was still discovering itself (start-up)
        expect = set(range(steps + 1))
        if topic == "/sanm/diagnostics":     # every k-th step, and the last (its final values)
            expect = set(range(0, steps + 1, k_diag)) | {steps}
        assert set(got) == expect, f"{topic}: missing steps {sorted(expect - set(got))[:10]}"
        assert all(k < 5 for k, v in got.items() if v > 1), f"{topic}: duplicated steps"


@pytest.mark.slow
def test_bag_decodes_with_mcap_ros2_reader(recorded_run):
    res, _ = recorded_run
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    f = next(Path(res.bag).glob("*.mcap"))
    n = 0
    with open(f, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        total = reader.get_summary().statistics.message_count
        for _schema, _channel, _message, decoded in reader.iter_decoded_messages():
            n += 1
    every_step = [t for t in recorded_per_step_topics() if t != "/sanm/diagnostics"]
    assert n == total and n > len(every_step) * DURATION * RATE


@pytest.mark.slow
def test_bag_info_and_report_from_the_bag(recorded_run, tmp_path):
    import subprocess
    res, _ = recorded_run
    r = subprocess.run(["ros2", "run", "sanm_bringup", "bag", "info", str(res.bag)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "scenario:   group_b   controller: sanm" in r.stdout
    assert "/system_state" in r.stdout and "sanm_msgs/msg/SystemState" in r.stdout
    assert "recording:  complete" in r.stdout and "run end:    completed: completed " in r.stdout
    out = tmp_path / "rep"
    r = subprocess.run(["ros2", "run", "sanm_bringup", "bag", "report", str(res.bag), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    csv = (out / "summary.csv").read_text().splitlines()
    assert csv[0].startswith("group,controller,completed") and csv[1].startswith("group_b,sanm,True")
    # the figures of a recorded run: each in three formats, the PNG at 300 dpi
    from PIL import Image
    stems = ["group_b_cables", "group_b_path", "group_b_sanm_outputs", "group_b_tracking"]
    assert sorted({p.stem for p in out.glob("*.png")}) == stems
    for s in stems:
        with Image.open(out / f"{s}.png") as im:
            assert [round(v) for v in im.info["dpi"]] == [300, 300]
        assert (out / f"{s}.pdf").read_bytes()[:5] == b"%PDF-" and b"<svg" in (out / f"{s}.svg").read_bytes()[:2000]


@pytest.mark.slow
def test_the_sanm_outputs_figure_draws_the_recorded_run_s_true_values(recorded_run):
    """On a bag the graph recorded: the m_bar_0 plot's true line is the plant's m0 the
    bag's parameters hold, and the phi_bar_x plot's applied line is the bag's own
    /disturbances (Delta_x0 / m0 + phi_x), read here with rosbags directly."""
    import numpy as np
    import yaml
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    from sanm_bringup.bags import report as R
    from sanm_bringup.bags.bagio import load_run
    res, _ = recorded_run
    bag = Path(res.bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    m0 = float(yaml.safe_load(meta["sanm.parameters"])["plant"]["m0"])
    assert m0 == 5.0                                   # config/scenarios/group_b.yaml
    dist = {}
    with AnyReader([bag], default_typestore=typestore()) as r:
        for c, _t, raw in r.messages(connections=[c for c in r.connections if c.topic == "/disturbances"]):
            m = r.deserialize(raw, c.msgtype)
            dist[m.step] = m
    run = load_run(bag)
    fig = R.sanm_outputs_figure(run, R.SANM_OUTPUTS["group_b"], R.scenario_title(run))
    assert " ".join(fig.get_suptitle().split()).startswith("Group B: model mismatch + paper Group B payload force")
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    true = next(ln for lab, ln in lines.items() if lab.startswith("true $m_0$"))
    assert np.all(true.get_ydata() == m0)
    applied = {ln.get_label(): ln for ln in fig.axes[1].get_lines()}["applied $\\Delta_{x_0}/m_0 + \\phi_x$, $j = 1$"]
    want = [dist[k].payload_force.x / m0 + dist[k].phi_x.x for k in run["step"]]
    assert np.allclose(applied.get_ydata(), want, rtol=0, atol=1e-12) and np.ptp(want) > 0


@pytest.mark.slow
def test_realtime_mode_multi_process_graph_answers_and_reports_command_age(tmp_path):
    """sim.mode realtime with every node its own process: the plant runs on the wall
    clock, the controllers take their inputs latest-first, and the payload controller
    uses the latest cable errors instead of joining on step k-1. The chain must keep
    answering from the first steps on (before this mode was handled it answered step 0
    only), and the plant reports how old the commands it held were. Not asserted:
    tracking, which depends on the machine (bench/bench_realtime.py measures it;
    docs/performance.md §5)."""
    from rosbags.highlevel import AnyReader
    from sanm_bringup.orchestration.run import run_scenario
    from sanm_common.typestore import typestore
    duration = 1.0
    res = run_scenario("group_a", "baseline", tmp_path / "bag", tmp_path / "logs",
                       extra={"sim.mode": "realtime", "sim.duration": duration}, timeout=600.0)
    assert "held command age median" in res.message, res.message
    answered, states = set(), set()
    with AnyReader([res.bag], default_typestore=typestore()) as r:
        for c, t, raw in r.messages():
            if c.topic == "/payload/wrench_command":
                answered.add(r.deserialize(raw, c.msgtype).step)
            elif c.topic == "/system_state":
                states.add(r.deserialize(raw, c.msgtype).step)
    # relative to the steps the plant ran (all of them, or fewer if the state diverged)
    steps = len(states)
    assert steps > 0 and steps <= int(round(duration * RATE)) + 1
    early = [k for k in answered if k < steps // 4]
    assert len(answered) > steps // 4, f"only {len(answered)} of {steps} steps answered"
    assert len(early) > steps // 16, f"only {len(early)} of the first {steps // 4} steps answered"


@pytest.mark.slow
def test_bag_duration_is_the_simulated_time(recorded_run):
    """Every message is logged at its header stamp (simulation time), so the bag spans
    exactly the run: steps 0..N, N = duration * rate (markers included: issue 9)."""
    res, _ = recorded_run
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    with AnyReader([res.bag], default_typestore=typestore()) as r:
        start, end = r.start_time, r.end_time
        late = [(c.topic, t) for c, t, _ in r.messages() if t > int(round(DURATION * 1e9))]
    assert start == 0, start
    assert abs((end - start) * 1e-9 - DURATION) <= 1.0 / RATE, (start, end)
    assert not late, late[:5]


@pytest.mark.slow
def test_every_node_logs_one_ready_line(recorded_run):
    """Each node of the run says once, when it has joined the graph, who it is and for which
    run (sanm_common.ready): the plant, the payload and cable controllers, one attitude
    controller per vehicle, the recorder."""
    import re
    res, logs = recorded_run
    lines = re.findall(r"\]: (ready: .*)$", "\n".join(logs.values()), re.M)
    want = ["ready: /cable_sim (vehicle 1-3, scenario group_b, controller sanm)",
            "ready: /cable_controller (vehicle -, scenario group_b, controller sanm)",
            "ready: /payload_controller (vehicle -, scenario group_b, controller sanm)",
            "ready: /recorder (vehicle -, scenario group_b, controller sanm)"] + \
        [f"ready: /quad{i}/attitude_controller (vehicle {i}, scenario group_b, controller sanm)" for i in (1, 2, 3)]
    assert sorted(lines) == sorted(want), lines
