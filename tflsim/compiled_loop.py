"""The closed loop of TFL compiled: state, projection, law, actuation and ``mj_step`` in one
numba function that returns to Python only when its row buffer is full, the run is over,
or a cold projection needs its Python part (scipy's derivative-free search: rare on the
named tracks, more often near a circle's centre).

It repeats :func:`tflsim.simulation.simulate` (with :class:`~tflsim.rollout.Rollout`)
step for step: the same rows, checks and failure reasons (tests compare the two), for
TFL with the distance implicit function, no scenario, on the mujoco backend. Two
actuations: ``SITE`` (one vehicle's own model: ``u`` to its input actuator) and
``JOINT`` (a :class:`models.fleet.Fleet` of N vehicles: the servo targets from the twin).

The vehicle's law, twin and output are sympy expressions printed as numba functions into
a generated module (:func:`generated`) together with :func:`run`'s source; numba caches
its machine code beside that module, in the user's cache folder, so a later process loads
it instead of compiling again (seconds). Rows use :class:`tflsim.result.RowLog`'s columns.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import math
import os
import sys
import tempfile
from pathlib import Path

import numba
import numba.core.options

from controllers.synthesis import abstract_law
from models.codegen import scalar_source
from models.spec import VehicleSpec
from paths import compiled as paths_compiled
from paths import projection
from paths.compiled import cold_project, distance_jet, newton, project_from_many, s_at, travelled
from tflsim.atomic import write_text_atomic
from tflsim.packed import unpack_source

RUNNING, FINISHED, LEFT_TUBE, BACK_PAST_START, SINGULAR, NOT_FINITE, SLIPPED, WARNED, NEEDS_COLD = range(9)
JOINT, SITE = 0, 1

# Bound in each generated module (the vehicle's own functions and sizes); placeholders here. The
# sizes are compile-time constants there: LLVM unrolls the small loops over states and joints,
# which as runtime-length loops cost ~100 ns a vehicle-step each.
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


@numba.njit(nogil=True, cache=True, inline="always")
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
    last foot and its progress (as :class:`tflsim.rollout.Rollout`). Returns ``False``, changing
    nothing but ``y[i]``, when the warm start fails (the caller projects it cold)."""
    output(x, params, y[i])
    u_new, seg_new, d_new, end_new, converged = newton(path, y[i, 0], y[i, 1], u_path[i], seg[i])
    if not (converged and not end_new and abs(d_new) < path.tube_radius):
        return False
    move_foot(path, u_new, seg_new, d_new, end_new, u_path, seg, dist, at_end, progress, s_last, i)
    return True


def follow_cold(path, y, u_path, seg, dist, at_end, progress, s_last, i):
    """Where :func:`follow`'s warm start failed: the cold search from ``y[i]`` and the progress, as
    Rollout does. Returns ``False``, changing nothing, where the search needs its Python part
    (:func:`paths.compiled.cold_project`; the caller hands the vehicle back)."""
    u_new, seg_new, d_new, end_new, found = cold_search(path, y[i, 0], y[i, 1])
    if not found:
        return False
    move_foot(path, u_new, seg_new, d_new, end_new, u_path, seg, dist, at_end, progress, s_last, i)
    return True


def cold_search(p, y1, y2):
    """:func:`paths.compiled.cold_project` as a call of its own (rare: not inlined into the loops)."""
    return cold_project(p, y1, y2)


def project_starts(p, y, u0, seg0, out):
    """:func:`paths.compiled.project_from_many` (a vector env's restarts). Compiled in the generated
    module, whose key covers paths/projection.py: numba's cache in paths/compiled.py would not
    notice a change there."""
    project_from_many(p, y, u0, seg0, out)


def move_foot(path, u_new, seg_new, d_new, end_new, u_path, seg, dist, at_end, progress, s_last, i):
    """Vehicle ``i``'s new foot (parameter, segment, signed distance, at an end) and its progress."""
    u_path[i], seg[i], dist[i], at_end[i] = u_new, seg_new, d_new, end_new
    s = s_at(path, u_new, seg_new)
    progress[i] += travelled(s - s_last[i], path.length, path.closed)
    s_last[i] = s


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
    rate_joints, warned, culprits, slip_limit, tg, x, slip_now,
):  # fmt: skip
    """Vehicle ``i`` after a physics step: its state into ``x[i]``, its largest servo slip (m/s) into
    ``slip_now[i]``; returns ``RUNNING`` or why it diverged (``NOT_FINITE``, ``WARNED``, ``SLIPPED``),
    as :meth:`tflsim.rollout.Rollout.apply` words it."""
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
    too_much_slip = slip > max(slip_limit[i], 1e-9)
    if mine:
        return WARNED
    if too_much_slip:
        return SLIPPED
    return RUNNING if finite else NOT_FINITE


#: The parameters of :func:`run`, for :func:`tflsim.packed.pack` (kind per parameter).
RUN_ARGUMENTS = (
    ("mode", "int"), ("m", "int"), ("d", "int"), ("qpos", "f8_1"), ("qvel", "f8_1"), ("qacc", "f8_1"),
    ("ctrl", "f8_1"), ("act_vel", "f8_1"), ("warnings", "i4_1"), ("qadr", "i8_2"), ("dadr", "i8_2"),
    ("ctrl_ids", "i8_2"), ("servo_targets", "f8_1"), ("P", "f8_2"), ("S", "f8_2"), ("pos_states", "i8_1"),
    ("rate_states", "i8_1"), ("rate_joints", "i8_1"), ("path", "path"), ("params", "f8_1"), ("gains", "f8_1"),
    ("limit", "float"), ("lower", "f8_1"), ("upper", "f8_1"), ("tolerance", "float"), ("timestep", "float"),
    ("period", "float"), ("substeps", "int"), ("k0", "int"), ("k_stop", "int"), ("k_end", "int"), ("every", "int"),
    ("slot0", "int"), ("lap_target", "float"), ("open_target", "f8_1"), ("slip_limit", "f8_1"), ("u_path", "f8_1"),
    ("dist", "f8_1"), ("progress", "f8_1"), ("s_last", "f8_1"), ("seg", "i8_1"), ("at_end", "b1_1"), ("y", "f8_2"),
    ("slip_now", "f8_1"), ("status", "i8_1"), ("stop_step", "i8_1"), ("tg", "f8_2"), ("metrics", "f8_2"),
    ("rows", "f8_3"), ("x", "f8_2"), ("u", "f8_1"), ("work", "f8_1"),
)  # fmt: skip


def run(
    mode, m, d, qpos, qvel, qacc, ctrl, act_vel, warnings, qadr, dadr, ctrl_ids, servo_targets, P, S, pos_states,
    rate_states, rate_joints, path, params, gains, limit, lower, upper, tolerance, timestep, period, substeps,
    k0, k_stop, k_end, every, slot0, lap_target, open_target, slip_limit, u_path, dist, progress, s_last, seg,
    at_end, y, slip_now, status, stop_step, tg, metrics, rows, x, u, work,
):  # fmt: skip
    """Steps ``k0 .. k_stop - 1`` (the row of ``k_end`` is the last; no step after it) of every vehicle.

    ``lap_target``: progress (m) that completes a closed path's run (negative: none, the duration rules).
    Per vehicle i the arrays hold its projection (``u_path, seg, dist, at_end``), progress, output
    point ``y``, last slip, status and the step it stopped at; ``metrics[i]`` accumulates (sum e^2,
    max |e|, rows, max slip, saturated rows). Row of step k: ``rows[ceil(k / every) - slot0, i]``, in
    :class:`tflsim.result.RowLog`'s columns and then the foot's unit tangent (2).
    Work space: ``x`` (N, n), ``u`` (N,), ``work`` (at least 13 + R + n).
    Returns the next step to run (before ``k_stop`` when a vehicle needs Python's cold search).

    Called packed (``run_packed``, :mod:`tflsim.packed`): its arrays are then views numba does not
    own, and views of them (``x[i]``, ``tg[i]``, ``rows[slot, i]``) cost no reference counting,
    ~0.12 us a vehicle-step with arrays numba owns.
    """
    count, n = qadr.shape[0], P.shape[1]
    jet, out, xd, uu = work[:10], work[10 : 12 + R], work[12 + R : 12 + R + n], work[12 + R + n : 13 + R + n]
    for k in range(k0, k_stop):
        slot = (k + every - 1) // every - slot0
        for i in range(count):
            read_state(qpos, qvel, qadr[i], dadr[i], S, pos_states, rate_states, rate_joints, x[i])
            u[i] = 0.0
            if status[i] != RUNNING:
                continue
            e = dist[i]
            ui, raw, saturated, singular, ended, lawful = math.nan, math.nan, False, False, False, False
            if path.closed:
                finished = lap_target >= 0.0 and progress[i] >= lap_target - 1e-9
            else:
                finished = progress[i] >= open_target[i] - 1e-9 or (at_end[i] and s_last[i] >= path.length / 2)
            if finished:
                status[i], ended = FINISHED, True
            elif k == k_end:
                ended = True
            elif abs(e) >= path.tube_radius:
                status[i], ended = LEFT_TUBE, True
            elif at_end[i] and s_last[i] < path.length / 2:
                status[i], ended = BACK_PAST_START, True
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
            metrics[i, 0] += e * e
            metrics[i, 1] = max(metrics[i, 1], abs(e))
            metrics[i, 2] += 1.0
            if saturated:
                metrics[i, 4] += 1.0
            if ended:
                stop_step[i] = k
            if k % every == 0 or ended:
                row = rows[slot, i]
                row[0], row[1], row[2], row[3] = k * period, ui, e, progress[i]
                row[4], row[5], row[6], row[7] = (
                    1.0 if saturated else 0.0,
                    1.0 if singular else 0.0,
                    slip_now[i],
                    s_last[i],
                )
                for j in range(n):  # by element: a slice copy allocates a buffer (see _LOOP_JIT)
                    row[8 + j] = x[i, j]
                row[8 + n], row[9 + n] = y[i, 0], y[i, 1]
                for j in range(R):
                    row[10 + n + j] = out[j] if lawful else math.nan
                # After RowLog's columns, the unit tangent at the foot (for the heading error).
                row[10 + n + R] = jet[2] if lawful else math.nan
                row[11 + n + R] = -jet[1] if lawful else math.nan
        if k == k_end:
            return k_end + 1
        for sub in range(substeps):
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
        warned, culprits = warning_state(mode, warnings, qacc, qvel, dadr)
        cold = False
        for i in range(count):
            if status[i] != RUNNING:
                continue
            why = settle(
                mode, i, qpos, qvel, qacc, act_vel, qadr, dadr, ctrl_ids, servo_targets, S, pos_states, rate_states,
                rate_joints, warned, culprits, slip_limit, tg, x, slip_now,
            )  # fmt: skip
            metrics[i, 3] = max(metrics[i, 3], slip_now[i])
            if why != RUNNING:
                status[i], stop_step[i] = why, k + 1
                continue
            if not (
                follow(path, params, x[i], y, u_path, seg, dist, at_end, progress, s_last, i)
                or follow_cold(path, y, u_path, seg, dist, at_end, progress, s_last, i)
            ):
                status[i], cold = NEEDS_COLD, True
        if cold:
            return k + 1
        running = False
        for i in range(count):
            running |= status[i] == RUNNING
        if not running:
            return k_end + 1
    return k_stop


# The loops compile without numba's reference counting (its private, long-standing option ``_nrt``):
# they allocate nothing, and with it every array argument of every inlined helper and every view
# (``x[i]``) is counted at each call, ~0.2 us a vehicle-step in the env step. Where numba lacks the
# option they compile with the counting (the same numbers, slower).
#: Functions of the generated module that are calls of their own (not inlined).
_CALL_JIT = "@numba.njit(nogil=True, cache=True)\n"
_LOOP_JIT = "@numba.njit(nogil=True, cache=True{})\n".format(
    ", _nrt=False" if hasattr(numba.core.options.DefaultOptions, "_nrt") else ""
)


def cache_folder() -> Path:
    """Where generated loops and their machine code live: ``$TFLSIM_CACHE_DIR``, else the user's
    cache folder (``$XDG_CACHE_HOME/tflsim`` or ``~/.cache/tflsim``), else a temporary folder."""
    base = os.environ.get("TFLSIM_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "tflsim"
    )
    folder = Path(base) / "loops"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError:
        folder = Path(tempfile.mkdtemp(prefix="tflsim-loops-"))
    return folder


def _constants(module) -> list[str]:
    """The names of ``module``'s integer constants (codes, indices), which the generated module imports."""
    sizes = ("R", "JET", "JET_XI", "N", "K", "NPOS", "NRATE")  # the generated module's own
    return sorted(k for k, v in vars(module).items() if k.isupper() and type(v) is int and k not in sizes)


def loop_source(spec: VehicleSpec, relative_degree: int | None = None) -> str:
    """The generated module for ``spec``: its law, twin and output as numba functions, then :func:`run`
    and the environments' :func:`tflsim.compiled_env.env_step` (with its packed wrapper, and
    ``env_step_shards`` for several batches on threads)."""
    from tflsim import compiled_env  # it builds on this module's functions

    law_info, _ = abstract_law(spec, relative_degree)
    sym = spec.symbolic()
    args = (list(sym.x), list(sym.params.values()))
    jet = list(law_info.args[2])
    # The environments observe xi alone: the partials it needs (to order r - 1) and no more.
    used = set().union(*(e.free_symbols for e in law_info.xi))
    jet_xi = 1 + max((jet.index(s) for s in used if s in jet), default=0)
    jit = '@numba.njit(nogil=True, cache=True, inline="always")\n'
    own = _constants(sys.modules[__name__])
    parts = [
        f"# Generated by tflsim.compiled_loop for the {spec.name} (relative degree {law_info.relative_degree}).",
        "import math\n\nimport numba\nimport numpy as np\n",
        "from paths.compiled import cold_project, distance_jet, eval2, interval_of, newton, project_from_many, s_at",
        "from paths.compiled import second_order_jet, travelled",
        "from paths.compiled import PathData",
        f"from tflsim.compiled_loop import {', '.join(own)}, saturate",
        f"from tflsim.compiled_env import {', '.join(sorted(set(_constants(compiled_env)) - set(own)))}",
        "from tflsim.mujoco_c import mj_step_external as mj_step",
        "from tflsim.packed import as_pointer\n",
        f"R = {law_info.relative_degree}\nJET = {len(jet)}\nJET_XI = {jet_xi}",
        f"N = {len(spec.state_names)}\nK = {len(spec.joint_positions)}",
        f"NPOS = {len(spec.state_names) - len(spec.rate_states)}\nNRATE = {len(spec.rate_states)}\n",
        jit + scalar_source("law", law_info.args, [*law_info.xi, law_info.drift, law_info.gain]),
        jit + scalar_source("transverse", (*law_info.args[:2], jet[:jet_xi]), list(law_info.xi)),
        jit + scalar_source("xdot", (*args, [sym.u]), list(sym.f + sym.g * sym.u)),
        jit + scalar_source("output", args, list(sym.h)),
        jit + scalar_source("output_velocity", args, list(sym.h.jacobian(sym.x) * sym.f)),
        *(_CALL_JIT + inspect.getsource(f) for f in (cold_search, project_starts)),
        *(
            jit + inspect.getsource(f)
            for f in (read_state, servo_targets_of, move_foot, follow, follow_cold, warning_state, settle)
        ),
        *(
            jit + inspect.getsource(f)
            for f in (compiled_env.log_row, compiled_env.score, compiled_env.observe, compiled_env.report_row)
        ),
        *(_LOOP_JIT + inspect.getsource(f) for f in (run, compiled_env.env_step)),
        unpack_source("run_packed", "run", RUN_ARGUMENTS),
        unpack_source("env_step_packed", "env_step", compiled_env.ARGUMENTS),
        "@numba.njit(nogil=True, cache=True, parallel=True)\n" + inspect.getsource(compiled_env.env_step_shards),
    ]
    return "\n".join(parts)


@functools.cache
def generated(spec: VehicleSpec, relative_degree: int | None = None):
    """The generated module for ``spec`` (:func:`run` and ``env_step`` with their packed wrappers
    ``run_packed`` and ``env_step_packed``, and ``env_step_shards``), written once to the cache
    folder, content-addressed, and imported."""
    from tflsim import compiled_env, packed

    source = loop_source(spec, relative_degree)
    # The key covers what run inlines from other files too: numba's cache would not notice them.
    modules = (sys.modules[__name__], compiled_env, packed, paths_compiled, projection)
    inlined = "".join(inspect.getsource(m) for m in modules)
    digest = hashlib.sha256((source + inlined + numba.__version__).encode()).hexdigest()[:16]
    name = f"tflsim_loop_{spec.name}_{digest}"
    file = cache_folder() / f"{name}.py"
    if not file.exists():
        write_text_atomic(file, source)
    module_spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    module_spec.loader.exec_module(module)
    return module
