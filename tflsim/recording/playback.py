"""Headless playback of a recording: its metrics recomputed from the recorded series, and a figure."""

from __future__ import annotations

import os
from pathlib import Path as FilePath

import numpy as np
from matplotlib.figure import Figure

from tflsim.atomic import atomic_output
from tflsim.recording.reader import Recording, read_path_polyline, read_recording
from tflsim.sim.metrics import metrics


def summarize(rrd: str | os.PathLike[str]) -> dict[str, object]:
    """The run's properties, outcome and metrics, recomputed from the recording's series.

    Raises:
      tflsim.recording.reader.RecordingError: not a complete tflsim recording.
    """
    recording = read_recording(rrd)
    result = recording.result
    # The run's own tolerance where it was given (a property); else the default, from the path.
    tolerance = recording.properties.get("convergence_tolerance_m")
    return {
        "rrd": str(rrd),
        **recording.properties,
        "status": result.status,
        "reason": result.reason,
        "metrics": metrics(result, tolerance=None if tolerance in (None, "default") else float(tolerance)),
    }


def _figure(recording: Recording, polyline: np.ndarray) -> Figure:
    result = recording.result
    figure = Figure(figsize=(12, 6), layout="constrained")
    top, error, control = figure.subplot_mosaic([["top", "error"], ["top", "input"]], width_ratios=[3, 2]).values()
    top.plot(*polyline.T, color="0.6", lw=3, label="path")
    top.plot(*result.output_points.T, color="tab:red", lw=1, label="output point")
    top.plot(*result.output_points[0], "o", color="tab:red", ms=4)
    top.set_aspect("equal", adjustable="datalim")
    top.set(xlabel="x (m)", ylabel="y (m)")
    top.legend(loc="best")
    error.plot(result.times, result.errors, color="tab:blue")
    error.set(ylabel="cross-track error (m)")
    error.grid(alpha=0.3)
    control.plot(result.times, result.inputs, color="tab:green")
    control.set(xlabel="simulation time (s)", ylabel=f"input {recording.properties.get('input', 'u')}")
    control.grid(alpha=0.3)
    p = recording.properties
    title = " ".join(f"{p[k]}" for k in ("vehicle", "path", "controller", "backend") if k in p)
    figure.suptitle(f"{title}: {result.status}, {result.reason}")
    return figure


def plot_recording(rrd: str | os.PathLike[str], out: str | os.PathLike[str]) -> FilePath:
    """Render the trajectory over the path and the error and input over time to ``out`` (PNG).

    Raises:
      tflsim.recording.reader.RecordingError: not a complete tflsim recording.
      OSError: ``out`` cannot be written (nothing is left behind).
    """
    figure = _figure(read_recording(rrd), read_path_polyline(rrd))
    with atomic_output(out) as temporary:
        figure.savefig(temporary, format="png", dpi=110)
    return FilePath(out)
