"""The ``tflsim`` console script's entry point: settings for its own process, then
:func:`tflsim.cli.command_line.main`.

A program that calls ``main`` itself keeps its process as it is; the console script's process
runs tflsim's commands and nothing else, so it can skip two costs of its imports:

- MuJoCo's import loads an OpenGL backend for its renderer (PyOpenGL's, for OSMesa, is most of
  a short run's import time). No command renders with MuJoCo (rerun draws the recordings), so
  ``MUJOCO_GL`` is ``disable`` unless it is set.
- numba, as it loads its array functions (on the first compile or cache load), probes for a BLAS
  by importing ``scipy.linalg`` (about half a second). Its answer only chooses how
  ``np.correlate`` and ``np.convolve`` form inner products, which no kernel of tflsim calls
  (``np.dot`` and ``np.linalg`` check for a BLAS again when compiled), so the probe is told
  there is none.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from tflsim.imports import around_import

#: The module whose import probes for a BLAS, and the probe's import.
BLAS_PROBE = ("numba.np.arraymath", "scipy.linalg.cython_blas")


def main(argv: list[str] | None = None) -> int:
    """The console script: this process's settings (see the module docstring), then the command."""
    os.environ.setdefault("MUJOCO_GL", "disable")
    probing, probed = BLAS_PROBE
    if probing not in sys.modules and probed not in sys.modules:
        around_import(probing, _without(probed))
    from tflsim.cli.command_line import main as run_command_line

    return run_command_line(argv)


def _without(name: str) -> Callable[[Callable[[], None]], None]:
    """Load a module while importing ``name`` fails (as if it were not installed); afterwards
    ``name`` imports as usual."""

    def around(load: Callable[[], None]) -> None:
        if name in sys.modules:  # imported meanwhile: nothing to skip
            load()
            return
        sys.modules[name] = None  # import raises ModuleNotFoundError, its parents not imported
        try:
            load()
        finally:
            if name in sys.modules and sys.modules[name] is None:
                del sys.modules[name]

    return around
