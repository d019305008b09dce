"""The closed loop of TFL compiled: state, projection, law, actuation and ``mj_step`` in one
numba function that returns to Python only when its row buffer is full, the run is over,
or a cold projection needs its Python part (scipy's derivative-free search: rare on the
named tracks, more often near a circle's centre).

It repeats :func:`tflsim.runs.simulation.simulate` (with :class:`~tflsim.sim.rollout.Rollout`)
step for step: the same rows, checks and failure reasons (tests compare the two), for
TFL with the distance implicit function, no scenario, on the mujoco backend. Two
actuations: ``SITE`` (one vehicle's own model: ``u`` to its input actuator) and
``JOINT`` (a :class:`models.fleet.Fleet` of N vehicles: the servo targets from the twin).

This module holds :func:`run` and the helpers it shares with the environments' step
(:mod:`tflsim.kernels.env_step`) as plain Python templates: :mod:`tflsim.kernels.source` copies
their source, with the vehicle's law, twin and output printed from sympy, into each vehicle's
generated module, where numba compiles them. Rows use :class:`tflsim.sim.result.RowLog`'s columns.
"""

from __future__ import annotations

import math

import numba

from paths.compiled import INLINED, cold_project, distance_jet, newton, project_from_many, s_at, travelled
from tflsim.kernels.packing import arguments

# The status codes are the rules' (re-exported: the drivers read them as ``closed_loop.X``).
from tflsim.sim.rules import BACK_PAST_START as BACK_PAST_START
from tflsim.sim.rules import FINISHED as FINISHED
from tflsim.sim.rules import LEFT_TUBE as LEFT_TUBE
from tflsim.sim.rules import NEEDS_COLD as NEEDS_COLD
from tflsim.sim.rules import NOT_FINITE as NOT_FINITE
from tflsim.sim.rules import RUNNING as RUNNING
from tflsim.sim.rules import SINGULAR as SINGULAR
from tflsim.sim.rules import SLIPPED as SLIPPED
from tflsim.sim.rules import WARNED as WARNED
from tflsim.sim.rules import completed, divergence, off_path, physics_time

JOINT, SITE = 0, 1

# Bound in each generated module (the vehicle's own functions and sizes); placeholders here. The
# sizes are compile-time constants there: LLVM unrolls the small loops over states and joints,
# which as runtime-length loops would dominate a vehicle-step.
law = xdot = output = output_velocity = mj_step = None
R = JET = N = K = NPOS = NRATE = 0


def read_state(qpos, qvel, qadr, dadr, S, pos_states, rate_states, rate_joints, x):
    """The thesis state ``x`` (n,) of one vehicle from MuJoCo's coordinates (its joint table)."""
    for a in range(NPOS):
        acc = 0.0
        for j in range(K):
            acc += S[a, j] * qpos[qadr[j]]
        x[pos_states[a]] = acc
    for a in range(NRATE):
        x[rate_states[a]] = qvel[dadr[rate_joints[a]]]


@numba.njit(cache=True, **INLINED)
def saturate(numerator, gain, limit):
    """(u, raw, nan) as :meth:`controllers.base.Controller.saturate` for ``numerator / gain``."""
    if gain != 0.0:
        raw = numerator / gain
    elif numerator != 0.0:
        raw = math.copysign(math.inf, numerator)
    else:
        raw = 0.0
    if math.isnan(raw):
        return 0.0, raw, True
    return min(max(raw, -limit), limit), raw, False


def servo_targets_of(x, params, u, P, rate_states, rate_joints, timestep, xd, uu, tg):
    """A fleet copy's servo targets ``tg`` (k,) at state ``x`` (n,) under input ``u``: the joint
    velocities ``P (f + g u)``; a rate joint's, ``x_i + h x_i'`` (``xd``, ``uu``: scratch)."""
    uu[0] = u
    xdot(x, params, uu, xd)
    for j in range(K):
        acc = 0.0
        for a in range(N):
            acc += P[j, a] * xd[a]
        tg[j] = acc
    for a in range(NRATE):
        tg[rate_joints[a]] = x[rate_states[a]] + timestep * xd[rate_states[a]]


def follow(path, params, x, y, u_path, seg, dist, at_end, progress, s_last, i):
    """Vehicle ``i`` at state ``x`` (n,): its output point into ``y[i]``, the warm projection from its
    last foot, where that fails the cold search, and its progress (as :class:`tflsim.sim.rollout.Rollout`).
    Returns ``False``, changing nothing but ``y[i]``, where the cold search needs its Python part
    (:func:`paths.compiled.cold_project`; the caller hands the vehicle back)."""
    output(x, params, y[i])
    u_new, seg_new, d_new, end_new, converged = newton(path, y[i, 0], y[i, 1], u_path[i], seg[i])
    if not (converged and not end_new and abs(d_new) < path.tube_radius):
        u_new, seg_new, d_new, end_new, found = cold_search(path, y[i, 0], y[i, 1])
        if not found:
            return False
    # One foot update for both searches: each inlined copy adds to the kernel's compile.
    u_path[i], seg[i], dist[i], at_end[i] = u_new, seg_new, d_new, end_new
    s = s_at(path, u_new, seg_new)
    progress[i] += travelled(s - s_last[i], path.length, path.closed)
    s_last[i] = s
    return True


def cold_search(p, y1, y2):
    """:func:`paths.compiled.cold_project` as a call of its own (rare: not inlined into the loops)."""
    return cold_project(p, y1, y2)


def project_starts(p, y, u0, seg0, out):
    """:func:`paths.compiled.project_from_many` (a vector env's restarts). Compiled in the generated
    module, whose key covers paths/projection.py: numba's cache in paths/compiled.py would not
    notice a change there."""
    project_from_many(p, y, u0, seg0, out)


def warning_state(mode, warnings, qacc, qvel, dadr):
    """(MuJoCo warned, culprits) after a physics step, clearing MuJoCo's warning counters (the next
    step sees only its own). One vehicle warns in SITE mode, as Rollout reads it; in a fleet a
    warning stops only the running copies whose motion is not finite (``culprits``: the copies,
    running or stopped, whose motion is not finite; all running ones when there are none: the
    warning cannot be placed)."""
    warned = False
    for w in range(len(warnings)):
        warned |= warnings[w] != 0
        warnings[w] = 0  # read once: the next step sees only its own warnings
    culprits = 0
    if warned and mode == JOINT:
        for i in range(dadr.shape[0]):  # stopped copies too: one left at NaN warns at every step
            for j in range(dadr.shape[1]):
                if not (math.isfinite(qacc[dadr[i, j]]) and math.isfinite(qvel[dadr[i, j]])):
                    culprits += 1
                    break
    return warned, culprits


def settle(
    mode, i, qpos, qvel, qacc, act_vel, qadr, dadr, ctrl_ids, servo_targets, S, pos_states, rate_states,
    rate_joints, warned, culprits, slip_limit, tg, x, slip_now, last,
):  # fmt: skip
    """Vehicle ``i`` after a physics step: its state into ``x[i]``, its largest servo slip (m/s) into
    ``slip_now[i]``; returns ``RUNNING`` or why it diverged (``NOT_FINITE``, ``WARNED``, ``SLIPPED``),
    as :meth:`tflsim.sim.rollout.Rollout.apply` words it."""
    read_state(qpos, qvel, qadr[i], dadr[i], S, pos_states, rate_states, rate_joints, x[i])
    finite = True
    for j in range(N):
        finite &= math.isfinite(x[i, j])
    slip, slip_nan = 0.0, False
    for j in range(len(servo_targets) if mode == SITE else K):
        if mode == SITE:
            error = abs(act_vel[ctrl_ids[i, 1 + j]] - servo_targets[j])
        else:
            error = abs(qvel[dadr[i, j]] - tg[i, j])
        slip_nan |= math.isnan(error)
        slip = max(slip, error)
    if slip_nan:
        slip = math.nan  # as numpy's max
    slip_now[i] = slip
    mine = warned
    if warned and mode == JOINT and culprits > 0:
        mine = False
        for j in range(K):
            mine |= not (math.isfinite(qacc[dadr[i, j]]) and math.isfinite(qvel[dadr[i, j]]))
    # The slip is judged at the period's last physics step (``last``; see tflsim.sim.rules).
    return divergence(finite, mine, slip, slip_limit[i] if last else math.inf)


def write_row(row, t, ui, e, progress, saturated, singular, slip, s, x, y, out, jet, lawful):
    """One row in :class:`tflsim.sim.result.RowLog`'s columns, then the foot's unit tangent (2): the law's
    outputs ``out`` and the tangent from ``jet`` where the law ran (``lawful``), else NaN."""
    n = x.shape[0]
    row[0], row[1], row[2], row[3] = t, ui, e, progress
    row[4], row[5], row[6], row[7] = 1.0 if saturated else 0.0, 1.0 if singular else 0.0, slip, s
    for j in range(n):  # by element: a slice copy allocates a buffer (see kernel_source._LOOP_JIT)
        row[8 + j] = x[j]
    row[8 + n], row[9 + n] = y[0], y[1]
    for j in range(R):
        row[10 + n + j] = out[j] if lawful else math.nan
    row[10 + n + R] = jet[2] if lawful else math.nan
    row[11 + n + R] = -jet[1] if lawful else math.nan


def count_row(metrics, e, saturated):
    """A row into a vehicle's ``metrics`` (sum e^2, max |e|, rows, max slip, saturated rows)."""
    metrics[0] += e * e
    metrics[1] = max(metrics[1], abs(e))
    metrics[2] += 1.0
    if saturated:
        metrics[4] += 1.0


def end_within(
    i, t, path, lap_target, open_target, progress, at_end, s_last, dist, slip_now, x, y, status, stop_time,
    metrics, row, out, jet,
):  # fmt: skip
    """After a physics step: vehicle ``i`` ends at time ``t`` (s) where it left the tube or went back
    past an open path's start (a completed run is not checked: it ends at the control update), with
    the row of the state it ended in (no input) into ``row``."""
    if completed(path.closed, path.length, lap_target, open_target[i], progress[i], at_end[i], s_last[i]):
        return
    code = off_path(path.tube_radius, path.length, dist[i], at_end[i], s_last[i])
    if code == RUNNING:
        return
    status[i], stop_time[i] = code, t
    count_row(metrics[i], dist[i], False)
    write_row(row, t, math.nan, dist[i], progress[i], False, False, slip_now[i], s_last[i], x[i], y[i], out, jet, False)


def run(
    mode, m, d, qpos, qvel, qacc, ctrl, act_vel, warnings, qadr, dadr, ctrl_ids, servo_targets, P, S, pos_states,
    rate_states, rate_joints, path, params, gains, limit, lower, upper, tolerance, timestep, period, substeps,
    k0, k_stop, k_end, every, slot0, lap_target, open_target, slip_limit, u_path, dist, progress, s_last, seg,
    at_end, y, slip_now, status, stop_time, resume, tg, metrics, rows, x, u, work,
):  # fmt: skip
    """Steps ``k0 .. k_stop - 1`` (the row of ``k_end`` is the last; no step after it) of every vehicle.

    ``lap_target``: progress (m) that completes a closed path's run (negative: none, the duration rules).
    Per vehicle i the arrays hold its projection (``u_path, seg, dist, at_end``), progress, output
    point ``y``, last slip, status and the time it stopped (s); ``metrics[i]`` accumulates (sum e^2,
    max |e|, rows, max slip, saturated rows). Row of step k: ``rows[ceil(k / every) - slot0, i]``, in
    :class:`tflsim.sim.result.RowLog`'s columns and then the foot's unit tangent (2); a vehicle that ends
    within step k's period writes its last row into the slot of step k + 1.
    The rules of :mod:`tflsim.sim.rules` run after every physics step. ``resume[0]``: 0, or the physics
    step of ``k0``'s period to go on from (after a cold hand-back within it; set here, cleared on entry).
    Work space: ``x`` (N, n), ``u`` (N,), ``work`` (at least 13 + R + n).
    Returns the next step to run (before ``k_stop`` when a vehicle needs Python's cold search).

    Compiled packed (``run_packed``, :mod:`tflsim.kernels.packing`): this body on arrays rebuilt from one
    table, views numba does not own, whose views (``x[i]``, ``tg[i]``, ``rows[slot, i]``) cost no
    reference counting.
    """
    count, n = qadr.shape[0], P.shape[1]
    jet, out, xd, uu = work[:10], work[10 : 12 + R], work[12 + R : 12 + R + n], work[12 + R + n : 13 + R + n]
    sub0 = resume[0]
    resume[0] = 0
    for k in range(k0, k_stop):
        slot = (k + every - 1) // every - slot0
        after = (k + every) // every - slot0  # the slot of step k + 1: a run that ends within the period
        if sub0 > 0:  # going on within step k's period: the vehicles handed back are checked first
            t = physics_time(k, sub0, substeps, period)
            for i in range(count):
                if status[i] == RUNNING:
                    end_within(i, t, path, lap_target, open_target, progress, at_end, s_last, dist, slip_now, x, y,
                               status, stop_time, metrics, rows[after, i], out, jet)  # fmt: skip
        for i in range(count):
            if sub0 > 0:
                break
            read_state(qpos, qvel, qadr[i], dadr[i], S, pos_states, rate_states, rate_joints, x[i])
            u[i] = 0.0
            if status[i] != RUNNING:
                continue
            e = dist[i]
            ui, raw, saturated, singular, ended, lawful = math.nan, math.nan, False, False, False, False
            if completed(path.closed, path.length, lap_target, open_target[i], progress[i], at_end[i], s_last[i]):
                status[i], ended = FINISHED, True
            elif k == k_end:
                ended = True
            else:
                # Off the path here only after a cold hand-back at a period's end (else its physics step saw it).
                code = off_path(path.tube_radius, path.length, e, at_end[i], s_last[i])
                if code != RUNNING:
                    status[i], ended = code, True
                else:
                    lawful = True
                    kappa = distance_jet(path, u_path[i], seg[i], e, jet)
                    valid = not at_end[i] and abs(e) < path.tube_radius and abs(kappa * e) < 1.0
                    law(x[i], params, jet[:JET], out)
                    numerator = -out[R]
                    for j in range(R):
                        numerator -= gains[j] * out[j]
                    singular = (not valid) or abs(out[R + 1]) < tolerance
                    for j in range(N):
                        singular |= x[i, j] < lower[j] or x[i, j] > upper[j]
                    ui, raw, nan = saturate(numerator, out[R + 1], limit)
                    singular |= nan
                    saturated = nan or ui != raw
                    if singular:
                        status[i], ui, ended = SINGULAR, math.nan, True
                    else:
                        u[i] = ui
            count_row(metrics[i], e, saturated)
            if ended:
                stop_time[i] = physics_time(k, 0, substeps, period)
            if k % every == 0 or ended:
                write_row(rows[slot, i], physics_time(k, 0, substeps, period), ui, e, progress[i], saturated,
                          singular, slip_now[i], s_last[i], x[i], y[i], out, jet, lawful)  # fmt: skip
        if k == k_end:
            return k_end + 1
        for sub in range(sub0, substeps):
            for i in range(count):
                if mode == SITE:
                    ctrl[ctrl_ids[i, 0]] = u[i]
                    continue
                if sub > 0:
                    read_state(qpos, qvel, qadr[i], dadr[i], S, pos_states, rate_states, rate_joints, x[i])
                if status[i] == RUNNING:
                    servo_targets_of(x[i], params, u[i], P, rate_states, rate_joints, timestep, xd, uu, tg[i])
                else:
                    tg[i, :] = 0.0  # a stopped vehicle comes to rest
                for j in range(K):
                    # A non-finite control makes MuJoCo zero every actuator of the model, the other
                    # vehicles' too: a vehicle whose state is not finite (it stops after this step) gets 0.
                    ctrl[ctrl_ids[i, j]] = tg[i, j] if math.isfinite(tg[i, j]) else 0.0
            mj_step(m, d)
            last = sub == substeps - 1
            t = physics_time(k, sub + 1, substeps, period)
            warned, culprits = warning_state(mode, warnings, qacc, qvel, dadr)
            cold = False
            for i in range(count):
                if status[i] != RUNNING:
                    continue
                why = settle(
                    mode, i, qpos, qvel, qacc, act_vel, qadr, dadr, ctrl_ids, servo_targets, S, pos_states,
                    rate_states, rate_joints, warned, culprits, slip_limit, tg, x, slip_now, last,
                )  # fmt: skip
                if last:
                    metrics[i, 3] = max(metrics[i, 3], slip_now[i])
                if why != RUNNING:
                    status[i], stop_time[i] = why, t
                    continue
                if not follow(path, params, x[i], y, u_path, seg, dist, at_end, progress, s_last, i):
                    status[i], cold = NEEDS_COLD, True
                    continue
                end_within(i, t, path, lap_target, open_target, progress, at_end, s_last, dist, slip_now, x, y,
                           status, stop_time, metrics, rows[after, i], out, jet)  # fmt: skip
            if cold:
                if last:
                    return k + 1
                resume[0] = sub + 1
                return k
            running = False
            for i in range(count):
                running |= status[i] == RUNNING
            if not running:
                return k_end + 1
        sub0 = 0
    return k_stop


#: :func:`run`'s argument table for :func:`tflsim.kernels.packing.pack`: the signature's names, each with its kind.
RUN_ARGUMENTS = arguments(run, {
    "mode": "int", "m": "int", "d": "int", "qpos": "f8_1", "qvel": "f8_1", "qacc": "f8_1", "ctrl": "f8_1",
    "act_vel": "f8_1", "warnings": "i4_1", "qadr": "i8_2", "dadr": "i8_2", "ctrl_ids": "i8_2",
    "servo_targets": "f8_1", "P": "f8_2", "S": "f8_2", "pos_states": "i8_1", "rate_states": "i8_1",
    "rate_joints": "i8_1", "path": "path", "params": "f8_1", "gains": "f8_1", "limit": "float", "lower": "f8_1",
    "upper": "f8_1", "tolerance": "float", "timestep": "float", "period": "float", "substeps": "int", "k0": "int",
    "k_stop": "int", "k_end": "int", "every": "int", "slot0": "int", "lap_target": "float", "open_target": "f8_1",
    "slip_limit": "f8_1", "u_path": "f8_1", "dist": "f8_1", "progress": "f8_1", "s_last": "f8_1", "seg": "i8_1",
    "at_end": "b1_1", "y": "f8_2", "slip_now": "f8_1", "status": "i8_1", "stop_time": "f8_1", "resume": "i8_1",
    "tg": "f8_2", "metrics": "f8_2", "rows": "f8_3", "x": "f8_2", "u": "f8_1", "work": "f8_1",
})  # fmt: skip
