"""Opening a recording in the Rerun viewer: native with a display, or the web viewer on localhost.

The viewer is the ``rerun`` binary of the rerun-sdk wheel (no download at run time),
started with a private configuration directory whose usage analytics are off, and,
for the web viewer, bound to the loopback address unless the caller asks otherwise
and forced to the WebGL renderer (WebGPU crashes on software rendering).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path
from types import TracebackType

LOOPBACK = "127.0.0.1"
DEFAULT_WEB_PORT = 9090
DEFAULT_GRPC_PORT = 9876
_URL = re.compile(r"connect at (\S+)")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


class ViewerError(RuntimeError):
    """The viewer cannot be started here; the message says what to do instead."""


def has_display() -> bool:
    """Whether a native window can open (an X11 or Wayland display is set)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _rerun_command() -> list[str]:
    """The rerun-sdk wheel's own viewer binary, run directly (``python -m rerun_cli`` would put a
    wrapper process between us and the server, and stopping the wrapper leaves the server running)."""
    import rerun_cli

    binary = Path(rerun_cli.__file__).with_name("rerun.exe" if sys.platform.startswith("win") else "rerun")
    if not binary.is_file():
        raise ViewerError(f"the rerun-sdk wheel has no viewer binary at {binary}; reinstall rerun-sdk")
    return [str(binary)]


@contextlib.contextmanager
def _private_config() -> object:
    """An environment for the viewer with analytics off, in a temporary config directory."""
    with tempfile.TemporaryDirectory(prefix="tflsim-rerun-") as home:
        config = Path(home, "rerun", "analytics.json")
        config.parent.mkdir()
        config.write_text(
            json.dumps(
                {
                    "analytics_enabled": False,
                    "analytics_id": "tflsim",
                    "metadata": {},
                    "config_file_path": str(config),
                    "data_dir_path": str(Path(home, "analytics")),
                }
            )
        )
        yield {**os.environ, "XDG_CONFIG_HOME": home}


def open_native(rrd: str | os.PathLike[str]) -> int:
    """Open ``rrd`` in the native viewer and wait until it is closed; returns its exit code.

    Raises:
      ViewerError: no display here.
    """
    if not has_display():
        raise ViewerError("no display here; use --web to watch in a browser, or --summary / --plot")
    with _private_config() as env:
        return subprocess.run([*_rerun_command(), str(rrd)], env=env, check=False).returncode


def port_free(port: int, bind: str = LOOPBACK) -> bool:
    """Whether TCP ``port`` can be bound on ``bind``."""
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers do: TIME-WAIT is free
        try:
            probe.bind((bind, port))
        except OSError:
            return False
    return True


def _die_with_parent() -> None:
    """In the child (Linux): get SIGTERM when tflsim dies, so no server outlives it."""
    import ctypes
    import signal

    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class WebViewer:
    """Serve a recording to Rerun's web viewer; a context manager that stops the server on exit.

    Args:
      rrd: the recording.
      port: HTTP port of the viewer page; ``None``: 9090, or a free port if taken.
      bind: address to listen on; the loopback address unless the caller chooses another.
      startup_timeout: s to wait for the server to report its URL.

    Attributes:
      url: the viewer's URL (after :meth:`start`).
    """

    def __init__(
        self,
        rrd: str | os.PathLike[str],
        *,
        port: int | None = None,
        bind: str = LOOPBACK,
        startup_timeout: float = 30.0,
    ) -> None:
        if not Path(rrd).is_file():
            raise ViewerError(f"{rrd}: no such file")
        if port is not None and not port_free(port, bind):
            raise ViewerError(f"port {port} on {bind} is in use; pick another with --port or leave it out")
        self.rrd = Path(rrd)
        self.bind = bind
        self.port = port if port is not None else (DEFAULT_WEB_PORT if port_free(DEFAULT_WEB_PORT, bind) else 0)
        self.grpc_port = DEFAULT_GRPC_PORT if port_free(DEFAULT_GRPC_PORT, bind) else 0
        self.startup_timeout = startup_timeout
        self.url: str | None = None
        self._process: subprocess.Popen[str] | None = None
        self._config: contextlib.AbstractContextManager | None = None
        self._log: list[str] = []

    def start(self) -> str:
        """Start the server; returns the viewer URL. Raises :class:`ViewerError` if it does not come up."""
        self._config = _private_config()
        try:
            env = self._config.__enter__()
            command = [
                *_rerun_command(),
                "--web-viewer",
                "--bind",
                self.bind,
                "--web-viewer-port",
                str(self.port),
                "--port",
                str(self.grpc_port),
                "--renderer",
                "webgl",
                str(self.rrd),
            ]
            env = {**env, "BROWSER": "true"}  # the viewer must not open a browser unless asked (--open)
            self._process = subprocess.Popen(
                command,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
            )
            found = threading.Event()
            threading.Thread(target=self._drain, args=(found,), daemon=True).start()
            if not found.wait(self.startup_timeout) or self.url is None:
                tail = " | ".join(self._log[-3:])
                raise ViewerError(f"the Rerun web viewer did not start within {self.startup_timeout:g} s: {tail}")
        except BaseException:
            self.stop()  # also on Ctrl-C while starting
            raise
        return self.url

    def _drain(self, found: threading.Event) -> None:
        assert self._process is not None and self._process.stdout is not None
        for line in self._process.stdout:  # keep reading, or the server blocks on a full pipe
            line = _ANSI.sub("", line).strip()
            self._log.append(line)
            match = _URL.search(line)
            if match and self.url is None:
                self.url = match.group(1)
                self._read_ports(self.url)
                found.set()
        found.set()

    def _read_ports(self, url: str) -> None:
        """The ports actually bound (a requested 0 means 'any free one')."""
        page = urllib.parse.urlsplit(url)
        self.port = page.port or self.port
        proxy = urllib.parse.parse_qs(page.query).get("url", [""])[0]
        self.grpc_port = urllib.parse.urlsplit(proxy.replace("rerun+", "")).port or self.grpc_port

    def wait(self, timeout: float | None = None) -> None:
        """Block until the server exits, ``timeout`` s pass, or Ctrl-C."""
        assert self._process is not None
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._process.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                return
            time.sleep(0.1)

    def stop(self) -> None:
        """Stop the server (terminate, then kill after 5 s) and remove its private config."""
        if self._process is not None and self._process.poll() is None:
            self._process.terminate()  # rerun shuts its servers down on SIGTERM
            try:
                self._process.wait(5.0)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        if self._config is not None:
            self._config.__exit__(None, None, None)
            self._config = None

    def __enter__(self) -> WebViewer:
        self.start()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.stop()
