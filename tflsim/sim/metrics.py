"""Path-following metrics of a run, named with their units (``e_rms_m``, ``t_converge_s``, ...)."""

from __future__ import annotations

import math

import numpy as np

from tflsim.sim.result import Result


def time_to_converge(times: np.ndarray, errors: np.ndarray, tolerance: float) -> float:
    """First time after which |error| stays below ``tolerance`` (s); ``nan`` if it never does."""
    above = np.flatnonzero(np.abs(errors) >= tolerance)
    if len(above) == 0:
        return 0.0
    if above[-1] == len(errors) - 1:
        return math.nan
    return float(times[above[-1] + 1])


def convergence_tolerance(tube_radius: float, path_length: float) -> float:
    """The cross-track error (m) that counts as converged by default: 1 % of the path's scale, so it
    scales with the problem from a 1 m circle to a race track (an absolute figure would call a 50 m/s
    car's invariance error non-convergence, or any error of a small vehicle converged).

    The scale is the path's tube radius (m), or where that is wider than a circle as long as the
    path (``path_length / 2 pi``, m: a straight line's tube is unbounded), that circle's radius.

    Raises:
      ValueError: no positive scale (e.g. a recording that does not hold the tube radius).
    """
    scale = min(tube_radius, path_length / (2 * math.pi))
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(
            f"no path scale (tube radius {tube_radius}, length {path_length}) for the convergence tolerance; "
            "give tolerance= (m)"
        )
    return 0.01 * scale


def metrics(result: Result, *, tolerance: float | None = None) -> dict[str, float]:
    """Metrics of ``result`` (computed from its series alone, so a recording read back gives the same).

    Args:
      tolerance: cross-track error (m) that counts as converged; ``None``:
        :func:`convergence_tolerance` of the run's path.

    Returns:
      ``e_rms_m``, ``e_mean_m`` (mean |e|), ``e_max_m`` over the run and ``e_rms_converged_m``,
      ``e_max_converged_m`` after convergence; ``t_converge_s``; ``final_error_m``;
      ``invariance_error_m`` (largest |e| of a run started on Gamma*, else nan); ``progress_m``;
      ``completion`` (fraction of the path, or of the requested laps' length); ``lap_time_s``
      (closed paths; nan before a lap); ``mean_speed_mps`` along the path; ``heading_error_rms_rad``;
      ``u_rms``; ``saturated_steps``; ``singular_steps``; ``max_lateral_slip_mps`` (the largest velocity
      error of the constraint servos: no-slip and, where the speed is servoed, speed; 0 for ode);
      ``steps_per_s`` (control steps per wall-clock second); ``tolerance_m``, the convergence
      tolerance used; and of the controller's optimisations (:func:`solve_metrics`): ``solves``,
      ``solver_failures``, ``solve_ms_median``, ``solve_ms_p99``, ``solve_ms_max``, ``realtime_factor``.
    """
    accumulator = MetricsAccumulator(tolerance=tolerance)
    accumulator.add(result)
    return accumulator.finish(result)


class MetricsAccumulator:
    """:func:`metrics` of a run whose rows arrive in consecutive chunks (Results of a chunk each,
    as :func:`tflsim.runs.simulation.simulate` hands them to ``on_chunk``), in constant memory.

    Args:
      tolerance: cross-track error (m) that counts as converged; ``None``:
        :func:`convergence_tolerance` of the run's path (from the first chunk).
    """

    def __init__(self, *, tolerance: float | None = None) -> None:
        if tolerance is not None and not (tolerance > 0 and math.isfinite(tolerance)):
            raise ValueError(f"the convergence tolerance must be a positive number of metres, got {tolerance!r}")
        self.tolerance = tolerance
        self.rows = 0
        self.sums = dict.fromkeys(("e2", "abs_e", "heading2", "u2", "u_count", "saturated", "singular"), 0.0)
        self.e_max = -math.inf
        self.max_slip = -math.inf
        self.ever_above = False  # some |e| >= tolerance
        self.pending = False  # the latest row was above: no row has converged after it yet
        self.t_after = 0.0  # time of the first row after the latest one above
        self.after = [0.0, 0, -math.inf]  # sum e^2, rows, max |e| since then
        self.lap_time = math.nan
        self.last_t = 0.0
        self.last_e = math.nan
        self.last_progress = 0.0

    def add(self, chunk: Result) -> None:
        """Take the next rows (a :class:`Result` of consecutive rows)."""
        t, e = chunk.times, chunk.errors
        if self.tolerance is None:
            self.tolerance = convergence_tolerance(chunk.tube_radius, chunk.path_length)
        if len(t) == 0:
            return
        above = np.abs(e) >= self.tolerance
        hits = np.flatnonzero(above)
        if len(hits):
            self.ever_above = True
            last = hits[-1]
            self.pending = last == len(e) - 1
            if not self.pending:
                self.t_after = float(t[last + 1])
            tail = e[last + 1 :]
            self.after = [float(np.sum(tail**2)), len(tail), float(np.max(np.abs(tail), initial=-math.inf))]
        else:
            if self.pending:
                self.pending, self.t_after = False, float(t[0])
            self.after[0] += float(np.sum(e**2))
            self.after[1] += len(e)
            self.after[2] = max(self.after[2], float(np.max(np.abs(e))))
        sums = self.sums
        sums["e2"] += float(np.sum(e**2))
        sums["abs_e"] += float(np.sum(np.abs(e)))
        sums["heading2"] += float(np.sum(chunk.heading_errors**2))
        finite = np.isfinite(chunk.inputs)
        sums["u2"] += float(np.sum(chunk.inputs[finite] ** 2))
        sums["u_count"] += int(np.sum(finite))
        sums["saturated"] += int(np.sum(chunk.saturated))
        sums["singular"] += int(np.sum(chunk.singular))
        self.e_max = max(self.e_max, float(np.max(np.abs(e))))
        self.max_slip = max(self.max_slip, float(np.max(chunk.max_slip)))
        lapped = chunk.progress >= chunk.path_length
        if chunk.path_closed and math.isnan(self.lap_time) and lapped.any():
            self.lap_time = float(t[np.argmax(lapped)])  # the first crossing, as metrics() takes it
        self.rows += len(t)
        self.last_t, self.last_e, self.last_progress = float(t[-1]), float(e[-1]), float(chunk.progress[-1])

    def finish(self, run: Result) -> dict[str, float]:
        """The metrics, with the outcome and wall time from ``run``: the Result :func:`simulate` returned
        (with ``keep_rows=False``, its last chunk with the outcome)."""
        n, sums = self.rows, self.sums
        if self.tolerance is None:
            self.tolerance = convergence_tolerance(run.tube_radius, run.path_length)
        # Never above: converged from the start; above at the last row: never converged.
        t_conv = (math.nan if self.pending else self.t_after) if self.ever_above else 0.0
        converged = math.isfinite(t_conv) and self.after[1] > 0
        progress = self.last_progress
        lap_time = self.lap_time if run.path_closed and progress >= run.path_length else math.nan
        return {
            "e_rms_m": math.sqrt(sums["e2"] / n),
            "e_mean_m": sums["abs_e"] / n,
            "e_max_m": self.e_max,
            "e_rms_converged_m": math.sqrt(self.after[0] / self.after[1]) if converged else math.nan,
            "e_max_converged_m": self.after[2] if converged else math.nan,
            "t_converge_s": t_conv,
            "final_error_m": self.last_e,
            "invariance_error_m": self.e_max if run.started_on_path else math.nan,
            "progress_m": progress,
            "completion": min(1.0, max(0.0, progress / run.target_progress)) if run.target_progress > 0 else math.nan,
            "lap_time_s": lap_time,
            "mean_speed_mps": progress / self.last_t if self.last_t > 0 else math.nan,
            "heading_error_rms_rad": math.sqrt(sums["heading2"] / n),
            "u_rms": math.sqrt(sums["u2"] / sums["u_count"]) if sums["u_count"] else math.nan,
            "saturated_steps": int(sums["saturated"]),
            "singular_steps": int(sums["singular"]),
            "max_lateral_slip_mps": self.max_slip,
            "steps_per_s": n / run.wall_time if run.wall_time > 0 else math.nan,
            "tolerance_m": self.tolerance,
            **solve_metrics(run.solves),
        }


def solve_metrics(solves: np.ndarray) -> dict[str, float]:
    """The cost of a controller's optimisations (:attr:`Result.solves`, (m, 3): time s, wall time s,
    failed).

    Returns:
      ``solves`` (count), ``solver_failures`` (failed or not converged), ``solve_ms_median``,
      ``solve_ms_p99``, ``solve_ms_max`` (wall time a solve, ms, over all of them) and
      ``realtime_factor``: the 99th-percentile solve time over the solve period (the median time
      between solves); above 1 the controller could not keep its period in real time on this
      machine. NaN where there are no solves (or, for the factor, fewer than two).
    """
    solves = np.asarray(solves, dtype=float).reshape(-1, 3)
    wall_ms = solves[:, 1] * 1e3
    count = len(solves)
    p99 = float(np.percentile(wall_ms, 99)) if count else math.nan
    period = float(np.median(np.diff(solves[:, 0]))) if count > 1 else math.nan
    return {
        "solves": count,
        "solver_failures": int(np.sum(solves[:, 2] != 0)),
        "solve_ms_median": float(np.median(wall_ms)) if count else math.nan,
        "solve_ms_p99": p99,
        "solve_ms_max": float(np.max(wall_ms)) if count else math.nan,
        "realtime_factor": p99 / (period * 1e3) if period > 0 else math.nan,
    }


def bound_violations(
    states: np.ndarray, bounds: tuple[np.ndarray, np.ndarray, np.ndarray], *, tolerance: float = 1e-6
) -> dict[str, float]:
    """How often and how far a run's states left the vehicle's bounds ``lower <= C x <= upper``
    (:meth:`models.Vehicle.linear_bounds`: the car's steering angle, the 1-trailer's hitch angle).

    Args:
      states: (k, n). bounds: ``(C (m, n), lower (m,), upper (m,))``. tolerance: an excess (in the
        bound's unit) that does not count (a solver keeps bounds to its tolerance).

    Returns:
      ``bound_violation_steps`` (rows beyond a bound by more than ``tolerance``) and
      ``bound_violation_max`` (the largest excess, 0 where none, inf for a state that is not finite;
      NaN without bounds).
    """
    C, lower, upper = bounds
    if len(C) == 0:
        return {"bound_violation_steps": 0, "bound_violation_max": math.nan}
    values = np.asarray(states, dtype=float) @ C.T
    excess = np.maximum(values - upper, lower - values).max(axis=1, initial=-math.inf)
    excess = np.where(np.isnan(excess), math.inf, excess)  # a state that is not finite is out of bounds
    return {
        "bound_violation_steps": int(np.sum(excess > tolerance)),
        "bound_violation_max": float(max(0.0, excess.max(initial=0.0))),
    }
