"""Recording a run to .rrd and reading it back: series and metrics equal the in-memory result."""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from controllers import make_controller
from models import get_vehicle
from paths import Circle
from tflsim.recording import reader, writer
from tflsim.recording.rrd import RecordingError, read_path_polyline, read_recording, write_recording
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.metrics import metrics

CAR = get_vehicle("car", v=20.0)
CIRCLE = Circle(100.0)


@pytest.fixture(scope="module")
def result():
    return simulate(
        CAR,
        CIRCLE,
        make_controller("tfl", CAR, CIRCLE),
        initial=InitialCondition(offset=0.5),
        options=SimulationOptions(backend="mujoco", duration=3.0, control_period=0.002),
    )


@pytest.fixture(scope="module")
def rrd(result, tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "run.rrd"
    return write_recording(result, CIRCLE, out, vehicle=CAR, properties={"vehicle": "car", "gains": [6, 7, 8]})


def test_record_then_read_back_equals_the_result(result, rrd):
    assert [p.name for p in rrd.parent.iterdir()] == ["run.rrd"]  # no temporary left
    recorded = read_recording(rrd)
    back = recorded.result
    for field in (
        "times",
        "errors",
        "inputs",
        "progress",
        "max_slip",
        "path_s",
        "speeds",
        "heading_errors",
        "xi",
        "states",
    ):
        assert np.array_equal(getattr(back, field), getattr(result, field), equal_nan=True), field
    assert np.array_equal(back.output_points, result.output_points)
    assert np.array_equal(back.saturated, result.saturated) and np.array_equal(back.singular, result.singular)
    assert (back.status, back.reason, back.path_closed) == (result.status, result.reason, True)
    assert recorded.properties == {"vehicle": "car", "gains": "[6, 7, 8]"}
    expected, recomputed = metrics(result), metrics(back)
    for name, value in expected.items():
        assert recomputed[name] == pytest.approx(value, rel=1e-12, nan_ok=True), name


def test_recording_holds_the_path_and_the_vehicle_outline(rrd):
    polyline = read_path_polyline(rrd)
    assert np.allclose(np.hypot(*polyline.T), 100.0, atol=1e-3)  # float32 storage
    outlines = [c for c in rr.chunk.RrdReader(str(rrd)).stream() if c.entity_path == "/world/vehicle"]
    batch = outlines[0].to_record_batch()
    first = batch.column("LineStrips3D:strips").to_pylist()[0]
    assert len(first) == 5  # chassis and four wheels
    chassis = np.array(first[0])
    assert np.all(chassis[:, 2] == 0.0)  # drawn on the ground plane
    # Started 0.5 m left of the circle at s = 0, (100, 0), heading +y: the 18 m chassis spans y in [-1.5, 16.5].
    assert chassis[:, 1].min() == pytest.approx(-1.5, abs=0.05) and chassis[:, 1].max() == pytest.approx(16.5, abs=0.05)
    assert len(batch) == pytest.approx(3.0 / 0.05 + 1, abs=1)  # pose rate 20 Hz


def test_strips_built_in_one_piece_are_what_rerun_makes_of_them():
    rng = np.random.default_rng(0)
    strips = [rng.normal(size=(k, 2)) * 100 for k in (2, 5, 1, 17)]
    ours = writer._strips(strips)
    theirs = rr.components.LineStrip3DBatch([writer._flat(s) for s in strips]).as_arrow_array()
    assert ours.type == theirs.type and ours.to_pylist() == theirs.to_pylist()
    assert rr.components.LineStrip3DBatch(ours).as_arrow_array() is ours  # taken as it is, not converted
    assert writer._strips([]).to_pylist() == []


def test_recording_passes_rerun_rrd_verify(rrd):
    rerun = Path(sys.executable).parent / "rerun"
    command = [str(rerun)] if rerun.exists() else [sys.executable, "-m", "rerun_cli"]
    check = subprocess.run([*command, "rrd", "verify", str(rrd)], capture_output=True, text=True, env=dict(os.environ))
    assert check.returncode == 0, check.stderr
    assert "verified without error" in check.stdout + check.stderr


def test_unwritable_output_leaves_nothing(result, tmp_path):
    with pytest.raises(OSError):
        write_recording(result, CIRCLE, tmp_path / "missing" / "run.rrd", vehicle=CAR, properties={})
    assert list(tmp_path.iterdir()) == []


def test_interrupted_write_leaves_no_file_under_the_final_name(result, tmp_path, monkeypatch):
    calls = []

    def interrupt(*args, **kwargs):
        calls.append(args[0])
        if len(calls) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(writer.rr, "send_columns", interrupt)
    with pytest.raises(KeyboardInterrupt):
        write_recording(result, CIRCLE, tmp_path / "run.rrd", vehicle=CAR, properties={})
    assert list(tmp_path.iterdir()) == []


def test_a_truncated_recording_is_refused(rrd, tmp_path):
    data = rrd.read_bytes()
    cuts = [int(len(data) * f) for f in np.linspace(0.02, 0.99, 25)] + [
        len(data) - k for k in (1, 2, 8, 31, 32, 33, 64)
    ]
    cut = tmp_path / "cut.rrd"
    for size in cuts:
        cut.write_bytes(data[:size])
        with pytest.raises(RecordingError, match=r"truncated|incomplete|not a readable"):
            read_recording(cut)
            pytest.fail(f"a file cut to {size} of {len(data)} bytes was read as a complete run")


def test_a_recording_of_another_format_is_refused(rrd, tmp_path, monkeypatch):
    monkeypatch.setattr(reader, "FORMAT_VERSION", 0)
    with pytest.raises(RecordingError, match="format 2, this tflsim reads format 0"):
        read_recording(rrd)


def test_non_recordings_are_clear_errors(tmp_path):
    bad = tmp_path / "bad.rrd"
    bad.write_text("not a recording")
    with pytest.raises(RecordingError, match=r"not a readable \.rrd recording"):
        read_recording(bad)
    with pytest.raises(RecordingError, match="no such file"):
        read_recording(tmp_path / "absent.rrd")
    other = tmp_path / "other.rrd"
    rec = rr.RecordingStream("someone_else")
    rec.save(str(other))
    rec.log("points", rr.Points2D([[0, 0]]))
    rec.flush()
    rec.disconnect()
    with pytest.raises(RecordingError, match="not a tflsim recording"):
        read_recording(other)


def test_a_failed_run_is_recorded_with_its_reason(tmp_path):
    unicycle = get_vehicle("unicycle", u_max=0.05)
    circle = Circle(2.0)
    failed = simulate(
        unicycle,
        circle,
        make_controller("tfl", unicycle, circle),
        initial=InitialCondition(offset=-0.2, heading_offset=-1.5),
        options=SimulationOptions(backend="ode", control_period=0.01, duration=60.0),
    )
    assert failed.status == "failed"
    back = read_recording(write_recording(failed, circle, tmp_path / "f.rrd", vehicle=unicycle, properties={})).result
    assert (back.status, back.reason) == (failed.status, failed.reason)
    assert math.isnan(metrics(back)["lap_time_s"])


def test_the_recorded_outcome_is_strict_json_and_non_finite_numbers_come_back(result, tmp_path):
    """An episode's Result has no wall time (NaN): the outcome inside the .rrd is strict JSON (null
    there), and reading it back gives NaN again, with the run's tube radius."""
    import dataclasses
    import json

    episode = dataclasses.replace(result, wall_time=math.nan)
    path = write_recording(episode, CIRCLE, tmp_path / "episode.rrd", vehicle=CAR, properties={})
    chunks = reader._entities(path)
    text = str(reader._property(chunks["/__properties/tflsim"], "result"))

    def refuse(constant: str) -> None:
        raise ValueError(f"not strict JSON: {constant}")

    assert json.loads(text, parse_constant=refuse)["wall_time"] is None
    back = read_recording(path).result
    assert math.isnan(back.wall_time) and back.tube_radius == result.tube_radius
