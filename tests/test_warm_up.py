"""The env step compiled beside a vehicle's first ``tflsim run`` (tflsim.envs.warm_up)."""

from __future__ import annotations

import contextlib
import logging
import os
import subprocess
import sys
import sysconfig
import time
import types
from pathlib import Path

import pytest

from tflsim.envs import warm_up
from tflsim.envs.warm_up import EnvStepWarmUp
from tflsim.kernels.source import compiling


def test_only_a_first_compile_calls_on_first_compile(tmp_path):
    module = types.SimpleNamespace(__file__=str(tmp_path / "tflsim_loop_car_0.py"), __name__="tflsim_loop_car_0")
    calls = []
    with compiling(module, "run_packed", what="it", on_first_compile=lambda: calls.append(1)):
        pass
    assert calls == [1]
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "tflsim_loop_car_0.run_packed-12.py311.nbi").write_bytes(b"")
    with compiling(module, "run_packed", what="it", on_first_compile=lambda: calls.append(2)):
        pass
    assert calls == [1]


@pytest.mark.parametrize(("vehicle", "cores"), [("car", 1), ("boat", 2)])
def test_no_second_process_on_one_core_nor_for_an_unregistered_vehicle(vehicle, cores, monkeypatch):
    monkeypatch.setattr(warm_up, "usable_cores", lambda: cores)
    with EnvStepWarmUp(vehicle) as warming:
        warming.start()
        assert warming.child is None


def test_no_second_process_where_each_process_would_cache_into_a_folder_of_its_own(tmp_path, monkeypatch):
    blocked = tmp_path / "a file, not a folder"
    blocked.write_text("")
    monkeypatch.setenv("TFLSIM_CACHE_DIR", str(blocked))  # not writable: each process a temporary folder
    monkeypatch.setattr(warm_up, "usable_cores", lambda: 2)
    with EnvStepWarmUp("car") as warming:
        warming.start()
        assert warming.child is None


def test_the_child_imports_tflsims_packages_not_the_working_folders(tmp_path):
    """A user's folder may hold a module named as one of tflsim's packages (paths, models)."""
    (tmp_path / "paths.py").write_text("raise ImportError('the working folder shadows tflsim')\n")
    command = [*EnvStepWarmUp("boat").command()]  # a vehicle that is not registered: the child stops at once
    child = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert child.returncode != 0
    assert "unknown vehicle 'boat'" in child.stderr and "shadows" not in child.stderr, child.stderr[-2000:]


def test_a_failed_warm_up_is_logged_not_raised(monkeypatch, caplog):
    monkeypatch.setattr(warm_up, "usable_cores", lambda: 2)
    failing = [sys.executable, "-c", "import sys; sys.exit('no env step here')"]
    monkeypatch.setattr(EnvStepWarmUp, "command", lambda self: failing)
    with caplog.at_level(logging.INFO, logger="tflsim.kernels"), EnvStepWarmUp("car") as warming:
        warming.start()
        warming.start()  # once
    said = [record.getMessage() for record in caplog.records]
    assert said[0] == "the car's env step compiles meanwhile, in a second process"
    assert said[-1].startswith("the car's env step did not compile beside the loop (no env step here)")
    assert [r.levelno for r in caplog.records].count(logging.WARNING) == 1


def test_a_warm_up_that_cannot_start_is_logged_and_the_run_goes_on(monkeypatch, caplog):
    monkeypatch.setattr(warm_up, "usable_cores", lambda: 2)
    monkeypatch.setattr(EnvStepWarmUp, "command", lambda self: ["/nonexistent/python"])
    with caplog.at_level(logging.INFO, logger="tflsim.kernels"), EnvStepWarmUp("car") as warming:
        warming.start()
        assert warming.child is None
    said = [record.getMessage() for record in caplog.records]
    assert len(said) == 1 and said[0].startswith("could not start the car's env step compile beside the loop")


def test_a_command_that_fails_stops_its_warm_up(monkeypatch):
    monkeypatch.setattr(warm_up, "usable_cores", lambda: 2)
    monkeypatch.setattr(EnvStepWarmUp, "command", lambda self: [sys.executable, "-c", "import time; time.sleep(60)"])
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt), EnvStepWarmUp("car") as warming:
        warming.start()
        child = warming.child
        raise KeyboardInterrupt
    assert child.returncode is not None and time.perf_counter() - start < 30


@pytest.mark.skipif(warm_up.usable_cores() < 2, reason="one core: the warm-up needs a spare one")
def test_a_first_run_leaves_the_env_step_compiled(tmp_path):
    """On a fresh cache, the first compiled run of the unicycle compiles its env step in a second
    process: the env's first use then compiles nothing."""
    script = Path(sysconfig.get_path("scripts")) / "tflsim"
    env = {**os.environ, "TFLSIM_CACHE_DIR": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    argv = ["run", "unicycle", "circle:radius=5", "--duration", "1", "--loop", "compiled", "--out", ""]
    command = [str(script)] if script.exists() else [sys.executable, "-m", "tflsim.cli"]
    run = subprocess.run([*command, *argv], capture_output=True, text=True, env=env, timeout=900)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "the unicycle's env step compiles meanwhile, in a second process" in run.stderr
    first_use = (
        "import logging, numpy as np\n"
        "logging.basicConfig(level=logging.INFO, format='%(name)s: %(message)s')\n"
        "from tflsim.envs.env import PathFollowingEnv\n"
        "env = PathFollowingEnv(vehicle='unicycle')\n"
        "env.reset(seed=0)\n"
        "env.step(np.zeros(1, np.float32))\n"
    )
    env_use = subprocess.run([sys.executable, "-c", first_use], capture_output=True, text=True, env=env, timeout=900)
    assert env_use.returncode == 0, env_use.stderr[-2000:]
    assert "compiling" not in env_use.stderr, env_use.stderr[-2000:]


def test_two_saves_of_one_functions_signatures_at_once_keep_both(tmp_path, monkeypatch):
    """numba saves a cache entry by reading the index, choosing a data file it does not name and
    writing both (numba/numba#10128): two processes saving at once chose the same file, and one
    signature's key named the other's code. Under tflsim's lock (paths.compiled applies it) the
    second save waits for the first."""
    import threading

    from numba.core import caching

    import paths.compiled  # noqa: F401

    both_read = threading.Barrier(2)
    load_index = caching.IndexDataCacheFile._load_index

    def load_index_then_meet(self):
        overloads = load_index(self)
        with contextlib.suppress(threading.BrokenBarrierError):  # unlocked, both read the empty index here
            both_read.wait(timeout=1.0)
        return overloads

    monkeypatch.setattr(caching.IndexDataCacheFile, "_load_index", load_index_then_meet)
    saves = [
        threading.Thread(target=caching.IndexDataCacheFile(str(tmp_path), "probe.f-1.py311", "stamp").save, args=entry)
        for entry in (("signature a", b"code a"), ("signature b", b"code b"))
    ]
    for save in saves:
        save.start()
    for save in saves:
        save.join()
    monkeypatch.undo()
    reader = caching.IndexDataCacheFile(str(tmp_path), "probe.f-1.py311", "stamp")
    assert (reader.load("signature a"), reader.load("signature b")) == (b"code a", b"code b")
