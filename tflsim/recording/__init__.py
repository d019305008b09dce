"""Rerun ``.rrd`` recordings: writing and reading them back, playback, the viewer, vehicle outlines."""


def __getattr__(name: str) -> object:
    """The names of the former module ``tflsim.recording``, now :mod:`tflsim.recording.rrd` (with a
    DeprecationWarning)."""
    if name.startswith("__"):
        raise AttributeError(name)
    import importlib
    import importlib.util

    # ``from tflsim.recording import writer`` asks for a submodule not yet imported: no warning.
    if importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    from tflsim import moved_module

    return getattr(moved_module("tflsim.recording", "tflsim.recording.rrd"), name)
