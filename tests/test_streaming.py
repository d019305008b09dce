"""Runs streamed in chunks: the recording and the metrics equal those of the whole run kept in memory."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controllers import make_controller
from models import get_vehicle
from paths import get_path
from tflsim.recording.reader import _entities, read_recording
from tflsim.recording.writer import RecordingWriter, write_recording
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.metrics import MetricsAccumulator, metrics
from tflsim.sim.result import Result


def _rows(result: Result, rows: slice) -> Result:
    """The rows ``rows`` of ``result`` as a Result of their own."""
    fields = {}
    for field in dataclasses.fields(Result):
        value = getattr(result, field.name)
        fields[field.name] = value[rows] if isinstance(value, np.ndarray) else value
    return dataclasses.replace(result, **fields)


def _same_metrics(a: dict, b: dict) -> None:
    for name in a:
        if name != "steps_per_s":
            assert a[name] == pytest.approx(b[name], rel=1e-12, abs=1e-15, nan_ok=True), name


@pytest.mark.parametrize("tolerance", [0.05, 1e-4, 10.0])
def test_metrics_accumulated_over_any_chunks_equal_the_whole_runs(tolerance):
    car, track = get_vehicle("car"), get_path("indy")
    result = simulate(
        car, track, make_controller("tfl", car, track), initial=InitialCondition(offset=1.0),
        options=SimulationOptions(duration=3.0, control_period=1e-3),
    )  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(5):
        cuts = np.sort(rng.choice(np.arange(1, len(result.times)), size=7, replace=False))
        accumulator = MetricsAccumulator(tolerance=tolerance)
        for start, stop in zip([0, *cuts], [*cuts, len(result.times)]):
            accumulator.add(_rows(result, slice(start, stop)))
        _same_metrics(metrics(result, tolerance=tolerance), accumulator.finish(result))


def test_convergence_is_tracked_across_chunks():
    t = np.arange(6) * 0.1
    base = Result(
        times=t, states=np.zeros((6, 3)), inputs=np.zeros(6), errors=np.array([1.0, 0.01, 0.01, 0.2, 0.01, 0.01]),
        progress=t, saturated=np.zeros(6, bool), singular=np.zeros(6, bool), max_slip=np.zeros(6),
        output_points=np.zeros((6, 2)), path_s=t, speeds=np.ones(6), heading_errors=np.zeros(6),
        xi=np.zeros((6, 0)), target_progress=1.0, path_length=10 * math.pi, path_closed=False, started_on_path=False,
        status="ok", reason="", wall_time=1.0, tube_radius=5.0,
    )  # fmt: skip
    for cut in range(1, 6):  # the default tolerance: 1 % of the tube radius, 0.05 m
        accumulator = MetricsAccumulator()
        accumulator.add(_rows(base, slice(0, cut)))
        accumulator.add(_rows(base, slice(cut, 6)))
        assert accumulator.finish(base)["t_converge_s"] == pytest.approx(0.4)
        assert accumulator.finish(base)["e_max_converged_m"] == pytest.approx(0.01)
    ending_above = dataclasses.replace(base, errors=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3]))
    accumulator = MetricsAccumulator()
    accumulator.add(ending_above)
    assert math.isnan(accumulator.finish(ending_above)["t_converge_s"])


@pytest.mark.parametrize("compiled", [True, False])
def test_a_streamed_recording_reads_back_as_the_whole_run(tmp_path, compiled):
    car, track = get_vehicle("car"), get_path("indy")
    # More rows than a chunk of either loop (16,384 compiled, 4,096 Python).
    options = SimulationOptions(duration=9.0 if compiled else 2.5, compiled=compiled)
    start = InitialCondition(offset=1.0)
    whole = simulate(car, track, make_controller("tfl", car, track), initial=start, options=options)
    write_recording(whole, track, tmp_path / "whole.rrd", vehicle=car, properties={"run": 1})
    chunks, accumulator = [], MetricsAccumulator()
    with RecordingWriter(track, tmp_path / "streamed.rrd", vehicle=car, properties={"run": 1}) as writer:

        def take(chunk: Result) -> None:
            chunks.append(len(chunk.times))
            accumulator.add(chunk)
            writer.add(chunk)

        last = simulate(
            car, track, make_controller("tfl", car, track), initial=start, options=options, on_chunk=take,
            keep_rows=False,
        )  # fmt: skip
        assert not (tmp_path / "streamed.rrd").exists()  # under a temporary name until closed
        writer.close(last)
    assert len(chunks) >= 2 and sum(chunks) == len(whole.times)
    assert len(last.times) == chunks[-1]  # keep_rows=False: only the last chunk is kept
    a, b = read_recording(tmp_path / "whole.rrd").result, read_recording(tmp_path / "streamed.rrd").result
    for field in dataclasses.fields(Result):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_allclose(x.astype(float), y.astype(float), rtol=0, atol=1e-12, err_msg=field.name)
        elif field.name != "wall_time":
            assert x == y, field.name
    _same_metrics(metrics(whole), accumulator.finish(last))
    trails = {name: batches for name, batches in _entities(tmp_path / "whole.rrd").items() if "trail" in name}
    streamed = {name: b for name, b in _entities(tmp_path / "streamed.rrd").items() if "trail" in name}
    assert trails.keys() == streamed.keys() and len(trails) >= 1
    for name in trails:
        strips = [[s for batch in batches for s in batch.column("LineStrips3D:strips").to_pylist()]
                  for batches in (trails[name], streamed[name])]  # fmt: skip
        assert strips[0] == strips[1], name


def test_an_aborted_streamed_recording_leaves_nothing(tmp_path):
    car, track = get_vehicle("car"), get_path("indy")
    with pytest.raises(KeyboardInterrupt), RecordingWriter(track, tmp_path / "r.rrd", vehicle=car, properties={}) as w:

        def interrupt(chunk: Result) -> None:
            w.add(chunk)
            raise KeyboardInterrupt

        simulate(
            car, track, make_controller("tfl", car, track),
            options=SimulationOptions(duration=3.0, compiled=False), on_chunk=interrupt,
        )  # fmt: skip
    assert list(tmp_path.iterdir()) == []
