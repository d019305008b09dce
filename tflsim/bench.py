"""The benchmark: a matrix of vehicles x paths x controllers x scenarios x seeds, run in parallel.

Each case is one :func:`tflsim.simulation.simulate` run and becomes one row: its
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
import json
import math
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from controllers import CONTROLLERS, make_controller
from controllers.registry import applicable, controller_defaults
from models import VEHICLES, Vehicle, get_vehicle
from paths import Path, get_path
from tflsim.metrics import metrics
from tflsim.simulation import InitialCondition, SimulationOptions, simulate

#: Each vehicle's benchmark paths: the thesis's path, then a closed track of the vehicle's size.
BENCH_PATHS: dict[str, tuple[str, ...]] = {
    "unicycle": ("circle:radius=1", "indy:scale=0.05"),
    "car": ("indy-graph", "indy"),
    "hovercraft": ("ontario-coarse", "indy:scale=0.5"),
    "trailer": ("sine", "circle:radius=60"),
}
DEFAULT_SCENARIOS = ("none", "stall", "stall:measured=1")
#: Metrics shown in the comparison table (all of them go to results.json / .csv).
TABLE_METRICS = ("e_rms_m", "e_max_m", "t_converge_s", "invariance_error_m", "completion", "u_rms")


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
      vehicles, paths, controllers: restrict the matrix (paths apply to every vehicle).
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
            for controller in controllers or list(CONTROLLERS):
                if controller in CONTROLLERS and not applicable(controller, vehicle):
                    continue
                for scenario in scenarios:
                    for seed in seeds:
                        cases.append(Case(vehicle_name, path, controller, scenario, int(seed), **case_options))
    return cases


@functools.lru_cache(maxsize=32)
def _path(spec: str) -> Path:
    return get_path(spec)  # paths are immutable: one per worker process and spec


def initial_condition(case: Case, vehicle: Vehicle, path: Path) -> InitialCondition:
    """The case's start: on Gamma* for seed 0, else drawn from the seed; fixed offsets override."""
    s, offset, heading = 0.0, 0.0, 0.0
    if case.seed != 0:
        rng = np.random.default_rng([case.seed, 7])  # independent of the scenario's stream
        a = min(case.offset_range, path.tube_radius / 2)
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
            metrics=metrics(result),
            series=_series(result),
            rrd=None,
        )
        if case.record:
            from tflsim.recording import write_recording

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
    executor: str = "local",
    ray_address: str | None = None,
) -> BenchRun:
    """Run ``cases`` in ``workers`` processes (1: in this process); Ctrl-C keeps the finished rows.

    Args:
      on_row: called with (rows done, total) after each row.
      executor: ``"local"`` (this machine's processes) or ``"ray"`` (a Ray cluster: the one at
        ``ray_address`` or ``RAY_ADDRESS``, else a local instance with ``workers`` CPUs started
        and stopped here). Each case is computed the same way by either, so the rows agree.
    """
    if executor not in ("local", "ray"):
        raise ValueError(f"executor must be 'local' or 'ray', got {executor!r}")
    run = BenchRun(list(cases), [None] * len(cases))
    start = time.perf_counter()
    done = 0
    try:
        if executor == "ray":
            _run_ray(cases, run, workers, on_row, ray_address)
        elif workers <= 1:
            for i, case in enumerate(cases):
                run.rows[i] = run_case(case)
                done += 1
                if on_row:
                    on_row(done, len(cases))
        else:
            pending = list(range(len(cases)))
            while pending:
                # A worker that dies breaks the whole pool: rerun what was unfinished, each case
                # alone, so only the case that kills its process is blamed.
                pending = _run_pool(cases, pending, run, workers if not run.crashed else 1, on_row)
    except KeyboardInterrupt:
        run.interrupted = True
    run.wall_s = time.perf_counter() - start
    return run


def _run_ray(
    cases: Sequence[Case], run: BenchRun, workers: int, on_row: Callable[[int, int], None] | None, address: str | None
) -> None:
    """Run every case as a Ray task; a failed task is a failed row, the rest go on."""
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray executor needs Ray: pip install 'tflsim[ray]' (or ray)") from None
    started = not ray.is_initialized()
    if started:
        options = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, **options)
    remote = ray.remote(run_case)
    refs = {remote.remote(case): i for i, case in enumerate(cases)}
    pending = list(refs)
    try:
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                i = refs[ref]
                try:
                    run.rows[i] = ray.get(ref)
                except Exception as error:  # the task's process died, or Ray lost it
                    run.rows[i] = _lost_row(cases[i], f"ray task failed: {type(error).__name__}: {error}")
                if on_row:
                    on_row(sum(r is not None for r in run.rows), len(cases))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


def _run_pool(
    cases: Sequence[Case], indices: list[int], run: BenchRun, workers: int, on_row: Callable[[int, int], None] | None
) -> list[int]:
    """Run ``indices`` of ``cases`` in one pool; returns those left unfinished by a dead worker."""
    from concurrent.futures.process import BrokenProcessPool

    batches = [indices] if workers > 1 else [[i] for i in indices]
    for position, batch in enumerate(batches):
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts)
        pending: dict[Future, int] = {pool.submit(run_case, cases[i]): i for i in batch}
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    i = pending.pop(future)
                    try:
                        run.rows[i] = future.result()
                    except BrokenProcessPool:
                        if len(batch) > 1:  # someone's death broke the pool: rerun the unfinished alone
                            run.crashed = True
                            unfinished = sorted(
                                [i, *pending.values()] + [j for b in batches[position + 1 :] for j in b]
                            )
                            pool.shutdown(wait=False, cancel_futures=True)
                            return unfinished
                        run.rows[i] = _lost_row(cases[i], "the worker process died running this case")
                    except Exception as error:
                        run.rows[i] = _lost_row(cases[i], f"{type(error).__name__}: {error}")
                    if on_row:
                        on_row(sum(r is not None for r in run.rows), len(cases))
        except BaseException:
            # Ctrl-C: stop the workers now rather than wait for their runs to finish.
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    return []


def _ignore_interrupts() -> None:
    """In a worker: Ctrl-C is the parent's to handle (it keeps the finished rows)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _lost_row(case: Case, why: str) -> dict[str, object]:
    return {
        **dataclasses.asdict(case),
        "params": dict(case.params),
        "controller_options": dict(case.controller_options),
        "status": "failed",
        "reason": f"error: {why}",
        "metrics": {},
        "rrd": None,
    }


# ---------------------------------------------------------------------------------------- tables
def comparison(rows: Iterable[dict[str, object]]) -> list[dict[str, object]]:
    """Per (vehicle, path, scenario, controller): runs, failures and the table metrics.

    e_rms_m, completion, u_rms: mean over the runs that finished ok; e_max_m: the largest;
    t_converge_s: the median over the runs started off the path (never converged or failed:
    inf); invariance_error_m: of the undisturbed seed-0 run (started on Gamma*; nan for
    disturbed scenarios).
    """
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["vehicle"], row["path"], row["scenario"], row["controller"]), []).append(row)
    table = []
    for (vehicle, path, scenario, controller), members in groups.items():
        ok = [r["metrics"] for r in members if r["status"] == "ok"]
        # Invariance: the largest error of the undisturbed run started on Gamma*.
        on_path = [
            r["metrics"]["invariance_error_m"]
            for r in members
            if r["seed"] == 0 and r["metrics"] and scenario == "none"
        ]

        def column(name: str, reduce: Callable, ok: list = ok) -> float:
            values = [m[name] for m in ok if isinstance(m.get(name), float) and math.isfinite(m[name])]
            return float(reduce(values)) if values else math.nan

        failures = [r for r in members if r["status"] != "ok"]
        table.append(
            {
                "vehicle": vehicle,
                "path": path,
                "scenario": scenario,
                "controller": controller,
                "runs": len(members),
                "failures": len(failures),
                "failure_reasons": sorted({str(r["reason"]) for r in failures}),
                "e_rms_m": column("e_rms_m", np.mean),
                "e_max_m": column("e_max_m", np.max),
                "t_converge_s": _median_convergence(members),
                "invariance_error_m": on_path[0] if on_path else math.nan,
                "completion": column("completion", np.mean),
                "u_rms": column("u_rms", np.mean),
            }
        )
    return table


def _median_convergence(members: list[dict]) -> float:
    """Median time to converge of the runs started off the path (seed > 0); one that never
    converges counts as infinitely late (inf when most never do, nan without such runs)."""
    times = [
        r["metrics"].get("t_converge_s", math.nan) if r["status"] == "ok" else math.inf
        for r in members
        if r["seed"] != 0
    ]
    times = [math.inf if math.isnan(t) else t for t in times]
    return float(np.median(times)) if times else math.nan


def format_table(table: Sequence[dict[str, object]]) -> str:
    """The comparison as Markdown, one section per vehicle and path."""
    lines: list[str] = []
    sections: dict[tuple, list] = {}
    for entry in table:
        sections.setdefault((entry["vehicle"], entry["path"]), []).append(entry)
    for (vehicle, path), entries in sections.items():
        lines += [f"### {vehicle} on {path}", ""]
        lines.append("| scenario | controller | " + " | ".join(TABLE_METRICS) + " | failures |")
        lines.append("|---|---|" + "---|" * (len(TABLE_METRICS) + 1))
        for e in entries:
            values = " | ".join(_fmt(e[name]) for name in TABLE_METRICS)
            fail = f"{e['failures']}/{e['runs']}"
            if e["failures"]:
                fail += " (" + "; ".join(_short(r) for r in e["failure_reasons"][:2]) + ")"
            lines.append(f"| {e['scenario']} | {e['controller']} | {values} | {fail} |")
        lines.append("")
    return "\n".join(lines)


def _fmt(value: object) -> str:
    if isinstance(value, float) and math.isinf(value):
        return "never"
    return f"{value:.4g}" if isinstance(value, float) and math.isfinite(value) else "-"


def json_safe(value: object) -> object:
    """``value`` with non-finite floats as None (strict JSON has no NaN or Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def _short(reason: str) -> str:
    return reason.split(" at t = ")[0][:60]


def csv_rows(rows: Iterable[dict[str, object]]) -> tuple[list[str], list[list[object]]]:
    """(header, rows) of results.csv: every case field, status, reason, wall_s and every metric."""
    rows = list(rows)
    metric_names = sorted({name for r in rows for name in r.get("metrics", {})})
    fixed = [f.name for f in dataclasses.fields(Case) if f.name != "params"]
    extra = ["params", "is_tfl", "offset_m", "heading_offset_rad", "start_s_m", "status", "reason", "wall_s", "rrd"]
    header = [*fixed, *extra, *metric_names]
    body = []
    for r in rows:
        values = [r.get(name) for name in fixed + extra]
        values[len(fixed)] = json.dumps(r.get("params", {}), sort_keys=True)
        body.append(values + [r.get("metrics", {}).get(name) for name in metric_names])
    return header, body
