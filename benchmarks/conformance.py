"""Conformance of the actuator-enforced MuJoCo models to their symbolic twins.

Prints the Markdown section recorded in BENCHMARKS.md:

    python benchmarks/conformance.py > /tmp/conformance.md

For every vehicle and open-loop input history (60 s) at the default physics
options, then for a sweep of servo rate and time step, it reports the largest
slip over |v| and the final output-position difference over the distance travelled.
"""

from __future__ import annotations

import argparse
import time

from common import machine

from models import VEHICLES, PhysicsOptions, get_vehicle
from models.conformance import compare, standard_histories


def default_table(duration: float) -> list[str]:
    options = PhysicsOptions()
    rows = [
        f"Default options: time step {options.timestep:g} s, servo rate {options.servo_rate:g} 1/s, "
        f"{duration:g} s per run.",
        "",
        "| vehicle | input history | max slip / v | servo with max slip | position error / distance "
        "| position error (m) | distance (m) | heading error (rad) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in VEHICLES:
        vehicle = get_vehicle(name)
        for history in standard_histories(vehicle):
            c = compare(vehicle, history, duration=duration, options=options)
            worst = max(c.max_slip_mps, key=c.max_slip_mps.get)
            rows.append(
                f"| {name} | {history.name} | {c.relative_slip:.2e} | {worst} | "
                f"{c.relative_position_error:.2e} | {c.position_error_m:.2e} | {c.distance_m:.0f} | "
                f"{c.heading_error_rad:.1e} |"
            )
    return rows


def sweep_table(duration: float) -> list[str]:
    rows = [
        "| vehicle / history | time step (s) | servo rate (1/s) | max slip / v | position error / distance |",
        "|---|---|---|---|---|",
    ]
    cases = [("car", 1), ("trailer", 2), ("hovercraft", 1)]
    grid = [(5e-4, r) for r in (1e3, 1e4, 1e5, 1e6, 1e7)] + [(dt, 1e6) for dt in (2e-3, 1e-3, 2.5e-4)]
    for name, index in cases:
        vehicle = get_vehicle(name)
        history = standard_histories(vehicle)[index]
        for timestep, rate in grid:
            c = compare(vehicle, history, duration=duration, options=PhysicsOptions(timestep, rate))
            rows.append(
                f"| {name} / {history.name} | {timestep:g} | {rate:g} | {c.relative_slip:.2e} | "
                f"{c.relative_position_error:.2e} |"
            )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per run (default 60)")
    args = parser.parse_args()
    start = time.perf_counter()
    lines = ["## Conformance: MuJoCo model versus symbolic twin", "", f"Machine: {machine()}.", ""]
    lines += default_table(args.duration)
    lines += ["", "### Sweep of servo rate and time step", ""]
    lines += sweep_table(args.duration)
    lines += ["", f"Produced by `python benchmarks/conformance.py` in {time.perf_counter() - start:.0f} s."]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
