"""The benchmark: a matrix of vehicles x paths x controllers x scenarios x seeds, run in parallel.

Each case is one :func:`tflsim.runs.simulation.simulate` run and becomes one row: its
parameters, status, reason and metrics. A case never raises (a diverging, singular or
crashing run is a failed row with its reason), and cases are deterministic: seed 0
starts on Gamma* (it gives the invariance error), seed k > 0 draws the initial offset
and heading from ``U(-a, a)`` and ``U(-h, h)`` (``a = min(offset_range, tube / 2)``) and
seeds the scenario's noise, so the same matrix gives the same numbers (wall-clock
figures aside).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import multiprocessing
import os
import pickle
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from controllers import CONTROLLERS, make_controller
from controllers.registry import UnknownControllerError, applicable, controller_defaults, suggest_controller
from models import VEHICLES, Vehicle, get_vehicle
from paths import Path, get_path
from tflsim.atomic import json_ready
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate, start_offset_limit
from tflsim.sim.metrics import bound_violations, metrics
from tflsim.sim.scenarios import get_scenario

#: Each vehicle's benchmark paths: the thesis's path, then a closed track of the vehicle's size.
BENCH_PATHS: dict[str, tuple[str, ...]] = {
    "unicycle": ("circle:radius=1", "indy:scale=0.05"),
    "car": ("indy-graph", "indy"),
    "hovercraft": ("ontario-coarse", "indy:scale=0.5"),
    "trailer": ("sine", "circle:radius=60"),
}
DEFAULT_SCENARIOS = ("none", "stall", "stall:measured=1")


@dataclass(frozen=True)
class Case:
    """One run of the matrix.

    Attributes:
      vehicle, path, controller, scenario: names / specs.
      seed: 0 starts on Gamma*; k > 0 draws the start (see the module docstring).
      params: vehicle parameters given (name, value) pairs; defaults for the rest.
      duration: simulated s (None: a lap, or to an open path's end).
      control_period: s. backend: ``"mujoco"`` or ``"ode"``.
      offset_range: m; heading_range: rad (the seeded start's bounds).
      offset, heading_offset: a fixed start instead of the seeded one (m, rad).
      controller_options: (name, value) pairs for the controller.
      record: write the run's ``.rrd`` here ("" for none).
    """

    vehicle: str
    path: str
    controller: str
    scenario: str = "none"
    seed: int = 0
    params: tuple[tuple[str, float], ...] = ()
    duration: float | None = 20.0
    control_period: float = 2e-3
    backend: str = "mujoco"
    offset_range: float = 1.0
    heading_range: float = 0.1
    offset: float | None = None
    heading_offset: float | None = None
    controller_options: tuple[tuple[str, object], ...] = ()
    record: str = ""

    @property
    def label(self) -> str:
        return f"{self.vehicle}/{self.path}/{self.controller}/{self.scenario}/seed {self.seed}"

    @property
    def key(self) -> str:
        """What identifies the run: every field but ``record`` (where it is written does not change
        it), as canonical JSON. A row holds its case's key as ``row["case"]``."""
        fields = {**dataclasses.asdict(self), "params": sorted(self.params)}
        fields["controller_options"] = sorted(self.controller_options)
        del fields["record"]
        return json.dumps(json_ready(fields), sort_keys=True, default=str)

    @property
    def file_stem(self) -> str:
        """A name for the run's files that is the same in every matrix holding the case."""
        return "run-" + hashlib.sha256(self.key.encode()).hexdigest()[:12]


def default_matrix(
    *,
    vehicles: Sequence[str] | None = None,
    paths: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
    scenarios: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
    quick: bool = False,
    **case_options: object,
) -> list[Case]:
    """The cases of a matrix; every vehicle on its :data:`BENCH_PATHS` with every applicable controller.

    Args:
      vehicles, paths, controllers: restrict the matrix (paths apply to every vehicle). Without
        ``controllers``, every registered controller whose extra is installed
        (:meth:`controllers.Controller.available`: ``mpc`` with ``tflsim[mpc]``).
      scenarios: default :data:`DEFAULT_SCENARIOS`. seeds: default 0, 1, 2 (non-negative).
      quick: a first look: the unicycle and the car on their closed tracks, TFL, pure pursuit
        and tracking, with and without a stall, seed 0, 10 s each (what is given still wins).
      case_options: other :class:`Case` fields (duration, control_period, backend, ...).
    """
    if quick:
        vehicles = vehicles or ("unicycle", "car")
        controllers = controllers or ("tfl", "pure-pursuit", "tracking")
        scenarios = scenarios or ("none", "stall:start=3,duration=3")
        seeds = seeds if seeds is not None else (0,)
        case_options = {"duration": 10.0, **case_options}
    scenarios = scenarios or DEFAULT_SCENARIOS
    seeds = (0, 1, 2) if seeds is None else seeds
    if any(int(s) != s or s < 0 for s in seeds):
        raise ValueError(f"seeds are non-negative integers, got {list(seeds)}")
    cases = []
    for vehicle_name in vehicles or list(VEHICLES):
        vehicle = get_vehicle(vehicle_name)
        known = BENCH_PATHS.get(vehicle_name, (vehicle.spec.analysis_path,))
        vehicle_paths = paths or (known[-1:] if quick else known)
        for path in vehicle_paths:
            for controller in controllers or [name for name, cls in CONTROLLERS.items() if cls.available()]:
                if controller in CONTROLLERS and not applicable(controller, vehicle):
                    continue
                for scenario in scenarios:
                    for seed in seeds:
                        cases.append(Case(vehicle_name, path, controller, scenario, int(seed), **case_options))
    return cases


def check_names(cases: Iterable[Case]) -> None:
    """Refuse, before any run, a matrix naming an unknown vehicle, path, controller or scenario.

    Raises:
      ParameterError, PathError, UnknownControllerError, ScenarioError: the first unknown name.
      MissingExtraError: a controller whose extra is not installed.
    """
    cases = list(cases)
    for name in {c.vehicle for c in cases}:
        get_vehicle(name)
    for spec in {c.path for c in cases}:
        get_path(spec)
    for name in {c.controller for c in cases}:
        if name not in CONTROLLERS:
            raise UnknownControllerError(suggest_controller(name))
        CONTROLLERS[name].require_available()
    for spec in {c.scenario for c in cases}:
        get_scenario(spec)


@functools.lru_cache(maxsize=32)
def _path(spec: str) -> Path:
    return get_path(spec)  # paths are immutable: one per worker process and spec


def initial_condition(case: Case, vehicle: Vehicle, path: Path) -> InitialCondition:
    """The case's start: on Gamma* for seed 0, else drawn from the seed; fixed offsets override."""
    s, offset, heading = 0.0, 0.0, 0.0
    if case.seed != 0:
        rng = np.random.default_rng([case.seed, 7])  # independent of the scenario's stream
        a = start_offset_limit(case.offset_range, path.tube_radius)
        s = float(rng.uniform(0.0, path.length)) if path.closed else 0.0
        offset = float(rng.uniform(-a, a))
        heading = float(rng.uniform(-case.heading_range, case.heading_range))
    return InitialCondition(
        s=s,
        offset=offset if case.offset is None else case.offset,
        heading_offset=heading if case.heading_offset is None else case.heading_offset,
    )


def run_case(case: Case) -> dict[str, object]:
    """Run one case; never raises. Returns its row (parameters, status, reason, metrics, wall_s)."""
    start = time.perf_counter()
    row: dict[str, object] = {
        **dataclasses.asdict(case),
        "params": dict(case.params),
        "controller_options": dict(case.controller_options),
        "is_tfl": None,
        "case": case.key,
    }
    try:
        vehicle = get_vehicle(case.vehicle, **dict(case.params))
        path = _path(case.path)
        options = {**controller_defaults(case.controller, vehicle, path), **dict(case.controller_options)}
        controller = make_controller(case.controller, vehicle, path, **options)
        initial = initial_condition(case, vehicle, path)
        result = simulate(
            vehicle,
            path,
            controller,
            initial=initial,
            options=SimulationOptions(
                backend=case.backend,
                duration=case.duration,
                control_period=case.control_period,
                scenario=case.scenario,
                seed=case.seed,
            ),
        )
        row.update(
            params=dict(vehicle.params),
            is_tfl=controller.is_tfl,
            offset_m=initial.offset,
            heading_offset_rad=initial.heading_offset,
            start_s_m=initial.s,
            status=result.status,
            reason=result.reason,
            metrics={**metrics(result), **bound_violations(result.states, vehicle.linear_bounds())},
            series=_series(result),
            rrd=None,
        )
        if case.record:
            from tflsim.recording.rrd import write_recording

            properties = {k: v for k, v in row.items() if k not in ("metrics", "record")}
            row["rrd"] = str(write_recording(result, path, case.record, vehicle=vehicle, properties=properties))
    except Exception as error:  # a crashing case is a failed row; the others go on
        where = traceback.extract_tb(error.__traceback__)[-1]
        row.update(
            status="failed",
            reason=f"error: {type(error).__name__}: {error} ({where.filename.rsplit('/', 1)[-1]}:{where.lineno})",
            metrics={},
            rrd=None,
        )
    row["wall_s"] = time.perf_counter() - start
    return row


def _series(result, period: float = 0.05) -> dict[str, list[float]]:
    """The run's error and output point every ``period`` s (for the report's figures; JSON only)."""
    stride = (
        max(1, round(period / max(float(result.times[1] - result.times[0]), 1e-12))) if len(result.times) > 1 else 1
    )
    rows = np.r_[np.arange(0, len(result.times), stride), len(result.times) - 1]
    return {
        "t": result.times[rows].round(6).tolist(),
        "e": result.errors[rows].round(6).tolist(),
        "x": result.output_points[rows, 0].round(4).tolist(),
        "y": result.output_points[rows, 1].round(4).tolist(),
    }


@dataclass
class BenchRun:
    """The rows of a (possibly interrupted) benchmark, in the matrix's order."""

    cases: list[Case]
    rows: list[dict[str, object] | None] = field(default_factory=list)
    interrupted: bool = False
    wall_s: float = 0.0
    crashed: bool = False  # a worker process died; the rest ran one case per pool

    @property
    def finished(self) -> list[dict[str, object]]:
        return [r for r in self.rows if r is not None]


def run_matrix(
    cases: Sequence[Case],
    *,
    workers: int = 1,
    on_row: Callable[[int, int], None] | None = None,
    on_result: Callable[[int, dict[str, object]], None] | None = None,
    executor: str = "local",
    ray_address: str | None = None,
) -> BenchRun:
    """Run ``cases`` in ``workers`` processes (1: in this process); Ctrl-C keeps the finished rows.

    Worker processes start from a fork server, not as forks of the caller (see
    :func:`_worker_context`), and import the caller's main module as multiprocessing's
    ``spawn`` does: a script that calls this with ``workers > 1`` puts the call under
    ``if __name__ == "__main__":``.

    Args:
      on_row: called with (rows done, total) after each row.
      on_result: called with (case index, row) as each row finishes, in this process (e.g. to
        write it down at once); an error it raises stops the matrix and propagates.
      executor: ``"local"`` (this machine's processes) or ``"ray"`` (a Ray cluster: the one at
        ``ray_address`` or ``RAY_ADDRESS``, else a local instance with ``workers`` CPUs started
        and stopped here). Each case is computed the same way by either, so the rows agree.
    """
    if executor not in ("local", "ray"):
        raise ValueError(f"executor must be 'local' or 'ray', got {executor!r}")
    run = BenchRun(list(cases), [None] * len(cases))
    start = time.perf_counter()

    def finish(i: int, row: dict[str, object]) -> None:
        run.rows[i] = row
        if on_result:
            on_result(i, row)
        if on_row:
            on_row(sum(r is not None for r in run.rows), len(cases))

    try:
        if executor == "ray":
            _run_ray(cases, run, workers, finish, ray_address)
        elif workers <= 1:
            for i, case in enumerate(cases):
                finish(i, run_case(case))
        else:
            pending = list(range(len(cases)))
            while pending:
                # A worker that dies breaks the whole pool: rerun what was unfinished, each case
                # alone, so only the case that kills its process is blamed.
                pending = _run_pool(cases, pending, run, workers if not run.crashed else 1, finish)
    except KeyboardInterrupt:
        run.interrupted = True
    run.wall_s = time.perf_counter() - start
    return run


def _run_ray(
    cases: Sequence[Case], run: BenchRun, workers: int, finish: Callable[[int, dict]], address: str | None
) -> None:
    """Run every case as a Ray task; a failed task is a failed row, the rest go on."""
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray executor needs Ray: pip install 'tflsim[ray]' (or ray)") from None
    controllers = _controllers_for_workers(cases)  # refused before a Ray instance is started
    started = not ray.is_initialized()
    if started:
        options = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, **options)
    remote = ray.remote(_run_case_with)
    controllers = ray.put(controllers)
    refs = {remote.remote(case, controllers): i for i, case in enumerate(cases)}
    pending = list(refs)
    try:
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                i = refs[ref]
                try:
                    row = ray.get(ref)
                except Exception as error:  # the task's process died, or Ray lost it
                    row = _lost_row(cases[i], f"ray task failed: {type(error).__name__}: {error}")
                finish(i, row)
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


def _run_pool(
    cases: Sequence[Case], indices: list[int], run: BenchRun, workers: int, finish: Callable[[int, dict]]
) -> list[int]:
    """Run ``indices`` of ``cases`` in one pool; returns those left unfinished by a dead worker."""
    from concurrent.futures.process import BrokenProcessPool

    batches = [indices] if workers > 1 else [[i] for i in indices]
    for position, batch in enumerate(batches):
        pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=_worker_context(),
            initializer=_start_worker,
            initargs=(_controllers_for_workers(cases), dict(os.environ)),
        )
        pending: dict[Future, int] = {pool.submit(_run_case_in_worker, cases[i]): i for i in batch}
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    i = pending.pop(future)
                    try:
                        row = future.result()
                    except BrokenProcessPool:
                        if len(batch) > 1:  # someone's death broke the pool: rerun the unfinished alone
                            run.crashed = True
                            unfinished = sorted(
                                [i, *pending.values()] + [j for b in batches[position + 1 :] for j in b]
                            )
                            pool.shutdown(wait=False, cancel_futures=True)
                            return unfinished
                        row = _lost_row(cases[i], "the worker process died running this case")
                    except Exception as error:
                        row = _lost_row(cases[i], f"{type(error).__name__}: {error}")
                    finish(i, row)
        except BaseException:
            _stop_workers(pool)
            raise
        pool.shutdown()
    return []


def _worker_context() -> multiprocessing.context.BaseContext:
    """Workers fork from a server process that has imported this module and run nothing else,
    never from the caller: a fork of a process whose threads are running or have run (torch's
    or numba's GNU OpenMP team after a training, rerun's stream) can deadlock in the child the
    first time it uses them (a bench worker building a learned policy waited forever in
    torch's QR). Where there is no fork server (not POSIX), each worker is a fresh interpreter.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__])  # each worker starts with the imports done
    return context


def _stop_workers(pool: ProcessPoolExecutor, *, grace: float = 5.0) -> None:
    """Stop the workers now rather than wait for their runs to finish: SIGTERM ends a run as an
    interrupt (its cleanup runs: no temporary file is left), SIGKILL whoever is still there."""
    processes = list(getattr(pool, "_processes", {}).values())
    for process in processes:
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + grace
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


_running_case = False  # in a worker: whether a case is running (see _start_worker)


def _run_case_in_worker(case: Case) -> dict[str, object]:
    global _running_case
    _running_case = True
    try:
        return run_case(case)
    finally:
        _running_case = False


def _controllers_for_workers(cases: Sequence[Case]) -> dict[str, type]:
    """The caller's classes of the controllers ``cases`` use, as sent to each worker (which
    imports only the built-in registry): controllers registered at run time run there too.

    Raises:
      ValueError: a class a worker cannot import by name (defined in a function, or in an
        interactive interpreter's ``__main__``, a notebook's).
    """
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    registry = {case.controller: CONTROLLERS[case.controller] for case in cases if case.controller in CONTROLLERS}
    for name, cls in registry.items():
        try:
            pickle.dumps(cls)
            if cls.__module__ == "__main__" and not main_file:
                raise pickle.PicklingError("it is defined in an interactive interpreter's __main__")
        except (pickle.PicklingError, AttributeError, TypeError) as error:
            raise ValueError(
                f"controller {name!r} ({cls.__qualname__}) cannot be sent to the worker processes ({error}): "
                "define its class at the top level of a module, or run the matrix with workers=1"
            ) from None
    return registry


def _run_case_with(case: Case, controllers: dict[str, type]) -> dict[str, object]:
    """:func:`run_case` in a process that has the caller's controller registry."""
    CONTROLLERS.update(controllers)
    return run_case(case)


def _start_worker(controllers: dict[str, type], environment: dict[str, str]) -> None:
    """In a new worker: the caller's environment as it is now (the fork server keeps the one it
    started with; e.g. ``TFLSIM_CACHE_DIR``), its controllers (see
    :func:`_controllers_for_workers`), then the signals (see :func:`_worker_signals`)."""
    os.environ.clear()
    os.environ.update(environment)
    CONTROLLERS.update(controllers)
    _worker_signals()


def _worker_signals() -> None:
    """In a worker: Ctrl-C reaches the whole process group, and it is the parent's to handle (it
    keeps the finished rows); SIGTERM or SIGHUP (the parent stopping it, or a kill of the group)
    ends a running case as an interrupt, so its cleanup runs, and an idle worker quietly."""

    def stop(signum: int, frame: object) -> None:
        if _running_case:
            raise KeyboardInterrupt
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):  # SIGHUP: POSIX only
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), stop)


def _lost_row(case: Case, why: str) -> dict[str, object]:
    return {
        **dataclasses.asdict(case),
        "params": dict(case.params),
        "controller_options": dict(case.controller_options),
        "case": case.key,
        "status": "failed",
        "reason": f"error: {why}",
        "metrics": {},
        "rrd": None,
    }
