"""The benchmark's comparison report: Markdown tables plus figures of the error and the trajectories.

For each vehicle and path: the cross-track error over time of every controller from a
start off the path (the lowest seed > 0, undisturbed), the same under the first stall
scenario from Gamma* (seed 0), and the trajectories of that stall run over the path.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path as FilePath

import numpy as np
from matplotlib.figure import Figure

from paths import get_path
from tflsim.atomic import atomic_output, write_text_atomic
from tflsim.bench.table import comparison, format_table


def _pick(rows: Sequence[dict], *, scenario_prefix: str, seed_zero: bool) -> dict[str, dict]:
    """One row per controller: the matching scenario, seed 0 or the lowest seed > 0."""
    chosen: dict[str, dict] = {}
    for row in sorted(rows, key=lambda r: r["seed"]):
        if not str(row["scenario"]).startswith(scenario_prefix) or "series" not in row:
            continue
        if (row["seed"] == 0) != seed_zero or row["controller"] in chosen:
            continue
        chosen[row["controller"]] = row
    return chosen


def _figure(vehicle: str, path_spec: str, rows: Sequence[dict]) -> Figure | None:
    start = _pick(rows, scenario_prefix="none", seed_zero=False)
    # The stall with the speed measured first: the tracking-versus-regulation comparison.
    stalls = sorted(
        {r["scenario"] for r in rows if str(r["scenario"]).startswith("stall")},
        key=lambda s: ("measured=1" not in s, s),
    )
    stall = _pick([r for r in rows if stalls and r["scenario"] == stalls[0]], scenario_prefix="stall", seed_zero=True)
    if not start and not stall:
        return None
    figure = Figure(figsize=(13, 8), layout="constrained")
    grid = figure.add_gridspec(2, 2, height_ratios=[1, 1.3])
    error_start, error_stall = figure.add_subplot(grid[0, 0]), figure.add_subplot(grid[0, 1])
    top = figure.add_subplot(grid[1, :])
    for axes, chosen, title in (
        (error_start, start, "from a seeded start off the path"),
        (error_stall, stall, f"{stalls[0] if stalls else 'stall'}, from the path"),
    ):
        for controller, row in chosen.items():
            s = row["series"]
            label = controller + ("" if row["status"] == "ok" else f" ({row['status']})")
            axes.plot(s["t"], s["e"], lw=1.2, label=label)
        axes.set(xlabel="time (s)", ylabel="cross-track error (m)", title=title)
        axes.grid(alpha=0.3)
        if chosen:
            axes.legend(fontsize=8)
        else:
            axes.text(0.5, 0.5, "no such run in the matrix", ha="center", va="center", transform=axes.transAxes)
    polyline = get_path(path_spec).polyline()
    top.plot(*polyline.T, color="0.75", lw=4, label="path")
    points = []
    for controller, row in stall.items():
        top.plot(row["series"]["x"], row["series"]["y"], lw=1, label=controller)
        points.append(np.c_[row["series"]["x"], row["series"]["y"]])
    top.set_aspect("equal", adjustable="box")
    if points:  # zoom on where the vehicles went
        every = np.vstack(points)
        low, high = every.min(axis=0), every.max(axis=0)
        margin = 0.15 * max(float(np.max(high - low)), 1e-3)
        top.set_xlim(low[0] - margin, high[0] + margin)
        top.set_ylim(low[1] - margin, high[1] + margin)
    top.set(xlabel="x (m)", ylabel="y (m)", title="trajectories of the output point in the stall run")
    top.legend(fontsize=8, loc="best")
    figure.suptitle(f"{vehicle} on {path_spec}")
    return figure


def write_report(rows: Sequence[dict], out: str | os.PathLike[str], *, title: str = "tflsim bench report") -> FilePath:
    """Write the Markdown report ``out`` and its PNG figures beside it (``<stem>-<k>.png``).

    Raises:
      OSError: the folder is not writable (no partial file is left under a final name).
    """
    target = FilePath(out)
    table = comparison(rows)
    lines = [f"# {title}", "", f"{len(rows)} runs; failures are counted per controller with their reasons.", ""]
    lines += [format_table(table), "## Figures", ""]
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["vehicle"], row["path"]), []).append(row)
    for k, ((vehicle, path_spec), members) in enumerate(groups.items()):
        figure = _figure(vehicle, path_spec, members)
        if figure is None:
            continue
        png = target.with_name(f"{target.stem}-{k}.png")
        with atomic_output(png) as temporary:
            figure.savefig(temporary, format="png", dpi=90)
        lines += [f"### {vehicle} on {path_spec}", "", f"![{vehicle} on {path_spec}]({png.name})", ""]
    worst = [e for e in table if e["failures"]]
    if worst:
        lines += ["## Failed runs", ""]
        lines += [
            f"- {e['vehicle']} on {e['path']}, {e['scenario']}, {e['controller']}: "
            f"{e['failures']}/{e['runs']}: {'; '.join(e['failure_reasons'])}"
            for e in worst
        ]
        lines.append("")
    write_text_atomic(target, "\n".join(lines))
    return target
