"""Path-following metrics of a run, named with their units (``e_rms_m``, ``t_converge_s``, ...)."""

from __future__ import annotations

import math

import numpy as np

from tflsim.result import Result


def time_to_converge(times: np.ndarray, errors: np.ndarray, tolerance: float) -> float:
    """First time after which |error| stays below ``tolerance`` (s); ``nan`` if it never does."""
    above = np.flatnonzero(np.abs(errors) >= tolerance)
    if len(above) == 0:
        return 0.0
    if above[-1] == len(errors) - 1:
        return math.nan
    return float(times[above[-1] + 1])


def metrics(result: Result, *, tolerance: float = 0.05) -> dict[str, float]:
    """Metrics of ``result`` (computed from its series alone, so a recording read back gives the same).

    Args:
      tolerance: cross-track error (m) that counts as converged.

    Returns:
      ``e_rms_m``, ``e_mean_m`` (mean |e|), ``e_max_m`` over the run and ``e_rms_converged_m``,
      ``e_max_converged_m`` after convergence; ``t_converge_s``; ``final_error_m``;
      ``invariance_error_m`` (largest |e| of a run started on Gamma*, else nan); ``progress_m``;
      ``completion`` (fraction of the path, or of the requested laps' length); ``lap_time_s``
      (closed paths; nan before a lap); ``mean_speed_mps`` along the path; ``heading_error_rms_rad``;
      ``u_rms``; ``saturated_steps``; ``singular_steps``; ``max_lateral_slip_mps`` (the largest velocity
      error of the constraint servos: no-slip and, where the speed is servoed, speed; 0 for ode);
      ``steps_per_s``
      (control steps per wall-clock second).
    """
    t, e = result.times, result.errors
    t_conv = time_to_converge(t, e, tolerance)
    after = e[t >= t_conv] if math.isfinite(t_conv) else np.array([math.nan])
    progress = float(result.progress[-1])
    lap_time = math.nan
    if result.path_closed and progress >= result.path_length:
        lap_time = float(t[np.argmax(result.progress >= result.path_length)])
    duration = float(t[-1]) if len(t) else 0.0
    return {
        "e_rms_m": float(np.sqrt(np.mean(e**2))),
        "e_mean_m": float(np.mean(np.abs(e))),
        "e_max_m": float(np.max(np.abs(e))),
        "e_rms_converged_m": float(np.sqrt(np.mean(after**2))),
        "e_max_converged_m": float(np.max(np.abs(after))),
        "t_converge_s": t_conv,
        "final_error_m": float(e[-1]),
        "invariance_error_m": float(np.max(np.abs(e))) if result.started_on_path else math.nan,
        "progress_m": progress,
        "completion": min(1.0, max(0.0, progress / result.target_progress)) if result.target_progress > 0 else math.nan,
        "lap_time_s": lap_time,
        "mean_speed_mps": progress / duration if duration > 0 else math.nan,
        "heading_error_rms_rad": float(np.sqrt(np.mean(result.heading_errors**2))),
        "u_rms": float(np.sqrt(np.nanmean(result.inputs**2))) if np.isfinite(result.inputs).any() else math.nan,
        "saturated_steps": int(np.sum(result.saturated)),
        "singular_steps": int(np.sum(result.singular)),
        "max_lateral_slip_mps": float(np.max(result.max_slip)),
        "steps_per_s": len(t) / result.wall_time if result.wall_time > 0 else math.nan,
    }
