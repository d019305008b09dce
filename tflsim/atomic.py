"""Writing files so that an interrupted write never leaves a partial file under the final name,
and strict JSON (no NaN or Infinity) for every JSON that tflsim writes or prints."""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``, else removed.

    The file gets the permissions a plain ``open`` would give (``mkstemp``'s 0600 would
    surprise a user).

    Raises:
      OSError: the directory does not exist or is not writable (nothing is left behind).
    """
    target = Path(path)
    fd, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:  # from here on an interrupt anywhere removes the temporary file
        os.close(fd)
        yield Path(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def interrupts_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back meanwhile and deliver the first that came when it ends, to the
    handler in force then, for a step that an interrupt must not cut in two (a third-party
    constructor an interrupt inside leaves half-made, whose finaliser then fails at exit). Python
    runs signal handlers in the main thread only: elsewhere it holds nothing."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: object) -> None:
        caught.append(signum)

    previous = {number: signal.signal(number, hold) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, signal.SIG_DFL if handler is None else handler)
        if caught:
            signal.raise_signal(caught[0])


def check_writable(target: str | os.PathLike[str], *, option: str) -> None:
    """Refuse, before any work, an output file that cannot be written; ``option`` names it in the
    message (e.g. the command-line option that gave it).

    The test is the one :func:`atomic_output` makes: a temporary file beside ``target``, created
    and removed.

    Raises:
      ValueError: ``target`` is a directory, its folder is missing, or nothing can be written there.
    """
    path = Path(target)
    if path.is_dir():
        raise ValueError(f"{option} {target} is a directory; give a file name, e.g. {option} {path / 'out'}")
    folder = path.parent
    if not folder.is_dir():
        raise ValueError(f"{option} {target}: there is no folder {folder}; create it or pick another {option}")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as error:
        raise ValueError(
            f"{option} {target}: cannot write in {folder} ({(error.strerror or str(error)).lower()}); "
            f"pick another {option}"
        ) from None
    os.close(fd)
    os.unlink(probe)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`atomic_output`."""
    with atomic_output(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return Path(path)


def json_ready(value: object) -> object:
    """``value`` with every non-finite float as None (strict JSON has no NaN or Infinity: a metric that
    does not apply is null), numpy scalars and arrays as numbers and lists, tuples as lists."""
    np = sys.modules.get("numpy")  # where numpy is not imported, no value is one of its types
    if isinstance(value, float) or (np is not None and isinstance(value, np.floating)):
        return float(value) if math.isfinite(value) else None
    if np is not None and isinstance(value, np.bool_):
        return bool(value)
    if np is not None and isinstance(value, np.integer):
        return int(value)
    if np is not None and isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def dumps_strict(value: object, *, indent: int | None = None, sort_keys: bool = False) -> str:
    """``value`` as strict JSON text (see :func:`json_ready`); any other object as its ``str``.

    Every JSON that tflsim writes or prints goes through here, so none holds ``NaN``.
    """
    return json.dumps(json_ready(value), indent=indent, sort_keys=sort_keys, allow_nan=False, default=str)


def write_json_atomic(path: str | os.PathLike[str], value: object, *, indent: int | None = 1) -> Path:
    """Write ``value`` as strict JSON (:func:`dumps_strict`) to ``path`` atomically."""
    return write_text_atomic(path, dumps_strict(value, indent=indent) + "\n")


class JsonLines:
    """An append-only file of strict JSON values, one a line, each on disk before :meth:`append`
    returns: a process killed at any point leaves every value appended before, whole.

    A line cut short by a kill during its write is not a value: :func:`read_json_lines` skips it,
    and opening the file again cuts it off before appending.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.exists():
            data = self.path.read_bytes()
            whole = data.rfind(b"\n") + 1
            if whole != len(data):
                os.truncate(self.path, whole)
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (closed by close())

    def append(self, value: object) -> None:
        """Write ``value`` as one line and flush it to disk."""
        self._file.write(dumps_strict(value) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> JsonLines:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_json_lines(path: str | os.PathLike[str]) -> list[object]:
    """The values of a :class:`JsonLines` file, without a last line cut short.

    Raises:
      OSError: the file cannot be read. ValueError: a whole line is not JSON (not such a file).
    """
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")[:-1]  # the text after the last newline is a line cut short
    return [json.loads(line) for line in lines if line]
