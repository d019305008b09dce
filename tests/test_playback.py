"""tflsim play: the summary recomputed from a recording, the figure, the web viewer, bad files."""

import contextlib
import io
import json
import math
import socket
import urllib.request

import numpy as np
import pytest
from matplotlib.image import imread

from tflsim.cli import main
from tflsim.recording.viewer import WebViewer, port_free


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 4 s car run on a circle from 1 m off the path, recorded, with its printed summary."""
    out = tmp_path_factory.mktemp("play") / "car.rrd"
    argv = ["run", "car", "circle:radius=150", "--param", "v=20", "--offset", "1", "--duration", "4"]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main([*argv, "--control-period", "0.002", "--out", str(out), "--json"]) == 0
    return out, json.loads(printed.getvalue())


def test_summary_recomputes_the_metrics_of_the_run(recorded, capsys):
    recorded, ran = recorded
    code, out, _ = run(capsys, "play", str(recorded), "--json")
    played = json.loads(out)
    assert code == 0 and played["status"] == ran["status"] and played["vehicle"] == "car"
    for name, value in ran["metrics"].items():
        if value is None:  # not applicable (strict JSON's null) in both
            assert played["metrics"][name] is None, name
        else:
            assert played["metrics"][name] == pytest.approx(value, rel=1e-12), name
    assert played["metrics"]["e_max_m"] == pytest.approx(1.0, abs=0.02)
    code, out, _ = run(capsys, "play", str(recorded), "--summary")
    assert code == 0 and "recomputed from the recording" in out and "e_rms_m" in out


def test_plot_draws_the_trajectory_and_the_error(recorded, tmp_path, capsys):
    recorded, _ = recorded
    png = tmp_path / "run.png"
    code, out, _ = run(capsys, "play", str(recorded), "--plot", str(png))
    assert str(png) in out
    assert code == 0 and png.exists() and [p.name for p in tmp_path.iterdir()] == ["run.png"]
    image = imread(png)
    assert image.shape[0] > 400 and image.shape[1] > 800
    red = (np.abs(image[..., :3] - np.array([214, 39, 40]) / 255).sum(axis=-1) < 0.1).sum()
    blue = (np.abs(image[..., :3] - np.array([31, 119, 180]) / 255).sum(axis=-1) < 0.1).sum()
    assert red > 100 and blue > 100  # the trajectory and the error curve are drawn


@pytest.mark.parametrize(
    ("content", "message"),
    [(None, "no such file"), (b"hello", "not a readable .rrd"), (b"", "not a readable .rrd")],
)
def test_bad_files_exit_2_with_a_reason(tmp_path, capsys, content, message):
    target = tmp_path / "x.rrd"
    if content is not None:
        target.write_bytes(content)
    code, _, err = run(capsys, "play", str(target), "--summary")
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_a_truncated_recording_exits_2(recorded, tmp_path, capsys):
    recorded, _ = recorded
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(recorded.read_bytes()[: recorded.stat().st_size // 2])
    code, _, err = run(capsys, "play", str(cut), "--summary")
    assert code == 2 and ("truncated" in err or "incomplete" in err or "not a readable" in err), err


def test_web_viewer_serves_on_loopback_and_stops(recorded, capsys):
    recorded, _ = recorded
    code, out, _ = run(capsys, "play", str(recorded), "--web", "--timeout", "0.5")
    assert code == 0
    url = next(line.split(": ", 1)[1] for line in out.splitlines() if line.startswith("Rerun web viewer"))
    assert url.startswith("http://127.0.0.1:") and "renderer=webgl" in url
    port = int(url.split(":")[2].split("?")[0])
    assert port_free(port)  # the server is gone once play returns


def test_web_viewer_page_is_served_while_running(recorded):
    recorded, _ = recorded
    with WebViewer(recorded) as viewer:
        page = urllib.request.urlopen(viewer.url.split("?")[0], timeout=10).read().decode()
        assert "<html" in page.lower()
        taken = viewer.port
        with pytest.raises(Exception, match="in use"):
            WebViewer(recorded, port=taken)
    with socket.socket() as probe:
        assert probe.connect_ex(("127.0.0.1", taken)) != 0


def test_headless_play_without_options_prints_the_summary(recorded, capsys, monkeypatch):
    recorded, _ = recorded
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code, out, _ = run(capsys, "play", str(recorded))
    assert code == 0 and "no display here" in out and "e_rms_m" in out
    assert math.isfinite(float(next(line.split()[1] for line in out.splitlines() if "e_rms_m" in line)))
