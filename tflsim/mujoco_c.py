"""MuJoCo's C ``mj_step`` for compiled (numba) loops, which call it directly.

The Python binding costs about as much per call as a small model's step; a compiled loop
that calls the C function runs at the raw C rate. It takes the ``_address`` of an
``MjModel`` and an ``MjData`` of the same process's mujoco, which owns them.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import mujoco


@functools.cache
def library() -> ctypes.CDLL:
    """The libmujoco that the ``mujoco`` package loaded (the same symbols, the same structs).

    Raises:
      OSError: the package ships no shared library where expected (name the fix).
    """
    folder = Path(mujoco.__file__).parent
    found = (
        sorted(folder.glob("libmujoco.so*"))
        + sorted(folder.glob("libmujoco*.dylib"))
        + sorted(folder.glob("mujoco.dll"))
    )
    if not found:
        raise OSError(f"no MuJoCo shared library in {folder}; reinstall the mujoco package from PyPI")
    return ctypes.CDLL(str(found[0]))


def _external_mj_step():
    """``mj_step`` as a numba external function, resolved by name in libmujoco: compiled code that
    calls it can be cached on disk (a ctypes pointer would tie the code to this process)."""
    import llvmlite.binding
    from numba import types

    llvmlite.binding.load_library_permanently(library()._name)
    return types.ExternalFunction("mj_step", types.void(types.intp, types.intp))


mj_step_external = _external_mj_step()
