"""Gymnasium environments: one vehicle following a path, stepped by the simulator's own core.

A step is one compiled call (:class:`tflsim.kernels.env_batch.EnvBatch`) on the mujoco backend without
a scenario, else the Python step on :class:`tflsim.sim.rollout.Rollout`; the two give the same
numbers to 1e-9 (tested), and the Python step reproduces ``tflsim run --loop python`` bit for bit.
One difference: in the observation that ends an episode by divergence, the compiled step
evaluates the transverse coordinates at the last foot point, the Python step at a fresh one.

Registered ids (after ``import tflsim``, or ``gymnasium.make("tflsim:tflsim/Car-v0")``):
``tflsim/<Vehicle>-v0`` for every registered vehicle: ``tflsim/Unicycle-v0``, ``tflsim/Car-v0``,
``tflsim/Hovercraft-v0``, ``tflsim/Trailer-v0``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from controllers.observation import OBSERVATION_BOUND, Observer
from paths import Path
from paths.compiled import path_data
from paths.projection import Projection
from tflsim.envs.render import TopView, record_episode
from tflsim.envs.task import TaskOptions, resolve_task
from tflsim.kernels import closed_loop as loop
from tflsim.kernels.drivers import Plant, joint_plant, own_model_plant
from tflsim.kernels.env_batch import EnvBatch, EnvTask, Feet, applied_input, checked_action, observed, projection_of
from tflsim.kernels.env_step import ARC, CODE, DIST, PROGRESS, REWARD, SLIP, T
from tflsim.runs.simulation import InitialCondition
from tflsim.sim import rules
from tflsim.sim.result import Result, RowLog, build_result
from tflsim.sim.rollout import Rollout
from tflsim.sim.scenarios import get_scenario


class PathFollowingEnv(gym.Env):
    """A vehicle of the thesis following a path; the action sets the vehicle's input ``u``.

    ## Action space

    ``Box(-1, 1, (1,), float32)``: ``u = a x action_limit`` (beyond +-1 clipped), the input of the
    vehicle (``vehicle.spec.input``): yaw rate (unicycle, trailer; rad/s), steering rate (car;
    rad/s), yaw torque (hovercraft; N m). ``action_limit`` defaults to the vehicle's input limit
    ``u_max``, the one every controller of the comparison has. With ``normalize_action=False``:
    ``Box(-u_max, u_max, (1,), float64)``, the input itself, applied exactly as given.

    ## Observation space

    ``Box(-B, B, (2 + K + r [+ n],), float32)``, B the largest float32 (a NaN of a diverging step
    is 0), from the state as measured (with any noise); each component in its unit, or with
    ``normalize_observation=True`` divided by its scale:

    ======  ==============================================================  ======  ==============
    index   observation                                                     unit    scale
    ======  ==============================================================  ======  ==============
    0       signed cross-track error of the output point (left +)           m       tube radius R
    1       heading error: direction of the output point's motion minus     rad     pi
            the path's tangent at its closest point, in (-pi, pi]
    2       speed of the output point over the last control period          m/s     nominal V
            (at reset: the model's at nominal speed)
    3..     path curvature at the K look-ahead distances ahead of the       1/m     the path's
            closest point (``lookahead``, m; default 0, 1, 2, 4 s at V;             largest |kappa|
            clamped to an open path's end; interpolated every 0.5 m)
    ..      transverse coordinates xi_2..xi_r = (L_f alpha, ...) of the      m/s,    R (V/R)^(k-1)
            TFL law (alpha, the signed distance xi_1, is index 0; the        m/s^2
            trailer's r = 3 is Remark 4.4.2's approximation), at the
            measured speed where the scenario measures it
    ..      the raw state x (only with ``include_state=True``)              per     1
                                                                            state
    ======  ==============================================================  ======  ==============

    :attr:`observation_layout` gives the columns of the full row and their factors
    (:func:`controllers.observation.observation_layout`).

    ## Rewards

    Per step: ``1 - error_weight * min(|e|, E) / E - effort_weight * (u / action_limit)^2``, e the
    cross-track error (m), E ``error_scale`` (default a tenth of the path's tube radius R, where a
    run fails), weights 1 and 0 by default (:func:`tflsim.sim.rules.step_reward`). So a step is
    worth at most 1 and an episode of the registered 3,000 steps at most 3,000; among episodes
    that stay within E of the path, the return is 3,000 x (1 - mean |e| / E), and an episode that
    leaves the tube forgoes its remaining steps. Ordering policies by return orders them by their
    tracking error (tested against e_rms: TFL, a detuned TFL, pure pursuit, a random policy).

    ## Starting state

    On the path, then offset sideways by ``U(-a, a)`` m, ``a = min(offset_range, tube / 2)``,
    and in heading by ``U(-heading_range, heading_range)`` rad; at arc length ``U(0, L)`` on a
    closed path (``random_start=True``), else 0. ``reset(options={"s": .., "offset": ..,
    "heading_offset": .., "state": (..)})`` sets them exactly. The same seed gives the same episode.

    ## Info

    Small values only (a vector env copies or pickles every info, every step):

    =========================  ===================================================  ======
    key                        value                                                unit
    =========================  ===================================================  ======
    ``state``                  the state as measured (n,)                           per state
    ``true_state``             the true state (n,)                                  per state
    ``time``                   simulated time                                       s
    ``s``                      arc length of the output point's closest point       m
    ``progress``               arc length travelled (unwrapped over laps)           m
    ``cross_track_error``      signed cross-track error of the true output point    m
    ``measured_speed_factor``  the speed as measured over nominal (a stall)
    ``output``                 the true output point (2,)                           m
    ``reason``                 why the episode ended ("" while it runs)
    =========================  ===================================================  ======

    The output point's projection onto the path (a :class:`paths.projection.Projection`, which
    refers to the path) is the env's :attr:`projection`.

    ## Episode end

    Terminated: the output point leaves the path's tube, the state leaves its valid set
    (singular), or the simulation diverges. Truncated: the registered ``max_episode_steps``
    (3,000 steps, 30 s at the default period, :data:`tflsim.envs.defaults.EPISODE_STEPS`; its info
    ``reason`` stays ""), the end of an open path, or ``time_limit`` s (default 1.5 x the path's
    length at the vehicle's speed). Long-horizon evaluation: ``gymnasium.make(id,
    max_episode_steps=-1)`` (the env's own ``time_limit`` alone).

    Args:
      vehicle: a registered vehicle name. vehicle_params: its parameters (SI).
      path: a path spec or a :class:`paths.Path`; default per vehicle (:data:`tflsim.envs.defaults.DEFAULT_PATHS`).
      backend: ``"mujoco"`` or ``"ode"``.
      scenario: disturbances (``tflsim.sim.scenarios.get_scenario`` spec).
      include_state, include_transverse: observation parts.
      render_mode: ``"rgb_array"`` (MuJoCo's offscreen renderer, a top view following the
        vehicle) or ``"rerun"`` (each episode written to ``rrd_path``, formatted with ``episode``).
      compiled: step in compiled code (:mod:`tflsim.kernels.env_step`: one call a step, 10-15x
        faster, the same numbers to 1e-9) or in Python (``False``); ``None``: compiled where it
        applies (the mujoco backend, no scenario, a path with compiled geometry).
      task_options: the task's keywords, as :class:`tflsim.envs.task.TaskOptions` lists them
        (``control_period``, ``physics``, ``time_limit``, ``offset_range``, ``heading_range``,
        ``random_start``, ``error_weight``, ``effort_weight``, ``error_scale``, ``lookahead``,
        ``normalize_action``, ``action_limit``, ``normalize_observation``), the same for the vector
        env; :attr:`task` holds them resolved for the vehicle and path.

    Raises:
      TypeError: an unknown keyword (named, with the valid ones).
      ValueError: an option out of its range (named).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "rerun"], "render_fps": 30}

    def __init__(
        self,
        vehicle: str = "car",
        path: str | Path | None = None,
        *,
        vehicle_params: dict[str, float] | None = None,
        backend: str = "mujoco",
        scenario: str = "none",
        include_state: bool = False,
        include_transverse: bool = True,
        render_mode: str | None = None,
        rrd_path: str = "tflsim-episode-{episode}.rrd",
        render_size: tuple[int, int] = (480, 640),
        compiled: bool | None = None,
        **task_options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        options = TaskOptions.from_keywords(task_options, owner="PathFollowingEnv")
        self.task = resolve_task(vehicle, path, vehicle_params=vehicle_params, options=options)
        self.vehicle, self.path, self.control_period = self.task.vehicle, self.task.path, options.control_period
        self.rollout = Rollout(
            self.vehicle,
            self.path,
            backend=backend,
            period=options.control_period,
            physics=options.physics,
            disturbances=get_scenario(scenario),
        )
        self.render_mode, self.rrd_path, self.render_size = render_mode, rrd_path, render_size
        self.include_state, self.include_transverse = include_state, include_transverse
        self._lower, self._upper = self.vehicle.state_bounds()
        self._observer = Observer(
            self.vehicle,
            self.path,
            lookahead=self.task.lookahead,
            period=options.control_period,
            transverse=include_transverse,
            include_state=include_state,
            curvature=self.task.curvature,
        )
        self.action_space = self.task.action_space()
        self._action_mapping = self.task.action_mapping
        w_error, w_effort, e_scale, u_scale = self.task.reward_parameters
        self._reward_weights, self._reward_scales = (w_error, w_effort), (e_scale, u_scale)
        observe_xi = self._observer.observe_xi
        size = 3 + len(self.task.lookahead) + observe_xi + (self.vehicle.n if include_state else 0)
        self.observation_layout = self.task.observation_layout(observe_xi=observe_xi, observe_state=include_state)
        bound = OBSERVATION_BOUND
        self.observation_space = gym.spaces.Box(-bound, bound, shape=self.observation_layout[0].shape, dtype=np.float32)
        # The compiled step's row: the full observation row, the state twice, the output point (env_step.observe).
        n = self.vehicle.n
        self._row_parts = (
            slice(0, size),
            slice(size, size + n),
            slice(size + n, size + 2 * n),
            slice(size + 2 * n, None),
        )
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self.control_period))}
        self.episode = 0
        self._top_view: TopView | None = None  # made by the first render()
        self._ended = True
        self._task = self._compiled_task(compiled, scenario)
        self._batch: EnvBatch | None = None  # the compiled step's batch of one, from the first reset

    def _compiled_task(self, compiled: bool | None, scenario: str) -> EnvTask | None:
        """The compiled step's task, or ``None`` for the Python step.

        Raises:
          ValueError: ``compiled=True`` where the compiled step does not apply (names why).
        """
        why = ""
        if self.rollout.plant.backend != "mujoco":
            why = "the ode backend steps in Python"
        elif self.rollout.disturbances.parts:
            why = f"scenario {scenario!r} acts in the Python step"
        else:
            try:
                data = path_data(self.path)
            except TypeError as error:
                why = str(error)
        if why:
            if compiled:
                raise ValueError(f"compiled=True does not apply here: {why}; pass compiled=None or False")
            return None
        if compiled is False:
            return None
        return self.task.compiled(
            path_data=data,
            observe_xi=self._observer.observe_xi,
            observe_state=self.include_state,
            max_slip_ratio=self.rollout.max_slip_ratio,
        )

    def _plant_now(self) -> Plant:
        """The rollout's model and the data its reset made, for the compiled step."""
        plant = self.rollout.plant
        if plant.fleet is not None:
            return joint_plant(plant.fleet, plant.data)
        return own_model_plant(plant.physics, plant.data)

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._finish_recording()
        options = dict(options or {})
        unknown = set(options) - {"s", "offset", "heading_offset", "state"}
        if unknown:
            raise ValueError(f"reset options {sorted(unknown)} unknown; use s, offset, heading_offset or state")
        low, high = self.task.start_limits()
        drawn = {"s": 0.0}
        for key, lower, upper in zip(("offset", "heading_offset", "s"), low, high):
            drawn[key] = float(self.np_random.uniform(lower, upper))
        state = options.pop("state", None)
        initial = InitialCondition(**{**drawn, **options}, state=None if state is None else tuple(state))
        self.initial = initial
        self.rollout.seed = int(self.np_random.integers(2**63 - 1))
        self.rollout.reset(initial.resolve(self.vehicle, self.path), near_s=initial.near_s)
        self._observer.reset()
        self.episode += 1
        self._ended, self._reason, self._failed = False, "", False
        self._measured = self.rollout.measured_state()
        if self._task is not None:
            if self._batch is None:
                self._batch = EnvBatch(self._task, self._plant_now(), rows=1024)
            else:
                self._batch.use(self._plant_now())  # a new MjData each reset: repack
            self._batch.start(np.array([0]), self.rollout.x[None], feet=Feet.of([self.rollout.projection]))
            row = self._batch.obs[0].copy()
            return self._observed(row), self._info_compiled("", self._batch.report[0].tolist(), row)
        return self._observed(self._observation()), self._info("")

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._ended:
            raise RuntimeError("the episode has ended; call reset() first")
        value = applied_input(checked_action(action, (1,)).item(), *self._action_mapping)
        batch = self._batch
        if batch is not None:  # the compiled step (tflsim.kernels.env_batch): one call
            batch.u[0] = value
            batch.step()
            report = batch.report[0].tolist()  # one conversion for every number read below
            if report[CODE] != loop.RUNNING:
                self._end_compiled(int(report[CODE]), report)
                terminated = self._failed
                truncated = not terminated
            else:
                terminated = truncated = False
            row = batch.obs[0].copy()  # one copy: the observation and the info's arrays are views of it
            return (
                self._observed(row),
                report[REWARD],
                terminated,
                truncated,
                self._info_compiled(self._reason, report, row),
            )
        u = value
        reason = self.rollout.apply(u)
        terminated = bool(reason)
        truncated = False
        if not reason:
            reason = self.rollout.left_tube()
            if not reason and (np.any(self.rollout.x < self._lower) or np.any(self.rollout.x > self._upper)):
                reason = rules.reason(rules.SINGULAR, t=self.rollout.t, words=rules.EPISODE_REASONS)
            terminated = bool(reason)
        if not reason:
            reason = "" if self.path.closed else self.rollout.completed(1.0)
            if not reason and self.rollout.t >= self.task.time_limit - 1e-9:
                reason = rules.EPISODE_REASONS[rules.TIME_LIMIT]
            truncated = bool(reason)
        diverged = terminated and "diverged" in reason  # counts as at the error scale
        e = math.nan if diverged else self.rollout.projection.distance
        reward = rules.step_reward(*self._reward_weights, e, u, *self._reward_scales)
        self._measured = self.rollout.measured_state() if not diverged else self.rollout.x
        if terminated or truncated:
            self._ended = True
            self.rollout.record(math.nan)
            self._reason, self._failed = reason, terminated
            self._finish_recording()
        return self._observed(self._observation()), float(reward), terminated, truncated, self._info(reason)

    def _end_compiled(self, code: int, report: list[float]) -> None:
        """The compiled step's episode ended with ``code``."""
        self._ended = True
        self._reason = rules.reason(
            code, t=report[T], e=abs(report[DIST]), slip=report[SLIP], words=rules.EPISODE_REASONS
        )
        self._failed = code not in (loop.FINISHED, rules.TIME_LIMIT)
        self._finish_recording()

    def _info_compiled(self, reason: str, report: list[float], row: np.ndarray) -> dict[str, Any]:
        """:meth:`_info` from the compiled step's ``report`` (its row as a list) and the copy ``row``
        of its observation row (the state twice and the output point follow the observation)."""
        _, state, true_state, output = self._row_parts
        return {
            "state": row[state],
            "true_state": row[true_state],
            "time": report[T],
            "s": report[ARC],
            "progress": report[PROGRESS],
            "cross_track_error": report[DIST],
            "measured_speed_factor": 1.0,
            "output": row[output],
            "reason": reason,
        }

    def _true_state(self) -> np.ndarray:
        return self._batch.x[0] if self._batch is not None else self.rollout.x

    def _log(self) -> RowLog:
        """The episode's rows so far."""
        if self._batch is None:
            return self.rollout.log
        return RowLog.from_table(self.vehicle.n, self._batch.row_table())

    def episode_result(self) -> Result:
        """The episode so far as a :class:`~tflsim.sim.result.Result` (the simulator's type)."""
        extra_row = None
        if not self._ended:
            extra_row = self.rollout.row(math.nan) if self._batch is None else self._current_row()
        return build_result(
            self._log(),
            self.path,
            target_progress=self.path.length if self.path.closed else self.rollout.target_progress,
            started_on_path=self.initial.on_path,
            status="failed" if self._failed else "ok",
            reason=self._reason or "running",
            wall_time=math.nan,
            extra_row=extra_row,
        )

    def _current_row(self) -> tuple:
        """:meth:`tflsim.sim.rollout.Rollout.row` of the compiled step's state, with no input."""
        b = self._batch
        t = int(b.steps[0]) * self.control_period
        return t, b.x[0], math.nan, b.dist[0], b.progress[0], False, False, b.slip[0], b.y[0], b.s_last[0], ()

    # ------------------------------------------------------------------ observation
    def _observed(self, row: np.ndarray) -> np.ndarray:
        """The observation (m,) float32 from a step's full row (:func:`tflsim.kernels.env_batch.observed`)."""
        return observed(row[None], *self.observation_layout)[0]

    def _observation(self) -> np.ndarray:
        """The full row of the Python step (:meth:`controllers.observation.Observer.row`)."""
        x = self._measured
        projection = None
        if x is not self.rollout.x:  # measured with noise: its own output point's projection
            projection = self.path.project(self.vehicle.output(x), hint=self.rollout.projection)
        projection = projection or self.rollout.projection
        factor = self.rollout.disturbances.measured_speed_factor(self.rollout.t)
        return self._observer.row(x, projection, speed_factor=factor)

    def _info(self, reason: str) -> dict[str, Any]:
        return {
            "state": self._measured.copy(),
            "true_state": self.rollout.x.copy(),
            "time": self.rollout.t,
            "s": self.rollout.projection.s,
            "progress": self.rollout.progress,
            "cross_track_error": self.rollout.projection.distance,
            "measured_speed_factor": self.rollout.disturbances.measured_speed_factor(self.rollout.t),
            "output": self.rollout.y,
            "reason": reason,
        }

    @property
    def projection(self) -> Projection | None:
        """The projection of the output point onto the path after the last ``reset`` or ``step``
        (a :class:`paths.projection.Projection`, which refers to the path), where the measured state
        is the true one (``None`` under measurement noise): what a controller acting on ``info``
        may reuse instead of projecting again; ``None`` before the first reset. Not in ``info``: an
        info holds small values only (vector envs copy or pickle every info, every step)."""
        if self._batch is not None:
            return projection_of(self._batch.report[0].tolist(), self.path)  # made at the first reset
        measured = getattr(self, "_measured", None)  # None before the first reset
        return self.rollout.projection if measured is not None and measured is self.rollout.x else None

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._top_view is None:
            self._top_view = TopView(self.vehicle, self.path, self.render_size)
        return self._top_view.frame(self._true_state())

    def _finish_recording(self) -> None:
        if self.render_mode != "rerun" or not getattr(self, "initial", None) or len(self._log()) == 0:
            return
        if getattr(self, "_recorded_episode", None) == self.episode:
            return
        self._recorded_episode = self.episode
        record_episode(
            self.episode_result(),
            self.path,
            self.rrd_path.format(episode=self.episode),
            vehicle=self.vehicle,
            episode=self.episode,
            backend=self.rollout.plant.backend,
        )

    def close(self) -> None:
        self._finish_recording()
        if self._top_view is not None:
            self._top_view.close()
            self._top_view = None
