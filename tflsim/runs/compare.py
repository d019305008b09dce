"""MuJoCo against the ideal model on the same run: how much the actuator-enforced constraints change.

The ``mujoco`` backend enforces no-slip and constant speed with velocity servos, which
slip slightly (about ``v w dt`` from the semi-implicit step); the ``ode`` backend
integrates the symbolic twin exactly. Run both with the same controller, initial
condition and control period, and everything they disagree on comes from that slip.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from controllers import Controller
from models import Vehicle
from paths import Path
from tflsim.runs.simulation import InitialCondition, Result, SimulationOptions, simulate
from tflsim.sim.metrics import metrics


@dataclass(frozen=True)
class BackendComparison:
    """Both runs and how they differ.

    Attributes:
      mujoco, ode: the two results (same control period and times while both run).
      error_difference: (k,) e_mujoco - e_ode at the common times, m.
      metric_differences: metric name -> mujoco minus ode (for the path-following metrics).
      max_slip_mps: the largest constraint slip of the MuJoCo run, m/s.
    """

    mujoco: Result
    ode: Result
    error_difference: np.ndarray
    metric_differences: dict[str, float]
    max_slip_mps: float


#: Metrics compared (the wall-clock and MuJoCo-only ones would differ for other reasons).
COMPARED = ("e_rms_m", "e_max_m", "e_max_converged_m", "final_error_m", "progress_m", "u_rms", "heading_error_rms_rad")


def compare_backends(
    vehicle: Vehicle,
    path: Path,
    make_controller: Callable[[], Controller],
    *,
    initial: InitialCondition = InitialCondition(),
    options: SimulationOptions = SimulationOptions(),
) -> BackendComparison:
    """Run ``make_controller()`` on ``vehicle`` along ``path`` in both backends and compare.

    Args:
      make_controller: builds a fresh controller per run (controllers keep projection hints).
      options: run options; ``backend`` is overridden, the control period must be set
        (the ode backend needs a sampling period; ``None`` would mean every physics step).
    """
    period = options.control_period or options.physics.timestep
    runs = {
        backend: simulate(
            vehicle,
            path,
            make_controller(),
            initial=initial,
            options=replace(options, backend=backend, control_period=period),
        )
        for backend in ("mujoco", "ode")
    }
    k = min(len(runs["mujoco"].times), len(runs["ode"].times))
    a, b = metrics(runs["mujoco"]), metrics(runs["ode"])
    return BackendComparison(
        mujoco=runs["mujoco"],
        ode=runs["ode"],
        error_difference=runs["mujoco"].errors[:k] - runs["ode"].errors[:k],
        metric_differences={name: a[name] - b[name] for name in COMPARED},
        max_slip_mps=float(runs["mujoco"].max_slip.max()),
    )
