"""Running code around another package's import, whenever that import happens.

tflsim uses it so that a package it would otherwise import early can be imported late, by
whoever needs it: the envs are registered when gymnasium's own import finishes, and the command
line's process skips numba's BLAS probe (see :mod:`tflsim.cli.console`). Imports only the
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
