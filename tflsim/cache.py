"""The user's cache of derived things: fitted paths, TFL laws, generated kernels.

Deriving them (a spline fit in scipy, a law in sympy, a kernel in numba) costs more than a short
run, so each is kept on disk and a later process reads it instead. Every entry is content
addressed: its name holds a digest of everything that determines it (its inputs, the source of the
code that derives it and the versions of the libraries involved), so a change of any of them gives
a new entry and a stale one is never read. Entries are written atomically (a process stopped
while writing leaves none); one that cannot be read is derived again.

The folder is ``$TFLSIM_CACHE_DIR``, else ``$XDG_CACHE_HOME/tflsim``, else ``~/.cache/tflsim``,
else (not writable) a temporary folder; deleting it is always safe.
"""

from __future__ import annotations

import builtins
import contextlib
import functools
import hashlib
import importlib
import importlib.util
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

from tflsim.atomic import write_json_atomic


def cache_folder(kind: str) -> Path:
    """The folder holding entries of ``kind`` (``"loops"``, ``"laws"``, ``"fits"``), created if needed."""
    folder = _kept_folder(kind)
    return folder if _writable(folder) else Path(tempfile.mkdtemp(prefix=f"tflsim-{kind}-"))


def cache_is_kept(kind: str) -> bool:
    """Whether entries of ``kind`` outlive this process (else :func:`cache_folder` gives each
    process a temporary folder of its own)."""
    return _writable(_kept_folder(kind))


def _kept_folder(kind: str) -> Path:
    base = os.environ.get("TFLSIM_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "tflsim"
    )
    return Path(base) / kind


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists (made here if need be) and takes a new file."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError:
        return False
    return True


def digest(*parts: str | bytes) -> str:
    """A short hex digest (16 characters) of ``parts`` in order, each delimited."""
    h = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else part
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:16]


def sources(*modules: ModuleType | str | os.PathLike[str]) -> str:
    """The source text of ``modules`` (module objects, dotted module names, which are found but
    not imported, or file paths), for a digest: an entry derived by code that has changed since
    is not read."""
    texts = []
    for module in modules:
        if isinstance(module, ModuleType):
            file = module.__file__
        elif isinstance(module, str):
            file = importlib.util.find_spec(module).origin
        else:
            file = module
        texts.append(Path(file).read_text(encoding="utf-8"))
    return "\0".join(texts)


def versions(*distributions: str) -> str:
    """The installed versions of ``distributions`` and of Python, for a digest (read from the
    packages' metadata, so the libraries themselves are not imported)."""
    found = [f"{name}={metadata.version(name)}" for name in distributions]
    return " ".join([f"python={sys.version_info[:3]}", *found])


def kept_function(
    kind: str, key: str | None, derive: Callable[[], tuple[Callable[..., Any], dict]], *, modules: str
) -> tuple[Callable[..., Any], dict]:
    """A generated Python function (sympy's ``lambdify`` over ``modules``, ``"math"`` or
    ``"numpy"``) and facts about it, read from the cache or derived by ``derive`` and kept.

    The entry holds the function's source and the global names it reads; executing that source
    over the same names builds the same code, so it computes the same numbers, bit for bit. A
    function reading a name that is not of ``modules`` or a builtin is not kept (derived each
    time), nor is any with ``key`` None.

    Args:
      kind: the cache folder (see :func:`cache_folder`). key: the entry's digest of everything
        the derivation reads. derive: ``() -> (function, facts)``, facts plain JSON values.
    """
    entry = None if key is None else cache_folder(kind) / f"{key}.json"
    if entry is not None:
        try:
            kept = json.loads(entry.read_text(encoding="utf-8"))
            namespace = _namespace(kept["names"], kept["modules"])
            exec(compile(kept["source"], f"<tflsim cache: {entry.name}>", "exec"), namespace)
            return namespace[kept["function"]], kept["facts"]
        except (OSError, ValueError, KeyError, TypeError, AttributeError, SyntaxError):
            pass  # not kept yet, or unreadable: derived again
    function, facts = derive()
    code = function.__code__
    names = [name for name in code.co_names if name in function.__globals__]
    # Its source alone rebuilds it only if all it reads besides its arguments are these globals:
    # no closure, no defaults, no inner functions (whose names would not be listed here).
    plain = function.__closure__ is None and not function.__defaults__ and not function.__kwdefaults__
    plain = plain and not any(isinstance(c, type(code)) for c in code.co_consts)
    try:
        same = plain and all(value is function.__globals__[n] for n, value in _namespace(names, modules).items())
    except AttributeError:
        same = False
    if entry is not None and same:
        import inspect

        kept = {
            "function": function.__name__,
            "modules": modules,
            "names": names,
            "source": inspect.getsource(function),
            "facts": facts,
        }
        with contextlib.suppress(OSError):
            write_json_atomic(entry, kept)
    return function, facts


def _namespace(names: list[str], modules: str) -> dict[str, Any]:
    """Each of ``names`` from the module ``modules`` (``math`` or ``numpy``), else a builtin.

    Raises:
      AttributeError: a name that is in neither.
    """
    module = importlib.import_module({"math": "math", "numpy": "numpy"}[modules])
    return {name: getattr(module, name) if hasattr(module, name) else getattr(builtins, name) for name in names}


def lock_numba_cache() -> None:
    """Make numba's cache safe for processes that compile at once (numba/numba#10128).

    numba saves an entry by reading its function's index, choosing a data file the index does
    not name, and writing both, unlocked: two processes adding different signatures of one
    function at once can both choose the same data file, so that one signature's key names the
    other's machine code. That happens when ``tflsim run`` compiles the env step beside the loop,
    or test or bench workers compile on an empty cache. Here each save holds an exclusive lock on
    a file in the index's folder and each load a shared one. Where ``fcntl`` is missing (Windows),
    numba's own behaviour stays.
    """
    try:
        import fcntl
    except ImportError:
        return
    from numba.core import caching

    index = getattr(caching, "IndexDataCacheFile", None)  # numba's private class, 0.60 to 0.68
    if index is None or getattr(index, "_tflsim_locked", False):
        return

    def locked(method: Callable, mode: int) -> Callable:
        @functools.wraps(method)
        def under_lock(self, *args: Any) -> Any:
            with _folder_lock(getattr(self, "_cache_path", None), mode, fcntl):
                return method(self, *args)

        return under_lock

    index.save = locked(index.save, fcntl.LOCK_EX)
    index.load = locked(index.load, fcntl.LOCK_SH)
    index._tflsim_locked = True


@contextlib.contextmanager
def _folder_lock(folder: str | None, mode: int, fcntl: ModuleType) -> Iterator[None]:
    """Inside: ``folder``'s lock file held in ``mode`` (none where the file cannot be opened:
    a folder not made yet holds no entry to guard)."""
    try:
        handle = open(os.path.join(folder, ".tflsim-lock"), "a")  # noqa: SIM115 (held across the yield)
    except (OSError, TypeError):
        yield
        return
    with handle:
        fcntl.flock(handle, mode)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
