"""The closed loop's rules, written once: status codes, their reasons and the checks that end a run.

Plain scalar Python: the Python loops (:class:`tflsim.sim.rollout.Rollout`) call these functions, and
:mod:`tflsim.kernels.closed_loop` copies their source into each vehicle's generated module, so the
compiled loops apply the same rule to the same floats. The checks run after every physics step
(not only at control updates), so a vehicle that leaves the tube or diverges between two control
updates ends there, whatever the control period. The servo slip alone is judged at a period's last
physics step: a scenario changes the speed servos' target at a control update, and a servo takes a
few physics steps to follow a new target, which is no failure of the constraints.
"""

from __future__ import annotations

import math

RUNNING, FINISHED, LEFT_TUBE, BACK_PAST_START, SINGULAR, NOT_FINITE, SLIPPED, WARNED, NEEDS_COLD = range(9)
#: An environment's episode beyond a run's endings: truncated at its time limit.
TIME_LIMIT = 9

#: How each ending is worded (``t``: time, s; ``e``: |cross-track error|, m; ``slip``: m/s).
REASONS = {
    FINISHED: "reached the end of the path",
    LEFT_TUBE: "left the path's tube (|e| = {e:.3g} m) at t = {t:.3f} s",
    BACK_PAST_START: "went back past the start of the open path at t = {t:.3f} s",
    SINGULAR: "controller singular at t = {t:.3f} s",
    NOT_FINITE: "simulation diverged at t = {t:.3f} s",
    SLIPPED: "simulation diverged at t = {t:.3f} s (constraint slip {slip:.3g} m/s)",
    WARNED: "simulation diverged at t = {t:.3f} s (MuJoCo warning)",
}


#: How an environment's episode ends, where its words differ from a run's: its state bounds are no
#: controller's singularity, and it has a time limit.
EPISODE_REASONS = {
    **REASONS,
    SINGULAR: "state left its valid set (singular) at t = {t:.3f} s",
    TIME_LIMIT: "time limit",
}


def reason(code: int, *, t: float, e: float = math.nan, slip: float = math.nan, words: dict[int, str] = REASONS) -> str:
    """The words of ending ``code`` at time ``t`` (s), with ``|e|`` (m) and the slip (m/s) it names
    (``words``: :data:`REASONS`, or :data:`EPISODE_REASONS` for an environment)."""
    return words[code].format(t=t, e=e, slip=slip)


def physics_time(k, sub, substeps, period):
    """Time (s) after physics step ``sub`` (0 .. ``substeps``) of control step ``k``: ``k * period``
    at a control update, and in between on the grid the period's physics steps divide."""
    return (k + sub / substeps) * period


def completed(closed, length, lap_target, open_target, progress, at_end, s):
    """Whether a run has completed its path: ``lap_target`` m of progress on a closed path (negative:
    no lap target, the duration rules), else ``open_target`` m or an open path's far end."""
    if closed:
        return lap_target >= 0.0 and progress >= lap_target - 1e-9
    return progress >= open_target - 1e-9 or (at_end and s >= length / 2)


def off_path(tube_radius, length, distance, at_end, s):
    """``LEFT_TUBE`` where the output point's ``distance`` (m) reaches the tube radius,
    ``BACK_PAST_START`` where its foot went back past an open path's start, else ``RUNNING``."""
    if abs(distance) >= tube_radius:
        return LEFT_TUBE
    if at_end and s < length / 2:
        return BACK_PAST_START
    return RUNNING


def divergence(finite, warned, slip, slip_limit):
    """After a physics step: ``WARNED`` (MuJoCo warned), ``SLIPPED`` (a constraint servo's velocity
    error ``slip`` above ``slip_limit``, m/s), ``NOT_FINITE`` (the state is not finite) or ``RUNNING``."""
    if warned:
        return WARNED
    if slip > max(slip_limit, 1e-9):
        return SLIPPED
    return RUNNING if finite else NOT_FINITE


def step_reward(w_error, w_effort, e, u, e_scale, u_scale):
    """An environment step's reward: 1, less ``w_error`` x the output point's distance ``|e|`` (m)
    from the path over ``e_scale`` (m) and capped at 1, less ``w_effort`` x ``(u / u_scale)^2``.

    A distance beyond ``e_scale``, and a non-finite one (a divergence), counts as ``e_scale``. With
    ``w_effort`` 0, every step is worth 1 - w_error min(|e|, E) / E in [1 - w_error, 1]: among
    episodes of the same length, a higher return is a smaller mean error (where the error stays
    within E), and an episode that leaves the tube early forgoes the rest of its steps, as if it
    stayed beyond E.
    """
    distance = abs(e) / e_scale
    if not distance <= 1.0:  # beyond the scale, or NaN
        distance = 1.0
    return 1.0 - w_error * distance - w_effort * (u / u_scale) * (u / u_scale)


def physics_steps(period: float, timestep: float) -> int:
    """The physics steps (of ``timestep`` s) in a control period of ``period`` s.

    Raises:
      ValueError: ``period`` is not a whole number of physics steps: the rows' times would not be
        the simulated ones.
    """
    steps = max(1, round(period / timestep))
    if abs(steps * timestep - period) > 1e-9 * max(period, timestep):
        lower, upper = max(1, math.floor(period / timestep)) * timestep, math.ceil(period / timestep) * timestep
        raise ValueError(
            f"the control period {period:g} s is not a whole number of physics steps ({timestep:g} s): "
            f"give {lower:g} s or {upper:g} s, or another physics time step"
        )
    return steps
