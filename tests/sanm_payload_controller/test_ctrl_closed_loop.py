"""Whole chain (payload -> tension planner/cables -> attitude) on the independent test plant.

Short runs (2 cores): they catch sign/frame errors anywhere in the chain, which
unit tests of single equations cannot. Evidence for the parameter choices in
docs/equations.md §6-§7 came from longer runs of the same harness.
"""
import numpy as np

from sanm_common.reference import Reference

from spc_testkit import RigidCablePlant, base_params, simulate

RHO = [1.0, 0.0, 0.0, -0.5, 0.8660254037844386, 0.0, -0.5, -0.8660254037844386, 0.0]


def _params_with_feedforward() -> dict:
    """base_controller.yaml with the cable feedforward these short-run claims were
    measured with (configuration Q of docs/closed_loop.md §6.2: kw 25, omega_id
    feedforward filtered at 2 Hz). The base file's own defaults (no feedforward, kw 40)
    trade Group A's lag error (9 mm) for stability at Group B's cable tilt; the
    scenario tests in tests/integration cover them."""
    d = base_params()
    d["controller"].update({"kw": 25.0, "cable_feedforward": "filtered", "cable_ff_hz": 2.0})
    return d


def _plant(m0=1.0, J0=(0.125, 0.125, 1 / 6)):
    return RigidCablePlant(m0=m0, J0=list(J0), rho=RHO, l=[1, 1, 1], m=[1, 1, 1], J=[0.04, 0.04, 0.08])


def test_group_a_baseline_tracks_paper_circle():
    d = _params_with_feedforward()
    d["sanm"]["enabled"] = False
    log, _ = simulate(d, Reference.from_dict(d["reference"]), _plant(), 2.5)
    late = log["t"] > 1.0
    assert log["e_x"][late].max() < 3e-3          # [m]  (paper Group A: "close to zero")
    assert log["e_R"][late].max() < 1e-3
    assert log["T"].min() > 0.0                    # cables stay taut
    assert log["e_q"].max() < 0.05


def test_heavy_payload_baseline_stays_bounded():
    d = _params_with_feedforward()
    d["sanm"]["enabled"] = False
    log, _ = simulate(d, Reference.from_dict(d["reference"]), _plant(5.0, (0.688, 0.594, 0.783)), 2.0)
    assert np.all(np.isfinite(log["e_x"])) and log["e_x"].max() < 0.15
    assert log["T"].min() > 0.0
