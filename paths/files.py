"""Loading user paths from files: CSV waypoints and GeoJSON LineStrings.

CSV: one point per row, ``x, y`` in metres in the first two columns; lines starting
with ``#`` and a header row are skipped; extra columns are kept, and race-track files
(``x_m,y_m,w_tr_right_m,w_tr_left_m``) give the track's half-widths. GeoJSON: the
first LineString (lon, lat), projected to metres about its first point.
A path is closed when stated, else when its last point repeats the first or lies
within three median spacings of it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from paths.geo import lonlat_to_local
from paths.validation import PathError


@dataclass(frozen=True)
class Waypoints:
    """Points read from a file.

    Attributes:
      points: (k, 2) metres; a closed path's first point is not repeated.
      closed: loop or open path.
      half_widths: (k, 2) track half-widths right and left of the centreline, m, or ``None``.
      origin_lonlat: the local frame's origin for GeoJSON input, else ``None``.
    """

    points: np.ndarray
    closed: bool
    half_widths: np.ndarray | None = None
    origin_lonlat: tuple[float, float] | None = None


def _decide_closed(points: np.ndarray, closed: bool | None, widths: np.ndarray | None):
    gap = float(np.hypot(*(points[-1] - points[0])))
    repeated = gap <= 1e-9 * max(1.0, float(np.ptp(points)))
    if repeated:
        points = points[:-1]
        widths = None if widths is None else widths[:-1]
    if closed is None:
        spacing = float(np.median(np.hypot(*np.diff(points, axis=0).T)))
        closed = repeated or gap <= 3.0 * spacing
    return points, closed, widths


def _fields(text: str) -> list[str]:
    return [f.strip() for f in text.replace(";", ",").split(",")]


def _column(header: list[str] | None, names: tuple[str, ...], default: int | None) -> int | None:
    if header is not None:
        lowered = [h.lower() for h in header]
        for name in names:
            if name in lowered:
                return lowered.index(name)
    return default


def read_csv(file: str | FilePath, *, closed: bool | None = None) -> Waypoints:
    """Waypoints from a CSV file (see the module docstring).

    Columns are chosen by header name where there is a header (``x_m``/``x`` and
    ``y_m``/``y``; ``w_tr_right_m``, ``w_tr_left_m`` for track widths), otherwise
    the first two columns are x and y. Fields may be separated by ``,`` or ``;``.
    """
    file = FilePath(file)
    header: list[str] | None = None
    rows: list[list[float]] = []
    for number, line in enumerate(file.read_text(encoding="utf-8").splitlines(), start=1):
        text = line.strip()
        if not text:
            continue
        if text.startswith("#"):
            fields = _fields(text.lstrip("#"))
            if header is None and _column(fields, ("x_m", "x"), None) is not None:
                header = fields
            continue
        fields = _fields(text)
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            if rows or header is not None:
                raise PathError(f"{file}:{number}: not a row of numbers: {text!r}") from None
            header = fields
    if not rows:
        raise PathError(f"{file}: no waypoints found (expected rows 'x, y' in metres)")
    width = min(len(r) for r in rows)
    data = np.array([r[:width] for r in rows])
    x_col, y_col = _column(header, ("x_m", "x"), 0), _column(header, ("y_m", "y"), 1)
    if max(x_col, y_col) >= width:
        raise PathError(
            f"{file}: rows have {width} columns; x and y (metres) are expected in columns {x_col + 1} and {y_col + 1}"
        )
    right, left = _column(header, ("w_tr_right_m",), None), _column(header, ("w_tr_left_m",), None)
    widths = data[:, [right, left]] if right is not None and left is not None else None
    points, closed, widths = _decide_closed(data[:, [x_col, y_col]], closed, widths)
    return Waypoints(points=points, closed=closed, half_widths=widths)


def read_geojson(file: str | FilePath, *, closed: bool | None = None) -> Waypoints:
    """Waypoints from the first LineString of a GeoJSON file, in metres about its first point."""
    file = FilePath(file)
    try:
        document = json.loads(file.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise PathError(f"{file}: not valid JSON ({error})") from None
    coords = _first_linestring(document)
    if coords is None:
        raise PathError(f"{file}: no LineString geometry found (a path needs a GeoJSON LineString)")
    lonlat = np.asarray(coords, dtype=float)[:, :2]
    origin = (float(lonlat[0, 0]), float(lonlat[0, 1]))
    points = lonlat_to_local(lonlat[:, 0], lonlat[:, 1], origin=origin)
    points, closed, _ = _decide_closed(points, closed, None)
    return Waypoints(points=points, closed=closed, origin_lonlat=origin)


def _first_linestring(node: object) -> list | None:
    if isinstance(node, dict):
        if node.get("type") == "LineString":
            return node.get("coordinates")
        for key in ("geometry", "features", "geometries"):
            found = _first_linestring(node.get(key))
            if found is not None:
                return found
    if isinstance(node, list):
        for item in node:
            found = _first_linestring(item)
            if found is not None:
                return found
    return None
