"""tflsim play --web in a real headless browser, and the server reachable from this machine only.

Needs Debian's Chromium and the npm package playwright-core (``.ci/run`` installs both:
``apt-get install chromium`` and ``npm ci --prefix tests/browser``). Elsewhere the browser
test is skipped with the reason; under CI (``CI`` set) a missing browser is a failure.
"""

import json
import os
import select
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from tflsim.recording.viewer import WebViewer

BROWSER_DIR = Path(__file__).parent / "browser"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


def _browser_or_skip() -> str:
    node = shutil.which("node")
    playwright = (BROWSER_DIR / "node_modules/playwright-core").is_dir()
    missing = [
        what
        for what, ok in (
            (f"Chromium at {CHROMIUM} (apt-get install chromium)", Path(CHROMIUM).exists()),
            ("node (apt-get install nodejs)", node is not None),
            ("playwright-core (npm ci --prefix tests/browser)", playwright),
        )
        if not ok
    ]
    if missing:
        message = "BROWSER TEST NOT RUN: missing " + "; ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(message + " (CI must install them: see .ci/run)")
        pytest.skip(message)
    return node


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("web") / "car.rrd"
    command = [sys.executable, "-m", "tflsim.cli", "run", "car", "indy", "--offset", "1", "--duration", "15"]
    subprocess.run([*command, "--out", str(out)], check=True, capture_output=True)
    return out


def test_the_web_viewer_shows_the_recording_in_headless_chromium(recording, tmp_path):
    node = _browser_or_skip()
    server = subprocess.Popen(
        [sys.executable, "-m", "tflsim.cli", "play", str(recording), "--web", "--timeout", "170"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = None
        deadline = time.monotonic() + 30
        while url is None and time.monotonic() < deadline:
            # Wait for output with a timeout: a silent server must not hang the test.
            ready, _, _ = select.select([server.stdout], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                break
            line = server.stdout.readline()
            if not line:
                break
            if line.startswith("Rerun web viewer: "):
                url = line.split(": ", 1)[1].strip()
        assert url and url.startswith("http://127.0.0.1:") and "renderer=webgl" in url
        shot = tmp_path / "web-viewer.png"
        browser = subprocess.run(
            [node, str(BROWSER_DIR / "screenshot.mjs"), url, str(shot), "120"],
            capture_output=True,
            text=True,
            timeout=160,
            cwd=BROWSER_DIR,
        )
        assert browser.returncode == 0, browser.stderr[-2000:]
        report = json.loads(browser.stdout.strip().splitlines()[-1])
    finally:
        server.terminate()
        server.wait(10)
    keep = os.environ.get("TFLSIM_SCREENSHOT_DIR")
    if keep:
        shutil.copy(shot, Path(keep) / "web-viewer.png")
    assert not report["crashed"], report["messages"]
    assert report["colours"] > 200, report  # drawn views, not the blank "loading wasm" page
    image = imread(shot)[..., :3]
    height, width = image.shape[:2]
    top_view = image[int(0.1 * height) : int(0.9 * height), int(0.15 * width) : int(0.65 * width)]
    # The path is drawn in (90, 90, 90): a long dark-grey line across the top view.
    path_pixels = (np.abs(top_view - 90 / 255).max(axis=-1) < 0.06).sum()
    assert path_pixels > 1500, path_pixels
    plots = image[int(0.05 * height) : int(0.95 * height), int(0.66 * width) :]
    coloured = (plots.max(axis=-1) - plots.min(axis=-1) > 0.25).sum()  # the plots' coloured lines
    assert coloured > 1500, coloured


def _listening_addresses(port: int) -> set[str]:
    """Local IPv4/IPv6 addresses with a listening TCP socket on ``port`` (from /proc/net)."""
    found = set()
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].split(":")
            if fields[3] == "0A" and int(port_hex, 16) == port:  # 0A: LISTEN
                found.add(address if len(address) == width else "?")
    return found


def _non_loopback_ipv4() -> list[str]:
    addresses = set()
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            addresses.add(info[4][0])
    except OSError:
        pass
    try:  # the address a route to elsewhere would use (no packet is sent)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect(("192.0.2.1", 9))
            addresses.add(probe.getsockname()[0])
    except OSError:
        pass
    return sorted(a for a in addresses if not a.startswith("127."))


def test_the_server_listens_on_loopback_only(recording):
    with WebViewer(recording) as viewer:
        for port in (viewer.port, viewer.grpc_port):
            listening = _listening_addresses(port)
            assert listening == {"0100007F"}, (port, listening)  # 127.0.0.1, nothing else
            for address in _non_loopback_ipv4():
                with socket.socket() as client:
                    client.settimeout(2)
                    assert client.connect_ex((address, port)) != 0, f"reachable on {address}:{port}"
            with socket.socket() as client:
                assert client.connect_ex(("127.0.0.1", port)) == 0
