"""``tflsim reproduce``: the thesis's Chapters 3 and 4 recomputed, claim by claim."""


def __getattr__(name: str) -> object:
    """The names of the former module ``tflsim.reproduce``, now :mod:`tflsim.reproduce.items` (with a
    DeprecationWarning)."""
    if name.startswith("__"):
        raise AttributeError(name)
    from tflsim import moved_module

    return getattr(moved_module("tflsim.reproduce", "tflsim.reproduce.items"), name)
