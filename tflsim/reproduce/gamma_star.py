"""Chapter 4's states on Gamma*: the unicycle, car and hovercraft on a circle, derived and compared
with the printed Gamma*, zero dynamics and flows of f* (Sections 4.1-4.3), and the three lemmas.

Gamma* is derived, never copied: over the point (R cos theta, R sin theta) of the circle
y1^2 + y2^2 - R^2 = 0, the heading solves L_f alpha = 0 and each further state the next
L_f^k alpha = 0 (:func:`circle_gamma_star`). A printed flow is checked by the residual of its ODE
x' = f*(x) = f(x) + g(x) u*(x) on a unit-speed circle, for v > 0 and v < 0.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

from controllers.synthesis import Y1, Y2, derive
from models import get_vehicle
from tflsim.reproduce.claims import Claim, Reproduction, claims_panel, printed_claim, same, symbols_by_name
from tflsim.reproduce.printed import parse

THETA = sp.Symbol("theta", real=True)  # polar angle of the point on the circle
RADIUS = sp.Symbol("R", positive=True)
PHI, KAPPA = sp.symbols("phi kappa", real=True)  # the path's tangent angle and signed curvature there
TIME = sp.Symbol("t", real=True)
#: sigma = (sigma1, sigma2) and its derivative (dsigma1, dsigma2), as the printed flows name them.
SIGMA = tuple(sp.Function(name, real=True) for name in ("sigma1", "sigma2", "dsigma1", "dsigma2"))


@functools.cache
def _circle_law(name: str):
    sym = get_vehicle(name).symbolic()
    if list(sym.h) != list(sym.x[:2]):
        raise ValueError(f"{name}: the output is not the position (x1, x2); Gamma* is not solved in closed form")
    return sym, derive(sym, gamma=Y1**2 + Y2**2 - RADIUS**2)


@functools.cache
def circle_gamma_star(name: str) -> tuple[sp.ImmutableMatrix, ...]:
    """The components of Gamma* over the point (R cos theta, R sin theta) of the circle of radius ``R``
    about the origin, for a vehicle whose output is its position (unicycle, car, hovercraft).

    Each component is an (n, 1) state in ``THETA``, ``RADIUS`` and the model's parameters with
    alpha = y1^2 + y2^2 - R^2 and L_f alpha, ..., L_f^(r-1) alpha zero: the heading from L_f alpha = 0,
    the k-th further state from L_f^k alpha = 0. The forward component comes first: there the output
    moves counter-clockwise for v > 0 (the tangent angle is theta + pi/2, the signed curvature 1/R).

    Computed once per vehicle (cached).

    Raises:
      ValueError: the output is not the position, or a state is not uniquely solved.
    """
    sym, law = _circle_law(name)
    x = sym.x
    point = {x[0]: RADIUS * sp.cos(THETA), x[1]: RADIUS * sp.sin(THETA)}
    offset = sp.Symbol("c", real=True)
    # By the circle's symmetry L_f alpha depends on the heading's offset from theta only.
    heading_rate = sp.simplify(law.xi[1].subs(point).subs(x[2], THETA + offset))
    if heading_rate.has(THETA):
        raise ValueError(f"{name}: L_f alpha on the circle depends on theta: {heading_rate}")
    v = sym.params["v"]
    tangent = sp.Matrix([-sp.sin(THETA), sp.cos(THETA)])
    components = []
    for c in sp.solve(heading_rate, offset):
        c = c - 2 * sp.pi * sp.floor(c / (2 * sp.pi))  # into [0, 2 pi)
        state = {**point, x[2]: THETA + c}
        for k in range(2, law.relative_degree):
            solutions = sp.solve(sp.simplify(law.xi[k].subs(state)), x[k + 1])
            if len(solutions) != 1:
                raise ValueError(f"{name}: L_f^{k} alpha = 0 has {len(solutions)} solutions for {x[k + 1]}")
            state[x[k + 1]] = solutions[0]
        along = sp.simplify((sym.f[:2, 0].T * tangent)[0].subs(state) / v)
        components.append((bool(along.is_negative), sp.ImmutableMatrix([state[s] for s in x])))
    return tuple(state for _, state in sorted(components, key=lambda item: item[0]))


def _on_component(name: str, expr: sp.Expr, state: sp.Matrix) -> sp.Expr:
    x = get_vehicle(name).symbolic().x
    return sp.simplify(expr.subs(dict(zip(x, state)), simultaneous=True))


def flow_residuals(name: str, printed: sp.Matrix, *, speeds, radius: float, times) -> list[float]:
    """Max over ``times`` of |d/dt Phi(t) - f*(Phi(t))| for a printed flow Phi of ``SIGMA`` and ``TIME``
    on the unit-speed counter-clockwise circle of ``radius`` (m) from (radius, 0), one per speed v (m/s);
    f* = f + g u*, u* = -L_f^r alpha / L_g L_f^(r-1) alpha. The other parameters take the defaults."""
    sym, law = _circle_law(name)
    s = sp.Dummy("s")
    circle = {
        SIGMA[0]: sp.Lambda(s, RADIUS * sp.cos(s / RADIUS)),
        SIGMA[1]: sp.Lambda(s, RADIUS * sp.sin(s / RADIUS)),
        SIGMA[2]: sp.Lambda(s, -sp.sin(s / RADIUS)),
        SIGMA[3]: sp.Lambda(s, sp.cos(s / RADIUS)),
    }
    curve = printed.subs(circle).doit()
    field = sym.f + sym.g * (-law.drift / law.gain)
    out = []
    for speed in speeds:
        values = {sym.params[k]: p for k, p in get_vehicle(name, v=speed).params.items()}
        values[RADIUS] = radius
        phi = sp.lambdify(TIME, list(curve.subs(values)), "numpy")
        rate = sp.lambdify(TIME, list(curve.diff(TIME).subs(values)), "numpy")
        f_star = sp.lambdify([list(sym.x)], list(field.subs(values)), "numpy")
        out.append(
            max(
                float(np.abs(np.asarray(rate(t), dtype=float) - np.asarray(f_star(phi(t)), dtype=float)).max())
                for t in times
            )
        )
    return out


def _headings_match(printed: sp.Matrix, derived: list[sp.Expr]) -> bool:
    """Whether the printed headings are the derived ones, each up to a multiple of 2 pi."""

    def match(a: sp.Expr, b: sp.Expr) -> bool:
        turns = sp.simplify((a - b) / (2 * sp.pi))
        return bool(turns.is_integer)

    return len(printed) == len(derived) and all(any(match(d, p) for p in printed) for d in derived)


def _circle_point(expr: sp.Expr) -> sp.Expr:
    """A printed expression in the path's tangent angle and curvature, at the circle's point theta."""
    return expr.subs({PHI: THETA + sp.pi / 2, KAPPA: 1 / RADIUS})


def _unicycle_claims() -> tuple[list[Claim], dict[str, float]]:
    sym, law = _circle_law("unicycle")
    names = symbols_by_name(sym.params, (PHI, KAPPA))
    components = circle_gamma_star("unicycle")
    headings = [c[2] for c in components]
    gains = [_on_component("unicycle", law.gain, c) for c in components]
    rates = [_on_component("unicycle", -law.drift / law.gain, c).subs(RADIUS, 1) for c in components]
    printed_headings = _circle_point(parse("V10", names))
    flow_names = symbols_by_name(sym.params, SIGMA, (TIME,))
    radius = 3.0
    residuals = flow_residuals("unicycle", parse("V11", flow_names), speeds=(2.0, -2.0), radius=radius, times=_times())
    claims = [
        printed_claim(
            "V9",
            f"on the unit circle Gamma* = {{alpha = L_f alpha = 0}} has {len(headings)} components, x3 = "
            f"{' and x3 = '.join(map(str, headings))} (x0's first); u* = -L_f^2 alpha / L_g L_f alpha gives x3' = "
            f"{', '.join(map(str, rates))} on them: the printed x3' = v holds on x0's component",
            same(parse("V9", names), sp.Matrix(rates)),
            "controllers.synthesis.derive on the circle; tflsim.reproduce.gamma_star.circle_gamma_star",
        ),
        printed_claim(
            "V10",
            f"over (R cos theta, R sin theta) L_f alpha = 0 gives the headings {headings} (the path's direction "
            f"theta + pi/2 and its reverse); L_g L_f alpha = {gains} there, nonzero: both are controlled invariant "
            "parts of Gamma*, the printed set is the forward one",
            _headings_match(printed_headings, headings) and all(gn != 0 for gn in gains),
            "tflsim.reproduce.gamma_star.circle_gamma_star",
        ),
        printed_claim(
            "V11",
            f"ODE residual of the printed flow (arctan read as arctan2) on a unit-speed circle of radius {radius:g}: "
            f"{residuals[0]:.1e} for v = 2, {residuals[1]:.1e} for v = -2 (for v < 0 arctan2(v sigma') is the "
            "reverse heading; (sigma(vt), arctan2(sigma'(vt))) solves it for any v != 0)",
            max(residuals) < 1e-9,
            "tflsim.reproduce.gamma_star.flow_residuals",
        ),
    ]
    return claims, {"unicycle_flow_residual_reverse": residuals[1], "unicycle_heading_components": float(len(headings))}


def _times() -> np.ndarray:
    return np.linspace(0.1, 3.0, 7)


#: Per vehicle: its Gamma* and flow claims, the circle radius (m) of the flow check, the name of its
#: fourth state and what solves the flow's ODE instead.
_VEHICLE_ROWS = (
    ("car", "V12", "V13", 3.0, "steering x4", "with arctan2(sigma'(vt)) it solves it for any v != 0; its x4 agrees"),
    (
        "hovercraft",
        "V14",
        "V15",
        2.0,
        "yaw rate x4",
        "the output moves at sqrt(2) |v|: (sigma(sqrt(2) v t), arctan2(sigma'(sqrt(2) v t)) - pi/4, "
        "sqrt(2) v kappa) solves it for any v != 0",
    ),
)


def _car_and_hovercraft_claims() -> tuple[list[Claim], dict[str, float]]:
    claims, numbers = [], {}
    for name, set_id, flow_id, radius, fourth, remedy in _VEHICLE_ROWS:
        sym, _ = _circle_law(name)
        vehicle = get_vehicle(name)
        forward, reverse = circle_gamma_star(name)
        printed = _circle_point(parse(set_id, symbols_by_name(sym.params, (PHI, KAPPA))))
        # The project's on-path state (models/<name>.py) at a test point, against the derived one.
        at = {THETA: 0.4, RADIUS: 40.0, **{sym.params[k]: p for k, p in vehicle.params.items()}}
        model_state = vehicle.state_on_path((40.0 * np.cos(0.4), 40.0 * np.sin(0.4)), 0.4 + np.pi / 2, 1 / 40.0)
        derived_state = np.array([float(e.subs(at)) for e in forward], dtype=float)
        model_ok = bool(np.allclose(model_state, derived_state, atol=1e-12))
        flow = parse(flow_id, symbols_by_name(sym.params, SIGMA, (TIME,)))
        residuals = flow_residuals(name, flow, speeds=(2.0, -2.0), radius=radius, times=_times())
        claims += [
            printed_claim(
                set_id,
                f"on a circle of radius R (signed curvature 1/R), (heading x3, {fourth}) = ({forward[2]}, "
                f"{forward[3]}) on the forward component, ({reverse[2]}, {reverse[3]}) on the reverse one; the "
                f"printed state there: ({printed[0]}, {printed[1]}); models/{name}.py on_path gives the derived "
                f"state: {model_ok}",
                same(printed, forward[2:, 0]),
                "tflsim.reproduce.gamma_star.circle_gamma_star",
            ),
            printed_claim(
                flow_id,
                f"ODE residual of the printed flow on a unit-speed circle of radius {radius:g}: {residuals[0]:.1e} "
                f"for v = 2, {residuals[1]:.1e} for v = -2; {remedy}",
                max(residuals) < 1e-9,
                "tflsim.reproduce.gamma_star.flow_residuals",
            ),
        ]
        numbers[f"{name}_flow_residual_forward"] = residuals[0]
        numbers[f"{name}_flow_residual_reverse"] = residuals[1]
        numbers[f"{name}_on_path_matches"] = float(model_ok)
    return claims, numbers


def lemma_claim(name: str, id: str) -> Claim:
    """Lemmas 4.1.1, 4.2.1, 4.3.1: the printed smoothness r of sigma against the jet order the law uses
    (abstract gamma), and the relative degree n - 1 on Gamma* of a circle (both components)."""
    sym = get_vehicle(name).symbolic()
    law = derive(sym)
    _, circle = _circle_law(name)
    gains = [_on_component(name, circle.gain, c) for c in circle_gamma_star(name)]
    printed = parse(id, {})
    return printed_claim(
        id,
        f"r = {law.relative_degree} = n - n* ({sym.n} - 1); the law uses gamma's partials up to order "
        f"{law.jet_order}, so sigma in C^{law.jet_order}; on Gamma* of a circle L_g L_f^{law.relative_degree - 1} "
        f"alpha = {gains} (nonzero): Corollary 3.1.2 applies",
        same(printed, law.jet_order) and law.relative_degree == sym.n - 1 and all(gn != 0 for gn in gains),
        "controllers.synthesis.derive (abstract gamma and a circle)",
    )


def lemma_claims() -> list[Claim]:
    """V6-V8: Lemmas 4.1.1 (unicycle), 4.2.1 (car) and 4.3.1 (hovercraft)."""
    return [lemma_claim(name, id) for name, id in (("unicycle", "V6"), ("car", "V7"), ("hovercraft", "V8"))]


def gamma_star(*, reduced: bool = False) -> Reproduction:
    """The printed states on Gamma*, zero dynamics and flows of f* of the unicycle, car and hovercraft,
    and Lemmas 4.1.1, 4.2.1 and 4.3.1, against their derivation on a circle (seconds; ``reduced`` has
    nothing to shorten)."""
    unicycle, numbers = _unicycle_claims()
    vehicles, more = _car_and_hovercraft_claims()
    claims = [*lemma_claims(), *unicycle, *vehicles]
    numbers.update(more)
    return Reproduction("gamma-star", "Chapter 4: the states on Gamma*", claims, numbers, claims_panel(claims))
