"""The tracking-versus-regulation test: a temporary speed drop, and who stays on the path.

Prints the Markdown section recorded in BENCHMARKS.md and draws ``docs/figures/stall.png``:

    python benchmarks/stall.py --figure docs/figures/stall.png > /tmp/stall.md

The car (v = 50 m/s) follows the Toronto Indy circuit in MuJoCo from the path; from
t = 10 s to 15 s its speed drops to 20 % (``stall:start=10,duration=5,speed=0.2``).
The thesis's argument (Chapter 1): a path-following (maneuver regulation) law does
not care when the vehicle gets somewhere, a trajectory-tracking law does, and once
the vehicle is behind its reference it cuts corners to catch up.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from common import machine
from matplotlib.figure import Figure

from controllers import CONTROLLERS, make_controller
from models import get_vehicle
from paths import get_path
from tflsim.runs.simulation import SimulationOptions, simulate
from tflsim.sim.metrics import metrics

STALL = "stall:start=10,duration=5,speed=0.2"
RUNS = (
    ("tfl", STALL + ",measured=1", "TFL, speed measured"),
    ("tfl", STALL, "TFL, nominal speed assumed"),
    ("pure-pursuit", STALL, "pure pursuit"),
    ("stanley", STALL, "Stanley"),
    ("lqr", STALL, "LQR"),
    ("tracking", STALL, "trajectory tracking"),
    ("mpc", STALL + ",measured=1", "MPC, speed measured"),
    ("mpc", STALL, "MPC, nominal speed assumed"),
    ("tfl", "none", "TFL, no stall"),
    ("tracking", "none", "tracking, no stall"),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--figure", help="write the figure here (PNG)")
    args = parser.parse_args()
    car, track = get_vehicle("car"), get_path("indy")
    results = []
    for name, scenario, label in RUNS:
        if not CONTROLLERS[name].available():
            print(f"{label}: not run, its extra is not installed", file=sys.stderr)
            continue
        options = SimulationOptions(duration=args.duration, control_period=1e-3, scenario=scenario)
        results.append((label, scenario, simulate(car, track, make_controller(name, car, track), options=options)))
    print("## The stall scenario: regulation against tracking\n")
    print(f"Machine: {machine()}.\n")
    print(f"Car on `indy` (MuJoCo), from the path, {args.duration:g} s; `{STALL}`.\n")
    print("| controller | scenario | status | e_max_m | e_rms_m | e_max after the stall (m) |")
    print("|---|---|---|---|---|---|")
    for label, scenario, r in results:
        m = metrics(r)
        after = np.abs(r.errors[r.times >= 15.0])
        after_max = f"{after.max():.3f}" if len(after) else "-"
        outcome = f"{r.status}: {r.reason}"
        print(f"| {label} | {scenario} | {outcome} | {m['e_max_m']:.3f} | {m['e_rms_m']:.3f} | {after_max} |")
    if args.figure:
        figure = Figure(figsize=(13, 5), layout="constrained")
        error, top = figure.subplots(1, 2, width_ratios=[1.2, 1])
        for label, scenario, r in results:
            if scenario == "none":
                continue
            error.plot(r.times, r.errors, lw=1.2, label=label)
            top.plot(*r.output_points.T, lw=1.2, label=label)
        error.axvspan(10, 15, color="0.9", label="speed at 20 %")
        error.set(xlabel="time (s)", ylabel="cross-track error (m)", title="car on indy, speed drop 10-15 s")
        error.set_ylim(-3, 3)
        error.grid(alpha=0.3)
        error.legend(fontsize=8)
        polyline = track.polyline()
        top.plot(*polyline.T, color="0.75", lw=5, zorder=0)
        tracking = next(r for label, _, r in results if label == "trajectory tracking")
        worst = int(np.argmax(np.abs(tracking.errors)))
        centre = tracking.output_points[worst]
        top.set_xlim(centre[0] - 60, centre[0] + 60)
        top.set_ylim(centre[1] - 45, centre[1] + 45)
        top.set_aspect("equal")
        top.set(xlabel="x (m)", ylabel="y (m)", title="where tracking's error is largest")
        figure.savefig(args.figure, dpi=110)
        print(f"\nFigure: `{args.figure}`.")


if __name__ == "__main__":
    main()
