"""The ``tflsim`` console script's entry point: settings for its own process, then
:func:`tflsim.cli.command_line.main`.

A program that calls ``main`` itself keeps its process as it is; the console script's process
runs tflsim's commands and nothing else, so it skips a cost of its imports: MuJoCo's import
loads an OpenGL backend for its renderer (PyOpenGL's, for OSMesa, is most of a short run's import
time). No command renders with MuJoCo (rerun draws the recordings), so ``MUJOCO_GL`` is
``disable`` unless it is set. (numba's BLAS probe is deferred in every process:
:func:`tflsim.imports.defer_blas_probe`.)

And the process ends as the command returns: the garbage collector's passes at the
interpreter's exit would walk every object the imports made (numba's typing tables above all),
0.2-0.35 s after a compiled run, to free nothing the command needs freed (its files, recording and
workers are closed by then). So the objects are frozen (``gc.freeze``) first, and those passes
skip them.
"""

from __future__ import annotations

import gc
import os


def main(argv: list[str] | None = None) -> int:
    """The console script: this process's settings (see the module docstring), then the command."""
    os.environ.setdefault("MUJOCO_GL", "disable")
    from tflsim.cli.command_line import main as run_command_line

    code = run_command_line(argv)
    gc.freeze()  # the process ends: its exit's collections need not walk what the command made
    return code
