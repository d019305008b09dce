"""Chapter 4 reproduced: the unicycle (Figs. 4.2, 4.3), the car (Fig. 4.7), the hovercraft (Fig. 4.9)
and the 1-trailer (Figs. 4.12-4.16, Remark 4.4.2), in MuJoCo with the sympy-derived laws."""

from __future__ import annotations

import numpy as np
import sympy as sp
from matplotlib.figure import Figure

from controllers import make_controller
from controllers.analysis import analyze, numeric_function, project_onto_zero_set, zero_dynamics
from controllers.lie import jet_symbol, lie_derivative
from controllers.registry import controller_defaults
from controllers.synthesis import Y1, Y2, derive
from controllers.systems import vehicle_system
from models import get_vehicle
from paths import get_path
from tflsim.reproduce.claims import Claim, Reproduction, check, printed_claim, same, same_zero_set
from tflsim.reproduce.printed import PRINTED, parse
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate


def _run(vehicle, path, *, duration, initial=InitialCondition(), controller="tfl", **options):
    options = {**controller_defaults(controller, vehicle, path), **options}
    return simulate(
        vehicle,
        path,
        make_controller(controller, vehicle, path, **options),
        initial=initial,
        options=SimulationOptions(duration=duration, control_period=1e-3),
    )


def unicycle_circle(*, reduced: bool = False) -> Reproduction:
    """Figs. 4.2 and 4.3: the unicycle (v = 1) on the unit circle, k1 = k2 = 1, from inside and outside."""
    unicycle, circle = get_vehicle("unicycle", v=1.0), get_path("circle:radius=1")
    sym = unicycle.symbolic()
    law = derive(sym, gamma=Y1**2 + Y2**2 - 1)
    v = sym.params["v"]
    # The printed law (Section 4.1.1) is -L_f^2 alpha - ... over L_g L_f alpha: read both off it.
    k1, k2 = sp.symbols("k1 k2", positive=True)
    names = {str(s): s for s in (*sym.x, v, k1, k2)}
    numerator, denominator = sp.fraction(parse("F3", names))
    printed_lf2 = -numerator.subs({k1: 0, k2: 0})
    lf2_ok, lglf_ok = same(printed_lf2, law.drift), same(denominator, law.gain)
    duration = 10.0 if reduced else 20.0
    starts = [(0.5, 0.0), (-0.6, 0.3), (0.0, 0.0)]  # (offset m, heading offset rad): inside (+), outside (-)
    runs = []
    for offset, heading in starts:
        r = _run(
            unicycle,
            circle,
            duration=duration,
            initial=InitialCondition(offset=offset, heading_offset=heading),
            implicit="polynomial",
            gains=(1.0, 1.0),
        )
        runs.append((f"offset {offset:+g} m, heading {heading:+g} rad", unicycle, circle, r))
    finals = [abs(r.errors[-1]) for *_, r in runs]
    shrink = max(finals[0] / abs(runs[0][3].errors[0]), finals[1] / abs(runs[1][3].errors[0]))
    radii = [float(np.hypot(*r.output_points[0])) for *_, r in runs]

    def draw(figure: Figure) -> None:
        plane, error = figure.subplots(1, 2)
        angle = np.linspace(0, 2 * np.pi, 200)
        plane.plot(np.cos(angle), np.sin(angle), color="0.7", lw=4, label="unit circle")
        for label, _, _, r in runs:
            plane.plot(*r.output_points.T, lw=1.2, label=label)
            error.plot(r.times, r.errors, lw=1.2, label=label)
        plane.set_aspect("equal")
        plane.set(xlabel="x1 (m)", ylabel="x2 (m)", title="Fig. 4.2: unicycle, v = 1, k1 = k2 = 1")
        error.set(xlabel="t (s)", ylabel="signed distance to the circle (m)", title="Fig. 4.3: convergence")
        for axes in (plane, error):
            axes.grid(alpha=0.3)
            axes.legend(fontsize=7)

    claims = [
        Claim(
            "C4.1",
            "Section 4.1.1",
            f"L_f^2 alpha = {printed_lf2} for alpha = x1^2 + x2^2 - 1 (the printed law's numerator)",
            f"L_f^2 alpha = {law.drift}",
            check(lf2_ok),
            "controllers.synthesis.derive",
            PRINTED["F3"].line,
        ),
        Claim(
            "C4.2",
            "Section 4.1.1",
            f"L_g L_f alpha = {denominator} (the printed law's denominator); relative degree 2",
            f"L_g L_f alpha = {law.gain}; r = {law.relative_degree}",
            check(lglf_ok and law.relative_degree == 2),
            "controllers.synthesis.derive",
            PRINTED["F3"].line,
        ),
        Claim(
            "C4.3",
            "Figs. 4.2, 4.3",
            "from inside and outside, the unicycle converges to the unit circle",
            f"starts at radius {', '.join(f'{q:.2f}' for q in radii)}; |e| after {duration:g} s: "
            f"{', '.join(f'{e:.1e}' for e in finals)} m (MuJoCo): at most {shrink:.1%} of the initial error",
            check(shrink < 0.01 and finals[2] < 1e-3),
            "tflsim.simulate, MuJoCo, control every 1 ms",
        ),
    ]
    return Reproduction(
        "unicycle",
        "Figs. 4.2 and 4.3 (unicycle)",
        claims,
        {"final_error_max_m": max(finals), "shrink": shrink},
        draw,
        runs,
    )


def _track_figure(title: str, runs):
    def draw(figure: Figure) -> None:
        axes = figure.subplots(1, len(runs) + 1)
        for top, (label, _, path, r) in zip(axes, runs):
            top.plot(*path.polyline().T, color="0.75", lw=4)
            top.plot(*r.output_points.T, color="tab:red", lw=1)
            top.set_aspect("equal", adjustable="datalim")
            top.set(title=label, xlabel="x (m)", ylabel="y (m)")
        for label, _, _, r in runs:
            axes[-1].plot(r.times, r.errors, lw=1.2, label=label)
        axes[-1].set(xlabel="t (s)", ylabel="cross-track error (m)", title=title)
        axes[-1].grid(alpha=0.3)
        axes[-1].legend(fontsize=7)

    return draw


def relative_degree_claim(vehicle_name: str, id: str) -> Claim:
    """The printed condition where the vehicle's relative degree 3 is lost ((4.7), (4.12)) against the
    derived L_g L_f^2 alpha (abstract gamma)."""
    sym = get_vehicle(vehicle_name).symbolic()
    law = derive(sym)
    jets = [jet_symbol((0,)), jet_symbol((1,))]
    names = {str(s): s for s in (*sym.x, *sym.params.values(), *jets)}
    return printed_claim(
        id,
        f"r = {law.relative_degree}; L_g alpha = L_g L_f alpha = 0 identically; L_g L_f^2 alpha = "
        f"{sp.simplify(law.gain)}",
        law.relative_degree == 3 and same_zero_set(parse(id, names), law.gain, variables=(*sym.x, *jets)),
        "controllers.synthesis.derive (abstract gamma)",
    )


def _vehicle_on_its_tracks(
    name: str,
    title: str,
    vehicle_name: str,
    tracks: list[tuple[str, str]],
    *,
    duration: float,
    ids: tuple[str, str],
    where: str,
    follows: str,
    labels: str,
    figure_title: str,
) -> Reproduction:
    """A relative-degree claim from the derived law and a convergence claim from MuJoCo runs from
    1 m off each track (the car's and the hovercraft's figures)."""
    vehicle, runs = get_vehicle(vehicle_name), []
    for spec, implicit in tracks:
        path = get_path(spec)
        # 20 m in: a graph spline's alpha is defined over its y1 range only, and 1 m off its first
        # point can be outside it.
        r = _run(vehicle, path, duration=duration, initial=InitialCondition(s=20.0, offset=1.0), implicit=implicit)
        runs.append((f"{spec} ({implicit} alpha)", vehicle, path, r))
    settled = [float(np.abs(r.errors[r.times > 10.0]).max()) for *_, r in runs]
    claims = [
        relative_degree_claim(vehicle_name, ids[0]),
        Claim(
            ids[1],
            where,
            follows,
            f"max |e| after 10 s: {', '.join(f'{e:.3f}' for e in settled)} m ({labels})",
            check(max(settled) < 0.1),
            "tflsim.simulate, MuJoCo, dt 0.5 ms, control 1 ms",
        ),
    ]
    return Reproduction(
        name, title, claims, {"settled_error_max_m": max(settled)}, _track_figure(figure_title, runs), runs
    )


def car_indy(*, reduced: bool = False) -> Reproduction:
    """Fig. 4.7: the car (v = 50, l = 15, gains 6, 7, 8) on the 38-knot quartic spline of the Indy track,
    in the thesis's graph-spline form and as the closed circuit, from 1 m off the path."""
    return _vehicle_on_its_tracks(
        "car",
        "Fig. 4.7 (car on the Toronto Indy track)",
        "car",
        [("indy-graph", "graph"), ("indy", "distance")],
        duration=15.0 if reduced else 50.0,
        ids=("C4.4", "C4.5"),
        where="Fig. 4.7",
        follows="the car converges to the Indy spline and follows it (graph-spline switching is bumpless)",
        labels="graph form, closed circuit",
        figure_title="Fig. 4.7: car, k = (6, 7, 8)",
    )


def hovercraft_ontario(*, reduced: bool = False) -> Reproduction:
    """Fig. 4.9: the hovercraft on the Lake Ontario coastline, the thesis's coarse graph spline and the
    OSM-derived shoreline."""
    return _vehicle_on_its_tracks(
        "hovercraft",
        "Fig. 4.9 (hovercraft on Lake Ontario)",
        "hovercraft",
        [("ontario-coarse", "graph"), ("ontario", "distance")],
        duration=15.0 if reduced else 60.0,
        ids=("C4.6", "C4.7"),
        where="Fig. 4.9",
        follows="the hovercraft converges to the coastline and follows it",
        labels="coarse spline, shoreline",
        figure_title="Fig. 4.9: hovercraft",
    )


def printed_x0_claim() -> tuple[Claim, float]:
    """C4.8: the printed x0 of (4.19) against Gamma* of the 1-trailer (L = 10 m, v = 5 m/s) and
    y2 = 100 cos(y1 / 100); returns the claim and |(H0, L_f H0, L_f^2 H0)(x0)| (no simulation)."""
    trailer = get_vehicle("trailer")
    printed_x0 = tuple(float(c) for c in parse("C4.8", {}))
    system = vehicle_system(trailer, Y2 - 100 * sp.cos(Y1 / 100), printed_x0)
    rows = [system.constraints[0]]
    for _ in range(2):  # Gamma* = {H0 = L_f H0 = L_f^2 H0 = 0} (n* = 1, C4.9)
        rows.append(lie_derivative(rows[-1], system.f, system.x))
    at = dict(zip(system.x, printed_x0))
    residual = float(np.sqrt(sum(float(r.subs(at)) ** 2 for r in rows)))
    claim = printed_claim(
        "C4.8",
        f"with L = 10 m (and v = 5 m/s), |(H0, L_f H0, L_f^2 H0)(x0)| = {residual:.1e}, G = "
        f"{residual**2:.1e}: on Gamma* to the printed 11 digits (G = 5.7e-21 needs more digits than printed); "
        "other L put x0 off Gamma*",
        residual < 1e-6,
        "zero-dynamics rows evaluated at x0",
    )
    return claim, residual


def trailer_sinusoid(*, reduced: bool = False) -> Reproduction:
    """Figs. 4.12-4.16 and Remark 4.4.2: the 1-trailer and y2 = 100 cos(y1 / 100)."""
    trailer = get_vehicle("trailer")  # L = 10 m, inferred from the printed x0 (see C4.8)
    printed_x0 = tuple(float(c) for c in parse("C4.8", {}))
    system = vehicle_system(trailer, Y2 - 100 * sp.cos(Y1 / 100), printed_x0)
    x, f, g = system.x, system.f, system.g
    points = 8 if reduced else 20
    report = analyze(system, step=1.0, points=points, per_cube=100)
    rows, _ = zero_dynamics(system)
    h0, h1, h2 = rows
    lglf_h0 = numeric_function(lie_derivative(h1, g, x), x)
    lglf2_h0 = numeric_function(lie_derivative(lie_derivative(h1, f, x), g, x), x)
    h2_fn = numeric_function(h2, x)
    m1 = sp.Matrix([h0, h1])
    m1_fn, m1_jac = numeric_function(m1, x), numeric_function(m1.jacobian(x), x)
    full_jac = numeric_function(sp.Matrix(rows).jacobian(x), x)
    gamma_star = np.array(report.gamma_star_points)
    # Grid M1 = {H0 = 0, L_f H0 = 0} across Gamma*: step along M1's direction transverse to Gamma*.
    offsets = np.linspace(-0.05, 0.05, 11)
    grid_lglf, grid_h2 = [], []
    for p in gamma_star:
        tangent_m1 = np.linalg.svd(m1_jac(p))[2][2:]  # (2, 4) basis of ker dM1
        along = np.linalg.svd(full_jac(p))[2][3]  # Gamma*'s own direction
        across = tangent_m1.T @ np.linalg.lstsq(tangent_m1.T, np.eye(4) - np.outer(along, along), rcond=None)[0]
        w = np.linalg.svd(across)[0][:, 0]
        q = [project_onto_zero_set(m1_fn, m1_jac, p + d * w) for d in offsets]
        grid_lglf.append([abs(float(lglf_h0(z))) for z in q])
        grid_h2.append([float(h2_fn(z)) for z in q])
    grid_lglf, grid_h2 = np.array(grid_lglf), np.array(grid_h2)
    centre = len(offsets) // 2
    grid_max = float(grid_lglf.max())
    h2_shrinks = bool(np.all(np.abs(grid_h2[:, centre]) < 1e-9) and np.all(np.abs(grid_h2[:, 0]) > 1e-6))
    lglf2_min = float(min(abs(float(lglf2_h0(p))) for p in gamma_star))
    output = np.array([trailer.output(p) for p in gamma_star])
    output_error = float(np.abs(output[:, 1] - 100 * np.cos(output[:, 0] / 100)).max())
    x0_claim, x0_residual = printed_x0_claim()
    well = next((n for n in report.notes if "well-conditioned" in n), "")
    count, total = (int(s) for s in well.split(" points")[0].split(" of "))
    duration = 30.0 if reduced else 120.0
    sine = get_path("sine")
    approx = _run(trailer, sine, duration=duration, initial=InitialCondition(s=50.0, offset=1.0))
    settled = float(np.abs(approx.errors[approx.times > duration / 2]).max())
    runs = [("Remark 4.4.2's approximate law", trailer, sine, approx)]

    def draw(figure: Figure) -> None:
        axes = figure.subplots(2, 3).ravel()
        axes[0].plot(gamma_star[:, 0], gamma_star[:, 1], "k.", label="Gamma*")
        axes[0].set(title="Fig. 4.12: Gamma* (tractor x1, x2)", xlabel="x1 (m)", ylabel="x2 (m)")
        image = axes[1].imshow(
            np.log10(grid_lglf.T + 1e-16),
            aspect="auto",
            origin="lower",
            extent=(0, len(gamma_star) - 1, offsets[0], offsets[-1]),
        )
        figure.colorbar(image, ax=axes[1], label="log10 |L_g L_f H0|")
        axes[1].set(title="|L_g L_f H0| over the M1 grid", xlabel="Gamma* point", ylabel="offset across (m)")
        for k in range(0, len(gamma_star), max(1, len(gamma_star) // 5)):
            axes[2].semilogy(offsets, np.abs(grid_h2[k]) + 1e-18, lw=1)
        axes[2].set(title="Fig. 4.13: H2 -> 0 towards Gamma*", xlabel="offset across Gamma* in M1 (m)")
        axes[3].plot([abs(float(lglf2_h0(p))) for p in gamma_star], "o-")
        axes[3].set(title="Fig. 4.14: |L_g L_f^2 H0| on Gamma*", xlabel="Gamma* point")
        y = np.linspace(output[:, 0].min() - 20, output[:, 0].max() + 20, 200)
        axes[4].plot(y, 100 * np.cos(y / 100), color="0.7", lw=4)
        axes[4].plot(output[:, 0], output[:, 1], "k.")
        axes[4].set(title="Fig. 4.15: trailer output on Gamma*", xlabel="y1 (m)", ylabel="y2 (m)")
        axes[5].plot(approx.times, approx.errors)
        axes[5].set(title="Remark 4.4.2: approximate law", xlabel="t (s)", ylabel="e (m)")
        for a in axes:
            a.grid(alpha=0.3)

    claims = [
        x0_claim,
        Claim(
            "C4.9",
            "Section 4.4.3, Fig. 4.12",
            "L_g L_f H0 vanishes on M1 = {H0 = 0, L_f H0 = 0} (the algorithm goes on to M2 = Gamma*), and on "
            "Gamma*: the path constraint has no relative degree there",
            f"max |L_g L_f H0| over the M1 grid (11 offsets in +-5 cm across each Gamma* point) = {grid_max:.1e}; "
            + "; ".join(n for n in report.notes if "vanishes on Gamma*" in n),
            check(grid_max < 1e-8 and report.relative_degree is None),
            "M1 gridded across Gamma*; controllers.analysis.analyze",
        ),
        Claim(
            "C4.10",
            "Fig. 4.13",
            "H2 converges to zero along the gridding towards Gamma*",
            f"|H2| on Gamma* < 1e-9 and > 1e-6 at the grid's edge: {h2_shrinks}",
            check(h2_shrinks),
            "the same M1 grid",
        ),
        Claim(
            "C4.11",
            "Fig. 4.14",
            "L_g L_f^2 H0 != 0 on Gamma*",
            f"min |L_g L_f^2 H0| on Gamma* = {lglf2_min:.3g}",
            check(lglf2_min > 1e-6),
            "sympy, at the Gamma* points",
        ),
        Claim(
            "C4.12",
            "Fig. 4.15",
            "the trailer's output on Gamma* follows y2 = 100 cos(y1 / 100)",
            f"max |y2 - 100 cos(y1 / 100)| = {output_error:.1e} m",
            check(output_error < 1e-6),
            "h at Gamma*",
        ),
        Claim(
            "C4.13",
            "Fig. 4.16",
            "the transverse-controllability matrix is well conditioned at random points in "
            "cubes of half-width 0.1 around Gamma* (100 per point)",
            well,
            check(count == total),
            "controllers.analysis.analyze",
        ),
        Claim(
            "C4.14",
            "Corollary 3.3.5",
            "Problems 2 and 3 are unsolvable for the trailer",
            f"D = span{{g, ad_f g}} involutive: {report.involutive}; closure rank {report.involutive_closure_rank}; "
            f"{report.verdict}",
            check(report.verdict.startswith("unsolvable")),
            "controllers.analysis.analyze",
        ),
        Claim(
            "C4.15",
            "Remark 4.4.2",
            "the approximate controller (ignoring L_g L_f H0) follows the path",
            f"from 1 m off: max |e| over the second half of {duration:g} s = {settled:.3f} m (MuJoCo)",
            check(settled < 0.1),
            "tflsim.simulate with relative_degree=3",
        ),
    ]
    numbers = {
        "x0_residual": x0_residual,
        "lglf_on_m1_max": grid_max,
        "lglf2_min": lglf2_min,
        "output_error_m": output_error,
        "well_conditioned": float(count),
        "cube_points": float(total),
        "approximate_settled_m": settled,
    }
    return Reproduction("trailer", "Figs. 4.12-4.16 and Remark 4.4.2 (1-trailer)", claims, numbers, draw, runs)
