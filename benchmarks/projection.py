"""Cost of closest-point projection against path size, with a MuJoCo step as the yardstick.

    python benchmarks/projection.py > /tmp/projection.md

The same closed track (the Toronto Indy circuit, ``indy-fine``) is resampled to
40, 1,000 and 100,000 waypoints and interpolated by a quintic spline, so only the
waypoint count changes. A query stream moves like a vehicle (50 m/s at 2 kHz,
weaving 2 m about the path). Reported per query: warm-started scalar projection,
cold start (KD-tree search), and warm-started batched projection of 1,000 vehicles.
"""

from __future__ import annotations

import mujoco
import numpy as np
from common import machine, per_call

from models import VehiclePhysics, get_vehicle
from paths import get_path, spline_through


def query_stream(path, n: int, *, step: float = 0.025, weave: float = 2.0, start: float = 0.0) -> np.ndarray:
    s = start + step * np.arange(n)
    f = path.frenet(s)
    return path.position(s) + (weave * np.sin(s / 30.0))[:, None] * f["N"]


def mujoco_step_seconds() -> float:
    physics = VehiclePhysics.build(get_vehicle("car"))
    data = physics.make_data(np.zeros(4))

    def run() -> int:
        for _ in range(20_000):
            mujoco.mj_step(physics.model, data)
        return 20_000

    return per_call(run)


def main() -> None:
    track = get_path("indy-fine")
    step_s = mujoco_step_seconds()
    rows = [
        "## Projection cost against path size",
        "",
        f"Machine: {machine()}.",
        "",
        f"Yardstick: one `mj_step` of the car model = {step_s * 1e6:.2f} us.",
        "",
        "| waypoints | segments | warm scalar (us) | warm / mj_step | warm + arc length s (us) "
        "| warm signed-distance jet to 3rd order (us) | cold scalar (us) | batched warm, 1000 vehicles (us/query) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    warm_costs = []
    for n in (40, 1_000, 100_000):
        s = np.linspace(0.0, track.length, n, endpoint=False)
        path = spline_through(track.position(s), closed=True, name=f"indy-{n}")
        stream = [np.array(p) for p in query_stream(path, 20_000)]

        def warm(path=path, stream=stream) -> int:
            hint = path.project(stream[0])
            for y in stream:
                hint = path.project(y, hint=hint)
            return len(stream)

        def warm_s(path=path, stream=stream) -> int:
            hint = path.project(stream[0])
            for y in stream:
                hint = path.project(y, hint=hint)
                hint.s  # noqa: B018 (the cost of reading it)
            return len(stream)

        def warm_jet(path=path, stream=stream) -> int:
            hint = path.project(stream[0])
            for y in stream:
                hint = path.jet(y, hint=hint)[3]
            return len(stream)

        cold_points = stream[::100]

        def cold(path=path, points=cold_points) -> int:
            for y in points:
                path.project(y)
            return len(points)

        vehicles = query_stream(path, 1000, step=path.length / 1000)
        hint_u, hint_seg, _ = path.project_many(vehicles)
        moved = vehicles + 0.025

        def batched(path=path, y=moved, hint_u=hint_u, hint_seg=hint_seg) -> int:
            for _ in range(20):
                path.project_many(y, hint_u=hint_u, hint_segment=hint_seg)
            return 20 * len(y)

        warm_t, s_t, jet_t = per_call(warm), per_call(warm_s), per_call(warm_jet)
        cold_t, batch_t = per_call(cold, repeats=3), per_call(batched)
        warm_costs.append(warm_t)
        rows.append(
            f"| {n:,} | {len(path.breaks) - 1:,} | {warm_t * 1e6:.2f} | {warm_t / step_s:.2f} | "
            f"{s_t * 1e6:.2f} | {jet_t * 1e6:.2f} | {cold_t * 1e6:.1f} | {batch_t * 1e6:.3f} |"
        )
    rows += [
        "",
        f"Warm-started cost, largest over smallest across the three sizes: "
        f"{max(warm_costs) / min(warm_costs):.2f}x (goal: within 1.5x).",
        "",
        "Produced by `python benchmarks/projection.py`.",
    ]
    print("\n".join(rows))


if __name__ == "__main__":
    main()
