"""``tflsim bench``: the controller comparison matrix, its results files and report."""

#: Where the names of the former module ``tflsim.bench`` are now, the first holding a name.
_FORMER_NAMES = ("tflsim.bench.matrix", "tflsim.bench.table", "tflsim.bench.results")


def __getattr__(name: str) -> object:
    """The names of the former module ``tflsim.bench``, now in :mod:`tflsim.bench.matrix`,
    :mod:`tflsim.bench.table` and :mod:`tflsim.bench.results` (with a DeprecationWarning)."""
    if name.startswith("__"):
        raise AttributeError(name)
    import importlib

    from tflsim import moved_module

    for new in _FORMER_NAMES:
        if hasattr(importlib.import_module(new), name):
            return getattr(moved_module("tflsim.bench", new), name)
    raise AttributeError(f"module 'tflsim.bench' has no attribute {name!r}")
