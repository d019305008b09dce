"""Recording a run to .rrd and reading it back: the series equal the in-memory result."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers import make_controller
from models import get_vehicle
from paths import Circle
from tflsim.recording import read_series, write_recording
from tflsim.simulation import InitialCondition, SimulationOptions, simulate


@pytest.fixture(scope="module")
def run():
    car = get_vehicle("car", v=20.0)
    circle = Circle(100.0)
    result = simulate(
        car,
        circle,
        make_controller("tfl", car, circle),
        initial=InitialCondition(offset=0.5),
        options=SimulationOptions(backend="ode", duration=3.0, control_period=0.01),
    )
    return result, circle


def test_record_then_read_back_equals_the_result(run, tmp_path):
    result, circle = run
    out = write_recording(result, circle, tmp_path / "run.rrd", properties={"vehicle": "car", "gains": [6, 7, 8]})
    assert out.exists() and [p.name for p in tmp_path.iterdir()] == ["run.rrd"]  # no temporary left
    for name, expected in (("cross_track_error_m", result.errors), ("input", result.inputs)):
        t, values = read_series(out, name)
        assert np.allclose(t, result.times, atol=1e-9)
        assert np.array_equal(values, expected)


def test_recording_passes_rerun_rrd_verify(run, tmp_path):
    result, circle = run
    out = write_recording(result, circle, tmp_path / "run.rrd", properties={"vehicle": "car"})
    rerun = Path(sys.executable).parent / "rerun"
    command = [str(rerun)] if rerun.exists() else [sys.executable, "-m", "rerun_cli"]
    env = {**os.environ, "RERUN_TELEMETRY": "false"}
    check = subprocess.run([*command, "rrd", "verify", str(out)], capture_output=True, text=True, env=env)
    assert check.returncode == 0, check.stderr
    assert "verified without error" in check.stdout + check.stderr


def test_unwritable_output_leaves_nothing(run, tmp_path):
    result, circle = run
    with pytest.raises(OSError):
        write_recording(result, circle, tmp_path / "missing" / "run.rrd", properties={})
    assert list(tmp_path.iterdir()) == []


def test_reading_a_non_recording_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.rrd"
    bad.write_text("not a recording")
    with pytest.raises(ValueError, match=r"not a readable \.rrd recording|no series"):
        read_series(bad, "input")
