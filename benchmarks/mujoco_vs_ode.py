"""MuJoCo against the ideal model on the same closed-loop run: the difference is the constraint slip.

Prints the Markdown section recorded in BENCHMARKS.md and draws the figure
``docs/figures/mujoco_vs_ode.png``:

    python benchmarks/mujoco_vs_ode.py --figure docs/figures/mujoco_vs_ode.png > /tmp/mujoco_vs_ode.md

The car follows the Toronto Indy circuit with TFL at the thesis's gains, from 1 m
off the path, for one lap, sampled every 2 ms in both backends. The MuJoCo time
step is halved three times: the servo slip halves, and so does every difference
from the ideal run, which stays the same. Then each vehicle on a circle at the
default time step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import machine
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from controllers import make_controller
from models import VEHICLES, PhysicsOptions, get_vehicle
from paths import get_path
from tflsim.runs.compare import BackendComparison, compare_backends
from tflsim.runs.simulation import InitialCondition, SimulationOptions

TIMESTEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)
PERIOD = 2e-3


def car_sweep(path_spec: str, duration: float | None) -> list[tuple[float, BackendComparison, float]]:
    car, path = get_vehicle("car"), get_path(path_spec)
    runs = []
    for dt in TIMESTEPS:
        start = time.perf_counter()
        comparison = compare_backends(
            car,
            path,
            lambda: make_controller("tfl", car, path),
            initial=InitialCondition(offset=1.0),
            options=SimulationOptions(duration=duration, control_period=PERIOD, physics=PhysicsOptions(timestep=dt)),
        )
        runs.append((dt, comparison, time.perf_counter() - start))
    return runs


def draw(runs: list[tuple[float, BackendComparison, float]], out: str) -> None:
    figure = Figure(figsize=(12, 4.5), layout="constrained")
    errors, difference, scaling = figure.subplots(1, 3)
    reference = runs[0][1].ode
    errors.plot(reference.times, reference.errors * 100, color="k", lw=2.5, label="ode (ideal)")
    for dt, c, _ in runs:
        errors.plot(c.mujoco.times, c.mujoco.errors * 100, lw=1, label=f"mujoco dt = {dt:g} s")
        k = len(c.error_difference)
        difference.plot(c.mujoco.times[:k], c.error_difference * 100, lw=1, label=f"dt = {dt:g} s")
    errors.set(xlabel="time (s)", ylabel="cross-track error (cm)", title="car on indy, TFL, from 1 m off")
    errors.set_xlim(0, 15)
    errors.legend(fontsize=8)
    difference.set(xlabel="time (s)", ylabel="mujoco - ode (cm)", title="difference from the ideal run")
    difference.legend(fontsize=8)
    slips = np.array([c.max_slip_mps for _, c, _ in runs])
    for name, label in (("e_max", "max |e_mj - e_ode| (m)"), ("u_rms", "|d u_rms| (rad/s)")):
        if name == "e_max":
            values = [np.abs(c.error_difference).max() for _, c, _ in runs]
        else:
            values = [abs(c.metric_differences[name]) for _, c, _ in runs]
        scaling.loglog(slips, values, "o-", label=label)
    scaling.loglog(slips, slips * (np.abs(runs[0][1].error_difference).max() / slips[0]), "k:", label="slope 1")
    scaling.set(xlabel="max constraint slip (m/s)", ylabel="difference", title="differences scale with the slip")
    scaling.legend(fontsize=8)
    for axes in (errors, difference):
        axes.grid(alpha=0.3)
    scaling.grid(alpha=0.3, which="both")
    scaling.xaxis.set_minor_formatter(NullFormatter())
    figure.savefig(out, dpi=110)


def vehicle_table() -> list[str]:
    rows = [
        "| vehicle | path | max slip (m/s) | max abs(e_mj - e_ode) (m) | e_rms mujoco (m) | e_rms ode (m) |",
        "|---|---|---|---|---|---|",
    ]
    for name in VEHICLES:
        vehicle = get_vehicle(name)
        path = get_path("circle:radius=100")
        options = {"relative_degree": 3} if name == "trailer" else {}
        c = compare_backends(
            vehicle,
            path,
            lambda vehicle=vehicle, path=path, options=options: make_controller("tfl", vehicle, path, **options),
            initial=InitialCondition(offset=0.5),
            options=SimulationOptions(duration=30.0, control_period=PERIOD),
        )
        a, b = c.mujoco.errors, c.ode.errors
        rows.append(
            f"| {name} | circle:radius=100 | {c.max_slip_mps:.2e} | {np.abs(c.error_difference).max():.2e} | "
            f"{np.sqrt(np.mean(a**2)):.4f} | {np.sqrt(np.mean(b**2)):.4f} |"
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--path", default="indy")
    parser.add_argument("--duration", type=float, help="s (default: one lap)")
    parser.add_argument("--figure", help="write the figure here (PNG)")
    args = parser.parse_args()
    runs = car_sweep(args.path, args.duration)
    print("## MuJoCo versus the ideal model in closed loop\n")
    print(f"Machine: {machine()}.\n")
    print(
        f"Car (v = 50, l = 15) on `{args.path}` with TFL (gains 6, 7, 8), from 1 m off the path, "
        f"control every {PERIOD * 1e3:g} ms in both backends; {runs[0][1].mujoco.times[-1]:.1f} s simulated.\n"
    )
    print(
        "| MuJoCo time step (s) | max slip (m/s) | max abs(e_mj - e_ode) (m) | diff / slip (s) "
        "| d e_rms (m) | d u_rms (rad/s) | wall (s, both runs) |"
    )
    print("|---|---|---|---|---|---|---|")
    for dt, c, wall in runs:
        worst = np.abs(c.error_difference).max()
        print(
            f"| {dt:g} | {c.max_slip_mps:.2e} | {worst:.2e} | {worst / c.max_slip_mps:.3f} | "
            f"{c.metric_differences['e_rms_m']:+.2e} | {c.metric_differences['u_rms']:+.2e} | {wall:.1f} |"
        )
    print("\nEach vehicle on a 100 m circle from 0.5 m off, 30 s, default physics (dt = 5e-4 s):\n")
    print("\n".join(vehicle_table()))
    if args.figure:
        draw(runs, args.figure)
        print(f"\nFigure: `{args.figure}`.")


if __name__ == "__main__":
    main()
