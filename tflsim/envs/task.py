"""What the single and the vector env share about their task, written once: the options and their
defaults, and what the options resolve to for a vehicle on a path (the nominal speed, the
look-ahead distances, the time limit, the curvature table, the action's scale, the observation's
columns and scales). Each vehicle's defaults are :mod:`tflsim.envs.defaults`'."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from controllers.observation import LOOKAHEAD_SECONDS, curvature_table, observation_layout
from models import PhysicsOptions, Vehicle, get_vehicle
from paths import Path, get_path
from paths.compiled import PathData
from tflsim.envs.defaults import DEFAULT_PATHS
from tflsim.kernels.env_batch import EnvTask
from tflsim.kernels.source import generated
from tflsim.runs.simulation import InitialCondition, start_offset_limit


@dataclass(frozen=True)
class TaskOptions:
    """The options of the path-following task, the same keywords for both envs.

    Attributes:
      control_period: s between actions (a whole number of physics steps).
      physics: MuJoCo options (the vector env always uses the fleet's joint servos).
      time_limit: s after which an episode is truncated; ``None``: 1.5 x the path's length at
        the vehicle's nominal path speed. The registered ``max_episode_steps``
        (:data:`tflsim.envs.defaults.EPISODE_STEPS`) ends an episode at that step count if sooner.
      offset_range: a random start's sideways offset is drawn from ``U(-a, a)`` m,
        ``a = min(offset_range, tube radius / 2)``.
      heading_range: a random start's heading offset is drawn from ``U(-h, h)`` rad.
      random_start: on a closed path, start at an arc length drawn from ``U(0, L)`` (else 0).
      error_weight, effort_weight, error_scale: the reward (:func:`tflsim.sim.rules.step_reward`):
        ``1 - error_weight min(|e|, E) / E - effort_weight (u / u_a)^2`` a step, e the cross-track
        error (m), E the ``error_scale`` (m; ``None``: a tenth of the path's tube radius, where a
        run fails), u_a the action limit.
      lookahead: the observation's curvature look-ahead distances, m; ``None``: 0, 1, 2 and 4 x
        the vehicle's nominal path speed x 1 s.
      normalize_action: the action is ``Box(-1, 1, (1,), float32)``, ``u = a x action_limit``
        (beyond +-1 clipped); ``False``: the input itself, ``Box(-u_max, u_max, (1,), float64)``.
      action_limit: the input of a normalised action of 1, in the input's unit, at most ``u_max``;
        ``None``: the vehicle's input limit ``u_max``, which every controller of the comparison
        has (MPC, LQR and pure pursuit reach it from the env's starts: the car's LQR leaves the
        tube in 2 of 3 seeded episodes when clipped to 3 rad/s).
      normalize_observation: each component divided by its scale (:meth:`Task.observation_layout`),
        so that a component is about +-1 where the task is; else in its own unit.
    """

    control_period: float = 0.01
    physics: PhysicsOptions = PhysicsOptions()
    time_limit: float | None = None
    offset_range: float = 1.0
    heading_range: float = 0.1
    random_start: bool = True
    error_weight: float = 1.0
    effort_weight: float = 0.0
    error_scale: float | None = None
    lookahead: Sequence[float] | None = None
    normalize_action: bool = True
    action_limit: float | None = None
    normalize_observation: bool = False

    def __post_init__(self) -> None:
        if not _number_at_least(self.control_period, 0.0) or self.control_period == 0:
            raise ValueError(f"control_period must be > 0 s, got {self.control_period!r}")
        if self.time_limit is not None and not (_number_at_least(self.time_limit, 0.0) and self.time_limit > 0):
            raise ValueError(f"time_limit must be > 0 s or None (1.5 laps' time), got {self.time_limit!r}")
        for name in ("offset_range", "heading_range", "error_weight", "effort_weight"):
            if not _number_at_least(getattr(self, name), 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {getattr(self, name)!r}")
        if self.error_scale is not None and not (_number_at_least(self.error_scale, 0.0) and self.error_scale > 0):
            raise ValueError(
                f"error_scale must be > 0 m or None (a tenth of the tube radius), got {self.error_scale!r}"
            )
        if self.action_limit is not None and not (_number_at_least(self.action_limit, 0.0) and self.action_limit > 0):
            raise ValueError(f"action_limit must be > 0 (the input's unit) or None, got {self.action_limit!r}")
        for name in ("random_start", "normalize_action", "normalize_observation"):
            if not isinstance(getattr(self, name), bool | np.bool_):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.lookahead is not None:
            distances = np.asarray(self.lookahead, dtype=float)
            if distances.ndim != 1 or not np.all(np.isfinite(distances)):
                raise ValueError(f"lookahead must be a sequence of finite distances (m), got {self.lookahead!r}")

    @classmethod
    def from_keywords(cls, keywords: Mapping[str, object], *, owner: str) -> TaskOptions:
        """The options from an env's keyword arguments.

        Raises:
          TypeError: a keyword that is no option of ``owner`` (named, with the valid ones).
        """
        names = [field.name for field in dataclasses.fields(cls)]
        unknown = sorted(set(keywords) - set(names))
        if unknown:
            raise TypeError(f"{owner} got unknown options {unknown}; its task options are {', '.join(names)}")
        return cls(**keywords)


def _number_at_least(value: object, lower: float) -> bool:
    """Whether ``value`` is a finite real number >= ``lower`` (a bool is no number here)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        return False
    return math.isfinite(value) and value >= lower


@dataclass(frozen=True)
class Task:
    """A task resolved for one vehicle on one path.

    Attributes:
      vehicle, path: what follows what. options: as given.
      nominal_speed: the output point's speed on the path, m/s.
      lookahead: the look-ahead distances (K,), m. time_limit: s.
      curvature: the look-ahead's table (s (M,), kappa (M,)) (:func:`curvature_table`).
      action_limit: the input of a normalised action of 1 (the input's unit).
    """

    vehicle: Vehicle
    path: Path
    options: TaskOptions
    nominal_speed: float
    lookahead: np.ndarray
    time_limit: float
    curvature: tuple[np.ndarray, np.ndarray]
    action_limit: float

    @property
    def reward_parameters(self) -> tuple[float, float, float, float]:
        """:func:`tflsim.sim.rules.step_reward`'s (error weight, effort weight, error scale m, effort's
        input scale)."""
        o = self.options
        scale = o.error_scale if o.error_scale is not None else self.path.tube_radius / 10
        return o.error_weight, o.effort_weight, scale, self.action_limit

    @property
    def action_mapping(self) -> tuple[float, float]:
        """:func:`controllers.observation.applied_input`'s (scale, bound): the input is the action x scale,
        clipped to +-bound (the action limit for a normalised action, else the vehicle's u_max)."""
        if self.options.normalize_action:
            return self.action_limit, self.action_limit
        return 1.0, self.vehicle.input_limit

    def action_space(self) -> gym.spaces.Box:
        """One vehicle's action space: ``Box(-1, 1, (1,), float32)`` normalised, else the input's
        ``Box(-u_max, u_max, (1,), float64)`` (float64: applied exactly as given, so a controller
        acting through the env reproduces ``tflsim run`` bit for bit)."""
        if self.options.normalize_action:
            return gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        limit = self.vehicle.input_limit
        return gym.spaces.Box(-limit, limit, shape=(1,), dtype=np.float64)

    def action_of(self, u: float) -> float:
        """The action that applies the input ``u`` (within the action's range): what a controller
        acting through the env returns."""
        scale, _ = self.action_mapping
        return u / scale

    def observation_layout(self, *, observe_xi: int, observe_state: bool) -> tuple[np.ndarray, np.ndarray]:
        """:func:`controllers.observation.observation_layout` for this task: the observation's columns
        of the full row and their factors (the inverse scales with ``normalize_observation``)."""
        return observation_layout(
            lookahead_count=len(self.lookahead),
            observe_xi=observe_xi,
            state_size=self.vehicle.n if observe_state else 0,
            tube_radius=self.path.tube_radius,
            nominal_speed=self.nominal_speed,
            max_curvature=float(np.max(np.abs(self.curvature[1]))),
            normalize=self.options.normalize_observation,
        )

    def start_limits(self) -> tuple[list[float], list[float]]:
        """A random start's bounds: (lower, upper) for the offset (m), the heading offset (rad) and,
        on a closed path with ``random_start``, the arc length (m); drawn in that order."""
        a = start_offset_limit(self.options.offset_range, self.path.tube_radius)
        h = self.options.heading_range
        low, high = [-a, -h], [a, h]
        if self.path.closed and self.options.random_start:
            low, high = [*low, 0.0], [*high, self.path.length]
        return low, high

    def compiled(
        self,
        *,
        path_data: PathData,
        observe_xi: int,
        observe_state: bool,
        info: bool = True,
        max_slip_ratio: float = 0.1,
    ) -> EnvTask:
        """The task as the compiled env step takes it (:class:`tflsim.kernels.env_batch.EnvTask`):
        ``path_data`` the path packed for compiled code, ``observe_xi`` the transverse coordinates
        observed (their count, else 0), ``observe_state`` the state too, ``info`` a one-vehicle
        env's info rows, ``max_slip_ratio`` the servo slip (fraction of the speed) that diverges."""
        spec = self.vehicle.spec
        return EnvTask(
            vehicle=self.vehicle,
            path=self.path,
            path_data=path_data,
            module=generated(spec, spec.approximate_relative_degree),
            period=self.options.control_period,
            reward=self.reward_parameters,
            time_limit=self.time_limit,
            lookahead=self.lookahead,
            curvature=self.curvature,
            observe_xi=observe_xi,
            observe_state=observe_state,
            info=info,
            max_slip_ratio=max_slip_ratio,
        )


def resolve_task(
    vehicle: str,
    path: str | Path | None,
    *,
    vehicle_params: Mapping[str, float] | None,
    options: TaskOptions,
) -> Task:
    """The task of the registered ``vehicle`` (with ``vehicle_params``, SI) on ``path`` (a spec or a
    path; ``None``: the vehicle's :data:`DEFAULT_PATHS` entry) with ``options``."""
    model = get_vehicle(vehicle, **dict(vehicle_params or {}))
    followed = get_path(path if path is not None else DEFAULT_PATHS.get(vehicle, model.spec.analysis_path))
    on_path = InitialCondition().resolve(model, followed)
    nominal = float(np.linalg.norm(model.output_velocity(on_path)))
    lookahead = options.lookahead if options.lookahead is not None else np.array(LOOKAHEAD_SECONDS) * nominal
    action_limit = options.action_limit if options.action_limit is not None else model.input_limit
    return Task(
        vehicle=model,
        path=followed,
        options=options,
        nominal_speed=nominal,
        lookahead=np.asarray(lookahead, dtype=float),
        time_limit=options.time_limit if options.time_limit is not None else 1.5 * followed.length / nominal,
        curvature=curvature_table(followed),
        action_limit=min(float(action_limit), model.input_limit),
    )
