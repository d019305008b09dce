"""The ``tflsim`` command line (:func:`main`, the console script's entry point)."""

from tflsim.cli.command_line import main

__all__ = ["main"]
