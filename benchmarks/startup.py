"""Fixed costs: the whole-process wall time of the commands a user types, beside the bare
``python -c "import mujoco"`` floor measured in the same run.

Each figure is the median of ``--repeats`` runs after one warm-up run (warm caches). With
``--baseline PYTHON`` (the Python of another install of tflsim, e.g. an older checkout's venv)
each command also runs with that install, alternating with this one run by run, and the table
gives both medians and their ratio. ``--fresh`` also times the first use on an empty cache (each
vehicle's loop and env step compiled) once.

    python benchmarks/startup.py [--repeats 7] [--baseline ../old/.venv/bin/python] [--fresh] [--only TEXT]
"""

from __future__ import annotations

import argparse
import os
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


def wall_time(command: list[str], *, cwd: str, env: dict[str, str] | None = None) -> float:
    """Seconds from start to exit of ``command`` (it must succeed)."""
    start = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return elapsed


def warm_table(pythons: list[str], repeats: int, cwd: str, only: list[str]) -> list[str]:
    """One row a command (those whose label holds one of ``only``, if given): the median wall
    time with each install, alternating run by run."""
    rows = []
    for what, goal, template in COMMANDS:
        if only and not any(text in what for text in only):
            continue
        commands = [command_for(template, python) for python in pythons]
        for command in commands:
            wall_time(command, cwd=cwd)  # warm-up: caches, page cache
        times = [[] for _ in commands]
        for _ in range(repeats):
            for i, command in enumerate(commands):
                times[i].append(wall_time(command, cwd=cwd))
        medians = [statistics.median(t) for t in times]
        spread = ", ".join(f"{min(t):.2f}-{max(t):.2f}" for t in times)
        cells = [f"{m:.2f} s" for m in medians]
        ratio = f"{medians[-1] / medians[0]:.2f}" if len(medians) == 2 else ""
        target = "" if goal is None else f"< {goal:g} s"
        status = "" if goal is None else ("met" if medians[0] < goal else "not met")
        rows.append(f"| {what} | {' | '.join(cells)} | {spread} | {ratio} | {target} | {status} |")
    return rows


def fresh_rows(python: str) -> list[str]:
    """The first use on an empty cache (tflsim's and numba's): the default job, then the env's first step."""
    rows = []
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
        env = {**os.environ, "TFLSIM_CACHE_DIR": cache, "NUMBA_CACHE_DIR": os.path.join(cache, "numba")}
        job = wall_time(command_for(["{tflsim}"], python), cwd=work, env=env)
        step = wall_time([python, "-c", ENV_STEP], cwd=work, env=env)
        rows.append(f"| the default job, first use on an empty cache | {job:.1f} s | | | | |")
        rows.append(f"| then `make`, `reset()`, one `step()` of the env, first use | {step:.1f} s | | | | |")
        status = "met" if job + step < 30 else "not met"
        rows.append(f"| both | {job + step:.1f} s | | | < 30 s | {status} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--baseline", help="the Python of another tflsim install, timed beside this one")
    parser.add_argument("--fresh", action="store_true", help="also time the first use on an empty cache")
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
        print("| first use | this tree | | | goal | |")
        print("|---|---|---|---|---|---|")
        print("\n".join(fresh_rows(sys.executable)))


if __name__ == "__main__":
    main()
