"""Writing runs to Rerun ``.rrd`` recordings (layout: :mod:`tflsim.recording.layout`), column-wise
and atomically, as the run goes (:class:`RecordingWriter`) or at its end (:func:`write_recording`).

Every series is sent in one ``send_columns`` call (one ``rr.log`` per step would cost
more than the step). The file is written under a temporary name and renamed on success, so an
interrupted run never leaves a truncated ``.rrd`` under the final name. The result's
outcome and sizes are recording properties, so :func:`tflsim.recording.reader.read_recording`
rebuilds the :class:`~tflsim.runs.simulation.Result` and its metrics exactly (times to the
timeline's 1 ns).
"""

from __future__ import annotations

import contextlib
import functools
import os
import uuid
from collections.abc import Mapping
from pathlib import Path as FilePath

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from models import Vehicle, VehiclePhysics
from paths import Path
from tflsim.atomic import atomic_output, dumps_strict, interrupts_held
from tflsim.recording.layout import (
    APPLICATION_ID,
    COLUMNS,
    FORMAT_VERSION,
    PACKED,
    PLOTS,
    SOLVE_TIME,
    SOLVES,
    TIMELINE,
    TRANSVERSE,
)
from tflsim.recording.outline import vehicle_outlines
from tflsim.sim.result import Result

_TRAIL_SEGMENT = 200  # samples per trail segment: O(N * segment) points, not O(N^2)


def _flat(points: np.ndarray) -> np.ndarray:
    """(..., 2) ground-plane points as (..., 3) with z = 0."""
    return np.concatenate([points, np.zeros((*points.shape[:-1], 1))], axis=-1)


@functools.cache
def _strip_type() -> pa.DataType:
    """The Arrow type of rerun's line strips, as rerun itself converts them."""
    return rr.components.LineStrip3DBatch([np.zeros((2, 3))]).as_arrow_array().type


def _strips(strips: list[np.ndarray]) -> pa.Array:
    """Ground-plane line strips (each (m, 2), m) as rerun's Arrow array of 3-D strips, from one
    concatenation: rerun's own conversion walks them in Python one strip at a time, which would be
    most of a recorded row's cost (a chunk's vehicle outlines and trail hold ~1,000 strips)."""
    lengths = np.fromiter((len(strip) for strip in strips), dtype=np.int32, count=len(strips))
    offsets = np.zeros(len(strips) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    points = _flat(np.concatenate(strips) if strips else np.zeros((0, 2))).astype(np.float32).reshape(-1)
    kind = _strip_type()
    vectors = pa.FixedSizeListArray.from_arrays(pa.array(points), type=kind.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets), vectors, type=kind)


def blueprint(bounds: np.ndarray) -> rrb.Blueprint:
    """The default layout: the top view beside the error, input, transverse and speed plots.

    Args:
      bounds: (2, 2) lower and upper corner of the path's bounding box, m.

    The top view is a 3D view looking straight down with +y up the screen (rerun's 2D views
    draw +y downwards, which would mirror the path and swap left and right of it).
    """
    centre = bounds.mean(axis=0)
    height = 1.2 * float(np.max(bounds[1] - bounds[0])) + 1.0
    eye = rrb.archetypes.EyeControls3D(
        position=[centre[0], centre[1], height], look_target=[centre[0], centre[1], 0.0], eye_up=[0.0, 1.0, 0.0]
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="Top view", origin="/world", eye_controls=eye),
            rrb.Vertical(
                rrb.TimeSeriesView(name="Cross-track error (m)", origin="/plots/cross_track_error"),
                rrb.TimeSeriesView(name="Input u", origin="/plots/input"),
                rrb.TimeSeriesView(name="Transverse coordinates", origin="/plots/transverse"),
                rrb.TimeSeriesView(name="Speed (m/s)", origin="/plots/speed"),
            ),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )


class RecordingWriter:
    """A recording written as the run goes: :meth:`add` sends each chunk of rows (a :class:`Result` of
    consecutive rows), :meth:`close` the outcome last; memory stays flat however long the run.

    The file is written under a temporary name and renamed by :meth:`close`; a writer left
    unclosed (an interrupted run) leaves nothing under the final name. Use it as a context
    manager, or call :meth:`abort` on failure.

    Args:
      path: the path followed. out: the ``.rrd`` to write. vehicle: the vehicle (for its outline).
      properties: run metadata shown in the viewer; values are stored as text.
      pose_period: s between the vehicle outlines drawn in the top view (the plots keep every row).

    Raises:
      OSError: the output directory is missing or not writable (nothing is left behind).
    """

    def __init__(
        self,
        path: Path,
        out: str | os.PathLike[str],
        *,
        vehicle: Vehicle,
        properties: Mapping[str, object],
        pose_period: float = 0.05,
    ) -> None:
        self.out, self.vehicle, self.properties, self.pose_period = out, vehicle, properties, pose_period
        self._atomic = atomic_output(out)
        temporary = self._atomic.__enter__()
        self.rec = None
        try:  # from here on an interrupt anywhere removes the temporary file
            polyline = path.polyline()
            bounds = np.array([polyline.min(0), polyline.max(0)])
            # An interrupt inside rerun's constructor leaves a stream whose finaliser fails at exit.
            with interrupts_held():
                self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
                self.rec.save(str(temporary), default_blueprint=blueprint(bounds))
            self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            self.rec.log("world/path", rr.LineStrips3D([_flat(polyline)], colors=[[90, 90, 90]]), static=True)
            self._physics = VehiclePhysics.build(vehicle)
        except BaseException:
            self.abort()
            raise
        self.rows = 0
        self._stride = 0  # rows between poses, from the first chunk's time step
        self._trail: list[tuple[float, np.ndarray]] = []  # pose samples of the trail segment being drawn
        self._segment = 0
        self._last: Result | None = None  # the latest chunk (its last row is the run's so far)
        self._last_pose = -1

    def add(self, chunk: Result) -> None:
        """Send the next rows."""
        count = len(chunk.times)
        if count == 0:
            return
        rec, times = self.rec, rr.TimeColumn(TIMELINE, duration=chunk.times)
        if self.rows == 0:
            width = chunk.xi.shape[1]
            if width:
                rec.log(TRANSVERSE, rr.SeriesLines(names=[f"xi_{i + 1}" for i in range(width)]), static=True)
        if not self._stride and (count > 1 or self.rows > 0):
            # The time step from the first two rows, whichever chunks they came in.
            step = float(chunk.times[1] - chunk.times[0]) if self.rows == 0 else float(chunk.times[0]) - self._t0
            self._stride = max(1, round(self.pose_period / step)) if step > 0 and self.pose_period > 0 else 1
        if self.rows == 0:
            self._t0 = float(chunk.times[0])
        stride = self._stride or 1  # a one-row first chunk: its row is a pose whatever the stride
        poses = np.flatnonzero((self.rows + np.arange(count)) % stride == 0)
        self._send_poses(chunk, poses)
        for field, entity in PLOTS.items():
            values = np.asarray(getattr(chunk, field), dtype=float)  # no copy when already float
            rr.send_columns(entity, indexes=[times], columns=rr.Scalars.columns(scalars=values), recording=rec)
        width = chunk.xi.shape[1]
        if width:
            columns = rr.Scalars.columns(scalars=chunk.xi.reshape(-1)).partition(lengths=np.full(count, width))
            rr.send_columns(TRANSVERSE, indexes=[times], columns=columns, recording=rec)
        self._names, packed = _packed_columns(chunk, self.vehicle)
        columns = rr.Scalars.columns(scalars=packed.reshape(-1)).partition(lengths=np.full(count, packed.shape[1]))
        rr.send_columns(COLUMNS, indexes=[times], columns=columns, recording=rec)
        self._last = chunk
        self.rows += count

    def _send_poses(self, chunk: Result, rows: np.ndarray, *, final: bool = False) -> None:
        """Vehicle outlines and the output point at ``rows`` of ``chunk``; the trail, in segments that
        each grow pose by pose and then stay (latest-at: scrubbing back shows the trail so far)."""
        if len(rows) == 0 and not final:
            return
        rec = self.rec
        if len(rows):
            times = rr.TimeColumn(TIMELINE, duration=chunk.times[rows])
            outlines = vehicle_outlines(self._physics, chunk.states[rows])
            strips = [outline[k] for k in range(len(rows)) for outline in outlines]
            rr.send_columns(
                "world/vehicle",
                indexes=[times],
                columns=rr.LineStrips3D.columns(strips=_strips(strips)).partition(
                    lengths=np.full(len(rows), len(outlines))
                ),
                recording=rec,
            )
            rr.send_columns(
                "world/output",
                indexes=[times],
                columns=rr.Points3D.columns(positions=_flat(chunk.output_points[rows])),
                recording=rec,
            )
        self._trail += [(float(chunk.times[k]), chunk.output_points[k]) for k in rows]
        # Segment g draws poses [g S, g S + S], each from the pose before its first.
        while len(self._trail) > _TRAIL_SEGMENT + (1 if self._segment else 0) or (final and self._trail):
            start = 1 if self._segment else 0  # the buffer's first sample is the one before the segment
            stop = min(len(self._trail), start + _TRAIL_SEGMENT + 1)
            if final and stop <= start:
                break
            points = np.array([p for _, p in self._trail])
            pieces = [points[: k + 1] for k in range(start, stop)]
            rr.send_columns(
                f"world/trail/{self._segment}",
                indexes=[rr.TimeColumn(TIMELINE, duration=[t for t, _ in self._trail[start:stop]])],
                columns=rr.LineStrips3D.columns(strips=_strips(pieces)).partition(
                    lengths=np.ones(len(pieces), dtype=np.int32)
                ),
                recording=rec,
            )
            self._segment += 1
            self._trail = self._trail[stop - 2 :] if stop - start == _TRAIL_SEGMENT + 1 else []
            if final and not self._trail:
                break

    def close(self, run: Result) -> FilePath:
        """Write the outcome (from ``run``: the Result :func:`~tflsim.runs.simulation.simulate` returned;
        with ``keep_rows=False``, its last chunk with the outcome) and move the file to its final
        name; returns that name."""
        try:
            last = self._last
            if last is not None and (self.rows - 1) % (self._stride or 1) != 0:
                self._send_poses(last, np.array([len(last.times) - 1]), final=True)
            else:
                self._send_poses(last, np.zeros(0, dtype=int), final=True)
            outcome = {
                "format": FORMAT_VERSION,
                "rows": self.rows,
                "columns": getattr(self, "_names", []),
                "xi_width": run.xi.shape[1],
                "n": run.states.shape[1],
                "target_progress": run.target_progress,
                "path_length": run.path_length,
                "path_closed": run.path_closed,
                "tube_radius": run.tube_radius,
                "started_on_path": run.started_on_path,
                "status": run.status,
                "reason": run.reason,
                "wall_time": run.wall_time,
                "solves": len(run.solves),
            }
            if len(run.solves):
                solve_times = [rr.TimeColumn(TIMELINE, duration=run.solves[:, 0])]
                rr.send_columns(
                    SOLVE_TIME,
                    indexes=solve_times,
                    columns=rr.Scalars.columns(scalars=run.solves[:, 1] * 1e3),
                    recording=self.rec,
                )
                packed = rr.Scalars.columns(scalars=run.solves.reshape(-1))
                packed = packed.partition(lengths=np.full(len(run.solves), 3))
                rr.send_columns(SOLVES, indexes=solve_times, columns=packed, recording=self.rec)
            if self.properties:
                self.rec.send_property("run", rr.AnyValues(**{k: str(v) for k, v in self.properties.items()}))
            # Last, after everything else is on disk, so a file cut short lacks it and is refused.
            self.rec.flush()
            self.rec.send_property("tflsim", rr.AnyValues(format=FORMAT_VERSION, result=dumps_strict(outcome)))
            self.rec.flush()
            self.rec.disconnect()
        except BaseException:
            self.abort()
            raise
        self._atomic.__exit__(None, None, None)  # the rename (an interrupt in it removes the temporary)
        return FilePath(self.out)

    def abort(self) -> None:
        """Drop the temporary file; nothing is left under the final name."""
        if self.rec is not None:
            self.rec.disconnect()  # the stream lets go of the temporary file
        error = RuntimeError("recording aborted")
        with contextlib.suppress(RuntimeError):
            self._atomic.__exit__(type(error), error, None)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, kind, error, trace) -> None:
        if kind is not None:
            self.abort()


def _packed_columns(result: Result, vehicle: Vehicle) -> tuple[list[str], np.ndarray]:
    names = [*PACKED, *(f"state.{s}" for s in vehicle.spec.state_names), "output.x", "output.y"]
    values = np.column_stack([*(getattr(result, f).astype(float) for f in PACKED), result.states, result.output_points])
    return names, values


def write_recording(
    result: Result,
    path: Path,
    out: str | os.PathLike[str],
    *,
    vehicle: Vehicle,
    properties: Mapping[str, object],
    pose_period: float = 0.05,
) -> FilePath:
    """Write ``result`` of ``vehicle`` on ``path`` to ``out`` (``.rrd``); returns the final path
    (:class:`RecordingWriter` with the whole run as one chunk; the arguments are its).

    Raises:
      OSError: the output directory is missing or not writable (nothing is left behind).
    """
    with RecordingWriter(path, out, vehicle=vehicle, properties=properties, pose_period=pose_period) as writer:
        writer.add(result)
        return writer.close(result)
