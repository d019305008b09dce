"""Fixed costs: the whole-process wall time of the commands a user types, beside the bare
``python -c "import mujoco"`` floor measured in the same run.

Each figure is the median of ``--repeats`` runs after one warm-up run (warm caches, Python's
bytecode cache among them: :func:`user_environment`). With
``--baseline PYTHON`` (the Python of another install of tflsim, e.g. an older checkout's venv)
each command also runs with that install, alternating with this one run by run, and the table
gives both medians and their ratio. ``--fresh RUNS`` also times the first use on an empty cache
(the car's loop and env step compiled) RUNS times with each install, and its CPU time.

    python benchmarks/startup.py [--repeats 7] [--baseline ../old/.venv/bin/python] [--fresh 3] [--only TEXT]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import machine

MAKE_AND_RESET = "import gymnasium, tflsim; env = gymnasium.make('tflsim/Car-v0'); env.reset(seed=0)"
ENV_STEP = MAKE_AND_RESET + "; env.step(env.action_space.sample())"

SHORT_RUN = ["run", "car", "indy", "--duration", "0.01", "--out", ""]
COMPILED_RUN = ["run", "car", "indy", "--duration", "10", "--out", ""]

#: (what, goal in s or None, command template: "{python}" and "{tflsim}" are the install's own)
COMMANDS = [
    ('floor: `python -c "import mujoco"`', None, ["{python}", "-c", "import mujoco"]),
    ("`tflsim --help`", 0.3, ["{tflsim}", "--help"]),
    ("`tflsim list`", 0.3, ["{tflsim}", "list"]),
    ("`import tflsim`", 0.3, ["{python}", "-c", "import tflsim"]),
    ("`gymnasium.make('tflsim/Car-v0')`, `reset()`", 1.0, ["{python}", "-c", MAKE_AND_RESET]),
    ("`tflsim run car indy --duration 0.01 --out ''`", 0.8, ["{tflsim}", *SHORT_RUN]),
    ("`tflsim run car indy --duration 10 --out ''` (compiled)", None, ["{tflsim}", *COMPILED_RUN]),
    ("`tflsim` (the default job: a lap of indy, recorded)", 2.0, ["{tflsim}"]),
]  # fmt: skip


def command_for(template: list[str], python: str) -> list[str]:
    """``template`` for the install whose interpreter is ``python`` (its console script beside it)."""
    tflsim = str(Path(python).parent / "tflsim")
    return [part.format(python=python, tflsim=tflsim) for part in template]


def user_environment(**variables: str) -> dict[str, str]:
    """This process's environment with ``variables``, and Python's bytecode cache on: an installed
    package has its bytecode (pip compiles it), which an editable install under
    ``PYTHONDONTWRITEBYTECODE`` would never keep, compiling tflsim's modules at every start."""
    return {**{k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}, **variables}


def timed(command: list[str], *, cwd: str, env: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds of ``command`` (it must succeed) in ``env`` (None: :func:`user_environment`):
    from start to exit, and the user and system time of its processes, the ones it started and
    waited for included."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env or user_environment(), capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return elapsed, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def warm_table(pythons: list[str], repeats: int, cwd: str, only: list[str]) -> list[str]:
    """One row a command (those whose label holds one of ``only``, if given): the median wall
    time with each install, alternating run by run."""
    rows = []
    for what, goal, template in COMMANDS:
        if only and not any(text in what for text in only):
            continue
        commands = [command_for(template, python) for python in pythons]
        for command in commands:
            timed(command, cwd=cwd)  # warm-up: caches, page cache
        times = [[] for _ in commands]
        for _ in range(repeats):
            for i, command in enumerate(commands):
                times[i].append(timed(command, cwd=cwd)[0])
        medians = [statistics.median(t) for t in times]
        spread = ", ".join(f"{min(t):.2f}-{max(t):.2f}" for t in times)
        cells = [f"{m:.2f} s" for m in medians]
        ratio = f"{medians[-1] / medians[0]:.2f}" if len(medians) == 2 else ""
        target = "" if goal is None else f"< {goal:g} s"
        status = "" if goal is None else ("met" if medians[0] < goal else "not met")
        rows.append(f"| {what} | {' | '.join(cells)} | {spread} | {ratio} | {target} | {status} |")
    return rows


def fresh_rows(pythons: list[str], runs: int) -> list[str]:
    """The first use on an empty cache (tflsim's and numba's), ``runs`` times with each install,
    alternating: the default job, then the env's first step; their wall times, and the CPU time
    of both (the processes they start included)."""
    times = {python: {"job": [], "env": [], "both": [], "cpu": []} for python in pythons}
    for _ in range(runs):
        for python in pythons:
            with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
                env = user_environment(TFLSIM_CACHE_DIR=cache, NUMBA_CACHE_DIR=os.path.join(cache, "numba"))
                job, job_cpu = timed(command_for(["{tflsim}"], python), cwd=work, env=env)
                step, step_cpu = timed([python, "-c", ENV_STEP], cwd=work, env=env)
            for key, value in (("job", job), ("env", step), ("both", job + step), ("cpu", job_cpu + step_cpu)):
                times[python][key].append(value)
    labels = {
        "job": "the default job, first use on an empty cache",
        "env": "then `make`, `reset()`, one `step()` of the env, first use",
        "both": "both",
        "cpu": "CPU time of both (every process)",
    }
    rows = []
    for key, what in labels.items():
        cells = [", ".join(f"{t:.1f}" for t in times[python][key]) + " s" for python in pythons]
        medians = [statistics.median(times[python][key]) for python in pythons]
        ratio = f"{medians[-1] / medians[0]:.2f}" if len(pythons) == 2 else ""
        goal = "< 30 s" if key == "both" else ""
        status = ("met" if medians[0] < 30 else "not met") if key == "both" else ""
        rows.append(f"| {what} | {' | '.join(cells)} | {ratio} | {goal} | {status} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--baseline", help="the Python of another tflsim install, timed beside this one")
    parser.add_argument(
        "--fresh", type=int, default=0, metavar="RUNS", help="also time the first use on an empty cache, RUNS times"
    )
    parser.add_argument("--only", action="append", default=[], help="the commands whose label holds this text")
    args = parser.parse_args()
    pythons = [sys.executable, *([args.baseline] if args.baseline else [])]
    print("## Fixed costs\n")
    print(f"Machine: {machine()}; median of {args.repeats} runs after a warm-up, whole process.\n")
    with tempfile.TemporaryDirectory() as work:  # the default job writes its recording here
        header = "this tree" + (" | baseline" if args.baseline else "")
        print(f"| command | {header} | range (s) | {'baseline / this' if args.baseline else ''} | goal | |")
        print("|---|---|" + ("---|" if args.baseline else "") + "---|---|---|---|")
        print("\n".join(warm_table(pythons, args.repeats, work, args.only)))
    if args.fresh:
        print()
        ratio = "baseline / this" if args.baseline else ""
        print(f"| first use ({args.fresh} runs each) | {header} | {ratio} | goal | |")
        print("|---|---|" + ("---|" if args.baseline else "") + "---|---|---|")
        print("\n".join(fresh_rows(pythons, args.fresh)))


if __name__ == "__main__":
    main()
