"""The outcome of a run: its series, one row per control update, and how it ended."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from paths import Path


@dataclass
class Result:
    """A run's series (one row per control update, the first at t = 0) and outcome.

    Row k holds the state at ``times[k]`` and the input applied from then on.

    Attributes:
      times: (k,) s. states: (k, n). inputs: (k,) u (the vehicle's input unit).
      errors: (k,) signed cross-track error of the output point, m (left of the path positive).
      progress: (k,) arc length travelled, m (unwrapped over laps).
      saturated, singular: (k,) bool, the controller's flags.
      max_slip: (k,) largest constraint-servo velocity error, m/s (mujoco; zeros for ode).
      output_points: (k, 2) the output point y = h(x), m. path_s: (k,) its closest point's arc length, m.
      speeds: (k,) speed of the output point, m/s (finite difference over the control period).
      heading_errors: (k,) direction of the output point's motion minus the path's tangent, rad.
      xi: (k, r) transverse coordinates (alpha, L_f alpha, ...) of TFL laws, (k, 0) for others.
      target_progress: the progress that completes the run, m.
      path_length: m. path_closed: whether the path is a loop.
      started_on_path: the run started on Gamma* (its largest error is the invariance error).
      status: ``"ok"`` or ``"failed"``; reason: why the run ended. wall_time: s.
      tube_radius: the path's tube radius, m (the scale of :func:`tflsim.sim.metrics.convergence_tolerance`).
      solves: (m, 3) the controller's optimisations (a model predictive controller's): time (s), wall
        time (s) and 1 where the solve failed or did not converge, else 0; (0, 3) for other controllers.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    errors: np.ndarray
    progress: np.ndarray
    saturated: np.ndarray
    singular: np.ndarray
    max_slip: np.ndarray
    output_points: np.ndarray
    path_s: np.ndarray
    speeds: np.ndarray
    heading_errors: np.ndarray
    xi: np.ndarray
    target_progress: float
    path_length: float
    path_closed: bool
    started_on_path: bool
    status: str
    reason: str
    wall_time: float
    tube_radius: float = math.nan
    solves: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def motion_series(
    times: np.ndarray, points: np.ndarray, tangents: np.ndarray, *, previous: tuple[float, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Speed (k,) m/s and heading error (k,) rad of a point's motion from its samples.

    Args:
      times: (k,) s. points: (k, 2) m. tangents: (k, 2) unit path tangents at the points' projections.
      previous: (time, point) of the sample before these (a run's earlier chunk), if any.

    Each sample uses the motion from the previous one (a run's first, the motion to the second).
    """
    if previous is not None:
        times = np.r_[previous[0], times]
        points = np.vstack([previous[1], points])
        speeds, headings = motion_series(times, points, np.vstack([tangents[:1], tangents]))
        return speeds[1:], headings[1:]
    if len(times) < 2:
        return np.zeros(len(times)), np.zeros(len(times))
    motion = np.diff(points, axis=0)
    motion = np.vstack([motion[:1], motion])
    dt = np.diff(times)
    dt = np.r_[dt[:1], dt]
    speeds = np.hypot(motion[:, 0], motion[:, 1]) / dt
    cross = motion[:, 0] * tangents[:, 1] - motion[:, 1] * tangents[:, 0]
    dot = np.einsum("ij,ij->i", motion, tangents)
    return speeds, np.arctan2(-cross, dot)


class RowLog:
    """A run's rows appended one at a time into numpy chunks.

    A row as Python objects (arrays, floats, tuples) takes about 1 kB; here it takes
    8 (10 + n + r) bytes. Columns: t, u, error, progress, saturated, singular, slip, s,
    then x (n), y (2) and xi (r: the first row's width; shorter rows are NaN-padded).
    """

    CHUNK = 4096

    def __init__(self, n: int, *, on_chunk: Callable[[np.ndarray], None] | None = None, keep: bool = True) -> None:
        """Args:
        on_chunk: called with each full chunk of rows (CHUNK, columns), and by :meth:`flush` with
          the last, partial one: a run streamed as it goes.
        keep: keep the rows (else only the chunk being filled: memory stays flat).
        """
        self.n = n
        self._chunks: list[np.ndarray] = []
        self._used = 0
        self._width: int | None = None
        self.on_chunk, self.keep = on_chunk, keep
        self._flushed = 0  # rows of the current chunk already handed to on_chunk

    def __len__(self) -> int:
        """Rows kept."""
        return max(0, (len(self._chunks) - 1) * self.CHUNK + self._used) if self._chunks else 0

    def append(self, t, x, u, error, progress, saturated, singular, slip, y, s, xi) -> None:
        """Add one row (see :class:`RowLog`)."""
        if self._width is None:
            self._width = len(xi)
        if not self._chunks or self._used == self.CHUNK:
            if self._chunks:
                self.flush()
                if not self.keep:
                    self._chunks.clear()
            self._chunks.append(np.full((self.CHUNK, 10 + self.n + self._width), np.nan))
            self._used, self._flushed = 0, 0
        row = self._chunks[-1][self._used]
        row[:8] = (t, u, error, progress, saturated, singular, slip, s)
        row[8 : 8 + self.n] = x
        row[8 + self.n : 10 + self.n] = y
        width = min(len(xi), self._width)
        row[10 + self.n : 10 + self.n + width] = xi[:width]
        self._used += 1

    def flush(self) -> None:
        """Hand the rows not yet handed to ``on_chunk`` (of the chunk being filled) to it."""
        if self.on_chunk is not None and self._chunks and self._used > self._flushed:
            self.on_chunk(self._chunks[-1][self._flushed : self._used])
            self._flushed = self._used

    @classmethod
    def from_table(cls, n: int, table: np.ndarray) -> RowLog:
        """A log holding the rows ``table`` (k, 10 + n + r), already in these columns."""
        log = cls(n)
        log._chunks, log._used, log._width = [np.asarray(table, dtype=float)], len(table), table.shape[1] - 10 - n
        return log

    def table(self) -> np.ndarray:
        """All rows, (k, 10 + n + r)."""
        if not self._chunks:
            return np.zeros((0, 10 + self.n))
        return np.concatenate([*self._chunks[:-1], self._chunks[-1][: self._used]])


def build_result(
    log: RowLog,
    path: Path,
    *,
    target_progress: float,
    started_on_path: bool,
    status: str,
    reason: str,
    wall_time: float,
    extra_row: tuple | None = None,
    previous: tuple[float, np.ndarray] | None = None,
    tangents: np.ndarray | None = None,
    solves: np.ndarray | None = None,
) -> Result:
    """A :class:`Result` from a run's :class:`RowLog` (and one more row, e.g. an episode's current
    state); the motion series come from the output points (``previous``: the (time, output point)
    of the row before, when the log is a later chunk of a run; ``tangents``: (k, 2) the path's unit
    tangents at the rows' closest points where known, NaN elsewhere; ``solves``: the run's
    optimisations, as :attr:`Result.solves`)."""
    table = log.table()
    if extra_row is not None:
        extra = RowLog(log.n)
        extra._width = table.shape[1] - 10 - log.n
        extra.append(*extra_row)
        table = np.vstack([table, extra.table()])
    n = log.n
    times, path_s = table[:, 0], table[:, 7]
    points = table[:, 8 + n : 10 + n]
    known = np.zeros(len(times), dtype=bool) if tangents is None else np.isfinite(tangents[:, 0])
    tangents = np.array(tangents, dtype=float) if tangents is not None else np.zeros((len(times), 2))
    if not known.all():
        s = path_s[~known]
        tangents[~known] = path.frenet(np.mod(s, path.length) if path.closed else s)["T"].reshape(-1, 2)
    speeds, heading_errors = motion_series(times, points, tangents, previous=previous)
    return Result(
        times=times,
        states=table[:, 8 : 8 + n],
        inputs=table[:, 1],
        errors=table[:, 2],
        progress=table[:, 3],
        saturated=table[:, 4].astype(bool),
        singular=table[:, 5].astype(bool),
        max_slip=table[:, 6],
        output_points=points,
        path_s=path_s,
        speeds=speeds,
        heading_errors=heading_errors,
        xi=table[:, 10 + n :],
        target_progress=target_progress,
        path_length=path.length,
        path_closed=path.closed,
        started_on_path=started_on_path,
        status=status,
        reason=reason,
        wall_time=wall_time,
        tube_radius=path.tube_radius,
        solves=np.zeros((0, 3)) if solves is None else np.asarray(solves, dtype=float).reshape(-1, 3),
    )


@dataclass
class BatchResult:
    """N runs of the same duration (:func:`tflsim.runs.fleet.simulate_fleet`);
    rows every ``record_every`` control steps (the first at t = 0).

    Attributes:
      times: (k,) s. states: (k, N, n). inputs: (k, N) (NaN once stopped). errors: (k, N) m.
      progress: (k, N) m. status, reason: per vehicle (``"ok"`` / ``"failed"``, and why).
      e_rms_m, e_max_m: (N,) over every control step. saturated_steps: (N,). max_slip_mps: (N,).
      control_steps: vehicle control steps simulated. wall_time: s (the loop, without compilation).
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    errors: np.ndarray
    progress: np.ndarray
    status: list[str]
    reason: list[str]
    e_rms_m: np.ndarray
    e_max_m: np.ndarray
    saturated_steps: np.ndarray
    max_slip_mps: np.ndarray
    control_steps: int
    wall_time: float

    @property
    def vehicle_steps_per_s(self) -> float:
        """Vehicle control steps per wall-clock second."""
        return self.control_steps / self.wall_time if self.wall_time > 0 else math.nan


class ChunkStream:
    """Turns a run's consecutive row tables into :class:`Result` chunks for a consumer (a
    :class:`~tflsim.recording.writer.RecordingWriter`, a :class:`~tflsim.sim.metrics.MetricsAccumulator`),
    carrying the motion series across chunk boundaries."""

    def __init__(
        self, n: int, path: Path, on_chunk: Callable[[Result], None], *, target_progress: float, started_on_path: bool
    ) -> None:
        self.n, self.path, self.on_chunk = n, path, on_chunk
        self.target_progress, self.started_on_path = target_progress, started_on_path
        self._previous: tuple[float, np.ndarray] | None = None
        #: (time, output point) of the row before the latest chunk.
        self.previous_before_last: tuple[float, np.ndarray] | None = None
        self._held: tuple[np.ndarray, np.ndarray | None] | None = None

    def close(self) -> None:
        """Hand on a held one-row first chunk (a run of one row)."""
        if self._held is not None:
            table, tangents = self._held
            self._held = None
            self._send(table, tangents)

    def __call__(self, table: np.ndarray, tangents: np.ndarray | None = None) -> None:
        """Hand rows ``table`` (k, columns) on as a Result chunk (status ``"running"``); ``tangents``:
        as :func:`build_result`'s. A run's first chunk of one row waits for the next (a first row's
        motion is that to the second); :meth:`close` hands on what waits."""
        if len(table) == 0:
            return
        if self._held is not None:
            held, held_tangents = self._held
            self._held = None
            if tangents is not None or held_tangents is not None:
                tangents = np.vstack(
                    [
                        held_tangents if held_tangents is not None else np.full((len(held), 2), np.nan),
                        tangents if tangents is not None else np.full((len(table), 2), np.nan),
                    ]
                )
            table = np.vstack([held, table])
        if self._previous is None and len(table) == 1:
            self._held = (table, tangents)
            return
        self._send(table, tangents)

    def _send(self, table: np.ndarray, tangents: np.ndarray | None) -> None:
        chunk = build_result(
            RowLog.from_table(self.n, table),
            self.path,
            target_progress=self.target_progress,
            started_on_path=self.started_on_path,
            status="running",
            reason="",
            wall_time=math.nan,
            previous=self._previous,
            tangents=tangents,
        )
        self.previous_before_last = self._previous
        self._previous = (float(chunk.times[-1]), chunk.output_points[-1].copy())
        self.on_chunk(chunk)
