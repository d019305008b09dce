"""The one controller interface, used by the simulator, the environments and the benchmark.

A controller is built from ``(vehicle, path, options)``, is ``reset()`` at the start
of a run, and maps the vehicle state (and time, for trajectory tracking) to the
input ``u`` with :meth:`Controller.control`, which never returns NaN or inf:
the input is saturated to the actuator limit and singular events are flagged.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from models import Vehicle
from paths import Path


class ControlOutput(NamedTuple):
    """One control decision.

    Attributes:
      u: the input to apply, within the vehicle's limit (its unit: ``vehicle.spec.input``).
      u_raw: what the law asked for before saturation (may be +-inf when singular).
      saturated: ``u`` was clipped to the limit.
      singular: the law was undefined here (input coefficient ~ 0, outside the path's
        tube, or the state outside its valid set; TFL's law also beyond an open path's end).
        The geometric baselines and MPC follow a measured point beyond an end from that end: the
        simulator ends a run at an end by its own rules, on the true state (a noisy measurement
        passes an end a step early or late).
      xi: transverse coordinates ``(alpha, L_f alpha, ...)`` where the law has them, else ().
      solve_time: wall time (s) of the optimisation solved for this decision (a model predictive
        controller at a solve); NaN where none was.
      solve_failed: that optimisation failed or did not converge (its plan was not used).
    """

    u: float
    u_raw: float
    saturated: bool
    singular: bool
    xi: tuple[float, ...] = ()
    solve_time: float = math.nan
    solve_failed: bool = False


class MissingExtraError(ImportError, ValueError):
    """An optional dependency is not installed; the message names the extra that brings it (a
    ValueError too: asking for what is not installed is refused like any unknown name)."""


def require_positive(**values: float) -> None:
    """Raise ``ValueError`` naming any option that is not a positive finite number."""
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"option {name!r} must be a positive number, got {value!r}")


class Controller:
    """Base of path-following controllers. Subclasses implement :meth:`_law`.

    Args:
      vehicle: the parametrised vehicle.
      path: the path to follow.
    """

    #: Registry name; set by each subclass.
    name: str = ""
    #: Whether the law is a TFL solution (False for baselines and approximations).
    is_tfl: bool = False
    #: Vehicle names the law applies to; ``None``: every vehicle.
    applies_to: tuple[str, ...] | None = None
    #: The optional dependencies it needs: (extra of ``pip install 'tflsim[extra]'``, module it brings).
    needs: tuple[str, str] | None = None

    @classmethod
    def available(cls) -> bool:
        """Whether what the controller needs is installed (:attr:`needs`), without importing it."""
        if cls.needs is None:
            return True
        import importlib.util

        return importlib.util.find_spec(cls.needs[1]) is not None

    @classmethod
    def require_available(cls) -> None:
        """Raise :class:`MissingExtraError`, naming the extra to install, where :meth:`available` is False."""
        if not cls.available():
            extra, module = cls.needs
            raise MissingExtraError(
                f"controller {cls.name!r} needs {module}, which is not installed: pip install 'tflsim[{extra}]'"
            )

    @classmethod
    def describe(cls) -> dict[str, object]:
        """The controller in plain values (``tflsim list controllers --json``): its registry name,
        whether it is a TFL solution, the first line of its docstring and the extra it needs (or None)."""
        summary = (cls.__doc__ or "").strip().splitlines()[0]
        return {"name": cls.name, "tfl": cls.is_tfl, "summary": summary, "extra": cls.needs and cls.needs[0]}

    def __init__(self, vehicle: Vehicle, path: Path) -> None:
        self.vehicle = vehicle
        self.path = path
        self.limit = vehicle.input_limit
        self.reset()

    def reset(self) -> None:
        """Forget the state of the previous run (projection hints, integrators)."""

    def offer_projection(self, projection, output=None) -> None:
        """A fresh projection of the vehicle's output point onto the path (a
        :class:`paths.projection.Projection`), and that point ``output`` (2,): a warm start for a
        controller that projects a point itself, used as is when it projects this very point, so
        the simulator's projection is not computed twice. Controllers that keep a projection hint
        (``_hint``) take it; others ignore it."""
        if hasattr(self, "_hint"):
            self._hint = projection
        self._offered = (projection, output)

    def project_output(self, y: np.ndarray):
        """The projection of the output point ``y`` (2,) onto the path: the offered one where it is
        of this very point (:meth:`offer_projection`), else projected from the last (``_hint``),
        which it becomes."""
        offered, point = getattr(self, "_offered", (None, None))
        if offered is not None and point is not None and np.array_equal(point, y):
            self._hint = offered
        else:
            self._hint = self.path.project(y, hint=getattr(self, "_hint", None))
        return self._hint

    def observe_speed(self, factor: float) -> None:
        """The vehicle's speed is now ``factor`` x nominal (a measured speed, e.g. in a stall).

        The default ignores it; a law that can use the measured speed overrides this.
        """

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        """Raw input, singular flag, transverse coordinates."""
        raise NotImplementedError

    def control(self, x: np.ndarray, t: float = 0.0) -> ControlOutput:
        """The input for state ``x`` (n,) at time ``t`` (s)."""
        raw, singular, xi = self._law(x, t)
        return self.saturate(raw, singular, xi)

    def saturate(
        self,
        raw: float,
        singular: bool,
        xi: tuple[float, ...] = (),
        *,
        solve_time: float = math.nan,
        solve_failed: bool = False,
    ) -> ControlOutput:
        """Clip ``raw`` to the actuator limit; NaN becomes 0 and is flagged singular.

        Where the law's input coefficient vanishes, ``raw`` is +-inf and ``u`` the limit.
        Other singular states (outside the tube, past an open path's end, the state outside
        its valid set) keep the clipped ``raw`` and are flagged, so that a simulator can end
        the run with a reason rather than act on an undefined law.
        """
        if math.isnan(raw):
            return ControlOutput(0.0, raw, True, True, xi, solve_time, solve_failed)
        u = min(max(raw, -self.limit), self.limit)
        return ControlOutput(u, raw, u != raw, singular, xi, solve_time, solve_failed)
