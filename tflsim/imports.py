"""Running code around another package's import, whenever that import happens.

tflsim uses it so that a package it would otherwise import early can be imported late, by
whoever needs it: the envs are registered when gymnasium's own import finishes, and numba's
BLAS probe runs where its answer is first read (:func:`defer_blas_probe`). Imports only the
standard library's ``sys``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable


def around_import(name: str, around: Callable[[Callable[[], None]], None]) -> None:
    """Have the next import of module ``name`` (in this process) run as ``around(load)``, where
    ``load()`` executes the module; ``around`` must call it once. Nothing happens if the module
    is already imported (check ``sys.modules`` first) or is never imported. A search for the
    module without its import (``importlib.util.find_spec``) leaves the hook in place.
    """
    sys.meta_path.insert(0, _AroundImport(name, around))


class _AroundImport:
    """A meta path finder for one module: it finds the module as the finders after it would,
    and wraps the loader's ``exec_module`` of that one search's spec."""

    def __init__(self, name: str, around: Callable[[Callable[[], None]], None]) -> None:
        self.name = name
        self.around = around
        self.done = False  # it stays in sys.meta_path (removing it could upset another thread's search)
        self.searching = False  # two hooks for one module each search past the other once

    def find_spec(self, fullname: str, path: object = None, target: object = None) -> object:
        if fullname != self.name or self.done or self.searching:
            return None
        self.searching = True
        try:
            spec = self._found(fullname, path, target)
        finally:
            self.searching = False
        if spec is not None and spec.loader is not None and hasattr(spec.loader, "exec_module"):
            exec_module = spec.loader.exec_module  # this spec's own loader (a new one per search)

            def exec_around(module: object) -> None:
                self.done = True
                self.around(lambda: exec_module(module))

            spec.loader.exec_module = exec_around
        return spec

    def _found(self, fullname: str, path: object, target: object) -> object:
        for finder in list(sys.meta_path):
            find = getattr(finder, "find_spec", None) if finder is not self else None
            spec = find(fullname, path, target) if find else None
            if spec is not None:
                return spec
        return None


#: numba's module that probes for a BLAS as it loads, and the import that probes.
BLAS_PROBE = ("numba.np.arraymath", "scipy.linalg.cython_blas")


def defer_blas_probe() -> None:
    """Have numba probe for a BLAS where its answer is first read, not as it loads its array
    functions (at a process's first compile or cache load).

    The probe imports ``scipy.linalg`` (about half a second, most of a cached env's start). numba
    reads its answer only where ``np.correlate`` or ``np.convolve`` is compiled, to choose how they
    form inner products (``np.dot`` and ``np.linalg`` check for a BLAS themselves when compiled).
    So the module loads with the probe's import failing, and the probe runs for real at the first
    such compile: what numba compiles is unchanged. Where numba's module lacks the function that
    reads the answer, the probe runs right after the module loads (numba's own order).
    """
    probing, probed = BLAS_PROBE
    if probing not in sys.modules and probed not in sys.modules:
        around_import(probing, _load_with_the_probe_deferred)


def _blas_found() -> bool:
    """numba's probe (``numba.np.linalg.ensure_blas``): is scipy's BLAS importable?"""
    try:
        import scipy.linalg.cython_blas  # noqa: F401
    except ImportError:
        return False
    return True


def _load_with_the_probe_deferred(load: Callable[[], None]) -> None:
    probing, probed = BLAS_PROBE
    if probed in sys.modules:  # imported meanwhile: the probe costs nothing
        load()
        return
    sys.modules[probed] = None  # its import raises ImportError, its parents not imported
    try:
        load()
    finally:
        if probed in sys.modules and sys.modules[probed] is None:
            del sys.modules[probed]
    module = sys.modules[probing]
    reader = getattr(module, "_get_inner_prod", None)
    if reader is None or not hasattr(module, "_HAVE_BLAS"):
        if hasattr(module, "_HAVE_BLAS"):
            module._HAVE_BLAS = _blas_found()
        return

    def read_after_probing(*args: object) -> object:
        module._get_inner_prod = reader  # once: later compiles call numba's own
        module._HAVE_BLAS = _blas_found()
        return reader(*args)

    module._get_inner_prod = read_after_probing
