"""A vehicle's env step compiled in a process of its own while something else compiles: on a
machine with a spare core, the first ``tflsim run`` of a vehicle leaves its env ready as well.

The compile of a vehicle's closed loop and that of its env step hold numba's compile lock, one
after the other, in one process; in two processes they run side by side. The child makes the
vehicle's registered env, resets it and takes one step, so it compiles (or loads) exactly what
the env's first use would (not the vector env's threaded step); the parent waits for it on
leaving :class:`EnvStepWarmUp` (or stops it), so it does not outlive the command unless the
command is killed outright. A child that fails only costs the env its compile at first use.

    python -m tflsim.envs.warm_up car
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from types import TracebackType

_LOG = logging.getLogger("tflsim.kernels")  # the compile announcements' logger, which the command line prints


def usable_cores() -> int:
    """The cores this process may run on (its affinity where the system tells it, else all)."""
    counted = getattr(os, "process_cpu_count", None)  # Python 3.13+
    if counted is not None:
        return counted() or 1
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class EnvStepWarmUp:
    """Inside: :meth:`start` compiles the env step of the registered vehicle ``vehicle`` in a
    second process, where this one may use two cores or more and the cache outlives it (else it
    does nothing); leaving waits for that process at most ``timeout`` s (an error in it, or the
    timeout, is logged, not raised), or stops it where the block raised.

    Example::

        with EnvStepWarmUp("car") as warm_up:
            simulate(car, indy, tfl, on_first_compile=warm_up.start)
    """

    def __init__(self, vehicle: str, *, timeout: float = 300.0) -> None:
        self.vehicle = vehicle
        self.timeout = timeout
        self.child: subprocess.Popen | None = None

    def command(self) -> list[str]:
        """The child's command line (``-P``: the working folder, which may hold a module named as one
        of tflsim's packages, is not on its path)."""
        return [sys.executable, "-P", "-m", __name__, self.vehicle]

    def start(self) -> None:
        """Start the child (once; not with one core, for a vehicle that is not registered, nor where
        each process caches into a temporary folder of its own)."""
        from models.registry import VEHICLES
        from tflsim.cache import cache_is_kept

        if self.child is not None or self.vehicle not in VEHICLES or usable_cores() < 2 or not cache_is_kept("loops"):
            return
        try:
            self.child = subprocess.Popen(
                self.command(),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
                errors="replace",
            )
        except OSError as error:  # side work: the run goes on without it
            _LOG.warning("could not start the %s's env step compile beside the loop (%s)", self.vehicle, error)
            return
        _LOG.info("the %s's env step compiles meanwhile, in a second process", self.vehicle)

    def __enter__(self) -> EnvStepWarmUp:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        child, self.child = self.child, None
        if child is None:
            return
        if kind is not None:  # the command failed or was interrupted: its side work goes too
            _stop(child)
            return
        waited = time.perf_counter()
        if child.poll() is None:
            _LOG.info("waiting for the %s's env step to compile", self.vehicle)
        try:
            _, errors = child.communicate(timeout=self.timeout)
        except subprocess.TimeoutExpired:
            _stop(child)
            _LOG.warning(
                "stopped the %s's env step compile beside the loop after %.0f s: the env compiles it at its first use",
                self.vehicle,
                self.timeout,
            )
            return
        except BaseException:  # interrupted while waiting
            _stop(child)
            raise
        if child.returncode != 0:
            last = (errors or "").strip().splitlines()[-1:] or [f"exit code {child.returncode}"]
            _LOG.warning(
                "the %s's env step did not compile beside the loop (%s): the env compiles it at its first use",
                self.vehicle,
                last[0],
            )
        elif time.perf_counter() - waited > 1.0:
            _LOG.info("compiled the %s's env step", self.vehicle)


def _stop(child: subprocess.Popen) -> None:
    """End ``child`` now and reap it."""
    child.kill()
    child.communicate()


def compile_env_step(vehicle: str) -> None:
    """Make ``vehicle``'s env (its defaults), reset it and take one step: what its first use compiles."""
    import numpy as np

    from tflsim.envs.env import PathFollowingEnv

    env = PathFollowingEnv(vehicle=vehicle)
    try:
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
    finally:
        env.close()


if __name__ == "__main__":
    compile_env_step(sys.argv[1])
