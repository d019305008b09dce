"""tflsim: a MuJoCo-backed benchmark for vehicle path following (maneuver regulation).

Layers, each depending only on those before it:
``paths`` and ``models`` (vehicle specs) -> ``controllers`` -> ``tflsim`` (simulation,
recording, environments, CLI).
"""

import os
import sys
from collections.abc import Callable

from tflsim.imports import around_import, defer_blas_probe

__version__ = "0.1.0"


def _headless_gl_default() -> None:
    """Without a display, point MuJoCo's renderer at EGL or OSMesa before mujoco is imported;
    an explicit ``MUJOCO_GL`` always wins.

    EGL where its library and a vendor of it (a glvnd vendor file: Mesa's renders without a GPU)
    are installed, since its backend imports in a fraction of OSMesa's time (PyOpenGL's OSMesa
    module is most of mujoco's import); else OSMesa where its library is found; else EGL."""
    if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    import ctypes.util
    import glob

    folders = ("/usr/share/glvnd/egl_vendor.d", "/etc/glvnd/egl_vendor.d")
    vendor = os.environ.get("__EGL_VENDOR_LIBRARY_FILENAMES") or any(glob.glob(f"{f}/*.json") for f in folders)
    egl = ctypes.util.find_library("EGL") is not None and bool(vendor)
    os.environ["MUJOCO_GL"] = "egl" if egl or not ctypes.util.find_library("OSMesa") else "osmesa"
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def _register_envs() -> None:
    """Register ``tflsim/<Vehicle>-v0`` for every registered vehicle (idempotent; the env module
    itself is imported only when an env is made)."""
    import gymnasium

    from models.registry import VEHICLES
    from tflsim.envs.defaults import EPISODE_STEPS, FALLBACK_EPISODE_STEPS

    for name in VEHICLES:
        env_id = f"tflsim/{name.capitalize()}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="tflsim.envs.env:PathFollowingEnv",
                vector_entry_point="tflsim.envs.vector:PathFollowingVectorEnv",
                max_episode_steps=EPISODE_STEPS.get(name, FALLBACK_EPISODE_STEPS),
                kwargs={"vehicle": name},
            )


def _started_by_the_command_line() -> bool:
    """Whether the ``tflsim`` console script is importing this package: it never makes a gym env,
    so it does not pay for gymnasium's import."""
    return bool(sys.argv) and os.path.basename(sys.argv[0]) == "tflsim"


def _quiet_until_main() -> None:
    """Under the console script, a Ctrl-C or SIGTERM before :func:`tflsim.cli.command_line.main`
    takes over (while its modules load) ends the command as main would: one line, exit 130."""
    import signal

    def stop(signum: int, frame: object) -> None:
        print("tflsim: interrupted while starting; nothing was written", file=sys.stderr)
        raise SystemExit(130)

    for name in ("SIGINT", "SIGTERM"):
        if signal.getsignal(getattr(signal, name)) in (signal.default_int_handler, signal.SIG_DFL):
            signal.signal(getattr(signal, name), stop)


def _then_register_envs(load: Callable[[], None]) -> None:
    load()
    _register_envs()


defer_blas_probe()
if _started_by_the_command_line():
    _quiet_until_main()
else:
    _headless_gl_default()
    # The ids are registered as soon as gymnasium's own import finishes: ``import tflsim`` does
    # not import gymnasium (a user of the simulator alone never pays for it), and
    # ``gymnasium.make("tflsim/Car-v0")`` works whichever of the two was imported first.
    if "gymnasium" in sys.modules:
        _register_envs()
    else:
        around_import("gymnasium", _then_register_envs)


#: Modules by their names before tflsim's sub-packages: importable for one release, with a
#: DeprecationWarning naming the new place (a name that is now a package forwards its attributes).
MOVED = {
    "tflsim.rules": "tflsim.sim.rules", "tflsim.result": "tflsim.sim.result", "tflsim.rollout": "tflsim.sim.rollout",
    "tflsim.scenarios": "tflsim.sim.scenarios", "tflsim.ideal": "tflsim.sim.ideal",
    "tflsim.metrics": "tflsim.sim.metrics", "tflsim.compiled_loop": "tflsim.kernels.closed_loop",
    "tflsim.compiled_env": "tflsim.kernels.env_step", "tflsim.compiled_run": "tflsim.kernels.drivers",
    "tflsim.packed": "tflsim.kernels.packing", "tflsim.mujoco_c": "tflsim.kernels.mujoco_c",
    "tflsim.simulation_compiled": "tflsim.kernels.fast_path", "tflsim.env_batch": "tflsim.kernels.env_batch",
    "tflsim.simulation": "tflsim.runs.simulation", "tflsim.compare": "tflsim.runs.compare",
    "tflsim.fleet": "tflsim.runs.fleet", "tflsim.playback": "tflsim.recording.playback",
    "tflsim.viewer": "tflsim.recording.viewer", "tflsim.outline": "tflsim.recording.outline",
    "tflsim.env": "tflsim.envs.env", "tflsim.vector_env": "tflsim.envs.vector", "tflsim.policy": "tflsim.envs.policy",
    "tflsim.report": "tflsim.bench.report", "tflsim.reproduce_chapter3": "tflsim.reproduce.chapter3",
    "tflsim.reproduce_chapter4": "tflsim.reproduce.chapter4", "tflsim.reproduce_formulas": "tflsim.reproduce.formulas",
    "tflsim.claims": "tflsim.reproduce.claims",
}  # fmt: skip


def moved_module(old: str, new: str) -> object:
    """Module ``new`` for a caller that imported it by its former name ``old``, with a warning."""
    import importlib
    import warnings

    warnings.warn(
        f"{old} is now {new}; import it from there (the old name goes in the next release)",
        DeprecationWarning,
        stacklevel=3,
    )
    return importlib.import_module(new)


class _MovedModules:
    """Finds the former module names of :data:`MOVED` (a meta path finder and loader)."""

    @staticmethod
    def find_spec(fullname: str, path: object = None, target: object = None) -> object:
        if fullname not in MOVED:
            return None
        import importlib.util

        return importlib.util.spec_from_loader(fullname, _MovedModules)

    @staticmethod
    def create_module(spec: object) -> object:
        return moved_module(spec.name, MOVED[spec.name])

    @staticmethod
    def exec_module(module: object) -> None:
        """Nothing to run: the module is the new one, already imported."""


sys.meta_path.append(_MovedModules)
