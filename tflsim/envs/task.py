"""What the single and the vector env share about their task, written once: the options and their
defaults, each vehicle's default path, and what the options resolve to for a vehicle on a path
(the nominal speed, the look-ahead distances, the time limit, the curvature table)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from models import PhysicsOptions, Vehicle, get_vehicle
from paths import Path, get_path
from paths.compiled import PathData
from tflsim.kernels.env_batch import EnvTask
from tflsim.kernels.source import generated
from tflsim.runs.simulation import InitialCondition, start_offset_limit

#: Each vehicle's default path: the thesis's, or a closed one of the vehicle's size.
DEFAULT_PATHS = {
    "unicycle": "circle:radius=5",
    "car": "indy",
    "hovercraft": "ontario",
    "trailer": "sine",
}


@dataclass(frozen=True)
class TaskOptions:
    """The options of the path-following task, the same keywords for both envs.

    Attributes:
      control_period: s between actions (a whole number of physics steps).
      physics: MuJoCo options (the vector env always uses the fleet's joint servos).
      time_limit: s after which an episode is truncated; ``None``: 1.5 x the path's length at
        the vehicle's nominal path speed.
      offset_range: a random start's sideways offset is drawn from ``U(-a, a)`` m,
        ``a = min(offset_range, tube radius / 2)``.
      heading_range: a random start's heading offset is drawn from ``U(-h, h)`` rad.
      random_start: on a closed path, start at an arc length drawn from ``U(0, L)`` (else 0).
      progress_weight, error_weight, effort_weight: the reward's weights
        (:func:`tflsim.sim.rules.step_reward`: per m of progress, per m^2 s of squared
        cross-track error, per squared input unit x s).
      lookahead: the observation's curvature look-ahead distances, m; ``None``: 0, 1, 2 and 4 x
        the vehicle's nominal path speed x 1 s.
    """

    control_period: float = 0.01
    physics: PhysicsOptions = PhysicsOptions()
    time_limit: float | None = None
    offset_range: float = 1.0
    heading_range: float = 0.1
    random_start: bool = True
    progress_weight: float = 1.0
    error_weight: float = 1.0
    effort_weight: float = 0.01
    lookahead: Sequence[float] | None = None

    def __post_init__(self) -> None:
        if not _number_at_least(self.control_period, 0.0) or self.control_period == 0:
            raise ValueError(f"control_period must be > 0 s, got {self.control_period!r}")
        if self.time_limit is not None and not (_number_at_least(self.time_limit, 0.0) and self.time_limit > 0):
            raise ValueError(f"time_limit must be > 0 s or None (1.5 laps' time), got {self.time_limit!r}")
        for name in ("offset_range", "heading_range", "progress_weight", "error_weight", "effort_weight"):
            if not _number_at_least(getattr(self, name), 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {getattr(self, name)!r}")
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
    """

    vehicle: Vehicle
    path: Path
    options: TaskOptions
    nominal_speed: float
    lookahead: np.ndarray
    time_limit: float
    curvature: tuple[np.ndarray, np.ndarray]

    @property
    def weights(self) -> tuple[float, float, float]:
        """The reward's (progress, error, effort) weights."""
        o = self.options
        return o.progress_weight, o.error_weight, o.effort_weight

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
            weights=self.weights,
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
    lookahead = options.lookahead if options.lookahead is not None else [0.0, 1.0, 2.0, 4.0] * np.array(nominal)
    return Task(
        vehicle=model,
        path=followed,
        options=options,
        nominal_speed=nominal,
        lookahead=np.asarray(lookahead, dtype=float),
        time_limit=options.time_limit if options.time_limit is not None else 1.5 * followed.length / nominal,
        curvature=curvature_table(followed),
    )


def curvature_table(path: Path, spacing: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(s, kappa) every <= ``spacing`` m along ``path``: the look-ahead curvature is interpolated from
    it (an exact arc-length inversion per look-ahead point would cost more than the physics)."""
    s = np.linspace(0.0, path.length, max(64, int(path.length / spacing) + 1))
    return s, path.curvature(s)
