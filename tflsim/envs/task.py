"""What the single and the vector env share about their task: each vehicle's default path and
the curvature table the observation's look-ahead is read from."""

from __future__ import annotations

import numpy as np

from paths import Path

#: Each vehicle's default path: the thesis's, or a closed one of the vehicle's size.
DEFAULT_PATHS = {
    "unicycle": "circle:radius=5",
    "car": "indy",
    "hovercraft": "ontario",
    "trailer": "sine",
}


def curvature_table(path: Path, spacing: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(s, kappa) every <= ``spacing`` m along ``path``: the look-ahead curvature is interpolated from
    it (an exact arc-length inversion per look-ahead point would cost more than the physics)."""
    s = np.linspace(0.0, path.length, max(64, int(path.length / spacing) + 1))
    return s, path.curvature(s)
