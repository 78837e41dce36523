"""Tracking metrics of one run (pure numpy; the report's numbers).

e_x0 = x0 - x0d [m, ENU]; e_R0 = 1/2 (R0d^T R0 - R0^T R0d)^vee [-] (paper
Eqs. (16) e_x0, (18) e_R0); cable direction error e_qi = q_id x q_i [-] (Eq. (49) e_qi).
"""
from __future__ import annotations

import numpy as np

from sanm_common.so3 import attitude_error


def attitude_error_norms(R: np.ndarray, Rd: np.ndarray) -> np.ndarray:
    """||e_R0|| for stacks (K,3,3)."""
    return np.linalg.norm(attitude_error(R, Rd), axis=-1)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def run_metrics(run: dict) -> dict:
    ex = np.linalg.norm(run["x0"] - run["x0d"], axis=1)
    eR = attitude_error_norms(run["R0"], run["R0d"])
    eq = np.linalg.norm(run["e_q"], axis=2).ravel() if run["e_q"].size else np.array([])
    st = run["status"] or {}
    sim_s = float(run["t"][-1] - run["t"][0]) if len(run["t"]) > 1 else 0.0
    rtf = st.get("rtf", 0.0) or 0.0
    return {
        "rms_pos_err_m": rms(ex), "max_pos_err_m": float(np.max(ex)),
        "rms_att_err": rms(eR), "max_att_err": float(np.max(eR)),
        "rms_cable_dir_err": rms(eq),
        "final_m0_hat": run["m0_hat"][-1].tolist(), "final_j0_hat": run["j0_hat"][-1].tolist(),
        "min_tension_n": float(np.min(run["min_tension"])), "slack": bool(np.any(run["slack"])),
        "slack_episodes": int(st.get("slack_episodes", 0)), "slack_time_s": float(st.get("slack_time", 0.0)),
        "max_impulse_ns": float(st.get("max_impulse", 0.0)),
        "sim_s": sim_s, "wall_s": (st.get("sim_time", sim_s) / rtf) if rtf > 0 else float("nan"),
        "completed": st.get("state") == 2, "status_message": st.get("message", ""),
        "steps": int(len(run["step"])),
    }


def trace_metrics(trace: dict, dt: float) -> dict:
    """The run metrics of a ROS-free loop's trace (sanm_bringup.analysis.numpy_loop: ``e_x``
    (K,3) [m], ``e_R`` (K,3) [-], ``e_q`` (K,n) norms [-], ``min_T`` (K,) [N],
    ``m0_hat``, ``J0_hat`` (K,3)), as :func:`run_metrics` names them for a bag;
    NaN / empty for an empty trace."""
    k = len(trace["t"])
    ex = np.linalg.norm(trace["e_x"], axis=1) if k else np.array([np.nan])
    eR = np.linalg.norm(trace["e_R"], axis=1) if k else np.array([np.nan])
    eq = trace["e_q"].ravel() if k else np.array([np.nan])
    return {"rms_pos_err_m": rms(ex), "max_pos_err_m": float(np.max(ex)),
            "rms_att_err": rms(eR), "max_att_err": float(np.max(eR)), "rms_cable_dir_err": rms(eq),
            "min_tension_n": float(np.min(trace["min_T"])) if k else float("nan"),
            "final_m0_hat": [float(v) for v in trace["m0_hat"][-1]] if k else [],
            "final_j0_hat": [float(v) for v in trace["J0_hat"][-1]] if k else [],
            "sim_s": k * dt}


def true_values(run: dict) -> dict:
    """What SANM's estimates estimate, from the run's own parameters and the plant's
    ground truth (keys of bagio.load_run: params, dist_*): ``m0`` [kg] (NaN when the
    bag has no parameters), ``J0_diag`` (3,) [kg m^2] (the diagonal of the plant's J0,
    what J_bar_0^[j] estimates), and the disturbance the plant applied to the payload at
    the acceleration level, as it enters paper Eqs. (1)-(2) and what phi_bar_x, phi_bar_R
    cancel in Eqs. (22)-(23): ``phi_x`` (K,3) = Delta_x0 / m0 + phi_x [m/s^2, inertial]
    and ``phi_r`` (K,3) = J0^-1 Delta_R0 + phi_R [rad/s^2, payload body] (NaN where a
    step has no /disturbances message)."""
    plant = (run.get("params") or {}).get("plant", {}) or {}
    k = len(run["t"])
    try:
        m0 = float(plant["m0"])
    except (KeyError, TypeError, ValueError):
        m0 = float("nan")
    J0 = np.full((3, 3), np.nan)
    try:
        v = np.asarray(plant["J0"], dtype=float).ravel()
        J0 = np.diag(v) if v.size == 3 else v.reshape(3, 3)
    except (KeyError, TypeError, ValueError):
        pass
    nan3 = np.full((k, 3), np.nan)
    force, moment = run.get("dist_force", nan3), run.get("dist_moment", nan3)
    phi_x, phi_r = run.get("dist_phi_x", nan3), run.get("dist_phi_r", nan3)
    with np.errstate(invalid="ignore", divide="ignore"):
        rot = np.linalg.solve(J0, moment.T).T if np.all(np.isfinite(J0)) else nan3
        return {"m0": m0, "J0_diag": np.diag(J0).copy(), "phi_x": force / m0 + phi_x, "phi_r": rot + phi_r}
