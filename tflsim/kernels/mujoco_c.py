"""MuJoCo's C library as tflsim uses it: ``mj_step`` for compiled (numba) loops, which call it
directly, the step timers, and where MuJoCo's warnings go.

The Python binding costs about as much per call as a small model's step; a compiled loop
that calls the C function runs at the raw C rate. It takes the ``_address`` of an
``MjModel`` and an ``MjData`` of the same process's mujoco, which owns them.
``mj_step_external`` is made on first use (it imports numba).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import os
import threading
from collections.abc import Iterator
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


def __getattr__(name: str) -> object:
    # ``mj_step_external`` on first use: importing numba is too slow for every importer of this module.
    if name == "mj_step_external":
        globals()[name] = value = _external_mj_step()
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Where MuJoCo's warnings go once :func:`route_warnings` is called.
WARNING_LOGGER = logging.getLogger("tflsim.mujoco")


def _log_warning(message: str) -> None:
    WARNING_LOGGER.warning("MuJoCo warning: %s", message)


def route_warnings() -> None:
    """Send MuJoCo's warnings to the ``tflsim.mujoco`` logger (standard error unless logging is
    configured) instead of MuJoCo's default, which prints them on standard output (into a
    ``--json`` document) and appends them to ``MUJOCO_LOG.TXT`` in the working directory.

    MuJoCo's handler is one for the process, so this is for programs that own the process (the
    command line, a benchmark's workers), not something importing tflsim does. tflsim's runs
    detect a warning themselves (``MjData.warning``) and end with it as the reason, so the
    message is a diagnostic only. Calling it again changes nothing.
    """
    setter = getattr(mujoco, "set_mju_user_warning", None)  # every mujoco >= 3.3 has it
    if setter is not None and getattr(mujoco, "get_mju_user_warning", lambda: None)() is not _log_warning:
        setter(_log_warning)


class _TimerHold:
    """Who holds MuJoCo's step timers off: a count, so that nested and concurrent holders compose."""

    lock = threading.Lock()
    holders = 0
    saved: int | None = None

    @classmethod
    def after_fork_in_child(cls) -> None:
        """A forked child has none of the holding threads: it starts unheld, timers as they were."""
        cls.lock = threading.Lock()  # another thread may have held it at the fork
        if cls.holders:
            cls.holders = 0
            slot = ctypes.c_void_p.in_dll(library(), "mjcb_time")
            if slot.value is None:
                slot.value = cls.saved


if hasattr(os, "register_at_fork"):  # POSIX; where there is no fork there is nothing to reset
    os.register_at_fork(after_in_child=_TimerHold.after_fork_in_child)


@contextlib.contextmanager
def timers_off() -> Iterator[None]:
    """MuJoCo's profiling timers off in this process while inside (``MjData.timer`` does not tick,
    in any thread).

    The ``mujoco`` package installs a timer callback (``mjcb_time``, a ``clock_gettime``) that
    MuJoCo calls twice for each of a step's stages, a cost per step whatever the model's size, as
    much as the physics of a few vehicles. MuJoCo's C library has none by default. When the last holder
    leaves, the callback the process had is put back, unless one was set meanwhile
    (``mujoco.set_mjcb_time``), which is then left as it is.
    """
    slot = ctypes.c_void_p.in_dll(library(), "mjcb_time")
    with _TimerHold.lock:
        if _TimerHold.holders == 0:
            _TimerHold.saved = slot.value
            slot.value = None
        _TimerHold.holders += 1
    try:
        yield
    finally:
        with _TimerHold.lock:
            # Not below 0: a child forked inside a hold starts unheld, then leaves the hold it forked in.
            _TimerHold.holders = max(0, _TimerHold.holders - 1)
            if _TimerHold.holders == 0 and slot.value is None:
                slot.value = _TimerHold.saved
