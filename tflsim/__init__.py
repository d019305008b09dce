"""tflsim: a MuJoCo-backed benchmark for vehicle path following (maneuver regulation).

Layers, each depending only on those before it:
``paths`` and ``models`` (vehicle specs) -> ``controllers`` -> ``tflsim`` (simulation,
recording, environments, CLI).
"""

import os

__version__ = "0.1.0"


def _headless_gl_default() -> None:
    """Without a display, point MuJoCo's renderer at OSMesa (or EGL) before mujoco is imported;
    an explicit ``MUJOCO_GL`` always wins."""
    if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    import ctypes.util

    os.environ["MUJOCO_GL"] = "osmesa" if ctypes.util.find_library("OSMesa") else "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


_headless_gl_default()


def _register_envs() -> None:
    """Register ``tflsim/<Vehicle>-v0`` for every registered vehicle (idempotent; the env module
    itself is imported only when an env is made)."""
    import gymnasium

    from models.registry import VEHICLES

    for name in VEHICLES:
        env_id = f"tflsim/{name.capitalize()}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="tflsim.env:PathFollowingEnv",
                vector_entry_point="tflsim.vector_env:PathFollowingVectorEnv",
                kwargs={"vehicle": name},
            )


_register_envs()
