"""How the baselines' default gains were chosen: a sweep of each one's main parameter.

    python benchmarks/tune_baselines.py > /tmp/tuning.md

Every baseline gets the same information and input as TFL: the state, the path,
and the vehicle's single input. The sweep runs the car (v = 50 m/s, l = 15 m, the
thesis's) once round the Toronto Indy circuit (``indy``, the thesis's 38-knot
spline) on the ideal model, starting 1 m to the left of the path, with the input
held over 5 ms steps (RK4), and reports the RMS and largest cross-track error of
the rear axle after the first 10 s. TFL at the thesis's gains is the reference row.
Model predictive control (``mpc``, where CasADi is installed) is swept one option at a time about
its defaults (horizon, error scale, input weight, terminal weight), with its median solve time.
On the ideal model its prediction is exact, so the sweep favours the tightest weights; a second
table runs the sweep's best error scale and input weight against the defaults where the prediction
is not exact: in MuJoCo, from the benchmark's seeded starts off the path, undisturbed and under
gusts and input saturation, on every vehicle's benchmark paths.
"""

from __future__ import annotations

import math

import numpy as np
from common import machine

from controllers import CONTROLLERS, make_controller
from models import get_vehicle
from paths import get_path
from tflsim.sim.ideal import sampled_run


def lap_errors(controller_name: str, options: dict, *, dt: float = 0.005) -> tuple[float, float, float, bool, str]:
    """RMS and largest error after 10 s (m), the RMS input after 10 s (rad/s), whether the run
    failed, and a note on its cost (the median solve time of a controller that solves optimisations)."""
    car = get_vehicle("car")
    path = get_path("indy")
    controller = make_controller(controller_name, car, path, **options)
    d = path.derivatives(np.array(0.0))
    heading = math.atan2(d[1, 1], d[1, 0])
    x = np.array([*(d[0] + [-math.sin(heading), math.cos(heading)]), heading, 0.0])
    steps = int(path.length / car.v / dt)
    errors, inputs, hint, failed, done = [], [], None, False, 0
    for t, state, out in sampled_run(car, controller, x, dt=dt, steps=steps):
        done += 1
        if abs(state[3]) > car.params["max_steer"] + 1e-6:
            failed = True
            break
        hint = path.project(state[:2], hint=hint)
        if t > 10.0:
            errors.append(hint.distance)
            inputs.append(out.u)
    failed |= done < steps  # the state stopped being finite
    e = np.array(errors) if errors else np.array([np.inf])
    solves = getattr(controller, "solves", None)
    cost = ""
    if solves:
        failures = sum(not ok for _, _, ok, _ in solves)
        cost = f"solve {1e3 * np.median([wall for _, wall, _, _ in solves]):.1f} ms median, {failures} failed"
    u_rms = float(np.sqrt(np.mean(np.square(inputs)))) if inputs else math.nan
    return float(np.sqrt(np.mean(e**2))), float(np.max(np.abs(e))), u_rms, failed, cost


SWEEPS = [
    ("tfl", "gains", [(6.0, 7.0, 8.0)]),
    ("pure-pursuit", "lookahead_time", [0.1, 0.15, 0.2, 0.3, 0.5, 1.0]),
    ("stanley", "gain", [0.1, 0.25, 0.5, 1.0, 2.5, 5.0]),
    ("lqr", "max_error", [0.1, 0.2, 0.3, 0.5, 1.0, 3.0]),
    ("tracking", "length_scale", [3.0, 4.0, 5.0, 7.0, 10.0, 20.0]),
    ("mpc", "horizon", [0.5, 1.0, 2.0]),
    ("mpc", "max_error", [0.05, 0.2, 1.0]),
    ("mpc", "input_weight", [0.01, 0.1, 1.0]),
    ("mpc", "terminal_weight", [0.1, 1.0, 10.0]),
]


def main() -> None:
    rows = [
        "## Baseline tuning: the car on the Toronto Indy circuit (ideal model)",
        "",
        f"Machine: {machine()}. Produced by `python benchmarks/tune_baselines.py`.",
        "",
        "| controller | parameter | value | e_rms (m) | e_max (m) | u_rms (rad/s) | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, parameter, values in SWEEPS:
        if not CONTROLLERS[name].available():
            rows.append(f"| {name} | {parameter} | - | - | - | - | not run: its extra is not installed |")
            continue
        results = []
        for value in values:
            rms, worst, effort, failed, cost = lap_errors(name, {parameter: value})
            results.append((rms, value, worst, failed, cost, effort))
        best = min(results, key=lambda r: (r[3], r[0]))
        for rms, value, worst, failed, cost, effort in results:
            note = "failed (steering limit or divergence)" if failed else ("best" if (rms, value) == best[:2] else "")
            note = "; ".join(filter(None, [note, cost]))
            rows.append(f"| {name} | {parameter} | {value} | {rms:.4g} | {worst:.4g} | {effort:.4g} | {note} |")
    if CONTROLLERS["mpc"].available():
        rows += ["", *mpc_in_mujoco({"max_error": 0.05, "input_weight": 0.01})]
    print("\n".join(rows))


def mpc_in_mujoco(candidate: dict[str, float]) -> list[str]:
    """The Markdown rows comparing ``candidate`` options of ``mpc`` with its defaults in MuJoCo (the
    benchmark's cases: seeds 1 and 2 undisturbed, seed 1 under gusts and under saturation)."""
    from tflsim.bench.matrix import BENCH_PATHS, Case, run_case

    rows = [
        "| mpc options | runs | failed | mean e_rms of the others (m) | mean u_rms of the others |",
        "|---|---|---|---|---|",
    ]
    for options in ({}, candidate):
        results = []
        for vehicle, paths in BENCH_PATHS.items():
            for path in paths:
                for scenario, seed in (("none", 1), ("none", 2), ("gusts", 1), ("saturation", 1)):
                    case = Case(vehicle, path, "mpc", scenario, seed, controller_options=tuple(options.items()))
                    results.append(run_case(case))
        finished = [r["metrics"] for r in results if r["status"] == "ok"]
        e_rms = np.mean([m["e_rms_m"] for m in finished])
        u_rms = np.mean([m["u_rms"] for m in finished])
        label = ", ".join(f"{k} = {v}" for k, v in options.items()) or "defaults"
        rows.append(f"| {label} | {len(results)} | {len(results) - len(finished)} | {e_rms:.4g} | {u_rms:.4g} |")
    return rows


if __name__ == "__main__":
    main()
