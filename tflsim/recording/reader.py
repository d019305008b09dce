"""Reading tflsim's Rerun ``.rrd`` recordings (layout: :mod:`tflsim.recording.layout`) back into
the run's :class:`~tflsim.sim.result.Result` and properties, refusing incomplete or foreign files."""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np
from rerun.chunk import RrdReader

from tflsim.recording.layout import COLUMNS, FORMAT_VERSION, PACKED, PLOTS, SOLVES, TIMELINE, TRANSVERSE
from tflsim.sim.result import Result


@dataclass(frozen=True)
class Recording:
    """A recording read back: the run's result and its properties (``run``: text values)."""

    result: Result
    properties: dict[str, str]


class RecordingError(ValueError):
    """The file is not a complete tflsim recording of a format this version reads."""


def _entities(rrd: str | os.PathLike[str]) -> dict[str, list]:
    if not FilePath(rrd).is_file():
        raise RecordingError(f"{rrd}: no such file; give the .rrd written by `tflsim run --out`")
    try:
        chunks: dict[str, list] = {}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for chunk in RrdReader(str(rrd)).stream():
                chunks.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    except Exception as error:  # rerun raises its own types for unreadable files
        raise RecordingError(f"{rrd}: not a readable .rrd recording ({error})") from None
    if any("no footer" in str(w.message) for w in caught):
        # tflsim writes the footer last: without it the file was cut short.
        raise RecordingError(f"{rrd}: the file is truncated (no footer); record it again with `tflsim run`")
    return chunks


def _series(batches: list, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(times (k,) s, values (k, width)) of one entity's Scalars, sorted by time."""
    batches = [b for b in batches if TIMELINE in b.schema.names and "Scalars:scalars" in b.schema.names]
    times = np.concatenate([np.asarray(b.column(TIMELINE).cast("int64")) for b in batches]) / 1e9
    values = np.concatenate(
        [np.asarray(b.column("Scalars:scalars").flatten(), dtype=float).reshape(-1, width) for b in batches]
    )
    order = np.argsort(times, kind="stable")
    return times[order], values[order]


def _property(batches: list, name: str) -> object:
    batch = batches[-1]
    return batch.column(name).to_pylist()[0][0] if name in batch.schema.names else None


#: The outcome's numbers (a recording without ``tube_radius`` is of an older tflsim: NaN).
_OUTCOME_FLOATS = ("target_progress", "path_length", "wall_time", "tube_radius")


def read_recording(rrd: str | os.PathLike[str]) -> Recording:
    """Read a recording written by :func:`tflsim.recording.writer.write_recording`.

    Raises:
      RecordingError: missing or unreadable file, not a tflsim recording, another format
        version, or a file cut short.
    """
    chunks = _entities(rrd)
    tflsim = chunks.get("/__properties/tflsim")
    if not tflsim:
        if not any(e.startswith("/plots") for e in chunks):
            raise RecordingError(f"{rrd}: not a tflsim recording (no tflsim run data in it)")
        raise RecordingError(
            f"{rrd}: incomplete or from an older tflsim (no format record); record it again with `tflsim run`"
        )
    version = _property(tflsim, "format")
    if version != FORMAT_VERSION:
        raise RecordingError(
            f"{rrd}: recording format {version}, this tflsim reads format {FORMAT_VERSION}; "
            "record it again with `tflsim run`"
        )
    outcome = json.loads(str(_property(tflsim, "result")))
    # Strict JSON holds a non-finite number as null (an episode's wall time, say): NaN again here.
    for key in _OUTCOME_FLOATS:
        outcome[key] = math.nan if outcome.get(key) is None else float(outcome[key])
    rows = outcome["rows"]
    series = {}
    for field, entity in PLOTS.items():
        times, values = _series(chunks.get("/" + entity, []) or _missing(rrd, entity), 1)
        series[field] = values[:, 0]
    width = outcome["xi_width"]
    xi = _series(chunks["/" + TRANSVERSE], width)[1] if width else np.zeros((len(times), 0))
    names = outcome["columns"]
    packed = _series(chunks.get("/" + COLUMNS) or _missing(rrd, COLUMNS), len(names))[1]
    for name, values in (("times", times), ("xi", xi), ("columns", packed), *series.items()):
        if len(values) != rows:
            raise RecordingError(f"{rrd}: {name} has {len(values)} rows, the run had {rows}; the file is truncated")
    solves = np.zeros((0, 3))
    if outcome.get("solves"):
        solves = _series(chunks.get("/" + SOLVES) or _missing(rrd, SOLVES), 3)[1]
        if len(solves) != outcome["solves"]:
            raise RecordingError(f"{rrd}: {len(solves)} solves, the run had {outcome['solves']}; the file is truncated")
    column = {name: packed[:, i] for i, name in enumerate(names)}
    n = outcome["n"]
    result = Result(
        times=column["times"],
        states=packed[:, len(PACKED) : len(PACKED) + n],
        inputs=series["inputs"],
        errors=series["errors"],
        progress=column["progress"],
        saturated=column["saturated"].astype(bool),
        singular=column["singular"].astype(bool),
        max_slip=column["max_slip"],
        output_points=packed[:, -2:],
        path_s=column["path_s"],
        speeds=series["speeds"],
        heading_errors=series["heading_errors"],
        xi=xi,
        target_progress=outcome["target_progress"],
        path_length=outcome["path_length"],
        path_closed=outcome["path_closed"],
        started_on_path=outcome["started_on_path"],
        status=outcome["status"],
        reason=outcome["reason"],
        wall_time=outcome["wall_time"],
        tube_radius=outcome["tube_radius"],
        solves=solves,
    )
    run = chunks.get("/__properties/run", [])
    properties = {} if not run else {k: _property(run, k) for k in run[-1].schema.names if not k.startswith("rerun.")}
    return Recording(result=result, properties=properties)


def _missing(rrd: str | os.PathLike[str], entity: str) -> list:
    raise RecordingError(f"{rrd}: no {entity} series; the file is truncated or not a tflsim recording")


def read_path_polyline(rrd: str | os.PathLike[str]) -> np.ndarray:
    """The recorded path as a polyline (m, 2), m."""
    batches = _entities(rrd).get("/world/path") or _missing(rrd, "world/path")
    strips = batches[-1].column("LineStrips3D:strips").to_pylist()[0]
    return np.asarray(strips[0], dtype=float)[:, :2]
