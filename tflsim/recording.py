"""Rerun ``.rrd`` recordings of runs, written column-wise and atomically, and read back.

One ``send_columns`` call per series (one ``rr.log`` per step would cost ~40 us each).
The file is written under a temporary name and renamed on success, so an
interrupted run never leaves a truncated ``.rrd`` under the final name.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from collections.abc import Mapping
from pathlib import Path as FilePath

import numpy as np
import rerun as rr
from rerun.chunk import RrdReader

from paths import Path
from tflsim.simulation import Result

TIMELINE = "sim_time"
#: Entity paths of the recorded series.
SERIES = {
    "cross_track_error_m": "plots/cross_track_error",
    "input": "plots/input",
    "progress_m": "plots/progress",
}


def write_recording(
    result: Result, path: Path, out: str | os.PathLike[str], *, properties: Mapping[str, object]
) -> FilePath:
    """Write ``result`` (and the static path) to ``out`` (``.rrd``); returns the final path.

    Raises:
      OSError: the output directory is missing or not writable (nothing is left behind).
    """
    target = FilePath(out)
    fd, temporary = tempfile.mkstemp(
        dir=target.parent if str(target.parent) else ".", prefix=f".{target.name}.", suffix=".tmp"
    )
    os.close(fd)
    try:
        rec = rr.RecordingStream("tflsim", recording_id=str(uuid.uuid4()))
        rec.save(temporary)
        rec.log("world/path", rr.LineStrips2D([path.polyline()]), static=True)
        times = rr.TimeColumn(TIMELINE, duration=result.times)
        rr.send_columns(
            "world/vehicle", indexes=[times], columns=rr.Points2D.columns(positions=result.output_points), recording=rec
        )
        for name, values in (
            ("cross_track_error_m", result.errors),
            ("input", result.inputs),
            ("progress_m", result.progress),
        ):
            rr.send_columns(SERIES[name], indexes=[times], columns=rr.Scalars.columns(scalars=values), recording=rec)
        rec.send_property("run", rr.AnyValues(**{k: str(v) for k, v in properties.items()}))
        rec.flush()
        rec.disconnect()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp's 0600 would surprise a user
        os.replace(temporary, target)
    except BaseException:
        FilePath(temporary).unlink(missing_ok=True)
        raise
    return target


def read_series(rrd: str | os.PathLike[str], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times (k,) s, values (k,)) of series ``name`` (a key of :data:`SERIES`) from a recording.

    Raises:
      ValueError: not a tflsim recording, or the series is missing.
    """
    entity = "/" + SERIES[name]
    try:
        chunks = [c for c in RrdReader(str(rrd)).stream() if c.entity_path == entity]
    except Exception as error:  # rerun raises its own types for unreadable files
        raise ValueError(f"{rrd}: not a readable .rrd recording ({error})") from None
    if not chunks:
        raise ValueError(f"{rrd}: no series {name!r}; is it a tflsim recording?")
    times, values = [], []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        times.append(np.asarray(batch.column(TIMELINE).cast("int64")) / 1e9)
        values.append(np.array([row[0] for row in batch.column("Scalars:scalars").to_pylist()]))
    t, v = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]
