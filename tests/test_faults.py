"""Fault injection: the real command line in a child process, stopped by SIGINT or SIGTERM at
start-up, mid-run, around a recording's close and mid-matrix. Whenever it is stopped: exit code
130, no traceback, no temporary file left, every output valid or absent, a benchmark's finished
rows kept and its earlier results intact."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tflsim.atomic import read_json_lines
from tflsim.recording.rrd import read_recording

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).parent / "tflsim"
SIGNALS = [signal.SIGINT, signal.SIGTERM]


def strict_loads(text):
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def _default_sigint():
    # As at a terminal: a job started in the background inherits SIGINT ignored, and Python
    # then installs no KeyboardInterrupt handler.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Child:
    """``tflsim ARGV`` in its own process group (a terminal's Ctrl-C and ``timeout`` signal the
    group), this checkout's code, output to files (a full pipe would stall it)."""

    def __init__(self, argv, cwd, *, env=None):
        self.cwd = Path(cwd)
        self.err_path = self.cwd.parent / f"{self.cwd.name}.stderr"
        command = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "tflsim.cli"]
        environment = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
        with open(self.err_path, "w") as err:
            self.process = subprocess.Popen(
                [*command, *argv],
                cwd=cwd,
                env=environment,
                stdout=subprocess.DEVNULL,
                stderr=err,
                preexec_fn=_default_sigint,
                start_new_session=True,
            )

    @property
    def stderr(self):
        return self.err_path.read_text()

    def wait_for(self, condition, *, timeout=90.0, what="the condition"):
        deadline = time.monotonic() + timeout
        while not condition():
            if self.process.poll() is not None:
                pytest.fail(f"exited {self.process.returncode} before {what}: {self.stderr[-2000:]}")
            if time.monotonic() > deadline:
                self.process.kill()
                pytest.fail(f"no {what} within {timeout} s: {self.stderr[-2000:]}")
            time.sleep(0.01)

    def stop(self, number):
        os.killpg(self.process.pid, number)
        return self.finish()

    def finish(self, timeout=90.0):
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            raise


def assert_quiet_interrupt(child, code):
    err = child.stderr
    assert code == 130, err[-2000:]
    assert "Traceback" not in err and "interrupted" in err, err[-2000:]


def litter(folder):
    return sorted(p.name for p in Path(folder).rglob(".*.tmp"))


def temporaries(folder, name):
    return list(Path(folder).glob(f".{name}.*.tmp"))


def written(folder, name):
    """Whether a temporary of ``name`` holds bytes (one may vanish between the listing and its size:
    the writability probe's, made and removed before the run starts)."""
    for path in temporaries(folder, name):
        try:
            if path.stat().st_size > 0:
                return True
        except FileNotFoundError:
            continue
    return False


# ------------------------------------------------------------------------------------------ run
LONG_RUN = ["run", "unicycle", "circle", "--backend", "ode", "--loop", "python", "--duration", "3600"]


@pytest.mark.parametrize("number", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_modules_load_exits_quietly(tmp_path, number):
    # Python reports each import as it ends: the controllers package done means the command is
    # still loading what it runs.
    child = Child([*LONG_RUN, "--out", "big.rrd"], tmp_path, env={"PYTHONPROFILEIMPORTTIME": "1"})
    child.wait_for(lambda: "| controllers\n" in child.stderr, what="the controllers loading")
    assert_quiet_interrupt(child, child.stop(number))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("number", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_as_the_package_itself_is_loaded_exits_quietly(tmp_path, number):
    # The tflsim package imported, its command line's modules next: the signal lands before
    # main takes over or just after; either way one line and exit 130.
    if not SCRIPT.exists():
        pytest.skip("CONSOLE-SCRIPT TEST NOT RUN: no tflsim script beside this Python (pip install .)")
    child = Child([*LONG_RUN, "--out", "big.rrd"], tmp_path, env={"PYTHONPROFILEIMPORTTIME": "1"})
    child.wait_for(lambda: re.search(r"\|\s+tflsim\n", child.stderr), what="the tflsim package")
    assert_quiet_interrupt(child, child.stop(number))
    assert list(tmp_path.iterdir()) == []


def test_a_signal_before_main_takes_over_exits_quietly(tmp_path):
    """The package's start-up handler itself, with no command line after it to take over."""
    code = "import sys; sys.argv[0] = 'tflsim'; import tflsim, os, signal; os.kill(os.getpid(), signal.SIGINT)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, preexec_fn=_default_sigint)
    assert done.returncode == 130 and "Traceback" not in done.stderr, done.stderr
    assert "interrupted while starting" in done.stderr


@pytest.mark.parametrize("number", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_mid_run_leaves_no_recording_and_no_temporary(tmp_path, number):
    child = Child([*LONG_RUN, "--out", "big.rrd"], tmp_path)
    child.wait_for(lambda: written(tmp_path, "big.rrd"), what="the recording's rows")
    assert_quiet_interrupt(child, child.stop(number))
    assert list(tmp_path.iterdir()) == []  # neither big.rrd nor its temporary file


@pytest.mark.parametrize(
    ("delay", "number"),
    [(0.0, signal.SIGINT), (0.15, signal.SIGTERM), (0.3, signal.SIGINT), (0.45, signal.SIGTERM), (0.6, signal.SIGINT)],
)
def test_a_signal_around_the_recordings_close_leaves_it_whole_or_absent(tmp_path, delay, number):
    # A run of a few hundred milliseconds: from its temporary file's appearance the signal lands
    # mid-run, while the recording closes, or after the command ended; whichever, the recording is
    # whole under its name or not there, and nothing else is left.
    argv = ["run", "unicycle", "circle", "--backend", "ode", "--loop", "python", "--duration", "2"]
    child = Child([*argv, "--out", "short.rrd"], tmp_path)
    child.wait_for(lambda: temporaries(tmp_path, "short.rrd") or (tmp_path / "short.rrd").exists(), what="a file")
    time.sleep(delay)
    if child.process.poll() is None:
        os.killpg(child.process.pid, number)
    code = child.finish()
    err = child.stderr
    assert "Traceback" not in err, err
    assert litter(tmp_path) == []
    if code == 130:
        assert list(tmp_path.iterdir()) == [] and "interrupted" in err
    else:
        # Done: it exited, or the signal came while Python itself shut down (after Python
        # gives the signals back, so it ends the process as the signal does).
        assert code in (0, -number), err
        assert [p.name for p in tmp_path.iterdir()] == ["short.rrd"]
        assert read_recording(tmp_path / "short.rrd").result.status == "ok"


# ---------------------------------------------------------------------------------------- bench
def bench_argv(seeds, *more, workers=1):
    argv = ["bench", "--vehicles", "unicycle", "--paths", "circle:radius=2", "--controllers", "tfl"]
    argv += ["--scenarios", "none", "--seeds", ",".join(map(str, seeds)), "--duration", "2", "--backend", "ode"]
    return [*argv, "--workers", str(workers), "--out", "d", *more]


def journal_rows(folder):
    path = Path(folder) / "results.jsonl"
    return path.read_text().count("\n") if path.exists() else 0


def assert_valid_results(folder, *, at_least):
    data = strict_loads((Path(folder) / "results.json").read_text())
    rows = data["rows"]
    assert len(rows) >= at_least and all(r["status"] in ("ok", "failed") and "metrics" in r for r in rows)
    journal = [strict_loads(line) for line in (Path(folder) / "results.jsonl").read_text().splitlines()]
    by_case = lambda table: sorted(table, key=lambda r: r["case"])  # noqa: E731 (the journal: as they finished)
    assert by_case(journal) == by_case(rows)  # every finished row is in both
    assert litter(folder) == []
    return data


@pytest.mark.parametrize(("number", "workers"), [(signal.SIGTERM, 1), (signal.SIGINT, 2), (signal.SIGTERM, 2)])
def test_a_signal_mid_matrix_keeps_the_finished_rows(tmp_path, number, workers):
    child = Child(bench_argv(range(12), workers=workers), tmp_path)
    child.wait_for(lambda: journal_rows(tmp_path / "d") >= 2, what="two finished rows")
    assert_quiet_interrupt(child, child.stop(number))
    data = assert_valid_results(tmp_path / "d", at_least=2)
    assert data["interrupted"] and len(data["rows"]) < 12


def test_an_interrupted_resume_keeps_the_earlier_results(tmp_path):
    first = Child(bench_argv(range(3)), tmp_path)
    assert first.finish() == 0, first.stderr
    earlier = assert_valid_results(tmp_path / "d", at_least=3)["rows"]
    child = Child(bench_argv(range(12), "--resume"), tmp_path)
    child.wait_for(lambda: journal_rows(tmp_path / "d") >= 4, what="a new finished row")
    assert_quiet_interrupt(child, child.stop(signal.SIGINT))
    rows = assert_valid_results(tmp_path / "d", at_least=4)["rows"]
    assert rows[:3] == earlier  # intact, not replaced by the few rows of the interrupted run


def test_a_killed_matrix_keeps_its_rows_for_resume(tmp_path):
    # SIGKILL runs no cleanup: the journal still holds every finished row, and --resume finishes
    # the matrix from it.
    child = Child(bench_argv(range(6)), tmp_path)
    child.wait_for(lambda: journal_rows(tmp_path / "d") >= 2, what="two finished rows")
    os.killpg(child.process.pid, signal.SIGKILL)
    child.finish()
    kept = read_json_lines(tmp_path / "d" / "results.jsonl")  # a line cut short by the kill is not a row
    assert len(kept) >= 2
    again = Child(bench_argv(range(6), "--resume"), tmp_path)
    assert again.finish() == 0, again.stderr
    rows = assert_valid_results(tmp_path / "d", at_least=6)["rows"]
    assert [r["seed"] for r in rows] == sorted(r["seed"] for r in rows) == list(range(6))
    assert rows[: len(kept)] == kept


@pytest.mark.parametrize("number", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_inside_a_held_step_arrives_when_it_ends(number):
    """interrupts_held: a signal sent inside is delivered after the block (the step is whole), as the
    KeyboardInterrupt the command line handles, whatever threads the process has."""
    from tflsim.atomic import interrupts_held

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    steps = []
    try:
        with pytest.raises(KeyboardInterrupt), interrupts_held():
            os.kill(os.getpid(), number)
            time.sleep(0.05)
            steps.append("after the signal")  # still inside: the step ran to its end
        assert steps == ["after the signal"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handlers came back
        assert signal.getsignal(signal.SIGTERM) is interrupt
    finally:
        signal.signal(signal.SIGTERM, previous)
