"""The TFL path-following controller: the sympy-derived law evaluated with the path's implicit function."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from controllers.base import Controller
from controllers.gains import check_hurwitz, gains_from_poles
from controllers.numeric_law import numeric_law
from models import Vehicle
from paths import Path

if TYPE_CHECKING:
    from controllers.synthesis import TransverseLaw


def thesis_gains(relative_degree: int) -> tuple[float, ...]:
    """The thesis's gains: k1 = k2 = 1 for r = 2 (Fig. 4.2), [6, 7, 8] for r = 3 (Section 4.2.2);
    otherwise all roots at -1."""
    return {2: (1.0, 1.0), 3: (6.0, 7.0, 8.0)}.get(relative_degree) or gains_from_poles([-1.0] * relative_degree)


class TFLController(Controller):
    """u = (-L_f^r alpha - k_1 alpha - ... - k_r L_f^(r-1) alpha) / (L_g L_f^(r-1) alpha).

    Args:
      vehicle, path: what to control and what to follow.
      gains: ``(k_1, ..., k_r)``; default: the thesis's (``[1, 1]`` for r = 2,
        ``[6, 7, 8]`` for r = 3). Mutually exclusive with ``poles``.
      poles: desired closed-loop roots of the transverse dynamics.
      implicit: which implicit function of the path: ``"distance"`` (every path),
        ``"graph"`` (graph splines and the sinusoid: the thesis's per-segment
        ``alpha_i``, switched at the knots), ``"polynomial"`` (circle: ``|y|^2 - R^2``).
      relative_degree: impose ``r`` (drops nonzero lower ``L_g L_f^k alpha``: the
        1-trailer's approximate law of Remark 4.4.2, which is not a TFL solution).
      singular_tolerance: ``|L_g L_f^(r-1) alpha|`` below this counts as singular.
    """

    name = "tfl"
    is_tfl = True  # False on an instance built with an imposed relative degree that drops terms

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        *,
        gains: Sequence[float] | None = None,
        poles: Sequence[complex] | None = None,
        implicit: str = "distance",
        relative_degree: int | None = None,
        singular_tolerance: float = 1e-9,
    ) -> None:
        if relative_degree is not None and not 1 <= relative_degree <= vehicle.n:
            raise ValueError(f"relative_degree must be between 1 and n = {vehicle.n}, got {relative_degree!r}")
        if not singular_tolerance >= 0:
            raise ValueError(f"singular_tolerance must be >= 0, got {singular_tolerance!r}")
        if implicit not in path.implicit_kinds:
            raise ValueError(f"path {path.name!r} offers implicit functions {path.implicit_kinds}, not {implicit!r}")
        self._numeric = numeric_law(vehicle.spec, relative_degree)
        self._imposed_degree = relative_degree
        r = self.relative_degree = self._numeric.relative_degree
        if gains is not None and poles is not None:
            raise ValueError("give gains or poles, not both")
        if poles is not None:
            gains = gains_from_poles(poles)
        self.gains = check_hurwitz(thesis_gains(r) if gains is None else gains, relative_degree=r)
        self.implicit_kind = implicit
        self.singular_tolerance = singular_tolerance
        self.approximate = self._numeric.approximate
        self.is_tfl = not self.approximate
        self._params = list(vehicle.params.values())
        speed = vehicle.spec.speed_parameter
        self._speed_index = None if speed is None else list(vehicle.params).index(speed)
        self._lower, self._upper = vehicle.state_bounds()
        self._jet_length = self._numeric.jet_length
        super().__init__(vehicle, path)
        if relative_degree is None:
            self._check_relative_degree_on_path()

    def _check_relative_degree_on_path(self) -> None:
        """Refuse a law whose input coefficient vanishes on the path (no relative degree on
        Gamma*, e.g. the 1-trailer's path constraint, Section 4.4.3)."""
        f = self.path.frenet(np.array(0.0))
        x = self.vehicle.state_on_path(
            self.path.position(np.array(0.0)), math.atan2(f["T"][1], f["T"][0]), float(f["kappa"])
        )
        self._hint = self.path.project(self.vehicle.output(x), near_s=0.0)  # placed at s = 0: no search
        _, _, gain, _ = self.transverse(x)
        self.reset()
        if abs(gain) <= max(self.singular_tolerance, 1e-9):
            from controllers.synthesis import SynthesisError

            r = self.relative_degree
            raise SynthesisError(
                f"{self.vehicle.name}: L_g L_f^{r - 1} alpha vanishes on the path, so alpha = gamma o h has no "
                f"relative degree {r} there and TFL by Corollary 3.1.2 does not apply; pass "
                f"relative_degree={r + 1} for the approximate law that ignores it (Remark 4.4.2, not a TFL solution)"
            )

    @property
    def law(self) -> TransverseLaw:
        """The symbolic law (:class:`controllers.synthesis.TransverseLaw`), derived in sympy when
        first asked for; running the controller needs only its numbers."""
        from controllers.synthesis import abstract_law

        return abstract_law(self.vehicle.spec, self._imposed_degree)[0]

    def reset(self) -> None:
        self._hint = None
        self._offered = (None, None)
        self._params = list(self.vehicle.params.values())

    def observe_speed(self, factor: float) -> None:
        """Evaluate the law at the measured speed: v is a parameter of the derived law."""
        if self._speed_index is not None:
            self._params[self._speed_index] = self.vehicle.params[list(self.vehicle.params)[self._speed_index]] * factor

    def transverse(self, x: np.ndarray) -> tuple[tuple[float, ...], float, float, bool]:
        """``(xi, L_f^r alpha, L_g L_f^(r-1) alpha, valid)`` at state ``x``."""
        y = self.vehicle.output(x)
        offered, point = getattr(self, "_offered", (None, None))
        same = point is not None and point[0] == y[0] and point[1] == y[1]
        jet, valid, _, projection = self.path.jet(
            y, kind=self.implicit_kind, hint=self._hint, projection=offered if same else None
        )
        if projection is not None:
            self._hint = projection
        xi, drift, gain = self._numeric.evaluate(list(x), self._params, jet[: self._jet_length])
        return tuple(xi), drift, gain, valid

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        xi, drift, gain, valid = self.transverse(x)
        numerator = -drift - sum(k * e for k, e in zip(self.gains, xi))
        singular = (not valid) or abs(gain) < self.singular_tolerance
        singular |= bool(np.any(x < self._lower) or np.any(x > self._upper))
        # A vanishing input coefficient asks for an infinite input, saturated by the caller.
        raw = numerator / gain if gain else (math.copysign(math.inf, numerator) if numerator else 0.0)
        return raw, singular, xi
