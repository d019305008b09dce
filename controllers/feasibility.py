"""The Chapter 3 analysis of a vehicle on a path: build the system, find a start on Gamma*, run it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.analysis import Report, analyze, defining_functions
from controllers.synthesis import Y1, Y2
from controllers.systems import vehicle_system
from models import Vehicle
from paths import Path, PathError


def analyze_vehicle(
    vehicle: Vehicle,
    path: Path,
    *,
    state: Sequence[float] | None = None,
    s: float = 0.0,
    points: int = 20,
    per_cube: int = 100,
) -> tuple[Report, dict[str, list[float]] | None]:
    """The Chapter 3 report for ``vehicle`` on ``path``, and H_k, L_g L_f^k H_0 (k < n - n*) at
    ``state`` if given.

    The path needs a closed-form implicit function (circle, sinusoid). The
    zero-dynamics algorithm starts from the vehicle's on-path state at arc length ``s``;
    Gamma* is sampled ``points`` times, a tenth of the path's tube radius apart.

    Raises:
      PathError: the path has no closed-form implicit function.
    """
    gamma = path.symbolic_implicit(Y1, Y2)
    if gamma is None:
        raise PathError(
            f"path {path.name!r} has no closed-form implicit function; the Chapter 3 analysis needs one "
            "(use a circle or sine path)"
        )
    f = path.frenet(np.array(s))
    point = path.position(np.array(s))
    guess = vehicle.state_on_path(point, math.atan2(f["T"][1], f["T"][0]), float(f["kappa"]))
    system = vehicle_system(vehicle, gamma, guess, name=f"{vehicle.name} on {path.name}")
    step = 0.1 * min(path.tube_radius, path.length / points)
    report = analyze(system, points=points, step=step, per_cube=per_cube)
    r = report.n - report.n_star
    values = None if state is None else defining_functions(system, state, order=r)
    return report, values
