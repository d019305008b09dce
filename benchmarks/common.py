"""Shared helpers of the benchmark scripts: machine description and robust timing."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable

import mujoco
import numpy as np


def machine() -> str:
    """CPU, core count and library versions, for the header of a results table."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            names = [line.split(":", 1)[1].strip() for line in info if line.startswith("model name")]
        cpu = f"{names[0]} x {len(names)}" if names else cpu
    except OSError:
        pass
    return f"{cpu}; Python {platform.python_version()}; mujoco {mujoco.__version__}; numpy {np.__version__}"


def per_call(run: Callable[[], int], *, repeats: int = 5) -> float:
    """Median over ``repeats`` of (wall time of ``run()``) / (the count it returns), seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        count = run()
        times.append((time.perf_counter() - start) / count)
    return float(np.median(times))
