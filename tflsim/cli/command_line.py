"""The ``tflsim`` command line. A thin layer: parsing, printing, exit codes.

Errors are one line on stderr naming the problem and the fix; the exit codes are in
:data:`EXIT_CODES`. Each command is a module of this package beside its parser (see
:data:`COMMANDS`); they are imported inside :func:`main`, where an interrupt is handled, so
Ctrl-C while they load is a quiet exit too, and each loads what its handler needs only when
that command runs.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
from collections.abc import Iterator, Sequence

from tflsim import __version__

EXIT_CODES = """exit codes:
  0    success (for run: the simulation ended ok)
  1    failed: the run ended failed (its reason is printed), or a file could not be
       written or read while working
  2    usage error, refused before any work: an unknown name, a malformed, non-finite or
       out-of-range value, an input file that is not what the command reads, or an output
       that cannot be written
  130  interrupted (Ctrl-C, SIGTERM or SIGHUP): every file is whole or absent, none is
       left half-written; bench keeps the rows that finished"""


#: The commands, in the help's order, and the module of this package holding each one's
#: ``add_parser`` and handler.
COMMANDS = {
    "run": "run",
    "play": "play",
    "bench": "bench",
    "reproduce": "reproduce",
    "list": "listing",
    "analyze": "analyze",
    "model": "model",
}

#: The commands that step or build MuJoCo models: only these load MuJoCo to take over its warnings.
PHYSICS_COMMANDS = frozenset({"run", "bench", "reproduce", "model"})


def build_parser() -> argparse.ArgumentParser:
    """The ``tflsim`` argument parser, every command's (they import the vehicle registry, for the help)."""
    parser = argparse.ArgumentParser(
        prog="tflsim",
        description=__doc__.splitlines()[0],
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"tflsim {__version__}")
    subparsers = parser.add_subparsers(dest="command")
    for module in COMMANDS.values():
        importlib.import_module(f"tflsim.cli.{module}").add_parser(subparsers)
    return parser


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGINT, SIGTERM and SIGHUP into KeyboardInterrupt meanwhile, so cleanup runs as on
    Ctrl-C (only in the main thread, where Python runs signal handlers). SIGINT is taken back from
    the package's start-up handler (:func:`tflsim._quiet_until_main`), unless it is ignored."""
    import signal
    import threading

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    names = ["SIGTERM", "SIGHUP"] + ([] if signal.getsignal(signal.SIGINT) is signal.SIG_IGN else ["SIGINT"])
    numbers = [getattr(signal, name) for name in names if hasattr(signal, name)]
    if threading.current_thread() is not threading.main_thread():
        numbers = []
    previous = {s: signal.signal(s, interrupt) for s in numbers}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _print_notices() -> None:
    """Print tflsim's notices (INFO and up: a vehicle's first use compiling, MuJoCo's warnings) on
    standard error as one line each, unless the process has configured logging itself."""
    import logging

    logger = logging.getLogger("tflsim")
    if not logger.handlers and not logging.getLogger().handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("tflsim: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tflsim`` console script; returns the exit code (see :data:`EXIT_CODES`).

    SIGTERM and SIGHUP are taken as Ctrl-C for the whole command, so every cleanup (temporary
    files, worker processes, the rows kept) runs whichever way it is stopped.
    """
    command = "run"
    _print_notices()
    try:
        with _terminate_as_interrupt():
            argv = list(sys.argv[1:] if argv is None else argv)
            if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version")):
                argv = ["run", *argv]  # no command: the default job, with any options given
            command = argv[0]
            return _dispatch(argv)
    except KeyboardInterrupt:
        # Whatever was being written is left under no final name (writes are atomic).
        print(f"tflsim {command}: interrupted; no partial file was kept", file=sys.stderr)
        return 130


def _dispatch(argv: list[str]) -> int:
    """Parse ``argv`` and run the command, mapping errors to one line and an exit code."""
    from tflsim.cli.options import UsageError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # argparse's own exit: --help or --version (0), a usage error (2)
        return stop.code if isinstance(stop.code, int) else 2
    if args.command in PHYSICS_COMMANDS:
        from tflsim.kernels.mujoco_c import route_warnings

        route_warnings()  # MuJoCo's own handler prints into stdout and writes MUJOCO_LOG.TXT here
    try:
        return args.func(args)
    except (UsageError, ValueError) as error:
        # ValueError: a value the library refuses (Python's convention), e.g. a start outside the
        # tube; tflsim's own errors for unknown names and bad parameters or paths are ValueErrors.
        print(f"tflsim: error: {error}", file=sys.stderr)
        return 2
    except (OSError, RuntimeError) as error:
        print(f"tflsim {args.command}: failed: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
