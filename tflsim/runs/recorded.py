"""One run streamed to its metrics and, if asked, to a recording, with the properties that
describe it: what ``tflsim run`` does between parsing and printing."""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from controllers import Controller
from models import Vehicle
from paths import Path
from tflsim import __version__
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.metrics import MetricsAccumulator
from tflsim.sim.result import Result

__all__ = ["RecordedRun", "run_and_record", "run_properties"]


def run_properties(
    vehicle: Vehicle,
    path: Path,
    controller: Controller,
    *,
    controller_name: str,
    initial: InitialCondition,
    options: SimulationOptions,
    tolerance: float | None = None,
) -> dict[str, object]:
    """What describes a run in its recording (and what its summary repeats): the vehicle, path
    and controller by name, the parameters, gains and options, the start and the version."""
    state = f", state {','.join(f'{v:g}' for v in initial.state)}" if initial.state else ""
    return {
        "vehicle": vehicle.name,
        "path": path.name,
        "controller": controller_name,
        "params": dict(vehicle.params),
        "gains": list(getattr(controller, "gains", ())) or "n/a",
        "input": f"{vehicle.spec.input.name} [{vehicle.spec.input.unit}]",
        "backend": options.backend,
        "control_period_s": options.control_period,
        # What tflsim play recomputes the metrics with ("default": 1 % of the tube radius).
        "convergence_tolerance_m": "default" if tolerance is None else tolerance,
        "initial": f"s {initial.s} m, offset {initial.offset} m, heading offset {initial.heading_offset} rad" + state,
        "seed": "none (a run is deterministic)",
        "tflsim": __version__,
    }


@dataclass(frozen=True)
class RecordedRun:
    """A finished run: its result (without rows), metrics, recording (None: not recorded) and properties."""

    result: Result
    metrics: dict[str, float]
    rrd: str | None
    properties: dict[str, object]

    @property
    def summary(self) -> dict[str, object]:
        """The run in one JSON-ready dict: who ran where, how it ended, its metrics and recording."""
        named = {key: self.properties[key] for key in ("vehicle", "path", "controller", "params", "backend")}
        return {
            **named,
            "status": self.result.status,
            "reason": self.result.reason,
            "metrics": self.metrics,
            "rrd": self.rrd,
        }


def run_and_record(
    vehicle: Vehicle,
    path: Path,
    controller: Controller,
    *,
    controller_name: str,
    initial: InitialCondition,
    options: SimulationOptions,
    tolerance: float | None = None,
    out: str | os.PathLike[str] | None = None,
    on_progress: Callable[[float], None] | None = None,
    writer_process: bool = False,
    on_first_compile: Callable[[], None] | None = None,
) -> RecordedRun:
    """:func:`tflsim.runs.simulation.simulate` with its rows streamed to the metrics and, given
    ``out``, to a Rerun recording there, as they are made (memory stays flat).

    Args:
      controller_name: the controller's registry name (the properties name it).
      tolerance: the cross-track error counted as converged, m (None: the path's default).
      out: the ``.rrd`` to write (None or "": no recording); it is whole or absent, whatever
        stops the run.
      on_progress: called with the fraction of the run done.
      writer_process: a process of its own writes the recording
        (:class:`tflsim.recording.process.RecordingProcess`): for one run in a process that has
        not imported rerun, whose import then runs beside the run on another core (a new
        interpreter each run, so not for runs in a loop). The file is the same either way.
      on_first_compile: as :func:`tflsim.runs.simulation.simulate`'s.
    """
    properties = run_properties(
        vehicle,
        path,
        controller,
        controller_name=controller_name,
        initial=initial,
        options=options,
        tolerance=tolerance,
    )
    accumulator = MetricsAccumulator(tolerance=tolerance)
    writer = None
    loading = None
    if out and writer_process:
        from tflsim.recording.process import RecordingProcess

        writer = RecordingProcess(path, out, vehicle=vehicle, properties=properties)
    elif out:
        # The compiled loop holds no GIL: rerun's import runs on a thread meanwhile (where it is
        # not imported yet), and the writer is made when the first rows arrive.
        loading = ThreadPoolExecutor(1, thread_name_prefix="tflsim-import")
        recording = loading.submit(importlib.import_module, "tflsim.recording.rrd")

    def opened_writer():
        """The recording's writer, made the first time it is needed (None: no recording)."""
        nonlocal writer
        if out and writer is None:
            writer = recording.result().RecordingWriter(path, out, vehicle=vehicle, properties=properties)
        return writer

    def take(chunk: Result) -> None:
        accumulator.add(chunk)
        if opened_writer() is not None:
            writer.add(chunk)

    rrd = None
    try:
        result = simulate(
            vehicle,
            path,
            controller,
            initial=initial,
            options=options,
            on_progress=on_progress,
            on_chunk=take,
            keep_rows=False,
            on_first_compile=on_first_compile,
        )
        if opened_writer() is not None:  # a run that ended before its first row is recorded too
            rrd = str(writer.close(result))
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        if loading is not None:
            loading.shutdown(wait=True)
    return RecordedRun(result, accumulator.finish(result), rrd, properties)
