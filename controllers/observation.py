"""What a policy of the environments observes and what its action means, written once: the env's
Python step (:class:`tflsim.envs.env.PathFollowingEnv`) and the learned controllers
(:mod:`controllers.learned`), which act on a state as the env observed it in training. The env's
compiled step computes the same row in compiled code (:func:`tflsim.kernels.env_step.observe`,
tested equal to 1e-9)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.tfl import TFLController
from models import Vehicle
from paths import Path
from paths.projection import Projection

#: The observations' bound: every finite float32 (a component out of it is clipped to it, a NaN is
#: 0; the divergence that ends an episode can give either).
OBSERVATION_BOUND = float(np.finfo(np.float32).max)

#: The default look-ahead distances of the observation's curvatures, in seconds at the nominal speed.
LOOKAHEAD_SECONDS = (0.0, 1.0, 2.0, 4.0)


def applied_input(action: float, scale: float, bound: float) -> float:
    """The input an env applies for ``action``: ``action x scale`` clipped to ``+-bound`` (a
    normalised action: scale = bound = the action limit; else 1 and the vehicle's ``u_max``)."""
    return min(max(action * scale, -bound), bound)


def curvature_table(path: Path, spacing: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(s, kappa) every <= ``spacing`` m along ``path``: the look-ahead curvature is interpolated from
    it (an exact arc-length inversion per look-ahead point would cost more than the physics)."""
    s = np.linspace(0.0, path.length, max(64, int(path.length / spacing) + 1))
    return s, path.curvature(s)


def observation_layout(
    *,
    lookahead_count: int,
    observe_xi: int,
    state_size: int,
    tube_radius: float,
    nominal_speed: float,
    max_curvature: float,
    normalize: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Which columns of the full observation row a policy sees, and each one's factor.

    The full row (:meth:`Observer.row`) is (e, heading error, speed, K curvatures, xi_1..xi_r
    (``observe_xi`` = r, or 0), the state (``state_size`` = n, or 0)); xi_1, the signed distance, is
    e again and is left out. The factors are 1, or with ``normalize`` the inverse scales: the tube
    radius R (m) for e, pi for the heading error, the nominal speed V (m/s) for the speed, the
    path's largest |kappa| (1/m) for the curvatures, R (V / R)^(k-1) for xi_k (xi_2 is the
    distance's rate, at most V); the state is not scaled.

    Returns:
      (columns (m,) int64, factors (m,) float64).
    """
    k, R, V = lookahead_count, tube_radius, nominal_speed
    kappa = max_curvature if max_curvature > 0 else 1.0
    columns = [0, 1, 2, *range(3, 3 + k)]
    scales = [R, math.pi, V, *[kappa] * k]
    columns += [3 + k + j for j in range(1, observe_xi)]
    scales += [R * (V / R) ** j for j in range(1, observe_xi)]
    first = 3 + k + observe_xi
    columns += list(range(first, first + state_size))
    scales += [1.0] * state_size
    factors = 1.0 / np.array(scales) if normalize else np.ones(len(columns))
    return np.array(columns, dtype=np.int64), factors


def observed_rows(rows: np.ndarray, columns: np.ndarray, factors: np.ndarray, out: np.ndarray) -> None:
    """Policies' observations into ``out`` (N, m) (float32) from full rows ``rows`` (N, >= m): their
    ``columns`` (m,) times the ``factors`` (m,) (:func:`observation_layout`), within
    :data:`OBSERVATION_BOUND`, a NaN as 0. Plain loops: compiled for the envs
    (:data:`tflsim.kernels.env_batch.observed_rows`)."""
    bound = OBSERVATION_BOUND
    for i in range(out.shape[0]):
        for j in range(columns.shape[0]):
            value = rows[i, columns[j]] * factors[j]
            out[i, j] = 0.0 if math.isnan(value) else min(max(value, -bound), bound)


def observed(row: np.ndarray, columns: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """One policy's observation (m,) float32 from a full row (n,): :func:`observed_rows` of one."""
    out = np.empty((1, len(columns)), dtype=np.float32)
    observed_rows(row[None], columns, factors, out)
    return out[0]


class Observer:
    """The full observation row of a measured state, stepping with the env (it keeps the last
    output point, for the speed over the last control period).

    Args:
      vehicle, path: what follows what. lookahead: (K,) m. period: the control period, s.
      transverse: observe TFL's transverse coordinates (the trailer's r = 3 is Remark 4.4.2's
        approximation). include_state: observe the state too.
      curvature: the look-ahead's table (:func:`curvature_table`; made here if None).
    """

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        *,
        lookahead: Sequence[float],
        period: float,
        transverse: bool = True,
        include_state: bool = False,
        curvature: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.vehicle, self.path, self.period = vehicle, path, period
        self.lookahead = np.asarray(lookahead, dtype=float)
        self.curvature = curvature if curvature is not None else curvature_table(path)
        self.include_state = include_state
        self.transverse = None
        if transverse:
            degree = vehicle.spec.approximate_relative_degree
            self.transverse = TFLController(vehicle, path, relative_degree=degree)
        self.reset()

    @property
    def observe_xi(self) -> int:
        """The transverse coordinates in the row (r, or 0)."""
        return self.transverse.relative_degree if self.transverse is not None else 0

    def reset(self) -> None:
        """A new episode: no previous output point."""
        self._previous_output = None
        if self.transverse is not None:
            self.transverse.reset()

    def row(
        self, x: np.ndarray, projection: Projection, *, speed_factor: float = 1.0, elapsed: float | None = None
    ) -> np.ndarray:
        """The full row (:func:`observation_layout`'s) of the measured state ``x`` (n,) whose output
        point projects to ``projection``; ``speed_factor``: the speed as measured over nominal;
        ``elapsed``: s since the last call (``None``: the period).

        The speed is the output point's motion since the last call over ``elapsed`` (the model's
        own velocity would assume the nominal speed, e.g. during a stall); at the first call of an
        episode, the model's."""
        y = self.vehicle.output(x)
        velocity = self.vehicle.output_velocity(x)
        ahead = projection.s + self.lookahead
        ahead = np.mod(ahead, self.path.length) if self.path.closed else np.clip(ahead, 0.0, self.path.length)
        curvatures = np.interp(ahead, *self.curvature)
        tx, ty = projection.tangent
        heading_error = math.atan2(tx * velocity[1] - ty * velocity[0], tx * velocity[0] + ty * velocity[1])
        previous = self._previous_output
        if previous is None:
            speed = float(np.hypot(*velocity))
        else:
            speed = float(np.hypot(*(y - previous))) / (self.period if elapsed is None else elapsed)
        self._previous_output = y
        parts = [[projection.distance, heading_error, speed], curvatures]
        if self.transverse is not None:
            self.transverse.observe_speed(speed_factor)
            xi, _, _, _ = self.transverse.transverse(x)
            parts.append(np.nan_to_num(np.asarray(xi, dtype=float), nan=0.0, posinf=0.0, neginf=0.0))
        if self.include_state:
            parts.append(x)
        return np.concatenate([np.asarray(p, dtype=float).reshape(-1) for p in parts])
