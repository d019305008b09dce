"""Many vehicles of one kind on one path under TFL, fast: a :class:`models.fleet.Fleet` stepped by
the compiled loop of :mod:`tflsim.kernels.closed_loop`, split across threads.

The vehicles are split into shards of a few hundred (:func:`models.fleet.shards`), each its own
fleet model and ``MjData``; each thread runs whole shards, one after another, in compiled code
without the GIL, so shards step in parallel. Per vehicle the rows are those of
:func:`tflsim.runs.simulation.simulate` with ``PhysicsOptions(actuation="joint")`` (tested to
1e-9 m); a vehicle that stops (fails, or reaches an open path's end) comes to rest and its
later rows repeat its last one, while the others go on. MuJoCo's profiling timers are off while
the fleet runs (:func:`tflsim.kernels.mujoco_c.timers_off`).
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from models import PhysicsOptions, Vehicle
from models.fleet import shards
from paths import Path
from tflsim.kernels.drivers import CompiledRun, fleet_plant
from tflsim.kernels.mujoco_c import timers_off
from tflsim.runs.simulation import InitialCondition, end_step
from tflsim.sim import rules
from tflsim.sim.result import BatchResult

#: Largest row table simulate_fleet keeps (bytes); beyond it, it asks for a larger record_every.
MAX_ROW_BYTES = 2 << 30


def simulate_fleet(
    vehicle: Vehicle,
    path: Path,
    initials: list[InitialCondition],
    *,
    duration: float,
    control_period: float | None = None,
    physics: PhysicsOptions = PhysicsOptions(actuation="joint"),
    gains: tuple[float, ...] | None = None,
    relative_degree: int | None = None,
    singular_tolerance: float = 1e-9,
    max_slip_ratio: float = 0.1,
    record_every: int = 1,
    threads: int = 1,
    model_size: int = 256,
) -> BatchResult:
    """Run TFL (distance implicit function) on ``len(initials)`` copies of ``vehicle`` for ``duration`` s.

    Args:
      control_period: s between control updates (a multiple of the physics step); ``None``: every step.
      physics: time step and servo rate (the actuation is always the fleet's joint servos).
      gains, relative_degree, singular_tolerance: as :class:`controllers.tfl.TFLController`'s.
      max_slip_ratio: a servo velocity error above this fraction of the speed is divergence.
      record_every: keep a row every this many control steps (the metrics use every step).
      threads: shards stepped in parallel (at most the number of vehicles).
      model_size: about this many vehicles a fleet model (:func:`models.fleet.shards`); a thread
        steps its models one after another.

    Raises:
      ValueError: a start outside the path's tube, or bad options.
      TypeError: a path kind without compiled geometry.
    """
    if not initials:
        raise ValueError("simulate_fleet needs at least one initial condition")
    for name, value in (("record_every", record_every), ("threads", threads)):
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
    period = control_period or physics.timestep
    x0 = np.array([ic.resolve(vehicle, path) for ic in initials], dtype=float)
    parts = shards(len(x0), threads=threads, model_size=model_size)
    runs = [
        CompiledRun(
            vehicle,
            path,
            x0[p],
            fleet_plant(vehicle, x0[p], physics),
            gains=gains,
            relative_degree=relative_degree,
            tolerance=singular_tolerance,
            period=period,
            substeps=rules.physics_steps(period, physics.timestep),
            k_end=end_step(duration, period),
            every=record_every,
            max_slip_ratio=max_slip_ratio,
            near_s=[initials[i].near_s for i in p],
        )
        for p in parts
    ]
    size = sum(run.slots() * len(run.status) * run.width * 8 for run in runs)
    if size > MAX_ROW_BYTES:
        every = math.ceil(record_every * size / MAX_ROW_BYTES)
        raise ValueError(
            f"the fleet's rows would take {size / 1e9:.1f} GB ({len(x0)} vehicles, {runs[0].slots()} rows each); "
            f"keep fewer: record_every={every} or more (the metrics still see every step)"
        )
    runs[0].compile()  # once per process (or loaded from the cache), outside the timing
    tables = [np.full((run.slots(), len(run.status), run.width), np.nan) for run in runs]

    def finish(job: tuple[CompiledRun, np.ndarray]) -> None:
        run, rows = job
        k = 0
        while k <= run.k_end:
            k = run.advance(k, rows, 0)

    start = time.perf_counter()
    with timers_off():  # ~0.6 us a step of a fleet model: what 5 cars' physics cost
        if threads == 1 or len(runs) == 1:
            for job in zip(runs, tables):
                finish(job)
        else:
            with ThreadPoolExecutor(min(threads, len(runs))) as pool:
                list(pool.map(finish, zip(runs, tables)))
    wall = time.perf_counter() - start
    return _result(runs, np.concatenate(tables, axis=1), vehicle.n, wall)


def _result(runs: list[CompiledRun], table: np.ndarray, n: int, wall: float) -> BatchResult:
    outcomes = [run.reason(i) for run in runs for i in range(len(run.status))]
    for row in range(1, len(table)):  # a stopped vehicle's later rows repeat its last one
        gap = np.isnan(table[row, :, 0])
        table[row, gap] = table[row - 1, gap]
        table[row, gap, 1] = np.nan
    metrics = np.concatenate([run.metrics for run in runs])
    first = runs[0]
    return BatchResult(
        times=np.minimum(np.arange(len(table)) * first.every, first.k_end) * first.period,
        states=table[:, :, 8 : 8 + n],
        inputs=table[:, :, 1],
        errors=table[:, :, 2],
        progress=table[:, :, 3],
        status=[s for s, _ in outcomes],
        reason=[r for _, r in outcomes],
        e_rms_m=np.sqrt(metrics[:, 0] / metrics[:, 2]),
        e_max_m=metrics[:, 1],
        saturated_steps=metrics[:, 4].astype(int),
        max_slip_mps=metrics[:, 3],
        control_steps=int(metrics[:, 2].sum()),
        wall_time=wall,
    )
