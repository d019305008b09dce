"""What the commands print beside their results: the progress bar and the metrics block."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator, Mapping

#: The metrics a run's and a recording's summary print, in this order.
PRINTED_METRICS = (
    "e_rms_m",
    "e_max_m",
    "t_converge_s",
    "e_max_converged_m",
    "invariance_error_m",
    "completion",
    "lap_time_s",
    "u_rms",
    "saturated_steps",
    "singular_steps",
    "max_lateral_slip_mps",
    "steps_per_s",
    "tolerance_m",
)
#: Printed after them where the controller solved optimisations (model predictive control).
SOLVE_METRICS = ("solves", "solver_failures", "solve_ms_median", "solve_ms_p99", "solve_ms_max", "realtime_factor")


@contextlib.contextmanager
def progress_bar(*, enabled: bool, label: str) -> Iterator[Callable[[float], None] | None]:
    """A terminal progress bar fed with fractions done (None when disabled: piped or --json)."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    with tqdm(
        total=1000,
        desc=label,
        unit="",
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
        file=sys.stderr,
        leave=False,
    ) as bar:

        def update(fraction: float) -> None:
            bar.update(round(fraction * 1000) - bar.n)

        yield update


def print_metrics(values: Mapping[str, float]) -> None:
    """Print :data:`PRINTED_METRICS` of ``values``, one a line, and :data:`SOLVE_METRICS` where there
    were solves."""
    for key in PRINTED_METRICS + (SOLVE_METRICS if values.get("solves") else ()):
        print(f"  {key:22s} {values[key]:.6g}")
