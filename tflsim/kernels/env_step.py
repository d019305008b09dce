"""The gymnasium environments' step compiled: physics, checks, projection, reward, episode end and
observation of N sub-environments in one call (:class:`tflsim.kernels.env_batch.EnvBatch` drives it).

Like :func:`tflsim.kernels.closed_loop.run`, :func:`env_step` is a template:
:func:`tflsim.kernels.source.loop_source` copies its body into each vehicle's generated module as
``env_step_packed``, its arguments rebuilt from one table (:mod:`tflsim.kernels.packing`) so that a
call costs one argument, where ``law``, ``transverse`` (xi alone), ``xdot``, ``output``,
``output_velocity`` and ``mj_step`` are the vehicle's own.

They repeat :meth:`tflsim.envs.env.PathFollowingEnv.step` on :class:`tflsim.sim.rollout.Rollout` (tests
compare them): the row logged before the step, the servo slip and MuJoCo's warnings, the warm
projection, then the checks in the same order (diverged, left the tube or went back past the
start, state out of its valid set; then an open path's end and the time limit), the reward and
the observation.
"""

from __future__ import annotations

import math

import numba

from paths.compiled import distance_jet, eval2, interval_of, second_order_jet
from tflsim.kernels.closed_loop import (
    SITE,
    follow,
    read_state,
    servo_targets_of,
    settle,
    warning_state,
)
from tflsim.kernels.packing import arguments
from tflsim.sim.rules import (
    BACK_PAST_START,
    FINISHED,
    LEFT_TUBE,
    NEEDS_COLD,
    RUNNING,
    SINGULAR,
    TIME_LIMIT,
    completed,
    off_path,
    physics_time,
    step_reward,
)

#: Indices of ``config`` (float64): physics step (s), control period (s), input limit, the reward's
#: error weight, effort weight, error scale (m) and effort's input scale, time limit (s).
TIMESTEP, PERIOD, LIMIT, W_ERROR, W_EFFORT, E_SCALE, U_SCALE, TIME_LIMIT_S = range(8)
#: Indices of ``flags`` (int64): actuation mode, physics steps a period, observe the transverse
#: coordinates (their count, else 0), observe the state (1/0), write the info columns after the
#: observation (1/0: a one-vehicle env's; a vector env has none); FINISH: the call finishes the
#: ``pending`` sub-environments instead of stepping (1: score them, after a cold projection;
#: 2: fresh starts, observed only; 0: a step).
MODE, SUBSTEPS, OBSERVE_XI, OBSERVE_STATE, INFO, FINISH = range(6)
#: Columns of ``report`` (N, REPORT_WIDTH), what a one-vehicle env reads back in one ``tolist()``:
#: time (s), arc length of the foot (m), progress (m), signed distance (m), the foot's path
#: parameter and segment, at an open path's end (1/0), foot point (m), reward, code, slip (m/s).
(T, ARC, PROGRESS, DIST, U_PATH, SEGMENT, AT_END, FOOT_X, FOOT_Y, REWARD, CODE, SLIP) = range(12)
REPORT_WIDTH = SLIP + 1
#: Added to env_step's count of handed-back cold projections when its row log is nearly full.
ROWS_FULL = 1 << 20
#: Length of ``scratch`` (float64), the compiled step's work space (at least n + 1 and 14 + r).
SCRATCH = 32

# Bound in each generated module (the vehicle's own functions and sizes); placeholders here.
transverse = output = output_velocity = mj_step = env_step_packed = None
R = JET_XI = N = K = 0


def log_row(i, t, u, x, dist, progress, slip, y, s_last, rows, row_count):
    """Vehicle ``i``'s row into ``rows[row_count[0]]`` in :class:`tflsim.sim.result.RowLog`'s columns
    (no transverse coordinates), if ``rows`` has room (a batch without rows has none)."""
    k = row_count[0]
    if k >= rows.shape[0]:
        return
    row, n = rows[k], x.shape[1]
    row[0], row[1], row[2], row[3] = t, u, dist[i], progress[i]
    row[4], row[5], row[6], row[7] = 0.0, 0.0, slip[i], s_last[i]
    for j in range(n):  # by element: a slice copy allocates (the loops have no allocator)
        row[8 + j] = x[i, j]
    row[8 + n], row[9 + n] = y[i, 0], y[i, 1]
    row_count[0] = k + 1


def score(i, path, lower, upper, config, u, steps, dist, at_end, progress, s_last, open_target, x, code, reward):
    """Vehicle ``i``'s episode end into ``code[i]`` (``RUNNING`` if it goes on) and its reward."""
    c = code[i]
    diverged = c != RUNNING
    if not diverged:
        if abs(dist[i]) >= path.tube_radius:
            c = LEFT_TUBE
        elif at_end[i] and s_last[i] < path.length / 2:
            c = BACK_PAST_START
        else:
            for j in range(N):
                if x[i, j] < lower[j] or x[i, j] > upper[j]:
                    c = SINGULAR
    if c == RUNNING:
        if not path.closed and (progress[i] >= open_target[i] - 1e-9 or (at_end[i] and s_last[i] >= path.length / 2)):
            c = FINISHED
        elif steps[i] * config[PERIOD] >= config[TIME_LIMIT_S] - 1e-9:
            c = TIME_LIMIT
    e = math.nan if diverged else dist[i]  # a diverged step counts as at the error scale
    reward[i] = step_reward(config[W_ERROR], config[W_EFFORT], e, u[i], config[E_SCALE], config[U_SCALE])
    code[i] = c


def observe(
    i, path, params, lookahead, curve_s, curve_k, flags, period, u_path, seg, dist, s_last, x, y, previous, fresh,
    obs, report, scratch,
):  # fmt: skip
    """Vehicle ``i``'s observation into ``obs[i]`` (:class:`tflsim.envs.env.PathFollowingEnv`'s table):
    cross-track error, heading error, speed (the output point's motion over the last period, or its
    model velocity on a fresh start), the curvature at ``lookahead`` (L,) m ahead of the foot
    (``s_last[i]``) from the table ``(curve_s, curve_k)``, the transverse coordinates (non-finite
    ones as 0), the state; then, with ``flags[INFO]``, the state twice and the output point ``y[i]``
    (a one-vehicle env's info, copied at once); and the foot point into ``report[i]`` (``scratch``:
    work space, no allocation per call)."""
    velocity, out, jet, point = scratch[:2], scratch[2 : 2 + R], scratch[2 + R : 12 + R], scratch[12 + R : 14 + R]
    # The point at x[i]: y[i] is the projection's, not refreshed when the vehicle diverged this step.
    output(x[i], params, point)
    output_velocity(x[i], params, velocity)
    px, py, dx, dy, ddx, ddy = eval2(path, u_path[i], seg[i])
    report[i, FOOT_X], report[i, FOOT_Y] = px, py
    observe_xi = flags[OBSERVE_XI] > 0
    if observe_xi and JET_XI > 6:
        distance_jet(path, u_path[i], seg[i], dist[i], jet)
    else:  # the transverse coordinates need the distance's partials to second order: from this evaluation
        second_order_jet(dx, dy, ddx, ddy, dist[i], jet)
    tx, ty = jet[2], -jet[1]  # the unit tangent: the normal (jet[1], jet[2]) turned back
    obs[i, 0] = dist[i]
    obs[i, 1] = math.atan2(tx * velocity[1] - ty * velocity[0], tx * velocity[0] + ty * velocity[1])
    # sqrt of the sum of squares: cheaper than math.hypot, whose care against overflow a speed does not need.
    if fresh[i]:
        obs[i, 2] = math.sqrt(velocity[0] * velocity[0] + velocity[1] * velocity[1])
    else:
        ex, ey = point[0] - previous[i, 0], point[1] - previous[i, 1]
        obs[i, 2] = math.sqrt(ex * ex + ey * ey) / period
    previous[i, 0], previous[i, 1] = point[0], point[1]
    fresh[i] = False
    for a in range(len(lookahead)):
        ahead = s_last[i] + lookahead[a]
        if not path.closed:
            ahead = min(max(ahead, 0.0), path.length)
        elif ahead < 0.0 or ahead >= path.length:  # a float modulo is slow: only when it changes ahead
            ahead %= path.length
        j = interval_of(curve_s, ahead)  # np.interp by hand: numba's is slower for one point at a time
        slope = (curve_k[j + 1] - curve_k[j]) / (curve_s[j + 1] - curve_s[j])
        obs[i, 3 + a] = slope * (ahead - curve_s[j]) + curve_k[j]
    k = 3 + len(lookahead)
    if observe_xi:
        transverse(x[i], params, jet[:JET_XI], out)
        for j in range(R):
            obs[i, k + j] = out[j] if math.isfinite(out[j]) else 0.0
        k += R
    if flags[OBSERVE_STATE] > 0:
        for j in range(N):
            obs[i, k + j] = x[i, j]
        k += N
    if flags[INFO] > 0:  # after the observation: the state twice and the output point (the env's info, one copy)
        for j in range(N):
            obs[i, k + j] = x[i, j]
            obs[i, k + N + j] = x[i, j]
        obs[i, k + 2 * N], obs[i, k + 2 * N + 1] = y[i, 0], y[i, 1]


def step_time(i, period, steps, end_time):
    """Vehicle ``i``'s time (s): where its episode ended within its last step, then."""
    return end_time[i] if math.isfinite(end_time[i]) else steps[i] * period


def report_row(i, period, steps, end_time, s_last, progress, dist, u_path, seg, at_end, reward, code, slip, report):
    """Vehicle ``i``'s numbers into ``report[i]`` (its foot point is written by :func:`observe`)."""
    r = report[i]
    r[T], r[ARC], r[PROGRESS], r[DIST] = step_time(i, period, steps, end_time), s_last[i], progress[i], dist[i]
    r[U_PATH], r[SEGMENT], r[AT_END] = u_path[i], seg[i], 1.0 if at_end[i] else 0.0
    r[REWARD], r[CODE], r[SLIP] = reward[i], code[i], slip[i]


def env_step(
    m, d, qpos, qvel, qacc, ctrl, act_vel, warnings, qadr, dadr, ctrl_ids, servo_targets, P, S, pos_states,
    rate_states, rate_joints, path, params, lower, upper, lookahead, curve_s, curve_k, config, flags, u, steps,
    u_path, seg, dist, at_end, y, progress, s_last, open_target, slip_limit, slip, end_time, tg, x, previous,
    fresh, code, reward, pending, obs, rows, row_count, report, scratch,
):  # fmt: skip
    """One control period of every running sub-environment (``code[i] == RUNNING``) under inputs
    ``u`` (N,) (clipped here to the input limit); in a fleet the others come to rest. After every
    physics step the rules of :mod:`tflsim.sim.rules` run: a sub-environment that diverges, leaves the
    tube or goes back past an open path's start ends there (``end_time``, s), its state kept. Scores
    and observes each (a failed warm projection is followed by the cold one here), except those whose
    cold search needs its Python part (rare on the named tracks): they get ``code[i] = NEEDS_COLD``, go
    on moving to the period's end unprojected (checked for divergence only), and the caller projects
    them cold, marks them ``pending`` and calls again with ``flags[FINISH]``.
    Returns their count, plus ``ROWS_FULL`` when ``rows`` has no room for the next step's two rows
    (the caller grows it).

    With ``flags[FINISH]`` set: the rest of a step for the ``pending`` sub-environments (cleared
    here), scored (1, after a cold projection) or not (2, a fresh start), and observed."""
    count, n = qadr.shape[0], x.shape[1]
    mode, period, limit = flags[MODE], config[PERIOD], config[LIMIT]
    cold = 0
    if flags[FINISH] == 0:
        xd, uu = scratch[:n], scratch[n : n + 1]  # the physics phase's work space (observe reuses it later)
        substeps = flags[SUBSTEPS]
        for i in range(count):
            u[i] = min(max(u[i], -limit), limit)
            end_time[i] = math.nan
            pending[i] = code[i] == RUNNING  # takes this step
            if pending[i]:
                log_row(i, steps[i] * period, u[i], x, dist, progress, slip, y, s_last, rows, row_count)
                steps[i] += 1
        for sub in range(substeps):
            stepping = False
            for i in range(count):
                # Stepped on: a running sub-environment, or one whose foot waits for Python's cold search.
                moving = pending[i] and (code[i] == RUNNING or code[i] == NEEDS_COLD)
                stepping |= moving
                if mode == SITE:
                    ctrl[ctrl_ids[i, 0]] = u[i]
                    continue
                if moving:  # (one that ended keeps the state it ended in)
                    read_state(qpos, qvel, qadr[i], dadr[i], S, pos_states, rate_states, rate_joints, x[i])
                    servo_targets_of(x[i], params, u[i], P, rate_states, rate_joints, config[TIMESTEP], xd, uu, tg[i])
                else:
                    tg[i, :] = 0.0  # a finished sub-environment comes to rest until it restarts
                for j in range(K):
                    # A non-finite control makes MuJoCo zero every actuator of the model, the other
                    # vehicles' too: a vehicle whose state is not finite (it stops after this step) gets 0.
                    ctrl[ctrl_ids[i, j]] = tg[i, j] if math.isfinite(tg[i, j]) else 0.0
            if not stepping:
                break
            mj_step(m, d)
            last = sub == substeps - 1
            warned, culprits = warning_state(mode, warnings, qacc, qvel, dadr)
            for i in range(count):
                if not (pending[i] and (code[i] == RUNNING or code[i] == NEEDS_COLD)):
                    continue
                t = physics_time(steps[i] - 1, sub + 1, substeps, period)
                why = settle(
                    mode, i, qpos, qvel, qacc, act_vel, qadr, dadr, ctrl_ids, servo_targets, S, pos_states,
                    rate_states, rate_joints, warned, culprits, slip_limit, tg, x, slip, last,
                )  # fmt: skip
                if why != RUNNING:
                    code[i], end_time[i] = why, t
                elif code[i] == RUNNING:  # a foot waiting for the cold search is checked at the period's end
                    if not follow(path, params, x[i], y, u_path, seg, dist, at_end, progress, s_last, i):
                        code[i] = NEEDS_COLD
                    elif not last and not completed(
                        path.closed, path.length, -1.0, open_target[i], progress[i], at_end[i], s_last[i]
                    ):  # the period's last physics step is scored below, in the episode's order
                        ended = off_path(path.tube_radius, path.length, dist[i], at_end[i], s_last[i])
                        if ended != RUNNING:
                            code[i], end_time[i] = ended, t
        for i in range(count):
            if not pending[i]:
                read_state(qpos, qvel, qadr[i], dadr[i], S, pos_states, rate_states, rate_joints, x[i])
            elif code[i] == NEEDS_COLD:
                pending[i] = False  # the caller projects it cold, then finishes it (flags[FINISH] = 1)
                cold += 1
    scored = flags[FINISH] != 2
    # One loop concludes both a step and a hand-back: each helper it calls is compiled into the kernel once.
    for i in range(count):
        if not pending[i]:
            continue
        pending[i] = False
        if flags[FINISH] == 1:
            code[i] = RUNNING
        if scored:
            score(i, path, lower, upper, config, u, steps, dist, at_end, progress, s_last, open_target, x, code,
                  reward)  # fmt: skip
        observe(i, path, params, lookahead, curve_s, curve_k, flags, period, u_path, seg, dist, s_last, x, y,
                previous, fresh, obs, report, scratch)  # fmt: skip
        report_row(i, period, steps, end_time, s_last, progress, dist, u_path, seg, at_end, reward, code, slip, report)
        if scored and code[i] != RUNNING:  # the row of the state the episode ended in, with no input
            log_row(i, step_time(i, period, steps, end_time), math.nan, x, dist, progress, slip, y, s_last, rows,
                    row_count)  # fmt: skip
    if flags[FINISH] == 0 and rows.shape[0] > 0 and row_count[0] + 2 > rows.shape[0]:
        cold += ROWS_FULL
    return cold


#: :func:`env_step`'s argument table for :func:`tflsim.kernels.packing.pack`: the signature's names, each with its kind.
ARGUMENTS = arguments(env_step, {
    "m": "int", "d": "int", "qpos": "f8_1", "qvel": "f8_1", "qacc": "f8_1", "ctrl": "f8_1", "act_vel": "f8_1",
    "warnings": "i4_1", "qadr": "i8_2", "dadr": "i8_2", "ctrl_ids": "i8_2", "servo_targets": "f8_1", "P": "f8_2",
    "S": "f8_2", "pos_states": "i8_1", "rate_states": "i8_1", "rate_joints": "i8_1", "path": "path",
    "params": "f8_1", "lower": "f8_1", "upper": "f8_1", "lookahead": "f8_1", "curve_s": "f8_1", "curve_k": "f8_1",
    "config": "f8_1", "flags": "i8_1", "u": "f8_1", "steps": "i8_1", "u_path": "f8_1", "seg": "i8_1",
    "dist": "f8_1", "at_end": "b1_1", "y": "f8_2", "progress": "f8_1", "s_last": "f8_1",
    "open_target": "f8_1", "slip_limit": "f8_1", "slip": "f8_1", "end_time": "f8_1", "tg": "f8_2", "x": "f8_2",
    "previous": "f8_2", "fresh": "b1_1", "code": "i8_1", "reward": "f8_1", "pending": "b1_1", "obs": "f8_2",
    "rows": "f8_2", "row_count": "i8_1", "report": "f8_2", "scratch": "f8_1",
})  # fmt: skip


def env_step_shards(tables, handed_back):
    """:func:`env_step` of several batches at once on numba's threads (with a thread-safe layer,
    OpenMP or TBB): ``tables`` (S, L) their packed arguments (:func:`tflsim.kernels.packing.pack`, a row a
    batch), their return values into ``handed_back`` (S,). The hand-off to threads that wait
    spinning is far cheaper than a Python thread pool's. (No ``numba.set_num_threads`` here:
    compiled code that calls it cannot be cached.)"""
    for s in numba.prange(tables.shape[0]):
        handed_back[s] = env_step_packed(tables[s])
