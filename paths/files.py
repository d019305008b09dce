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

from paths.geo import check_lonlat, lonlat_to_local
from paths.validation import PathError

_CSV_FORMAT = "a path CSV is a text file of rows 'x, y' in metres"
_GEOJSON_FORMAT = "a path GeoJSON is a text (UTF-8) file with a LineString of [longitude, latitude] positions"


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
    if len(points) < 3:  # too few for a path: validate_waypoints says so
        return points, bool(closed), widths
    gap = float(np.hypot(*(points[-1] - points[0])))
    repeated = gap <= 1e-9 * max(1.0, float(np.ptp(points)))
    if repeated:
        points = points[:-1]
        widths = None if widths is None else widths[:-1]
    if closed is None:
        spacing = float(np.median(np.hypot(*np.diff(points, axis=0).T)))
        closed = repeated or gap <= 3.0 * spacing
    return points, closed, widths


def _read_text(file: FilePath, form: str) -> str:
    """The file's text, or a :class:`PathError` naming the file and the format ``form`` expected."""
    try:
        data = file.read_bytes()
    except OSError as error:
        raise PathError(f"cannot read path file {str(file)!r}: {error.strerror or error}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise PathError(f"{file}: not a text file (byte {error.start} is not UTF-8); {form}") from None
    if "\x00" in text:
        raise PathError(f"{file}: not a text file (it holds NUL bytes); {form}")
    return text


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

    Raises:
      PathError: the file cannot be read, is not text, or holds no rows of numbers; the message
        names the file (and the line) and the format expected.
    """
    file = FilePath(file)
    header: list[str] | None = None
    rows: list[list[float]] = []
    numbers: list[int] = []  # each row's line
    for number, line in enumerate(_read_text(file, _CSV_FORMAT).splitlines(), start=1):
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
            numbers.append(number)
        except ValueError:
            if rows or header is not None:
                raise PathError(f"{file}:{number}: not a row of numbers: {text[:80]!r}; {_CSV_FORMAT}") from None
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
    # Here, where the line is known (and before a NaN could pass for the repeated first point).
    bad = np.flatnonzero(~np.isfinite(data[:, [x_col, y_col]]).all(axis=1))
    if len(bad):
        row = data[bad[0], [x_col, y_col]].tolist()
        raise PathError(f"{file}:{numbers[bad[0]]}: x, y = {row} is not finite; give x, y in metres")
    right, left = _column(header, ("w_tr_right_m",), None), _column(header, ("w_tr_left_m",), None)
    widths = data[:, [right, left]] if right is not None and left is not None else None
    points, closed, widths = _decide_closed(data[:, [x_col, y_col]], closed, widths)
    return Waypoints(points=points, closed=closed, half_widths=widths)


def read_geojson(file: str | FilePath, *, closed: bool | None = None) -> Waypoints:
    """Waypoints from the first LineString of a GeoJSON file, in metres about its first point.

    Raises:
      PathError: the file cannot be read, is not JSON, has no LineString, or a position is not a
        finite [longitude, latitude] in degrees (:func:`paths.geo.check_lonlat`: projected metres
        or swapped axes are named as the likely cause); the message names the file.
    """
    file = FilePath(file)
    text = _read_text(file, _GEOJSON_FORMAT)
    try:
        document = json.loads(text)
        coords = _first_linestring(document)
    except json.JSONDecodeError as error:
        raise PathError(f"{file}: not valid JSON ({error}); {_GEOJSON_FORMAT}") from None
    except RecursionError:
        raise PathError(f"{file}: JSON nested too deeply to be GeoJSON; {_GEOJSON_FORMAT}") from None
    if coords is None:
        raise PathError(f"{file}: no LineString geometry found (a path needs a GeoJSON LineString)")
    lonlat = _positions(coords, file)
    check_lonlat(lonlat, source=str(file))  # before projecting: metres read as degrees fail late and far
    origin = (float(lonlat[0, 0]), float(lonlat[0, 1]))
    points = lonlat_to_local(lonlat[:, 0], lonlat[:, 1], origin=origin)
    points, closed, _ = _decide_closed(points, closed, None)
    return Waypoints(points=points, closed=closed, origin_lonlat=origin)


def _positions(coords: object, file: FilePath) -> np.ndarray:
    """A LineString's ``coordinates`` as (k, 2) longitude, latitude, or a :class:`PathError`
    naming the file and the first malformed position."""
    if not isinstance(coords, list):
        raise PathError(
            f"{file}: the LineString's coordinates are {type(coords).__name__}, not a list of "
            "[longitude, latitude] positions"
        )
    rows = []
    for i, position in enumerate(coords):
        numbers = isinstance(position, list) and len(position) >= 2
        numbers = numbers and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in position[:2])
        if not numbers:
            raise PathError(f"{file}: LineString position {i} is {str(position)[:60]}, not [longitude, latitude]")
        try:
            rows.append((float(position[0]), float(position[1])))
        except OverflowError:  # an integer beyond any float
            raise PathError(
                f"{file}: LineString position {i} is {str(position)[:60]}, not [longitude, latitude]"
            ) from None
    if not rows:
        raise PathError(f"{file}: the LineString has no positions (a path needs at least 4)")
    return np.array(rows, dtype=float)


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
