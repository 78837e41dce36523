"""The figures of `bag report` and `sweep report` (issue 27 item 3), checked on the
files they write: every figure as PNG (300 dpi), PDF and SVG; the figure objects'
labels carry units; the SANM estimate plots draw the true values the bag holds (the
plant's m0, J0 from the bag's parameters, the applied disturbance from
/disturbances); the sweep maps' controllers share one colour scale and the ratio map
is centred at 1 with a labelled colour bar."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from sanm_bringup.common import figures as F

K = 60                 # steps of each synthetic run (0.01 s apart)
M0 = 5.0               # [kg] the plant's payload mass in the bags' parameters
J0 = [0.688, 0.594, 0.783]
DESCRIPTION = {"group_b": "model mismatch + a test force", "group_c": "model mismatch + a test moment"}


def _force(k):                  # [N] Delta_x0 the synthetic plant applies at step k
    return (3.0 * math.sin(0.1 * k), -1.0, 0.5)


def _moment(k):                 # [N m] Delta_R0
    return (0.4, 0.2 * math.cos(0.1 * k), 0.0)


PHI_X, PHI_R = (0.1, 0.0, -0.2), (0.0, 0.3, 0.0)


def write_run(path, group: str, controller: str, slack_from: int | None = None):
    """A run's bag written by the recorder's own BagSession (so its custom_data holds the
    run's parameters as a real run's does): per step a SystemState (a circle, an error
    that depends on the controller, three cables), a PayloadWrenchCommand (reference and
    SANM outputs), a Disturbances (the ground truth above); a final RunStatus."""
    from geometry_msgs.msg import Vector3
    from rclpy.serialization import serialize_message
    from sanm_bringup.bags.bag_session import BagSession
    from sanm_bringup.bags.recording import RecorderSettings
    from sanm_common import prototypes as P
    from sanm_common.typestore import typestore
    from sanm_msgs.msg import RunStatus
    params = {"recorder": {"output": str(path)}, "scenario": {"name": group, "description": DESCRIPTION[group]},
              "sanm": {"enabled": controller == "sanm"}, "plant": {"m0": M0, "J0": J0}}
    bag = BagSession(RecorderSettings.from_params(params), params, typestore())
    w_state = bag.add("/system_state", "sanm_msgs/msg/SystemState")
    w_wrench = bag.add("/payload/wrench_command", "sanm_msgs/msg/PayloadWrenchCommand")
    w_dist = bag.add("/disturbances", "sanm_msgs/msg/Disturbances")
    w_status = bag.add("/run_status", "sanm_msgs/msg/RunStatus")
    err = 0.05 if controller == "baseline" else 0.02
    for k in range(K):
        t = 0.01 * k
        stamp = (int(t), int(round((t - int(t)) * 1e9)))
        ref = (math.cos(t), math.sin(t), 1.0)
        s = P.system_state(3)
        s.header.stamp.sec, s.header.stamp.nanosec = stamp
        s.step = k
        s.payload_pose.position.x, s.payload_pose.position.y, s.payload_pose.position.z = \
            ref[0] + err, ref[1], ref[2]
        s.payload_pose.orientation.w = 1.0
        slack = slack_from is not None and k >= slack_from
        for i, c in enumerate(s.cables):
            c.tension = 0.0 if (slack and i == 0) else 16.0 + i
            c.taut = not (slack and i == 0)
            c.length = 0.9 if (slack and i == 0) else 1.0
        s.min_tension = min(c.tension for c in s.cables)
        s.slack = slack
        w_state(bytes(serialize_message(s)))
        w = P.wrench_command(3, controller == "sanm")
        w.header.stamp.sec, w.header.stamp.nanosec = stamp
        w.step = k
        w.reference.position.x, w.reference.position.y, w.reference.position.z = ref
        w.reference.orientation.w = 1.0
        w.m0_hat = Vector3(x=1.0 + 0.01 * k, y=1.0, z=1.0)
        w.j0_hat = Vector3(x=0.125, y=0.125, z=1 / 6)
        w.phi_x = Vector3(x=0.01 * k, y=0.0, z=0.0)
        w.phi_r = Vector3(x=0.0, y=0.01 * k, z=0.0)
        w_wrench(bytes(serialize_message(w)))
        d = P.disturbances(3)
        d.header.stamp.sec, d.header.stamp.nanosec = stamp
        d.step = k
        d.payload_force = Vector3(x=_force(k)[0], y=_force(k)[1], z=_force(k)[2])
        d.payload_moment = Vector3(x=_moment(k)[0], y=_moment(k)[1], z=_moment(k)[2])
        d.phi_x = Vector3(x=PHI_X[0], y=PHI_X[1], z=PHI_X[2])
        d.phi_r = Vector3(x=PHI_R[0], y=PHI_R[1], z=PHI_R[2])
        w_dist(bytes(serialize_message(d)))
    st = RunStatus(step=K - 1, state=RunStatus.STATE_DONE, scenario=group, controller=controller,
                   sim_time=0.01 * (K - 1), duration=0.01 * (K - 1), real_time_factor=1.0,
                   slack_episodes=int(slack_from is not None), message="completed")
    st.header.stamp.sec, st.header.stamp.nanosec = 0, int(0.01 * (K - 1) * 1e9)
    w_status(bytes(serialize_message(st)))
    assert bag.close(None, "completed").startswith("complete")
    return path


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("figbags")
    out = [write_run(tmp / f"{g}_{c}", g, c, slack_from=40 if (g == "group_b" and c == "sanm") else None)
           for g in ("group_b", "group_c") for c in ("baseline", "sanm")]
    return out


@pytest.fixture(scope="module")
def report(bags, tmp_path_factory):
    from sanm_bringup.bags.report import build_report
    out = tmp_path_factory.mktemp("figreport")
    rows = build_report(bags, out)
    return out, rows


def check_three_formats(outdir, stem):
    """``stem`` exists as PNG (300 dpi), PDF and SVG, read from the files."""
    from PIL import Image
    png, pdf, svg = (outdir / f"{stem}.{e}" for e in ("png", "pdf", "svg"))
    with Image.open(png) as im:
        assert im.format == "PNG"
        assert [round(v) for v in im.info["dpi"]] == [300, 300], (stem, im.info.get("dpi"))
        assert im.size[0] > 1000 and im.size[1] > 500, (stem, im.size)    # a 300 dpi figure of ~5 in
    assert pdf.read_bytes()[:5] == b"%PDF-" and b"%%EOF" in pdf.read_bytes()[-64:]
    assert ET.parse(svg).getroot().tag == "{http://www.w3.org/2000/svg}svg"


EXPECTED = ["group_b_cables", "group_b_path", "group_b_sanm_outputs", "group_b_tracking",
            "group_c_cables", "group_c_path", "group_c_sanm_outputs", "group_c_tracking"]


def test_the_report_writes_every_figure_in_three_formats(report):
    out, rows = report
    assert len(rows) == 4
    assert F.figure_list(out) == EXPECTED
    assert sorted(p.name for p in out.iterdir() if p.suffix in (".png", ".pdf", ".svg")) == sorted(
        f"{s}.{e}" for s in EXPECTED for e in ("png", "pdf", "svg"))
    for stem in EXPECTED:
        check_three_formats(out, stem)
    md = (out / "summary.md").read_text()
    for stem in EXPECTED:                 # each listed with the question it answers, the three files linked
        assert f"[{stem}.png]({stem}.png) ([pdf]({stem}.pdf), [svg]({stem}.svg)): " in md


def test_a_figure_is_the_same_file_twice(bags, tmp_path):
    """No creation date in the PDF and SVG, a fixed SVG hash salt: a figure drawn again
    gives byte-identical files (a figure that changed did change)."""
    from sanm_bringup.bags import report as R
    runs = _runs(bags)["group_b"]
    for d in ("a", "b"):
        with F.style():
            F.save(R.tracking_figure(runs, "t"), tmp_path / d, "fig")
    for e in ("png", "pdf", "svg"):
        assert (tmp_path / "a" / f"fig.{e}").read_bytes() == (tmp_path / "b" / f"fig.{e}").read_bytes(), e


def _runs(bags):
    from sanm_bringup.bags.bagio import load_run
    runs = {}
    for b in bags:
        r = load_run(b)
        runs.setdefault(r["meta"]["sanm.scenario"], {})[r["meta"]["sanm.controller"]] = r
    return runs


def _bag_truth(bag):
    """m0, J0 and the /disturbances of a bag, read with rosbags directly (not bagio)."""
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    plant = yaml.safe_load(meta["sanm.parameters"])["plant"]
    dist = {}
    with AnyReader([bag], default_typestore=typestore()) as r:
        for c, _t, raw in r.messages(connections=[c for c in r.connections if c.topic == "/disturbances"]):
            m = r.deserialize(raw, c.msgtype)
            dist[m.step] = m
    return float(plant["m0"]), np.asarray(plant["J0"], float), meta["sanm.parameters"], dist


def _lines(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


def test_the_estimate_plots_draw_the_true_values_the_bag_holds(bags):
    from sanm_bringup.bags import report as R
    runs = _runs(bags)
    # Group B: m_bar_0 beside the plant's m0; phi_bar_x beside Delta_x0 / m0 + phi_x
    bag_b = next(b for b in bags if b.name == "group_b_sanm")
    m0, J0_bag, params_text, dist = _bag_truth(bag_b)
    assert m0 == M0 and "description: model mismatch + a test force" in params_text
    fig = R.sanm_outputs_figure(runs["group_b"]["sanm"], R.SANM_OUTPUTS["group_b"], "t")
    ax_m, ax_phi = fig.axes[:2]
    true_m = [ln for lab, ln in _lines(ax_m).items() if lab.startswith("true $m_0$")]
    assert len(true_m) == 1 and np.all(true_m[0].get_ydata() == m0)
    assert np.allclose(true_m[0].get_xdata(), runs["group_b"]["sanm"]["t"])
    steps = sorted(dist)
    for j, axis in enumerate("xyz"):
        applied = _lines(ax_phi)[f"applied $\\Delta_{{x_0}}/m_0 + \\phi_x$, $j = {j + 1}$"]
        want = [getattr(dist[k].payload_force, axis) / m0 + getattr(dist[k].phi_x, axis) for k in steps]
        assert np.allclose(applied.get_ydata(), want, rtol=0, atol=1e-12), axis
        est = _lines(ax_phi)[f"$j = {j + 1}$"]
        assert est.get_linestyle() == "-" and applied.get_linestyle() == "--"
    assert ax_m.get_ylabel() == r"$\bar{m}_0^{[j]}$ [kg]" and ax_phi.get_ylabel().endswith("[m/s$^2$]")
    # Group C: J_bar_0^[j] beside the plant's J0 (per axis); phi_bar_R beside J0^-1 Delta_R0 + phi_R
    bag_c = next(b for b in bags if b.name == "group_c_sanm")
    _m0, J0_bag, _p, dist = _bag_truth(bag_c)
    fig = R.sanm_outputs_figure(runs["group_c"]["sanm"], R.SANM_OUTPUTS["group_c"], "t")
    ax_j, ax_phi = fig.axes[:2]
    for j in range(3):
        true_j = [ln for lab, ln in _lines(ax_j).items() if lab.startswith(f"true $J_0^{{[{j + 1}]}}$")]
        assert len(true_j) == 1 and np.all(true_j[0].get_ydata() == J0_bag[j])
    for j, axis in enumerate("xyz"):
        applied = _lines(ax_phi)[f"applied $J_0^{{-1}}\\Delta_{{R_0}} + \\phi_R$, $j = {j + 1}$"]
        want = [getattr(dist[k].payload_moment, axis) / J0_bag[j] + getattr(dist[k].phi_r, axis) for k in steps]
        assert np.allclose(applied.get_ydata(), want, rtol=0, atol=1e-12), axis
    F.pyplot().close("all")


def test_titles_are_the_scenarios_descriptions_and_every_axis_has_a_unit(bags):
    from sanm_bringup.bags import report as R
    runs = _runs(bags)
    for g in ("group_b", "group_c"):
        title = R.scenario_title(runs[g]["sanm"])
        assert title == f"Group {g[-1].upper()}: {DESCRIPTION[g]}"
        figs = [R.tracking_figure(runs[g], title), R.path_figure(runs[g], title), R.cables_figure(runs[g], title),
                R.sanm_outputs_figure(runs[g]["sanm"], R.SANM_OUTPUTS[g], title)]
        for fig in figs:
            assert " ".join(fig.get_suptitle().split()).startswith(title)   # (wrapped at 64 characters)
            for ax in fig.axes:
                for label in (ax.get_xlabel(), ax.get_ylabel()):
                    if label:            # a shared axis' inner panes have none
                        assert "[" in label and label.rstrip().endswith("]") or "[m] (" in label, label
            assert any(ax.get_xlabel() for ax in fig.axes)
    tr = R.tracking_figure(runs["group_b"], "t")
    assert tr.axes[0].get_ylabel() == r"$\|x_0 - x_{0,d}\|$ [m]" and tr.axes[1].get_xlabel() == "$t$ [s]"
    F.pyplot().close("all")


def test_the_top_view_draws_the_reference_and_every_controllers_path(bags):
    from sanm_bringup.bags import report as R
    runs = _runs(bags)["group_b"]
    fig = R.path_figure(runs, "t")
    ax = fig.axes[0]
    lines = _lines(ax)
    ref = lines[r"reference $x_{0,d}$"]
    assert np.allclose(ref.get_xdata(), runs["baseline"]["x0d"][:, 0])
    assert np.allclose(ref.get_ydata(), runs["baseline"]["x0d"][:, 1])
    for c, name in (("baseline", R.CONTROLLER_LABEL["baseline"]), ("sanm", "SANM")):
        assert np.allclose(lines[name].get_xdata(), runs[c]["x0"][:, 0])
        assert np.allclose(lines[name].get_ydata(), runs[c]["x0"][:, 1])
    assert ax.get_xlabel() == "$x$ [m]" and ax.get_ylabel() == "$y$ [m]" and ax.get_aspect() == 1.0
    F.pyplot().close("all")


def test_the_tension_plot_has_every_cable_of_every_controller(bags):
    from sanm_bringup.bags import report as R
    runs = _runs(bags)
    fig = R.cables_figure(runs["group_c"], "t")          # no slack: tensions only, one pane per controller
    assert len(fig.axes) == 2
    for ax, c in zip(fig.axes, ("baseline", "sanm")):
        got = [ln.get_ydata() for ln in ax.get_lines()]
        assert len(got) == 3
        for i in range(3):
            assert np.array_equal(got[i], runs["group_c"][c]["tension"][:, i])
    assert fig.axes[0].get_ylabel() == "tension $T_i$ [N]"
    slack = R.cables_figure(runs["group_b"], "t")          # a cable went slack: its length too
    assert len(slack.axes) == 4 and slack.axes[2].get_ylabel().startswith("length $d_i$ [m]")
    F.pyplot().close("all")


# ---- the sweep maps ---------------------------------------------------------------------

def _sweep(tmp_path, axes, controllers=("baseline", "sanm"), **more):
    """A sweep's Parquet file written by the sweep's own writer, with made-up metrics."""
    from sanm_bringup.sweeps import sweep as sweep_mod
    from sanm_bringup.sweeps import sweep_def as sd
    d = {"name": "unit", "description": "a made-up sweep", "base": "group_b", "duration": 1.0,
         "controllers": list(controllers), "axes": axes, **more}
    sw = sd.parse(d, yaml.safe_dump(d))
    rows = []
    for p, point in enumerate(sd.points(sw)):
        for ci, c in enumerate(controllers):
            x = [point[a.name] for a in sw.axes]
            err = (0.1 + 0.05 * sum(x)) * (1.0 if c == "baseline" else 0.6 + 0.3 * ci)
            done = not (c == "baseline" and p == 0 and len(controllers) == 2)
            rows.append({"point": p, "controller": c, "run_key": f"{p}-{c}", **point,
                         "completed": done, "ending": "" if done else "diverged", "ending_t": 0.0 if done else 0.5,
                         "rms_pos_err_m": err, "rms_att_err": err / 10, "sweep_hash": sw.digest})
    tmp_path.mkdir(parents=True, exist_ok=True)
    out = tmp_path / "runs.parquet"
    sweep_mod.write_rows(out, rows, sw)
    return sw, out


def test_the_sweep_maps_share_one_scale_and_the_ratio_is_centred_at_1(tmp_path):
    import matplotlib.colors as mcolors
    from sanm_bringup.sweeps import sweep_report as SR
    sw, path = _sweep(tmp_path, {"disturbances.payload_force.scale": {"grid": [0.0, 1.0, 2.0]},
                                 "plant.m0": {"grid": [1.0, 5.0]}})
    SR.report(path, tmp_path / "maps")
    stems = F.figure_list(tmp_path / "maps")
    assert stems == ["disturbances_payload_force_scale__plant_m0__rms_att_err",
                     "disturbances_payload_force_scale__plant_m0__rms_pos_err_m"]
    for s in stems:
        check_three_formats(tmp_path / "maps", s)
    _sw, rows = SR.load(path)
    ax_x, ax_y = sw.axes
    grids = {c: SR._grid(rows, sw, ax_x, ax_y, c, "rms_pos_err_m") for c in ("baseline", "sanm")}
    fig = SR.map_figure(grids, ax_x, ax_y, "rms_pos_err_m", "t")
    images = [ax.images[0] for ax in fig.axes if ax.images]
    base, sanm, ratio = images
    # one colour scale for both controllers: the min and max over both maps (the baseline's
    # diverged cell left out)
    vals = np.concatenate([grids[c][0][np.isfinite(grids[c][0])] for c in grids])
    assert base.norm is sanm.norm or (base.norm.vmin, base.norm.vmax) == (sanm.norm.vmin, sanm.norm.vmax)
    assert math.isclose(base.norm.vmin, vals.min()) and math.isclose(base.norm.vmax, vals.max())
    assert base.cmap.name == sanm.cmap.name
    # the ratio: diverging, centred at 1, symmetric in the factor
    assert isinstance(ratio.norm, mcolors.TwoSlopeNorm) and ratio.norm.vcenter == 1.0
    assert math.isclose(ratio.norm.vmin * ratio.norm.vmax, 1.0)
    assert ratio.cmap.name == "RdBu_r"
    with np.errstate(invalid="ignore"):
        r = grids["sanm"][0] / grids["baseline"][0]
    assert np.allclose(np.ma.filled(ratio.get_array(), np.nan), r, equal_nan=True)
    # the colour bars: one for the two controllers (the metric with its unit), one for the ratio
    bars = [ax for ax in fig.axes if not ax.images]
    labels = sorted(ax.get_ylabel() for ax in bars)
    assert labels == [r"RMS $\|x_0 - x_{0,d}\|$ [m]",
                      "ratio sanm / baseline of RMS $\\|x_0 - x_{0,d}\\|$ [-]\n(< 1: sanm lower)"]
    # the grid's axes are labelled with their units
    assert base.axes.get_xlabel() == r"payload force $\Delta_{x_0}$ [$\times$ printed]"
    assert base.axes.get_ylabel() == "payload mass $m_0$ [kg]"
    F.pyplot().close("all")


def test_three_controllers_each_against_the_baseline_and_the_plugin_against_sanm_too(tmp_path):
    """Baseline, SANM and a plug-in (made-up errors: x1.0, x0.9, x1.2): the controllers' maps on
    one scale in the first row; SANM / baseline, plug-in / baseline and plug-in / SANM in the
    second, on one diverging scale centred at 1; summary.md says each ratio."""
    from sanm_bringup.sweeps import sweep_report as SR
    pd = "sanm_payload_controller.examples.pd_wrench:PDWrench"
    sw, path = _sweep(tmp_path, {"disturbances.payload_force.scale": {"grid": [0.0, 1.0]},
                                 "plant.m0": {"grid": [1.0, 5.0]}}, controllers=("baseline", "sanm", pd))
    assert SR.ratio_pairs(sw.controllers) == [("sanm", "baseline"), (pd, "baseline"), (pd, "sanm")]
    text = SR.report(path, tmp_path / "maps").read_text()
    for s in F.figure_list(tmp_path / "maps"):
        check_three_formats(tmp_path / "maps", s)
    for (num, den), want in ((("sanm", "baseline"), "0.900"), ((pd, "baseline"), "1.200"), ((pd, "sanm"), "1.333")):
        assert (f"Ratio {num} / {den} of the RMS position error over the 4 points both completed: median {want}, "
                f"10-90 % {want}-{want}; {num} better in {'100' if want < '1' else '0'}%.") in text, text
    ax_x, ax_y = sw.axes
    _sw, rows = SR.load(path)
    grids = {c: SR._grid(rows, sw, ax_x, ax_y, c, "rms_pos_err_m") for c in sw.controllers}
    fig = SR.map_figure(grids, ax_x, ax_y, "rms_pos_err_m", "t")
    panes = [ax for ax in fig.axes if ax.images]
    assert [ax.get_title() for ax in panes] == ["baseline", "sanm", "PDWrench", "sanm / baseline",
                                                "PDWrench / baseline", "PDWrench / sanm"]
    maps, ratios = panes[:3], panes[3:]
    assert len({(ax.images[0].norm.vmin, ax.images[0].norm.vmax) for ax in maps}) == 1
    assert len({(ax.images[0].norm.vmin, ax.images[0].norm.vmax) for ax in ratios}) == 1
    n = ratios[0].images[0].norm
    assert n.vcenter == 1.0 and math.isclose(n.vmin * n.vmax, 1.0) and math.isclose(n.vmax, 4.0 / 3.0)
    for ax, want in zip(ratios, (0.9, 1.2, 4.0 / 3.0)):
        assert np.allclose(np.ma.filled(ax.images[0].get_array(), np.nan), want)
        assert ax.images[0].cmap.name == "RdBu_r"
    assert maps[0].get_subplotspec().rowspan.start == 0 and ratios[0].get_subplotspec().rowspan.start == 1
    labels = sorted(ax.get_ylabel() for ax in fig.axes if not ax.images and ax.get_visible())
    assert labels == [r"RMS $\|x_0 - x_{0,d}\|$ [m]", "ratio of RMS $\\|x_0 - x_{0,d}\\|$ [-]\n(< 1: the first named lower)"]
    F.pyplot().close("all")


def test_the_ratio_scale_is_centred_at_1_even_when_one_side_is_empty():
    from sanm_bringup.sweeps import sweep_report as SR
    for r in (np.array([[0.5, 0.8]]), np.array([[1.2, 3.0]]), np.array([[np.nan, np.nan]])):
        n = SR.ratio_norm(r)
        assert n.vcenter == 1.0 and n.vmin < 1.0 < n.vmax and math.isclose(n.vmin * n.vmax, 1.0)
        assert math.isclose(float(n(1.0)), 0.5)


def test_one_axis_and_monte_carlo_figures_in_three_formats(tmp_path):
    from sanm_bringup.sweeps import sweep_report as SR
    _sw, path = _sweep(tmp_path / "one", {"team.radius": {"grid": [0.5, 1.0]}},
                       controllers=("baseline", "sanm", "sanm:stable+no_remedy"))
    SR.report(path, tmp_path / "one" / "maps")
    assert F.figure_list(tmp_path / "one" / "maps") == ["time_to_failure"]
    check_three_formats(tmp_path / "one" / "maps", "time_to_failure")
    _sw, path = _sweep(tmp_path / "mc", {"plant.m0": {"uniform": [1.0, 9.0]}}, draws=6, seed=1)
    text = SR.report(path, tmp_path / "mc" / "maps").read_text()
    assert F.figure_list(tmp_path / "mc" / "maps") == ["monte_carlo"]
    check_three_formats(tmp_path / "mc" / "maps", "monte_carlo")
    assert "![monte carlo](monte_carlo.png) (also [pdf](monte_carlo.pdf), [svg](monte_carlo.svg))" in text


def test_parameter_labels_carry_units():
    assert F.parameter_label("plant.m0") == "payload mass $m_0$ [kg]"
    assert F.parameter_label("plant.J0", scale=True) == r"payload inertia $J_0$ [$\times$ base]"
    assert F.parameter_label("team.cable_length") == "cable length $l_i$ [m]"
    assert F.parameter_label("disturbances.payload_moment.scale").endswith(r"[$\times$ printed]")


def test_figures_drawn_in_two_processes_are_the_files_one_process_draws(bags, report, tmp_path):
    """build_report draws its figures in two worker processes (report.draw_figures); one
    process draws the same bytes."""
    from sanm_bringup.bags.report import build_report
    out, _rows = report
    build_report(bags, tmp_path / "one", workers=1)
    files = sorted(p.name for p in out.iterdir() if p.suffix in (".png", ".pdf", ".svg"))
    assert files and files == sorted(p.name for p in (tmp_path / "one").iterdir() if p.suffix in (".png", ".pdf", ".svg"))
    for name in files:
        assert (out / name).read_bytes() == (tmp_path / "one" / name).read_bytes(), name
