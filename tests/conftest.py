"""Test-wide settings."""

import functools
import os
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, settings

# tflsim's own headless choice (EGL where a vendor of it is installed, else OSMesa where its library
# is found, else EGL; a developer's MUJOCO_GL wins), made before anything imports mujoco: the tests
# run what a user's import runs.
import tflsim  # noqa: F401

# Hypothesis's timing checks (a per-example deadline, the slow-generation health check) fail on a
# busy two-core machine for reasons that are not the code's; speed is measured in benchmarks/.
# A test that bounds its time on purpose sets its own deadline. CI runs the same examples every
# time (a failure there is reproducible); local runs explore.
settings.register_profile("untimed", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", parent=settings.get_profile("untimed"), derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "untimed")

_RENDER_PROBE = (
    "import tflsim, mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8).render()"
)


@functools.cache
def offscreen_gl_failure() -> str:
    """Why MuJoCo cannot render offscreen here with this process's MUJOCO_GL ("" where it can). Probed
    in a child process: a backend that fails to load can leave this one unable to try another."""
    probe = subprocess.run([sys.executable, "-c", _RENDER_PROBE], capture_output=True, text=True, timeout=300)
    if probe.returncode == 0:
        return ""
    lines = [line for line in probe.stderr.strip().splitlines() if line.strip()]
    return lines[-1] if lines else f"exit code {probe.returncode}"


@pytest.fixture
def offscreen_gl() -> None:
    """Skip (fail under CI) a rendering test where no headless OpenGL works, in one line."""
    why = offscreen_gl_failure()
    if why:
        message = (
            f"RENDERING TEST NOT RUN: MUJOCO_GL={os.environ.get('MUJOCO_GL')} cannot render here ({why}); "
            "install EGL (Debian: libegl1) or OSMesa (libosmesa6)"
        )
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


def require_module(module: str, extra: str) -> None:
    """Skip (fail under CI, which installs every extra) a test that needs ``module``, in one line."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        message = f"NOT RUN: needs {module}: pip install 'tflsim[{extra}]'"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


@pytest.fixture
def casadi_installed() -> None:
    """The model predictive controller's CasADi (the extra ``mpc``)."""
    require_module("casadi", "mpc")


@pytest.fixture
def rl_installed() -> None:
    """stable-baselines3 and torch (the extra ``rl``)."""
    require_module("stable_baselines3", "rl")
    require_module("torch", "rl")
