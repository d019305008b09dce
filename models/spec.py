"""What a vehicle is: its symbolic twin (the single source of truth) and its MuJoCo binding.

A :class:`VehicleSpec` is plain data plus one function, ``dynamics``, that builds
the control-affine model ``x' = f(x) + g(x) u, y = h(x)`` in sympy. Everything
numeric (ODE integration, controllers, the MuJoCo state map) is derived from it.
A :class:`Vehicle` is a spec with validated parameter values.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from models import parameters as model_parameters
from models.parameters import Parameter, ParameterError, resolve_parameters

if TYPE_CHECKING:  # numpy where a vehicle computes, sympy where a model is derived: not to list one
    import numpy as np
    import sympy as sp


@dataclass(frozen=True)
class StateVar:
    """One component of the thesis state ``x``."""

    name: str  # sympy name, "x1", "x2", ...
    unit: str
    description: str


@dataclass(frozen=True)
class InputVar:
    """The scalar control input ``u`` of the thesis model."""

    name: str  # e.g. "steer_rate"
    unit: str
    description: str
    limit_parameter: str  # parameter bounding |u|


@dataclass(frozen=True)
class TypicalManoeuvre:
    """The size of a typical turn, for open-loop experiments (conformance tests).

    Attributes:
      amplitude: typical magnitude of ``u`` itself (``shapes_state=False``), or of
        the state that ``u`` drives, i.e. the component where ``g`` is nonzero
        (``shapes_state=True``: the car's steering angle, the hovercraft's yaw rate).
      shapes_state: which of the two ``amplitude`` bounds.
    """

    amplitude: float
    shapes_state: bool


@dataclass(frozen=True)
class VelocityServo:
    """A velocity constraint enforced by one MuJoCo actuator.

    The actuator drives its transmission velocity (a site velocity along a body
    axis, or a joint velocity) to ``target`` (a parameter name such as ``"v"``,
    or ``None`` for zero). Its residual is the constraint violation, e.g. slip.
    """

    actuator: str
    target: str | None
    description: str


@dataclass(frozen=True)
class SymbolicModel:
    """``x' = f(x) + g(x) u``, ``y = h(x)`` with parameters left as symbols.

    Attributes:
      x: (n, 1) state symbols.
      u: input symbol.
      params: parameter symbols by name.
      f, g: (n, 1) drift and input vector fields.
      h: (2, 1) planar output (the point that must follow the path), metres.
    """

    x: sp.Matrix
    u: sp.Symbol
    params: Mapping[str, sp.Symbol]
    f: sp.Matrix
    g: sp.Matrix
    h: sp.Matrix

    @property
    def n(self) -> int:
        """State dimension."""
        return self.x.shape[0]


Dynamics = Callable[["sp.Matrix", Mapping[str, "sp.Symbol"]], tuple["sp.Matrix", "sp.Matrix", "sp.Matrix"]]


@dataclass(frozen=True, eq=False)  # identity hash: specs key the caches below
class VehicleSpec:
    """Declaration of one vehicle; see ``models/car.py`` for a commented example.

    Attributes:
      name: registry key, e.g. ``"car"``.
      title: human name.
      source: where the model comes from (thesis equation number).
      states, input, parameters: the twin's variables.
      dynamics: builds ``(f, g, h)`` from state symbols and parameter symbols.
      mjcf: file name of the MJCF model inside the ``models`` package.
      joint_positions: MuJoCo joint name -> its position as a linear expression
        in the state names (e.g. ``"hitch": "x4 - x3"``).
      rate_states: state name -> MuJoCo joint whose *velocity* that state is
        (the hovercraft's yaw rate).
      servos: velocity constraints enforced by actuators.
      input_actuator: the one actuator the controller commands with ``u``.
      input_is_servo: whether that actuator is a velocity servo (its gain is
        then set from the servo rate) or applies ``u`` directly as a force.
      output_site: site whose planar position is ``y = h(x)``.
      apply_geometry: resizes bodies, geoms and sites of an ``mujoco.MjSpec`` to
        the parameter values (e.g. the wheelbase).
      typical_manoeuvre: size of a typical turn, for open-loop experiments.
      on_path: ``(params, point, tangent angle, curvature) -> state`` moving along a path
        whose output point, direction and signed curvature there are given: a point of
        Gamma* (exact where the output is the steered point; for the 1-trailer a first
        guess that the zero-dynamics algorithm refines).
      analysis_path: spec of the closed-form path the thesis analyses the vehicle on
        (``tflsim analyze``'s default).
      state_bounds: state name -> (lower, upper) parameter names or numbers;
        outside them the model is invalid (the car's steering angle).
      operating_bounds: linear expression in the state names (as in ``joint_positions``) ->
        (lower, upper) parameter names or numbers: limits the model is valid beyond but the vehicle
        must not cross (the 1-trailer's hitch angle: jackknife). A controller that plans keeps them
        with the state bounds (:meth:`Vehicle.linear_bounds`); the simulator does not enforce them.
      approximate_relative_degree: where the path constraint has no relative degree on the path
        (TFL is not solvable), the relative degree of the approximate law used instead (the
        1-trailer's 3, Remark 4.4.2); ``None``: TFL applies as it is.
    """

    name: str
    title: str
    source: str
    states: tuple[StateVar, ...]
    input: InputVar
    parameters: tuple[Parameter, ...]
    dynamics: Dynamics
    mjcf: str
    joint_positions: Mapping[str, str]
    rate_states: Mapping[str, str]
    servos: tuple[VelocityServo, ...]
    input_actuator: str
    input_is_servo: bool  # True: velocity servo tracking u; False: u is a force/torque
    output_site: str
    apply_geometry: Callable[[Any, Mapping[str, float]], None]
    typical_manoeuvre: TypicalManoeuvre
    on_path: Callable[[Mapping[str, float], tuple[float, float], float, float], tuple[float, ...]]
    analysis_path: str
    state_bounds: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    operating_bounds: Mapping[str, tuple[str | float, str | float]] = field(default_factory=dict)
    approximate_relative_degree: int | None = None

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def speed_parameter(self) -> str | None:
        """The parameter the drive servos hold, the constant speed (``"v"``); ``None`` unless exactly
        one parameter is a servo target."""
        targets = {s.target for s in self.servos if s.target}
        return next(iter(targets)) if len(targets) == 1 else None

    @property
    def heading_states(self) -> tuple[int, ...]:
        """Indices of the heading states (rad): what a turn of the whole vehicle adds to, and what is
        unwrapped (a multiple of 2 pi apart is the same pose)."""
        return tuple(i for i, s in enumerate(self.states) if s.unit == "rad" and "heading" in s.description)

    def describe(self) -> dict[str, object]:
        """The vehicle in plain values (``tflsim list --json``): name, title, source, its states and
        input with units, and each parameter's default, unit, valid range and description."""
        return {
            "name": self.name,
            "title": self.title,
            "source": self.source,
            "states": [f"{s.name} [{s.unit}] {s.description}" for s in self.states],
            "input": f"{self.input.name} [{self.input.unit}]",
            "parameters": {
                p.name: {"default": p.default, "unit": p.unit, "range": p.valid_range, "description": p.description}
                for p in self.parameters
            },
        }

    def parameter(self, name: str) -> Parameter:
        """The declaration of parameter ``name``."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise ParameterError(f"{self.name} has no parameter {name!r}")

    def symbolic(self) -> SymbolicModel:
        """The symbolic twin, built once per spec (cached)."""
        return _build_symbolic(self)

    def twin_digest(self) -> str | None:
        """A digest of everything the symbolic twin is derived from: the spec's states,
        parameters and joints, the source of the module defining :attr:`dynamics` and of this
        one, and sympy's version. None where the dynamics are not defined in a file (then
        nothing derived from the twin is kept in the cache)."""
        return _twin_digest(self)

    def bind(self, **params: float) -> Vehicle:
        """This vehicle with parameter values (defaults for those not given)."""
        return Vehicle(self, resolve_parameters(self.parameters, params, owner=self.name))


@functools.cache
def _twin_digest(spec: VehicleSpec) -> str | None:
    # Imported here: the tflsim package registers its envs by the vehicles' names, from this package.
    from tflsim.cache import digest, sources, versions

    file = Path(spec.dynamics.__code__.co_filename)
    if not file.is_file():
        return None
    described = repr((spec.name, spec.states, spec.input, spec.parameters, spec.joint_positions, spec.rate_states))
    return digest(described, sources(file, sys.modules[__name__], model_parameters), versions("sympy"))


def _symbol_for(p: Parameter) -> sp.Symbol:
    import sympy as sp

    # Sign assumptions from the valid range let sympy simplify sqrt(l**2) etc.
    if p.lower > 0 or (p.lower == 0 and (p.lower_open or p.nonzero)):
        return sp.Symbol(p.name, positive=True)
    if p.lower >= 0:
        return sp.Symbol(p.name, nonnegative=True)
    return sp.Symbol(p.name, real=True, nonzero=p.nonzero or None)


@functools.cache
def _build_symbolic(spec: VehicleSpec) -> SymbolicModel:
    import sympy as sp

    x = sp.Matrix([sp.Symbol(s.name, real=True) for s in spec.states])
    params = {p.name: _symbol_for(p) for p in spec.parameters}
    f, g, h = spec.dynamics(x, params)
    n = x.shape[0]
    if f.shape != (n, 1) or g.shape != (n, 1) or h.shape != (2, 1):
        raise ValueError(f"{spec.name}: dynamics must return f, g (n x 1) and h (2 x 1)")
    return SymbolicModel(x=x, u=sp.Symbol("u", real=True), params=params, f=f, g=g, h=h)


#: Up to this many states, :meth:`Vehicle.drifts_and_outputs` goes state by state (a vector env
#: restarting a few cars), where numpy's overhead a call outweighs vectorising.
_FEW_STATES = 16


@functools.cache
def _numeric(spec: VehicleSpec, what: str, modules: str) -> Callable[..., Any]:
    """The twin's expressions ``what`` as a function of ``(x, params)`` over ``modules`` (sympy's
    ``lambdify``), kept in the cache (:func:`tflsim.cache.kept_function`): sympy is imported only
    to derive one that is not kept yet.

    ``what``: ``"fgh"`` (the matrices f, g, h), ``"elements"`` (f and h element by element, lists:
    with ``"numpy"`` an element that does not depend on the state comes back as one number, which
    the caller broadcasts), ``"output_velocity"`` (dh/dx f and dh/dx g), ``"output"`` (h).
    """

    def derive() -> tuple[Callable[..., Any], dict]:
        import sympy as sp

        sym = spec.symbolic()
        args = (list(sym.x), list(sym.params.values()))
        if what == "fgh":
            return sp.lambdify(args, [sym.f, sym.g, sym.h], modules=modules, cse=True), {}
        if what == "elements":
            return sp.lambdify(args, [list(sym.f), list(sym.h)], modules=modules, cse=True), {}
        if what == "output_velocity":
            jacobian = sym.h.jacobian(sym.x)
            terms = [list(jacobian * sym.f), list(jacobian * sym.g)]
            return sp.lambdify(args, terms, modules=modules, cse=True), {}
        # Scalar math: the output is evaluated once per control step, where numpy's overhead dominates.
        return sp.lambdify(args, list(sym.h), modules=modules), {}

    from tflsim.cache import kept_function  # see _twin_digest

    twin = spec.twin_digest()
    key = twin and f"{spec.name}_{what}_{modules}_{twin}"
    return kept_function("models", key, derive, modules=modules)[0]


@dataclass(frozen=True)
class Vehicle:
    """A vehicle spec with validated parameter values (SI units)."""

    spec: VehicleSpec
    params: Mapping[str, float]

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def n(self) -> int:
        """State dimension."""
        return len(self.spec.states)

    @property
    def v(self) -> float:
        """Constant forward speed, m/s."""
        return self.params["v"]

    @property
    def input_limit(self) -> float:
        """Bound on ``|u|`` in the input's unit."""
        return self.params[self.spec.input.limit_parameter]

    def symbolic(self) -> SymbolicModel:
        """The symbolic twin (parameters left as symbols)."""
        return self.spec.symbolic()

    def state_on_path(self, point: Sequence[float], tangent_angle: float, curvature: float) -> np.ndarray:
        """A state moving along a path at ``point`` (m) with direction ``tangent_angle`` (rad) and
        signed ``curvature`` (1/m) there; see :attr:`VehicleSpec.on_path`."""
        import numpy as np

        return np.array(self.spec.on_path(self.params, (float(point[0]), float(point[1])), tangent_angle, curvature))

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds of the valid state set, shape (n,) each."""
        import numpy as np

        lower = np.full(self.n, -math.inf)
        upper = np.full(self.n, math.inf)
        for i, s in enumerate(self.spec.states):
            if s.name in self.spec.state_bounds:
                lo, hi = self.spec.state_bounds[s.name]
                lower[i], upper[i] = self._value(lo), self._value(hi)
        return lower, upper

    def linear_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every bound on the state as ``lower <= C x <= upper``: the state bounds, then the operating
        bounds (:attr:`VehicleSpec.operating_bounds`).

        Returns:
          C (k, n), lower (k,) and upper (k,), in the states' units.
        """
        import numpy as np

        from models.linear import linear_form

        rows, lower, upper = [], [], []
        bounded = {**self.spec.state_bounds, **self.spec.operating_bounds}
        for expression, (lo, hi) in bounded.items():
            try:
                coefficients, offset = linear_form(expression, self.spec.state_names)
            except ValueError as error:
                raise ValueError(f"{self.name}: bounded expression {expression!r}: {error}") from None
            rows.append([coefficients[s] for s in self.spec.state_names])
            lower.append(self._value(lo) - offset)
            upper.append(self._value(hi) - offset)
        matrix = np.array(rows, dtype=float).reshape(-1, self.n)
        return matrix, np.array(lower, dtype=float), np.array(upper, dtype=float)

    def _value(self, ref: str | float) -> float:
        if isinstance(ref, str):
            return -self.params[ref[1:]] if ref.startswith("-") else self.params[ref]
        return float(ref)

    def fgh(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the twin at one state.

        Args:
          x: state, shape (n,).

        Returns:
          f(x), g(x) with shape (n,), and h(x) with shape (2,).
        """
        import numpy as np

        f, g, h = _numeric(self.spec, "fgh", "numpy")(list(x), list(self.params.values()))
        return (
            np.asarray(f, dtype=float).reshape(-1),
            np.asarray(g, dtype=float).reshape(-1),
            np.asarray(h, dtype=float).reshape(-1),
        )

    def drifts_and_outputs(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``f(x)`` and ``h(x)`` at many states at once (a vector env's restarts): one vectorised call,
        or for up to 16 finite states one Python-float call each.

        Args:
          x: states, shape (k, n).

        Returns:
          f(x), shape (k, n) (the motion at zero input), and h(x), shape (k, 2), metres.
        """
        import numpy as np

        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.n:
            raise ValueError(f"states must be (k, {self.n}): one row per state, got shape {x.shape}")
        count, params = x.shape[0], list(self.params.values())
        # State by state in Python floats where numpy's overhead an operation costs more (and only
        # finite states: math raises where numpy gives NaN).
        if count <= _FEW_STATES and np.isfinite(x).all():
            one = _numeric(self.spec, "elements", "math")
            table = np.array([[*f, *h] for f, h in (one(state, params) for state in x.tolist())], dtype=float)
            table = table.reshape(count, self.n + 2)
        else:
            f, h = _numeric(self.spec, "elements", "numpy")(list(x.T), params)
            table = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (count,)) for v in (*f, *h)], axis=1)
        return table[:, : self.n], table[:, self.n :]

    def xdot(self, x: np.ndarray, u: float) -> np.ndarray:
        """``f(x) + g(x) u``, shape (n,)."""
        f, g, _ = self.fgh(x)
        return f + g * u

    def output_velocity(self, x: np.ndarray, u: float = 0.0) -> np.ndarray:
        """``dh/dx (f(x) + g(x) u)``: the output point's velocity, shape (2,), m/s."""
        import numpy as np

        drift, gain = _numeric(self.spec, "output_velocity", "math")(list(x), list(self.params.values()))
        return np.array(drift, dtype=float) + u * np.array(gain, dtype=float)

    def output(self, x: np.ndarray) -> np.ndarray:
        """``y = h(x)``, shape (2,), metres."""
        import numpy as np

        return np.array(_numeric(self.spec, "output", "math")(list(x), list(self.params.values())))
