""":func:`tflsim.runs.simulation.simulate` through the compiled loop, where it applies: TFL with the
distance implicit function, no scenario, the mujoco backend, a path with compiled geometry.

The rows, the outcome and its wording are those of the Python loop (tests compare every
column); only the speed differs (BENCHMARKS.md). ``SimulationOptions(compiled=False)``
always takes the Python loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from controllers import Controller
from controllers.tfl import TFLController
from models import PhysicsOptions, Vehicle
from paths import Path
from paths.analytic import Circle, Sine
from paths.polynomial import PolynomialPath
from tflsim.sim import rules
from tflsim.sim.result import ChunkStream, Result, RowLog, build_result

#: Rows per call of the compiled loop: between calls the progress callback runs.
CHUNK_ROWS = 1 << 14


def compiled_loop_applies(vehicle: Vehicle, path: Path, controller: Controller, *, backend: str, scenario: str) -> bool:
    """Whether the compiled loop runs this (else the Python loop does)."""
    return (
        backend == "mujoco"
        and scenario.strip() == "none"
        and type(controller) is TFLController
        and controller.implicit_kind == "distance"
        and isinstance(path, (PolynomialPath, Circle, Sine))
        # The compiled law is the simulated vehicle's: a controller built for other parameters
        # (a model-mismatch study) or another path runs in Python.
        and controller.vehicle == vehicle
        and controller.path is path
    )


def simulate_compiled(
    vehicle: Vehicle,
    path: Path,
    controller: TFLController,
    x0: np.ndarray,
    *,
    duration: float,
    k_end: int,
    period: float,
    physics: PhysicsOptions,
    laps: float | None,
    target: float,
    started_on_path: bool,
    near_s: float | None = None,
    max_slip_ratio: float,
    on_progress: Callable[[float], None] | None,
    on_chunk: Callable[[Result], None] | None = None,
    keep_rows: bool = True,
    on_first_compile: Callable[[], None] | None = None,
) -> Result:
    """One run of ``controller`` from state ``x0`` (n,) (see :func:`tflsim.runs.simulation.simulate`).

    Args:
      k_end: the step of the last row (the duration's). laps: laps that complete a closed path (None: none).
      target: progress that completes the run, m (for the progress callback).
      near_s: the arc length the start was placed beside (:class:`~tflsim.runs.simulation.InitialCondition`).
      on_chunk, keep_rows, on_first_compile: as :func:`tflsim.runs.simulation.simulate`'s.
    """
    from tflsim.kernels.drivers import CompiledRun, fleet_plant, site_plant  # imports numba

    if physics.actuation == "joint":
        plant = fleet_plant(vehicle, x0[None], physics)
    else:
        plant = site_plant(vehicle, x0, physics)
    run = CompiledRun(
        vehicle,
        path,
        x0[None],
        plant,
        gains=controller.gains,
        relative_degree=controller.relative_degree if controller.approximate else None,
        tolerance=controller.singular_tolerance,
        period=period,
        substeps=rules.physics_steps(period, physics.timestep),
        k_end=k_end,
        max_slip_ratio=max_slip_ratio,
        laps=laps,
        near_s=[near_s],
    )
    run.compile(on_first_compile=on_first_compile)
    stream = None
    if on_chunk is not None:
        stream = ChunkStream(vehicle.n, path, on_chunk, target_progress=target, started_on_path=started_on_path)
    blocks, k, pending = [], 0, None
    columns = run.width - 2  # RowLog's; the loop adds the foot's tangent
    start = time.perf_counter()
    # The consumer of each chunk (recording, metrics) runs on a thread beside the loop, which
    # holds no GIL: on two cores the two overlap. One chunk in flight keeps the order and the memory.
    with ThreadPoolExecutor(1) as consumer:
        while k <= k_end:
            if on_progress is not None:
                on_progress(min(1.0, max(k * period / duration, run.progress[0] / target if target > 0 else 0.0)))
            rows = np.full((CHUNK_ROWS, 1, run.width), np.nan)
            k_next = run.advance(k, rows, k)
            block = rows[: min(k_next, k_end + 1) - k, 0]
            block = block[~np.isnan(block[:, 0])]  # steps after the run stopped wrote no row
            if stream is not None:
                if pending is not None:
                    pending.result()
                pending = consumer.submit(stream, block[:, :columns], block[:, columns:])
            blocks = [*blocks, block] if keep_rows else [block]
            k = k_next
        wall = time.perf_counter() - start
        if pending is not None:
            pending.result()
    if stream is not None:
        stream.close()
    if on_progress is not None:
        on_progress(1.0)
    table = np.concatenate(blocks)
    status, reason = run.reason(0)
    return build_result(
        RowLog.from_table(vehicle.n, table[:, :columns]),
        path,
        target_progress=target,
        started_on_path=started_on_path,
        status=status,
        reason=reason,
        wall_time=wall,
        previous=None if keep_rows or stream is None else stream.previous_before_last,
        tangents=table[:, columns:],
    )
