"""Paths by name, with options, and from files: ``get_path("circle:radius=10")``.

A path spec is a built-in name, optionally followed by ``:key=value,key=value``
(``circle:radius=10,clockwise=1``, ``sine:amplitude=100,w=100``), or a file
(``.csv``, ``.geojson``, ``.json``), optionally followed by options
(``track.csv:closed=1,smoothing=0.5``). Built-in names win over files of the same
name. Every layer that takes a path (the simulator, environments, benchmark and
CLI) resolves it here, so the same spec works everywhere.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path as FilePath

import numpy as np

from paths.analytic import Circle, Sine
from paths.files import Waypoints, read_csv, read_geojson
from paths.fitting import spline_through
from paths.graph import GraphSpline
from paths.path import Path
from paths.polynomial import line
from paths.validation import PathError, check_path

FILE_SUFFIXES = (".csv", ".geojson", ".json")


@dataclass(frozen=True)
class NamedPath:
    """A built-in path: a description, its options with defaults, and a builder."""

    description: str
    options: Mapping[str, float]
    build: Callable[..., Path]

    def describe(self, name: str) -> dict[str, object]:
        """The path registered as ``name`` in plain values (``tflsim list paths --json``)."""
        return {"name": name, "description": self.description, "options": dict(self.options)}


def _data(name: str) -> Waypoints:
    text = resources.files("paths").joinpath("data", name)
    with resources.as_file(text) as file:
        return read_csv(file)


def _indy(*, knots: float, degree: float, scale: float, name: str) -> Path:
    if not scale > 0:
        raise PathError(f"path {name!r}: scale must be > 0, got {scale!r}")
    points = _data("indy.csv").points
    # Scaled about the circuit's centre: the same shape for vehicles of another size.
    points = points.mean(axis=0) + scale * (points - points.mean(axis=0))
    return spline_through(points, closed=True, degree=int(degree), knots=int(knots), name=name)


def _shore(file: str) -> Callable[..., Path]:
    def build(*, smoothing: float, name: str) -> Path:
        return spline_through(_data(file).points, closed=False, degree=5, smoothing=smoothing, name=name)

    return build


def _shore_graph(*, knots: float, name: str) -> Path:
    points = _data("ontario_humber_bluffs.csv").points
    # A graph over y1 needs increasing y1: drop the few points where the shore turns back west.
    keep = np.concatenate([[True], np.diff(np.maximum.accumulate(points[:, 0])) > 0])
    return GraphSpline.fit(points[keep, 0], points[keep, 1], knots=int(knots), degree=4, name=name)


def _indy_graph(*, knots: float, name: str) -> Path:
    """The circuit's longest stretch that is a graph over y1 (west to east), as eq. 4.8."""
    points = _data("indy.csv").points
    x = points[:, 0]
    # Longest run of consecutive (cyclic) steps with increasing x.
    rising = np.tile(np.diff(np.append(x, x[0])) > 0, 2)
    run = np.zeros(len(rising), dtype=int)
    for i, up in enumerate(rising):
        run[i] = run[i - 1] + 1 if up and i else int(up)
    end = int(np.argmax(np.minimum(run, len(x) - 1)))
    idx = np.arange(end - run[end] + 1, end + 2) % len(x)
    return GraphSpline.fit(points[idx, 0], points[idx, 1], knots=int(knots), degree=4, name=name)


def _circle(*, radius: float, clockwise: float, cx: float, cy: float, name: str) -> Path:
    return Circle(radius, center=(cx, cy), clockwise=bool(clockwise), name=name)


def _line(*, length: float, heading: float, name: str) -> Path:
    return line((0.0, 0.0), heading, length, name=name)


def _sine(*, amplitude: float, w: float, wavelength: float, x_start: float, x_end: float, name: str) -> Path:
    if not math.isnan(wavelength):
        w = wavelength / (2 * math.pi)
    return Sine(amplitude, w, x_start=x_start, x_end=None if math.isnan(x_end) else x_end, name=name)


NAMED: dict[str, NamedPath] = {
    "indy": NamedPath(
        "Toronto Indy street circuit (2.97 km trace), periodic quartic least-squares spline with 38 knots as in "
        "the thesis (C^3; cuts corners by up to 12.5 m, 2.89 km); scale=0.02 shrinks it for small vehicles",
        {"knots": 38, "degree": 4, "scale": 1.0},
        _indy,
    ),
    "indy-fine": NamedPath(
        "Toronto Indy circuit, periodic quintic least-squares spline with 100 knots (C^4; within 6.2 m of "
        "the trace, 2.94 km)",
        {"knots": 100, "degree": 5, "scale": 1.0},
        _indy,
    ),
    "indy-graph": NamedPath(
        "the circuit's longest west-to-east stretch as a graph spline y2 = p_i(y1), quartic (eq. 4.8)",
        {"knots": 12},
        _indy_graph,
    ),
    "ontario": NamedPath(
        "Lake Ontario shoreline, Humber Bay to the Scarborough Bluffs (27.7 km, open, west to east), "
        "quintic smoothing spline",
        {"smoothing": 10.0},
        _shore("ontario_humber_bluffs.csv"),
    ),
    "ontario-long": NamedPath(
        "Lake Ontario shoreline, Credit River to Rouge River (53.7 km, open, west to east)",
        {"smoothing": 10.0},
        _shore("ontario_credit_rouge.csv"),
    ),
    "ontario-coarse": NamedPath(
        "the thesis's coarse coastline: a quartic graph spline with 3 knots over the Humber-Bluffs shore",
        {"knots": 3},
        _shore_graph,
    ),
    "circle": NamedPath(
        "circle, counter-clockwise unless clockwise=1",
        {"radius": 100.0, "clockwise": 0, "cx": 0.0, "cy": 0.0},
        _circle,
    ),
    "line": NamedPath("straight line from the origin", {"length": 1000.0, "heading": 0.0}, _line),
    "sine": NamedPath(
        "y2 = amplitude cos(y1 / w) for y1 in [x_start, x_end] (the thesis's trailer path: amplitude = w = 100; "
        "wavelength = 2 pi w may be given instead of w)",
        {"amplitude": 100.0, "w": 100.0, "wavelength": math.nan, "x_start": 0.0, "x_end": math.nan},
        _sine,
    ),
}


def _suggest(name: str, choices) -> str:
    close = difflib.get_close_matches(name, list(choices), n=3, cutoff=0.5)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def parse_options(text: str, *, owner: str, example: str = "radius=10") -> dict[str, float]:
    """``"radius=10,clockwise=1"`` -> ``{"radius": 10.0, "clockwise": 1.0}``.

    Raises:
      PathError: an item is not ``key=value`` or its value is not a number; the message
        names ``owner`` (what the options belong to) and shows ``example``.
    """
    options: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise PathError(f"{owner} option {item!r} is malformed: write key=value, e.g. {example}")
        try:
            options[key.strip()] = float(value)
        except ValueError:
            raise PathError(f"{owner} option {key.strip()!r}: {value!r} is not a number") from None
    return options


def _split_spec(spec: str) -> tuple[str, str]:
    name, sep, options = spec.partition(":")
    if sep and name in NAMED:
        return name, options
    head, sep, tail = spec.rpartition(":")  # a file name may itself hold colons
    return (head, tail) if sep and "=" in tail else (spec, "")


def get_path(spec: str | Path, **options: float) -> Path:
    """A path from a spec string (see the module docstring), or the path itself.

    Raises:
      PathError: unknown name (with near-name suggestions), unknown or malformed
        option, unreadable file, or waypoints that do not make a valid path.
    """
    if isinstance(spec, Path):
        return spec
    base, option_text = _split_spec(spec.strip())
    given = {**parse_options(option_text, owner=f"path {base!r}"), **options}
    if base not in NAMED and (base.lower().endswith(FILE_SUFFIXES) or FilePath(base).exists()):
        return _from_file(base, given)
    if base not in NAMED:
        raise PathError(
            f"unknown path {base!r}{_suggest(base, NAMED)} (built-in: {', '.join(NAMED)}; "
            "or give a .csv or .geojson file)"
        )
    named = NAMED[base]
    for key in given:
        if key not in named.options:
            raise PathError(
                f"path {base!r} has no option {key!r}{_suggest(key, named.options)} "
                f"(its options: {', '.join(named.options) or 'none'})"
            )
    return named.build(**{**named.options, **given}, name=spec if given else base)


def _from_file(file: str, options: Mapping[str, float]) -> Path:
    allowed = {"closed", "smoothing", "degree", "knots"}
    for key in options:
        if key not in allowed:
            raise PathError(f"file path option {key!r} is unknown{_suggest(key, allowed)} (options: {sorted(allowed)})")
    closed = None if "closed" not in options else bool(options["closed"])
    try:
        reader = read_csv if file.lower().endswith(".csv") else read_geojson
        data = reader(file, closed=closed)
    except OSError as error:
        raise PathError(f"cannot read path file {file!r}: {error.strerror or error}") from None
    try:
        kw = {"smoothing": float(options.get("smoothing", 0.0)), "degree": int(options.get("degree", 5))}
        if options.get("knots"):
            kw["knots"] = int(options["knots"])
        path = spline_through(data.points, closed=data.closed, name=FilePath(file).name, **kw)
    except PathError:
        raise
    except ValueError as error:  # the fit's own (options, or waypoints it cannot fit): name the file
        raise PathError(f"path file {file!r}: {error}") from None
    check_path(path)  # Assumption 1: no self-intersection
    if data.half_widths is not None:
        path.set_track_half_widths(data.points, data.half_widths)
    return path


def path_names() -> dict[str, str]:
    """Built-in path names and their descriptions."""
    return {name: p.description for name, p in NAMED.items()}
