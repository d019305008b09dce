"""A recording written by a process of its own (:class:`RecordingProcess`), for a process that has
not imported rerun: rerun's import (most of a second, nearly all of it Python) and the logging then
run on another core beside the simulation, instead of sharing this process's GIL.

The child is ``python -m tflsim.recording.process``. It reads length-prefixed pickled messages
(``open``, ``add``, ``close``, ``abort``) on its standard input, from the start, while it imports
the writer, and hands them to a :class:`~tflsim.recording.writer.RecordingWriter`, which writes
the file atomically (a temporary name, renamed on ``close``). It answers once, on its standard
output, the file written or the error that stopped it, and exits with :data:`CLOSED`,
:data:`FAILED` or :data:`ABORTED`. It runs in a process group of its own and ignores SIGINT,
SIGTERM and SIGHUP: a Ctrl-C of the terminal reaches the parent only, which decides (an
interrupted run aborts the recording). An end of its input before ``close`` (the parent gone)
aborts it. Aborted, nothing is left under the final name.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import queue
import signal
import struct
import subprocess
import sys
import threading
import traceback
from collections.abc import Mapping
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, BinaryIO

if TYPE_CHECKING:  # the child imports them as it unpickles, after its reader has started
    from models import Vehicle
    from paths import Path
    from tflsim.sim.result import Result

_LENGTH = struct.Struct("<Q")  # each message's length, ahead of its pickle
_BUFFERED = 32  # messages the child holds before its parent waits (memory stays flat)
#: The child's exit codes.
CLOSED, FAILED, ABORTED = 0, 1, 3


class RecordingProcess:
    """:class:`~tflsim.recording.writer.RecordingWriter`'s :meth:`add`, :meth:`close` and
    :meth:`abort`, carried out by a child process (see the module docstring).

    Args:
      path, out, vehicle, properties: as for :class:`~tflsim.recording.writer.RecordingWriter`.

    Raises (from :meth:`add` or :meth:`close`, once the child has stopped):
      RuntimeError: the child failed; the message names its error.
    """

    def __init__(
        self, path: Path, out: str | os.PathLike[str], *, vehicle: Vehicle, properties: Mapping[str, object]
    ) -> None:
        self.out = out
        # The child renders nothing: MuJoCo's import there skips its OpenGL backend.
        env = {**os.environ, "MUJOCO_GL": "disable", **_search_path_of_this_tflsim()}
        self._child = subprocess.Popen(
            [sys.executable, "-m", "tflsim.recording.process"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, process_group=0,
        )  # fmt: skip
        self._written: FilePath | None = None
        self._send(("open", path, os.fspath(out), vehicle, dict(properties)))

    def add(self, chunk: Result) -> None:
        """Send the next rows."""
        self._send(("add", chunk))

    def close(self, run: Result) -> FilePath:
        """Send the outcome, wait for the child to write and rename the file; returns its name."""
        self._send(("close", run))
        self._child.stdin.close()
        try:
            answer = self._answer()
        except BaseException:  # interrupted while the child writes: it finishes, then the file goes
            self._child.wait()
            if self._child.returncode == CLOSED:
                FilePath(self.out).unlink(missing_ok=True)
            raise
        if answer[0] != "closed":
            raise self._failure(answer)
        self._written = FilePath(answer[1])
        return self._written

    def abort(self) -> None:
        """Have the child drop its temporary file, and wait for it; nothing is left under the final
        name (after :meth:`close`, the file it wrote is removed: an interrupt that lands just after
        the close still leaves no recording of an interrupted run)."""
        if self._written is not None:
            self._written.unlink(missing_ok=True)
            return
        child = self._child
        closing = child.stdin.closed  # the close was sent: the child may finish it first
        if not child.stdin.closed:
            with contextlib.suppress(OSError):  # the child has already ended
                _write(child.stdin, ("abort",))
            with contextlib.suppress(OSError):
                child.stdin.close()
        try:
            child.wait(timeout=30)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
        finally:
            child.stdout.close()
        if closing and child.returncode == CLOSED:
            FilePath(self.out).unlink(missing_ok=True)

    def _send(self, message: tuple) -> None:
        try:
            _write(self._child.stdin, message)
        except OSError:  # the child stopped (an error, or it died): say why
            raise self._failure(self._answer()) from None

    def _answer(self) -> tuple:
        """The child's one answer (waits for it to end)."""
        try:
            answer = pickle.load(self._child.stdout)
        except (EOFError, pickle.UnpicklingError):
            answer = ("died", self._child.wait())
        self._child.wait()
        self._child.stdout.close()
        return answer

    def _failure(self, answer: tuple) -> RuntimeError:
        if answer[0] == "error":
            _, kind, message = answer
            return RuntimeError(f"writing the recording {os.fspath(self.out)} failed: {kind}: {message}")
        return RuntimeError(
            f"the process writing the recording {os.fspath(self.out)} ended without writing it ({answer}); "
            "its standard error says why"
        )


def _search_path_of_this_tflsim() -> dict[str, str]:
    """``PYTHONPATH`` for a child that imports the tflsim this process runs: its folder first,
    unless it is a site folder the child searches anyway (put ahead of the standard library, a
    site folder could shadow it)."""
    import site

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    sites = {os.path.realpath(folder) for folder in [*site.getsitepackages(), site.getusersitepackages()]}
    if os.path.realpath(root) in sites:
        return {}
    return {"PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}


def _write(stream: BinaryIO, message: tuple) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_LENGTH.pack(len(data)) + data)
    stream.flush()


def _answer_with(answers: BinaryIO, message: tuple) -> None:
    pickle.dump(message, answers)
    answers.flush()


def _read_messages(stream: BinaryIO, messages: queue.Queue) -> None:
    """Put each message's pickle in ``messages`` as it arrives; None at the end of the input."""
    try:
        while True:
            head = _read_exactly(stream, _LENGTH.size)
            data = _read_exactly(stream, _LENGTH.unpack(head)[0]) if len(head) == _LENGTH.size else b""
            if not data:
                return
            messages.put(data)
    finally:
        messages.put(None)


def _read_exactly(stream: BinaryIO, size: int) -> bytes:
    """``size`` bytes of ``stream``, or fewer at its end (a pipe's reads may return less)."""
    parts, left = [], size
    while left and (part := stream.read(left)):
        parts.append(part)
        left -= len(part)
    return b"".join(parts)


def main() -> int:
    """The child: read the messages from the start, import the writer meanwhile, then write."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    answers = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # anything printed goes to standard error
    messages: queue.Queue = queue.Queue(maxsize=_BUFFERED)
    # Raw reads: the thread may still wait on its input when this process exits.
    stream = os.fdopen(os.dup(sys.stdin.fileno()), "rb", buffering=0)
    threading.Thread(target=_read_messages, args=(stream, messages), daemon=True).start()
    writer = None
    try:
        from tflsim.recording.writer import RecordingWriter  # the import this process exists for

        while (data := messages.get()) is not None:
            kind, *args = pickle.loads(data)
            if kind == "open":
                path, out, vehicle, properties = args
                writer = RecordingWriter(path, out, vehicle=vehicle, properties=properties)
            elif kind == "add":
                writer.add(args[0])
            elif kind == "close":
                out = writer.close(args[0])
                writer = None
                _answer_with(answers, ("closed", os.fspath(out)))
                return CLOSED
            else:  # "abort"
                break
    except BaseException as error:
        if writer is not None:
            writer.abort()
        traceback.print_exc(limit=4)  # to standard error, the parent's
        _answer_with(answers, ("error", type(error).__name__, str(error)[:2000]))
        return FAILED
    if writer is not None:  # aborted, or the parent is gone
        writer.abort()
    _answer_with(answers, ("aborted",))
    return ABORTED


if __name__ == "__main__":
    code = main()
    sys.stderr.flush()
    os._exit(code)  # at once: the reader thread may still wait on its input
