"""Rerun ``.rrd`` recordings of runs in one place: the writer (:mod:`tflsim.recording.writer`),
the reader (:mod:`tflsim.recording.reader`) and their layout (:mod:`tflsim.recording.layout`)."""

from tflsim.recording.layout import APPLICATION_ID, COLUMNS, FORMAT_VERSION, PACKED, PLOTS, TIMELINE, TRANSVERSE
from tflsim.recording.reader import Recording, RecordingError, read_path_polyline, read_recording
from tflsim.recording.writer import RecordingWriter, blueprint, write_recording

__all__ = [
    "APPLICATION_ID",
    "COLUMNS",
    "FORMAT_VERSION",
    "PACKED",
    "PLOTS",
    "TIMELINE",
    "TRANSVERSE",
    "Recording",
    "RecordingError",
    "RecordingWriter",
    "blueprint",
    "read_path_polyline",
    "read_recording",
    "write_recording",
]
