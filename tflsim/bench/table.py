"""The benchmark's comparison table: its rows reduced per vehicle, path, scenario and controller."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np

#: Metrics shown in the comparison table (all of them go to results.json / .csv): accuracy,
#: invariance, effort, then the constraint violations and the cost of a decision.
TABLE_METRICS = (
    "e_rms_m",
    "e_max_m",
    "t_converge_s",
    "invariance_error_m",
    "completion",
    "u_rms",
    "bound_violation_steps",
    "decision_us",
    "solve_ms_p99",
    "solver_failures",
)


def comparison(rows: Iterable[dict[str, object]]) -> list[dict[str, object]]:
    """Per (vehicle, path, scenario, controller): runs, failures and the table metrics.

    e_rms_m, completion, u_rms: mean over the runs that finished ok; e_max_m: the largest;
    t_converge_s: the median over the runs started off the path (never converged or failed:
    inf); invariance_error_m: of the undisturbed seed-0 run (started on Gamma*; nan for
    disturbed scenarios); bound_violation_steps, solver_failures: the sum over all runs (steps
    beyond the vehicle's state bounds; failed optimisations, nan for a controller that solves
    none); decision_us: the wall time of a control step (controller and physics), microseconds:
    one over the median of the runs' control steps per second; solve_ms_p99: the largest of the
    runs' 99th-percentile solve times (controllers that solve optimisations; nan for others).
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
        solvers = [r for r in members if (r.get("metrics") or {}).get("solves")]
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
                "bound_violation_steps": _total(members, "bound_violation_steps"),
                "decision_us": 1e6 / column("steps_per_s", np.median) if ok else math.nan,
                "solve_ms_p99": _largest(members, "solve_ms_p99"),
                "solver_failures": _total(solvers, "solver_failures"),
            }
        )
    return table


def _total(members: list[dict], name: str) -> float:
    """The sum of integer metric ``name`` over the runs that have it (nan where none has)."""
    values = [r["metrics"][name] for r in members if isinstance((r.get("metrics") or {}).get(name), int)]
    return float(sum(values)) if values else math.nan


def _largest(members: list[dict], name: str) -> float:
    """The largest finite value of metric ``name`` over the runs (nan where none has one)."""
    values = [(r.get("metrics") or {}).get(name) for r in members]
    values = [v for v in values if isinstance(v, float) and math.isfinite(v)]
    return max(values) if values else math.nan


def _median_convergence(members: list[dict]) -> float:
    """Median time to converge of the runs started off the path (seed > 0); one that never
    converges counts as infinitely late (inf when most never do, nan without such runs)."""
    times = [r["metrics"].get("t_converge_s") if r["status"] == "ok" else math.inf for r in members if r["seed"] != 0]
    # Never converged: nan in memory, null once read back from results.json.
    times = [math.inf if t is None or math.isnan(t) else t for t in times]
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


def _short(reason: str) -> str:
    return reason.split(" at t = ")[0][:60]
