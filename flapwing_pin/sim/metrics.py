"""Metrics of a simulation result, as written to ``metrics.json`` (docs/simulation.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .result import SimulationResult
from .store import atomic_write_text

SETTLING_FRACTION = 0.05  # settling band: 5 % of the initial error
STEADY_WINDOW_S = 2.0  # [s] window of the steady-state lift range
FINAL_WINDOW_S = 1.0  # [s] window of the final error ratio
PARAM_MOVE_FRACTION = 0.01  # an Ω̂ entry counts as updated past 1 % of its initial value


def _json_float(x):
    x = float(x)
    return x if math.isfinite(x) else None


def settling_time(t: np.ndarray, error: np.ndarray, fraction: float = SETTLING_FRACTION):
    """Settling time of an error series.

    The first time after which every joint's |error| stays within ``fraction`` of the initial
    largest |error|; ``None`` if it never does (or the initial error is zero).
    """
    scale = np.abs(error[0]).max()
    if scale == 0.0:
        return None
    outside = np.any(np.abs(error) > fraction * scale, axis=1)
    if not outside.any():
        return float(t[0])
    last = int(np.flatnonzero(outside)[-1])
    return None if last == t.size - 1 else float(t[last + 1])


def compute_metrics(result: SimulationResult, layout=None) -> dict:
    """The issue's metrics from a result.

    Parameters
    ----------
    result
        A finished run.
    layout
        The controller's :class:`~flapwing_pin.aero.OmegaLayout`, to count updated parameters
        per section (adaptive laws only).
    """
    t = result.t
    n = result["q_d"].shape[1]
    q_err = result["q"][:, -n:] - result["q_d"]
    v_err = result["v"][:, -n:] - result["v_d"]
    tau = result["tau"]
    settle = settling_time(t, q_err)
    split = settle if settle is not None else t[-1] / 2
    transient, steady = t <= split, t > split
    out = {
        "status": result.status,
        "duration_s": result.duration,
        "settling_time_s": settle,
        "peak_torque_Nm": {
            "all": np.abs(tau).max(axis=0).tolist(),
            "transient": np.abs(tau[transient]).max(axis=0).tolist(),
            "steady_state": (np.abs(tau[steady]).max(axis=0).tolist() if steady.any() else None),
            "split_time_s": float(split),
        },
    }
    if "total_lift" in result.series:
        window = t >= t[-1] - STEADY_WINDOW_S
        lift = result["total_lift"][window]
        out["steady_lift_N"] = [float(lift.min()), float(lift.max())]
    final = t >= t[-1] - FINAL_WINDOW_S
    q0, v0 = np.abs(q_err[0]).max(), np.abs(v_err[0]).max()
    out["final_error_ratio"] = {
        "position": _json_float(np.abs(q_err[final]).max() / q0) if q0 else None,
        "velocity": _json_float(np.abs(v_err[final]).max() / v0) if v0 else None,
    }
    after5 = t >= 5.0
    if after5.any():
        out["error_ratio_after_5s"] = {
            "position": _json_float(np.abs(q_err[after5]).max() / q0) if q0 else None,
            "velocity": _json_float(np.abs(v_err[after5]).max() / v0) if v0 else None,
        }
    lyap = result["lyapunov"]
    if np.all(np.isfinite(lyap)) and lyap.size > 1:
        inc = float(np.max(np.diff(lyap)))
        out["lyapunov_max_increase"] = max(inc, 0.0)
        out["lyapunov_max_increase_relative"] = max(inc, 0.0) / max(abs(float(lyap[0])), 1e-300)
        out["lyapunov_initial_final"] = [float(lyap[0]), float(lyap[-1])]
    if "omega_hat" in result.series and layout is not None:
        omega = result["omega_hat"]
        initial = omega[0]
        moved = np.abs(omega - initial).max(axis=0)
        threshold = np.where(initial != 0.0, PARAM_MOVE_FRACTION * np.abs(initial), 1e-12)
        updated = moved > threshold
        per_section = {}
        for i, name in enumerate(layout.section_names):
            per_section[name] = {kind: int(updated[layout.block(i, kind)].sum())
                                 for kind in ("D", "L")}
            per_section[name]["total"] = per_section[name]["D"] + per_section[name]["L"]
        out["params_updated"] = per_section
    if "alpha" in result.series:
        alpha = np.degrees(result["alpha"])
        out["alpha_range_deg"] = [[float(a.min()), float(a.max())] for a in alpha.T]
    out["wall_time_s"] = result.wall_time_s
    out["real_time_factor"] = (result.duration / result.wall_time_s
                               if result.wall_time_s > 0 else None)
    out["message"] = result.message
    return out


def write_metrics(metrics: dict, folder) -> Path:
    """Write ``metrics.json`` atomically."""
    path = Path(folder) / "metrics.json"
    atomic_write_text(path, json.dumps(metrics, indent=2))
    return path
