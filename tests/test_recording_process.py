"""A recording written by a process of its own: the same file as one written in this process, and
nothing left under the final name when the run is interrupted, the child fails or its parent goes."""

from __future__ import annotations

import dataclasses
import pickle
import subprocess
import sys

import numpy as np
import pytest

from controllers import make_controller
from models import get_vehicle
from paths import get_path
from tflsim.recording import process
from tflsim.recording.process import RecordingProcess
from tflsim.recording.reader import _entities, read_recording
from tflsim.runs.recorded import run_and_record
from tflsim.runs.simulation import InitialCondition, SimulationOptions
from tflsim.sim.result import Result

CAR, INDY = get_vehicle("car"), get_path("indy")


def _run(out, *, writer_process, duration=9.0, on_progress=None):
    return run_and_record(
        CAR, INDY, make_controller("tfl", CAR, INDY), controller_name="tfl", initial=InitialCondition(offset=1.0),
        options=SimulationOptions(duration=duration), out=out, writer_process=writer_process, on_progress=on_progress,
    )  # fmt: skip


def _children(monkeypatch) -> list[RecordingProcess]:
    """The RecordingProcess objects made from now on."""
    made = []
    original = RecordingProcess.__init__

    def init(self, *args, **kwargs):
        made.append(self)
        original(self, *args, **kwargs)

    monkeypatch.setattr(RecordingProcess, "__init__", init)
    return made


def test_a_recording_written_by_its_own_process_is_the_one_written_here(tmp_path, monkeypatch):
    """More rows than a chunk of the compiled loop (16,384): several chunks cross the pipe."""
    made = _children(monkeypatch)
    there = _run(tmp_path / "there.rrd", writer_process=True)
    here = _run(tmp_path / "here.rrd", writer_process=False)
    assert len(made) == 1 and made[0]._child.returncode == process.CLOSED
    assert there.rrd == str(tmp_path / "there.rrd") and sorted(p.name for p in tmp_path.iterdir()) == [
        "here.rrd",
        "there.rrd",
    ]
    a, b = read_recording(tmp_path / "here.rrd"), read_recording(tmp_path / "there.rrd")
    assert a.properties == b.properties and len(a.result.times) > 16_384
    for field in dataclasses.fields(Result):
        x, y = getattr(a.result, field.name), getattr(b.result, field.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), field.name
        elif field.name != "wall_time":
            assert x == y, field.name
    assert {k: v for k, v in there.metrics.items() if k != "steps_per_s"} == {
        k: v for k, v in here.metrics.items() if k != "steps_per_s"
    }
    entities = [_entities(tmp_path / name) for name in ("here.rrd", "there.rrd")]
    assert entities[0].keys() == entities[1].keys()
    drawn = [name for name in entities[0] if not name.startswith("/__properties")]  # those hold the wall time
    assert len(drawn) >= 10
    for name in drawn:  # row by row: rerun's batching into chunks follows the wall clock
        rows = [[row for batch in e[name] for row in batch.drop_columns(
            [c for c in batch.column_names if "RowId" in c]).to_pylist()] for e in entities]  # fmt: skip
        assert repr(rows[0]) == repr(rows[1]), name  # repr: NaN equals NaN


def test_an_interrupted_run_leaves_nothing_and_its_writer_process_ends(tmp_path, monkeypatch):
    made = _children(monkeypatch)
    calls = []

    def interrupt(fraction: float) -> None:
        calls.append(fraction)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "run.rrd", writer_process=True, on_progress=interrupt)
    assert list(tmp_path.iterdir()) == []
    assert len(made) == 1 and made[0]._child.poll() is not None


def test_the_writer_process_error_is_raised_with_its_name_and_leaves_nothing(tmp_path):
    target = tmp_path / "a-directory.rrd"
    target.mkdir()  # the rename onto it fails in the child, at the end
    with pytest.raises(RuntimeError, match=r"writing the recording .*a-directory.rrd failed: IsADirectoryError"):
        _run(target, writer_process=True, duration=1.0)
    assert [p.name for p in tmp_path.iterdir()] == ["a-directory.rrd"] and list(target.iterdir()) == []


def test_a_writer_process_whose_parent_is_gone_leaves_nothing(tmp_path):
    """The end of its input before ``close`` (its parent killed) aborts the recording."""
    child = subprocess.Popen(
        [sys.executable, "-m", "tflsim.recording.process"], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    process._write(child.stdin, ("open", INDY, str(tmp_path / "run.rrd"), CAR, {}))
    child.stdin.close()
    assert child.wait(timeout=120) == process.ABORTED
    assert pickle.load(child.stdout) == ("aborted",)
    child.stdout.close()
    assert list(tmp_path.iterdir()) == []


def test_a_writer_process_that_fails_with_its_input_open_exits_as_failed(tmp_path):
    """Its reader thread still waits on the open input when it exits (it must not abort the process)."""
    child = subprocess.Popen(
        [sys.executable, "-m", "tflsim.recording.process"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )  # fmt: skip
    process._write(child.stdin, ("open", INDY, str(tmp_path / "missing" / "run.rrd"), CAR, {}))
    try:
        assert child.wait(timeout=120) == process.FAILED, child.stderr.read()
        kind, name, message = pickle.load(child.stdout)
        assert (kind, name) == ("error", "FileNotFoundError") and "missing" in message
    finally:
        child.stdin.close()
        child.stdout.close()
        child.stderr.close()
    assert list(tmp_path.iterdir()) == []
