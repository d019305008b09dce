"""The compiled closed loop (tflsim.kernels.closed_loop) against the Python loop it repeats, the fleet
against one-vehicle runs, and the compiled path geometry against the scalar Python one."""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import subprocess
import sys
import threading
import warnings

import mujoco
import numpy as np
import pytest

from controllers.tfl import TFLController
from models import PhysicsOptions, get_vehicle
from models.fleet import shards
from paths import get_path
from paths.compiled import distance_jet, newton, path_data, s_at
from paths.projection import newton as python_newton
from tflsim.kernels.mujoco_c import timers_off
from tflsim.runs.fleet import simulate_fleet
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.result import Result


def assert_same_run(a: Result, b: Result, *, atol: float = 1e-9) -> None:
    """Every column and the outcome equal (floats to ``atol``; NaN where the other is NaN)."""
    for field in dataclasses.fields(Result):
        if field.name == "wall_time":
            continue
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape, field.name
            if x.dtype == bool:
                assert np.array_equal(x, y), field.name
            else:
                np.testing.assert_allclose(x, y, rtol=0, atol=atol, err_msg=field.name)
        else:
            assert x == y, field.name


CASES = {
    # vehicle, path, duration (None: the path's end or a lap), start
    "car-indy-offset": ("car", "indy", 3.0, InitialCondition(offset=1.0)),
    "car-leaves-tube": ("car", "indy", 4.0, InitialCondition(offset=3.0, heading_offset=1.2)),
    "unicycle-circle-lap": ("unicycle", get_path("circle", radius=2.0), None, InitialCondition(offset=0.3)),
    "unicycle-line-end": ("unicycle", get_path("line", length=5.0), None, InitialCondition(offset=0.2)),
    "trailer-sine": ("trailer", "sine", 4.0, InitialCondition(offset=0.5)),
    "hovercraft-ontario": ("hovercraft", "ontario", 3.0, InitialCondition(offset=1.0)),
}


@pytest.mark.parametrize("actuation", ["site", "joint"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_loop_gives_the_python_loops_rows(case, actuation):
    name, path, duration, start = CASES[case]
    vehicle = get_vehicle(name)
    path = get_path(path) if isinstance(path, str) else path
    relative_degree = 3 if name == "trailer" else None
    runs = [
        simulate(
            vehicle,
            path,
            TFLController(vehicle, path, relative_degree=relative_degree),
            initial=start,
            options=SimulationOptions(duration=duration, physics=PhysicsOptions(actuation=actuation), compiled=flag),
        )
        for flag in (False, True)
    ]
    assert_same_run(*runs)
    expected = {"car-leaves-tube": "left the path's tube", "unicycle-circle-lap": "completed 1 lap(s)"}
    expected["unicycle-line-end"] = "reached the end of the path"
    assert runs[1].reason.startswith(expected.get(case, "duration reached"))


def test_site_and_joint_actuation_agree_within_the_servos_lag():
    car, track = get_vehicle("car"), get_path("indy")
    runs = {
        a: simulate(
            car,
            track,
            TFLController(car, track),
            initial=InitialCondition(offset=1.0),
            options=SimulationOptions(duration=5.0, physics=PhysicsOptions(actuation=a)),
        )
        for a in ("site", "joint")
    }
    # Two models of the same constraints, each slipping by under 0.1 % of the speed: they part by < 1 mm.
    assert np.max(np.abs(runs["site"].errors - runs["joint"].errors)) < 1e-3
    assert max(r.max_slip.max() for r in runs.values()) < 1e-3 * car.v


def test_fleet_rows_are_one_vehicle_runs_and_a_failure_stops_only_its_vehicle():
    car, track = get_vehicle("car"), get_path("indy")
    starts = [InitialCondition(s=100.0, offset=1.0), InitialCondition(offset=3.0, heading_offset=1.2)]
    starts.append(InitialCondition(s=900.0, offset=-0.5))
    fleet = simulate_fleet(car, track, starts, duration=1.5)
    assert fleet.status == ["ok", "failed", "ok"]
    for i, start in enumerate(starts):
        one = simulate(
            car,
            track,
            TFLController(car, track),
            initial=start,
            options=SimulationOptions(duration=1.5, physics=PhysicsOptions(actuation="joint"), compiled=False),
        )
        rows = len(one.times)
        assert fleet.reason[i] == one.reason
        np.testing.assert_allclose(fleet.states[:rows, i], one.states, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fleet.errors[:rows, i], one.errors, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fleet.progress[:rows, i], one.progress, rtol=0, atol=1e-9)
        assert np.allclose(fleet.e_max_m[i], np.max(np.abs(one.errors)), atol=1e-9)
        # After it stopped, a vehicle's rows repeat its last one (no input).
        assert np.all(fleet.errors[rows:, i] == one.errors[-1])
        assert np.all(np.isnan(fleet.inputs[rows - 1 :, i]))


def test_fleet_is_the_same_on_any_number_of_threads_and_rows_can_be_thinned():
    unicycle, circle = get_vehicle("unicycle"), get_path("circle")
    starts = [InitialCondition(s=10.0 * i, offset=0.1 * i) for i in range(7)]
    one = simulate_fleet(unicycle, circle, starts, duration=2.0)
    two = simulate_fleet(unicycle, circle, starts, duration=2.0, threads=3)
    thin = simulate_fleet(unicycle, circle, starts, duration=2.0, record_every=7)
    assert np.array_equal(one.states, two.states) and np.array_equal(one.e_rms_m, two.e_rms_m)
    for threads in (1, 2):  # small fleet models: 4 of 2 vehicles on one thread or two
        small = simulate_fleet(unicycle, circle, starts, duration=2.0, threads=threads, model_size=2)
        assert np.array_equal(one.states, small.states) and np.array_equal(one.e_rms_m, small.e_rms_m)
    assert np.array_equal(thin.errors, one.errors[::7][: len(thin.errors)]) or np.array_equal(
        thin.errors[:-1], one.errors[::7][: len(thin.errors) - 1]
    )
    np.testing.assert_array_equal(thin.e_rms_m, one.e_rms_m)  # metrics see every step
    assert thin.times[-1] == one.times[-1] == pytest.approx(2.0)


FREE_BODY = '<mujoco><worldbody><body><freejoint/><geom size="1"/></body></worldbody></mujoco>'


def _step_timer(model, data) -> float:
    """MuJoCo's accumulated step time of ``data`` after one more step."""
    mujoco.mj_step(model, data)
    return float(data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration)


def test_timers_are_off_inside_and_back_after_nested_and_concurrent_holders():
    model = mujoco.MjModel.from_xml_string(FREE_BODY)
    data = mujoco.MjData(model)
    assert _step_timer(model, data) > 0.0  # the mujoco package's default timer
    calls = []
    mujoco.set_mjcb_time(lambda: calls.append(1) or float(len(calls)))  # a timer of the caller's
    try:
        ticked = _step_timer(model, data)
        inside, leave = threading.Event(), threading.Event()

        def hold_until_told():
            with timers_off():
                inside.set()
                leave.wait(timeout=60)

        other = threading.Thread(target=hold_until_told)
        other.start()
        inside.wait(timeout=60)
        with timers_off(), timers_off():
            before = len(calls)
            assert _step_timer(model, data) == ticked and len(calls) == before
        assert _step_timer(model, data) == ticked  # the other thread still holds them off
        leave.set()
        other.join()
        assert _step_timer(model, data) > ticked and len(calls) > before  # the caller's timer is back
        with timers_off():
            mujoco.set_mjcb_time(None)  # the package's default, set while held: left as it is
        ticked = _step_timer(model, data)
        assert _step_timer(model, data) > ticked and mujoco.get_mjcb_time() is None
    finally:
        mujoco.set_mjcb_time(None)
    unicycle, circle = get_vehicle("unicycle"), get_path("circle")
    simulate_fleet(unicycle, circle, [InitialCondition()], duration=0.1)  # holds them off while it runs
    ticked = _step_timer(model, data)
    assert _step_timer(model, data) > ticked


def _timer_ticks_in_child(connection) -> None:
    model = mujoco.MjModel.from_xml_string(FREE_BODY)
    data = mujoco.MjData(model)
    ticked = _step_timer(model, data)
    with timers_off():
        held = _step_timer(model, data) == ticked
    connection.send((_step_timer(model, data) > ticked, held))


def test_a_child_forked_while_timers_are_held_off_starts_unheld():
    context = multiprocessing.get_context("fork")
    mine, theirs = context.Pipe()
    with timers_off(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # fork() of a multi-threaded process (3.12+)
        child = context.Process(target=_timer_ticks_in_child, args=(theirs,))
        child.start()
    got = mine.recv() if mine.poll(60) else None
    child.join(30)
    if child.exitcode is None:
        child.kill()
    assert child.exitcode == 0 and got == (True, True)


def test_fleet_models_split_the_vehicles_evenly_over_the_threads():
    assert [len(p) for p in shards(10, threads=2, model_size=256)] == [5, 5]
    assert [len(p) for p in shards(1000, threads=2, model_size=256)] == [250] * 4
    assert [len(p) for p in shards(1001, threads=2, model_size=256)] == [251, 250, 250, 250]
    assert len(shards(10_000, threads=2, model_size=256)) == 40  # a multiple of the threads
    assert [len(p) for p in shards(1, threads=4, model_size=256)] == [1]
    parts = shards(777, threads=3, model_size=100)
    assert len(parts) % 3 == 0 and np.array_equal(np.concatenate(parts), np.arange(777))
    for bad in ({"threads": 0, "model_size": 1}, {"threads": 1, "model_size": 0}, {"threads": 1.5, "model_size": 4}):
        with pytest.raises(ValueError, match=r"threads|model_size"):
            shards(10, **bad)


def test_fleet_refuses_bad_input_by_name():
    unicycle, circle = get_vehicle("unicycle"), get_path("circle")
    with pytest.raises(ValueError, match="outside its tube"):
        simulate_fleet(unicycle, circle, [InitialCondition(offset=500.0)], duration=1.0)
    with pytest.raises(ValueError, match="record_every"):
        simulate_fleet(unicycle, circle, [InitialCondition()], duration=1.0, record_every=0)
    with pytest.raises(ValueError, match="at least one"):
        simulate_fleet(unicycle, circle, [], duration=1.0)
    with pytest.raises(ValueError, match=r"GB .*record_every=\d+"):
        simulate_fleet(unicycle, circle, [InitialCondition()] * 200, duration=3600.0)


@pytest.mark.parametrize("name", ["indy", "circle", "sine", "indy-graph"])
def test_compiled_geometry_is_the_python_geometry(name):
    path = get_path(name)
    data = path_data(path)
    rng = np.random.default_rng(7)
    for _ in range(300):
        s = rng.uniform(0.0, path.length)
        u0 = float(path.u_of_s(np.array(s))[0])
        y = path.position(np.array(s)) + rng.normal(size=2) * 0.2 * min(path.tube_radius, 5.0)
        start = u0 + rng.normal() * 0.01 * path.period / len(path.breaks)
        start_seg = int(path._segment_of(np.array(start if not path.closed else start % path.period)))
        start = float(np.clip(start, path.breaks[0], path.breaks[-1])) if not path.closed else start % path.period
        expected, converged = python_newton(path, y[0], y[1], start, start_seg)
        u, seg, d, at_end, ok = newton(data, y[0], y[1], start, start_seg)
        assert (seg, at_end, ok) == (expected.segment, expected.at_end, converged)
        assert u == pytest.approx(expected.u, abs=1e-12 * path.period) and d == pytest.approx(
            expected.distance, abs=1e-12
        )
        assert s_at(data, u, seg) == pytest.approx(path.s_at(expected.u, expected.segment), abs=1e-9)
        jet = np.zeros(10)
        distance_jet(data, u, seg, d, jet)
        np.testing.assert_allclose(jet, path.jet(y, projection=expected)[0], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", ["indy", "circle", "sine", "ontario"])
def test_compiled_arc_length_finds_the_binary_searchs_interval_from_any_segment(name):
    # s_at walks from the given segment's first table interval: whatever the segment (right, a
    # neighbour, far off), it must land where the Python binary search does, exactly.
    path = get_path(name)
    data = path_data(path)
    rng = np.random.default_rng(3)
    table = path._table_u
    values = np.concatenate([table, path.breaks, rng.uniform(path.breaks[0], path.breaks[-1], 200)])
    last = len(path.breaks) - 2
    for u in values:
        u = float(min(u, path.breaks[-1]))
        right = int(path._segment_of(np.array(u)))
        for seg in {right, max(right - 1, 0), min(right + 1, last), 0, last, int(rng.integers(0, last + 1))}:
            assert s_at(data, u, seg) == path.s_at(u), (u, seg)


def test_a_path_without_compiled_geometry_is_refused_with_the_fix():
    from paths.path import Path

    class Odd(Path):
        pass

    odd = Odd.__new__(Odd)
    odd.name = "odd"
    with pytest.raises(TypeError, match=r"no compiled geometry.*simulate"):
        path_data(odd)


def test_the_generated_loop_is_cached_for_the_next_process(tmp_path):
    code = (
        "import numpy as np\n"
        "from models import PhysicsOptions, get_vehicle\n"
        "from paths import get_path\n"
        "from tflsim.kernels.drivers import CompiledRun, site_plant\n"
        "v, p = get_vehicle('unicycle'), get_path('circle')\n"
        "x0 = v.state_on_path(p.position(np.array(0.0)), 0.5 * np.pi, 0.01)\n"
        "CompiledRun(v, p, x0[None], site_plant(v, x0, PhysicsOptions()), gains=None,"
        " relative_degree=None, tolerance=1e-9, period=5e-4, substeps=1, k_end=10).compile()\n"
    )
    env = {**os.environ, "TFLSIM_CACHE_DIR": str(tmp_path), "NUMBA_DEBUG_CACHE": "1"}
    first, second = (
        subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
        for _ in range(2)
    )
    generated = list((tmp_path / "loops").glob("tflsim_loop_unicycle_*.py"))
    assert len(generated) == 1
    run_cache = f"{generated[0].stem}.run_packed-"  # the entry point (run is linked into it)
    assert any("data saved" in line and run_cache in line for line in first.splitlines())
    assert any("data loaded" in line and run_cache in line for line in second.splitlines())
    assert not any("data saved" in line and run_cache in line for line in second.splitlines())


def test_a_controller_built_for_other_parameters_runs_in_the_python_loop():
    car, track = get_vehicle("car"), get_path("indy")
    plant = get_vehicle("car", v=40.0)  # the law assumes 50 m/s; the car does 40 (a model-mismatch study)
    options = SimulationOptions(duration=3.0)
    auto = simulate(plant, track, TFLController(car, track), initial=InitialCondition(offset=1.0), options=options)
    python = simulate(
        plant, track, TFLController(car, track), initial=InitialCondition(offset=1.0),
        options=dataclasses.replace(options, compiled=False),
    )  # fmt: skip
    assert np.array_equal(auto.states, python.states) and np.array_equal(auto.inputs, python.inputs, equal_nan=True)
