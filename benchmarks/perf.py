"""Speed against references (raw stepping, another env, the same loop at another size), measured in one run.

Prints the Markdown section recorded in BENCHMARKS.md:

    python benchmarks/perf.py > /tmp/perf.md

1. One vehicle, control at every physics step, recording on, against the raw mj_step loop.
2. Many vehicles (tflsim.runs.fleet, 2 threads) against raw stepping of the same fleet models, N = 10 .. 10,000
   (five rounds of every N, best of each), and the fleet's cost per vehicle-step across N.
3. The gymnasium env step against gymnasium's InvertedPendulum-v5 step, and the batched vector env against
   the fleet and raw stepping (ten interleaved rounds).
4. Per-step cost against the number of path waypoints (40 and 100,000).
5. `tflsim bench --quick` on 1 and 2 worker processes.
6. Memory: peak resident memory of a 1-minute and a 1-hour `tflsim run` (streamed).
7. Start-up: `tflsim run` to its first simulated step.
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import gymnasium as gym
import mujoco
import numba
import numpy as np
from common import machine

import tflsim  # noqa: F401  (registers the envs)
from controllers import make_controller
from models import PhysicsOptions, VehiclePhysics, get_vehicle
from models.fleet import Fleet, shards
from paths import get_path, spline_through
from tflsim.kernels.mujoco_c import mj_step_external, timers_off
from tflsim.recording.writer import RecordingWriter
from tflsim.runs.fleet import simulate_fleet
from tflsim.runs.simulation import InitialCondition, SimulationOptions, end_step, simulate


@numba.njit(nogil=True)
def _raw_steps(model: int, data: int, steps: int) -> None:
    for _ in range(steps):
        mj_step_external(model, data)


def raw_step_us(physics: VehiclePhysics, steps: int = 20000) -> tuple[float, float]:
    """(Python loop, compiled loop) microseconds per raw mj_step of the vehicle's own model."""
    data = physics.make_data(np.array([0.0, 0.0, 0.0, 0.0]))
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(physics.model, data)
    python = (time.perf_counter() - start) / steps * 1e6
    _raw_steps(physics.model._address, data._address, 10)
    start = time.perf_counter()
    _raw_steps(physics.model._address, data._address, steps)
    return python, (time.perf_counter() - start) / steps * 1e6


def _recorded_run_us(car, track, options: SimulationOptions) -> float:
    """Microseconds per physics step of a run with the recording streamed, as `tflsim run` does it."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        with RecordingWriter(track, f"{folder}/r.rrd", vehicle=car, properties={}) as writer:
            result = simulate(
                car, track, make_controller("tfl", car, track), options=options, on_chunk=writer.add, keep_rows=False
            )
            writer.close(result)
        total = time.perf_counter() - start
    return total / (end_step(options.duration, options.control_period) + 1) * 1e6


def one_vehicle() -> list[str]:
    """TFL at every physics step with the recording streamed as `tflsim run` does it, against raw
    mj_step: five rounds, each the raw loop then the runs, best of each (the load changes fast)."""
    car, track = get_vehicle("car"), get_path("indy")
    physics = VehiclePhysics.build(car)
    dt = PhysicsOptions().timestep
    cases = [(True, 50.0), (True, 5.0), (False, 2.0)]
    for compiled, _ in cases:  # compiles (or loads) outside the timing
        options = SimulationOptions(duration=0.01, control_period=dt, compiled=compiled)
        simulate(car, track, make_controller("tfl", car, track), options=options)
    raw = raw_c = math.inf
    loops = dict.fromkeys(cases, math.inf)
    for _ in range(5):
        python, c_loop = raw_step_us(physics)
        raw, raw_c = min(raw, python), min(raw_c, c_loop)
        for compiled, duration in cases:
            options = SimulationOptions(duration=duration, control_period=dt, compiled=compiled)
            loops[compiled, duration] = min(loops[compiled, duration], _recorded_run_us(car, track, options))
    rows = []
    for (compiled, duration), loop in loops.items():
        what = "compiled loop (the default)" if compiled else "Python loop (compiled=False)"
        rows.append(
            f"| car on indy, TFL at every 0.5 ms physics step, recording streamed, {duration:g} s, {what} | "
            f"{loop:.2f} us/step | raw mj_step {raw:.2f} us (Python loop), {raw_c:.2f} us (C loop) | "
            f"{loop / raw:.2f}x (goal 2x) |"
        )
    return rows


def _raw_models(car, sizes: list[int]) -> list[tuple[mujoco.MjModel, mujoco.MjData, int]]:
    """Fleet models of ``sizes`` cars (model, data, cars), servo targets at the drive speed."""
    models = []
    for size in sizes:
        fleet = Fleet.build(car, size, options=PhysicsOptions(actuation="joint"))
        data = mujoco.MjData(fleet.model)
        data.ctrl[fleet.servo[:, 0]] = car.v
        _raw_steps(fleet.model._address, data._address, 2)
        models.append((fleet.model, data, size))
    return models


def _raw_rate(pool: ThreadPoolExecutor, models: list, steps: int, *, timers: bool) -> float:
    """Vehicle-steps/s of ``steps`` raw steps of every model, on the pool's threads, with MuJoCo's
    timers on or off (the fleet runs without them, the vector env with them)."""
    with contextlib.nullcontext() if timers else timers_off():
        start = time.perf_counter()
        list(pool.map(lambda md: _raw_steps(md[0]._address, md[1]._address, steps), models))
        wall = time.perf_counter() - start
    return sum(size for _, _, size in models) * steps / wall


def _best_fleet_rate(car, track, starts, duration: float, threads: int, runs: int) -> tuple[float, int]:
    """(vehicle-steps/s, vehicles failed) of the fastest of ``runs`` fleet runs."""
    fleets = [
        simulate_fleet(car, track, starts, duration=duration, threads=threads, record_every=100) for _ in range(runs)
    ]
    fleet = max(fleets, key=lambda run: run.vehicle_steps_per_s)
    return fleet.vehicle_steps_per_s, fleet.status.count("failed")


def many_vehicles(threads: int = 2) -> list[str]:
    """The fleet against raw stepping of its models, N = 10 .. 10,000 cars, ~400,000 vehicle-steps
    a run (at least 100 steps: 1,000,000 at N = 10,000): five rounds, each every N's fleet run and
    raw run (best of each: this machine's load changes within seconds, and the cost across N is
    compared in the same minutes); then on one thread at N = 10 and 1,000, alternating."""
    car, track = get_vehicle("car"), get_path("indy")
    counts = (10, 100, 1000, 10_000)
    starts, steps, models = {}, {}, {}
    for count in counts:
        starts[count] = [
            InitialCondition(s=float(s), offset=0.3) for s in np.linspace(0, track.length, count, endpoint=False)
        ]
        steps[count] = max(100, 400_000 // count)
        models[count] = _raw_models(car, [len(part) for part in shards(count, threads=threads, model_size=256)])
    rates, raws, one_thread = dict.fromkeys(counts, (0.0, 0)), dict.fromkeys(counts, 0.0), {10: 0.0, 1000: 0.0}
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(5):
            for count in counts:
                duration = steps[count] * 5e-4
                rates[count] = max(rates[count], _best_fleet_rate(car, track, starts[count], duration, threads, 1))
                raws[count] = max(raws[count], _raw_rate(pool, models[count], steps[count], timers=False))
            for count in one_thread:
                rate = _best_fleet_rate(car, track, starts[count], steps[count] * 5e-4, 1, 1)[0]
                one_thread[count] = max(one_thread[count], rate)
    rows, per_thread = [], {}
    for count in counts:
        (rate, failed), raw = rates[count], raws[count]
        per_thread[count] = 1e9 / rate * threads
        rows.append(
            f"| fleet of {count} cars, TFL + projection + metrics every physics step, {threads} threads"
            f"{f', {failed} failed' if failed else ''} | {rate / 1e6:.2f} M vehicle-steps/s "
            f"({per_thread[count]:.0f} ns per vehicle-step per thread) | raw fleet stepping {raw / 1e6:.2f} M/s | "
            f"{rate / raw:.2f} of raw (goal >= 0.5, and >= 2 M/s) |"
        )
    costs = " / ".join(f"{cost:.0f}" for cost in per_thread.values())
    rows.append(
        f"| fleet cost per vehicle-step per thread at N = {' / '.join(f'{n:,}' for n in per_thread)}, "
        f"{threads} threads | {costs} ns | | {max(per_thread.values()) / min(per_thread.values()):.2f}x "
        "largest / smallest (goal: flat) |"
    )
    one = {count: 1e9 / rate for count, rate in one_thread.items()}
    rows.append(
        f"| the same on one thread at N = 10 and 1,000 | {one[10]:.0f} and {one[1000]:.0f} ns | | "
        f"{one[10] / one[1000]:.2f}x |"
    )
    return rows


def _per_step_us(env, action, steps: int) -> float:
    """Microseconds per ``env.step`` over ``steps`` steps (resetting at episode ends)."""
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / steps * 1e6


def env_step() -> list[str]:
    """The env step against InvertedPendulum-v5's, interleaved in rounds (best of 5): this machine's
    load changes within seconds, and both sides of a ratio should see the same."""
    rows = []
    try:
        pendulum = gym.make("InvertedPendulum-v5")
        pendulum.reset(seed=0)
        pendulum_action = np.zeros(1, dtype=np.float32)
    except Exception as error:  # gymnasium's MuJoCo envs missing: say so
        pendulum = None
        rows.append(f"| InvertedPendulum-v5 unavailable: {error} | | | |")
    cases = {
        "compiled step (the default), 0.5 ms: 1 physics step": {"control_period": 5e-4},
        "compiled step (the default), 1 ms: 2 physics steps": {"control_period": 1e-3},
        "Python step (compiled=False), 1 ms: 2 physics steps": {"control_period": 1e-3, "compiled": False},
    }
    singles = {}
    for name, options in cases.items():
        singles[name] = gym.make("tflsim/Car-v0", path="circle:radius=200", time_limit=1e9, **options)
        singles[name].reset(seed=0)
        _per_step_us(singles[name], np.zeros(1), 200)  # compiles (or loads) outside the timing
    best = dict.fromkeys([*cases, "pendulum"], math.inf)
    for _ in range(5):
        if pendulum is not None:
            best["pendulum"] = min(best["pendulum"], _per_step_us(pendulum, pendulum_action, 2000))
        for name, env in singles.items():
            best[name] = min(best[name], _per_step_us(env, np.zeros(1), 2000 if "compiled step" in name else 300))
    for name in cases:
        rows.append(
            f"| tflsim/Car-v0 step, {name} | {best[name]:.1f} us | InvertedPendulum-v5 {best['pendulum']:.1f} us | "
            f"{best['pendulum'] / best[name]:.2f}x as fast (goal 3x) |"
        )
    ours = best["compiled step (the default), 0.5 ms: 1 physics step"]
    car, track = get_vehicle("car"), get_path("indy")
    # The third case ends every episode after 500 steps (a time limit of 0.25 s): from the
    # 500th step on, about count / 500 sub-environments restart a step, in Python.
    for count, time_limit in ((1000, None), (10_000, None), (1000, 0.25)):
        rows.append(_vector_env_row(car, track, count, time_limit, ours))
    rows.append(_learner_row(car, 1000))
    return rows


def _learner_row(car, count: int) -> str:
    """What a learner starting out sees: the vector env of ``count`` cars at its default control
    period (0.01 s: 20 physics steps a step) under uniformly random actions, whose episodes end
    often (leaving the tube: a cold projection, then a restart); against raw stepping of models of
    its size for as many physics steps, in eight interleaved rounds (best of each, and the median
    of the rounds' ratios)."""
    envs = gym.make_vec(
        "tflsim/Car-v0", num_envs=count, vectorization_mode="vector_entry_point", path="indy", threads=2
    )
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    limit = float(envs.single_action_space.high[0])
    substeps = round(envs.unwrapped.control_period / 5e-4)
    for _ in range(100):  # compiles (or loads); the first episodes end
        envs.step(rng.uniform(-limit, limit, (count, 1)))
    raw_models = _raw_models(car, [len(part) for part in np.array_split(np.arange(count), 2)])
    steps, rates, raws, ends = 50, [], [], 0
    with ThreadPoolExecutor(2) as pool:
        for _ in range(8):
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = envs.step(rng.uniform(-limit, limit, (count, 1)))
                ends += int(np.count_nonzero(terminated | truncated))
            rates.append(steps * count / (time.perf_counter() - start))
            raws.append(_raw_rate(pool, raw_models, steps * substeps, timers=True) / substeps)
    envs.close()
    of_raw = float(np.median(np.array(rates) / np.array(raws)))
    return (
        f"| batched vector env, {count} cars (2 threads), random actions at the default 0.01 s period "
        f"({substeps} physics steps a step; {ends / (8 * steps):.1f} episode ends a step) | "
        f"{max(rates) / 1e3:.0f} k env-steps/s ({max(rates) * substeps / 1e6:.2f} M vehicle-physics-steps/s) | "
        f"raw stepping of two models of {count // 2}: {max(raws) * substeps / 1e6:.2f} M/s | "
        f"{max(rates) / max(raws):.2f} of raw (the rounds' median ratio {of_raw:.2f}) |"
    )


def _vector_env_row(car, track, count: int, time_limit: float | None, one_env_us: float) -> str:
    """The vector env of ``count`` cars on two threads at zero input against the fleet of the same
    cars and raw stepping of models of its size, in ten interleaved rounds of ~0.1 s each, best of
    each as for the fleet's rows, and the median of the rounds' ratios to raw (this machine's slow
    spells last seconds; a round's three see about the same machine); with a ``time_limit``, timed
    after the first episodes end."""
    envs = gym.make_vec(
        "tflsim/Car-v0",
        num_envs=count,
        vectorization_mode="vector_entry_point",
        path="indy",
        control_period=5e-4,
        threads=2,
        time_limit=time_limit,
    )
    envs.reset(seed=0)
    actions = np.zeros((count, 1))
    for _ in range(1 if time_limit is None else round(time_limit / 5e-4) + 1):
        envs.step(actions)  # compiles (or loads) outside the timing; the first episodes end
    steps = max(20, 200_000 // count)
    starts = [InitialCondition(s=float(s), offset=0.3) for s in np.linspace(0, track.length, count, endpoint=False)]
    raw_models = _raw_models(car, [len(part) for part in np.array_split(np.arange(count), 2)])
    rates, fleets, raws, ends = [], [], [], 0
    with ThreadPoolExecutor(2) as pool:
        for _ in range(10):
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = envs.step(actions)
                ends += int(np.count_nonzero(terminated | truncated))
            rates.append(steps * count / (time.perf_counter() - start))
            fleets.append(_best_fleet_rate(car, track, starts, steps * 5e-4, 2, 1)[0])
            raws.append(_raw_rate(pool, raw_models, steps, timers=True))
    envs.close()
    rate, fleet, raw = max(rates), max(fleets), max(raws)
    of_raw = float(np.median(np.array(rates) / np.array(raws)))
    episodes = ""
    if time_limit is not None:
        episodes = f", episodes of {round(time_limit / 5e-4)} steps ({ends / (10 * steps):.1f} restarts a step)"
    return (
        f"| batched vector env, {count} cars (a fleet, 2 threads), one physics step each{episodes} | "
        f"{rate / 1e6:.2f} M vehicle-steps/s, median {np.median(rates) / 1e6:.2f} "
        f"({rate * one_env_us / 1e6:.0f}x one env's rate) | the fleet (TFL, MuJoCo's timers off), same cars: "
        f"{fleet / 1e6:.2f} M/s; "
        f"raw stepping of two models of {count // 2}: {raw / 1e6:.2f} M/s | {rate / fleet:.2f} of the fleet's rate; "
        f"{rate / raw:.2f} of raw (the rounds' median ratio {of_raw:.2f}) (goal: >= 2 M/s and >= 0.5 of raw) |"
    )


def path_length() -> list[str]:
    """Closed-loop cost per step on the same loop sampled by 40 and by 100,000 waypoints."""
    car = get_vehicle("car")
    costs = {}
    for count in (40, 100_000):
        angle = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
        loop = spline_through(np.c_[800 * np.cos(angle), 500 * np.sin(angle)], closed=True, name=f"{count}")
        runs = [  # best of three: a run is short, not much longer than this machine's hiccups
            simulate(car, loop, make_controller("tfl", car, loop), options=SimulationOptions(duration=4.0))
            for _ in range(3)
        ]
        costs[count] = min(run.wall_time / len(run.times) for run in runs) * 1e6
    return [
        f"| closed loop on a 40-waypoint and a 100,000-waypoint path | {costs[40]:.1f} and {costs[100_000]:.1f} "
        f"us/step | | {costs[100_000] / costs[40]:.2f}x (goal <= 1.5x) |"
    ]


def bench_workers() -> list[str]:
    from tflsim.bench.matrix import default_matrix, run_matrix

    cases = default_matrix(quick=True)
    run_matrix(cases, workers=2)  # compiles (or loads) every vehicle's loop outside the timing
    walls = {}
    for workers in (1, 2):
        walls[workers] = run_matrix(cases, workers=workers).wall_s
    return [
        f"| `tflsim bench --quick` ({len(cases)} runs) on 1 and 2 workers | {walls[1]:.1f} s and {walls[2]:.1f} s | | "
        f"{walls[1] / walls[2]:.2f}x faster on 2 |"
    ]


def _peak_rss_mb(command: list[str]) -> float:
    """Peak resident memory (MB) of a child process running ``command``: its VmHWM, polled (the
    child's own, from exec on; rusage would count the pages of this process it was forked from)."""
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = 0.0
    while child.poll() is None:
        try:
            with open(f"/proc/{child.pid}/status") as status:
                for line in status:
                    if line.startswith("VmHWM:"):
                        peak = max(peak, int(line.split()[1]) / 1024)
        except OSError:
            pass
        time.sleep(0.1)
    if child.returncode != 0:
        raise RuntimeError(f"{command} failed ({child.returncode})")
    return peak


def memory() -> list[str]:
    """Peak memory of `tflsim run` (rows streamed to the recording and the metrics) for 1 minute and
    1 hour of simulated time at 1 kHz control."""
    rows = []
    peaks = {}
    with tempfile.TemporaryDirectory() as folder:
        for seconds in (60, 3600):
            out = f"{folder}/run{seconds}.rrd"
            command = [sys.executable, "-m", "tflsim.cli", "run", "car", "indy", "--duration", str(seconds)]
            start = time.perf_counter()
            peaks[seconds] = _peak_rss_mb([*command, "--control-period", "1e-3", "--out", out])
            wall = time.perf_counter() - start
            size = os.path.getsize(out) / 1e6
            rows.append(
                f"| `tflsim run car indy --duration {seconds}` at 1 kHz, recording streamed | "
                f"{peaks[seconds]:.0f} MB peak resident ({wall:.0f} s wall, {size:.0f} MB .rrd) | | |"
            )
    rows.append(f"| memory, 1 hour against 1 minute simulated | {peaks[3600] / peaks[60]:.2f}x | | goal: flat |")
    return rows


def main() -> None:
    print("## Speed against the speed issue's goals\n")
    print(f"Machine: {machine()}; one thread unless a row says otherwise.\n")
    print("| what | measured | reference (same run) | ratio |")
    print("|---|---|---|---|")
    for rows in (one_vehicle(), many_vehicles(), env_step(), path_length(), bench_workers(), memory()):
        print("\n".join(rows))


if __name__ == "__main__":
    main()
