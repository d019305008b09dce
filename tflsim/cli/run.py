"""``tflsim run``: simulate a vehicle following a path, print its metrics, record it."""

from __future__ import annotations

import argparse
import sys

from tflsim import __version__
from tflsim.cli.options import add_param, finite, number_list, parse_params, positive
from tflsim.cli.output import print_metrics, progress_bar


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``run`` command's arguments."""
    from models import VEHICLES

    run = subparsers.add_parser("run", help="simulate a vehicle following a path (default: the car on indy with TFL)")
    run.add_argument("vehicle", nargs="?", default="car", help=f"one of {', '.join(VEHICLES)} (default car)")
    run.add_argument("path", nargs="?", default="indy", help="a path spec or file (default indy)")
    run.add_argument("--controller", default="tfl", help="a controller of tflsim list (default tfl)")
    add_param(run, help="vehicle parameter")
    run.add_argument(
        "--gains", type=number_list("--gains", "6,7,8"), metavar="K1,K2,...", help="TFL gains (default: the thesis's)"
    )
    run.add_argument("--start", type=finite, default=0.0, metavar="S", help="start at this arc length, m (default 0)")
    run.add_argument("--offset", type=finite, default=0.0, help="initial lateral offset, m (left +)")
    run.add_argument("--heading-offset", type=finite, default=0.0, help="initial heading offset, rad")
    run.add_argument(
        "--state", type=number_list("--state", "0,0,0,0"), metavar="X1,X2,...", help="explicit initial state"
    )
    run.add_argument("--duration", type=positive, help="simulated time, s (default: one lap / to the end)")
    run.add_argument("--laps", type=positive, default=1.0, help="laps of a closed path (default 1)")
    run.add_argument("--backend", default="mujoco", choices=["mujoco", "ode"])
    run.add_argument("--control-period", type=positive, default=1e-3, help="s between control updates (default 1 ms)")
    run.add_argument(
        "--tolerance",
        type=positive,
        metavar="M",
        help="cross-track error counted as converged, m (default: 1%% of the path's tube radius, at most of "
        "length / 2 pi)",
    )
    run.add_argument(
        "--actuation",
        default="site",
        choices=["site", "joint"],
        help="MuJoCo model: the vehicle's own (body-frame servos on sites) or the fleet's joint servos",
    )
    run.add_argument(
        "--loop",
        default="auto",
        choices=["auto", "compiled", "python"],
        help="TFL runs in a compiled loop (the same rows, faster: see BENCHMARKS.md); auto: for runs of 5000+ steps",
    )
    run.add_argument("--out", default="tflsim-run.rrd", help="Rerun recording to write ('' for none)")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Run it; exit code 0 when the run ended ok, 1 when it failed."""
    from controllers import make_controller
    from controllers.registry import controller_defaults
    from models import PhysicsOptions, get_vehicle
    from paths import get_path
    from tflsim.atomic import check_writable, dumps_strict
    from tflsim.envs.warm_up import EnvStepWarmUp
    from tflsim.runs.recorded import run_and_record
    from tflsim.runs.simulation import InitialCondition, SimulationOptions

    if args.out:
        check_writable(args.out, option="--out")  # before the run, not after it
    vehicle = get_vehicle(args.vehicle, **parse_params(args.param))
    path = get_path(args.path)
    options = {} if args.gains is None else {"gains": args.gains}
    options = {**controller_defaults(args.controller, vehicle, path), **options}
    controller = make_controller(args.controller, vehicle, path, **options)
    state = None if args.state is None else tuple(args.state)
    initial = InitialCondition(s=args.start, offset=args.offset, heading_offset=args.heading_offset, state=state)
    run_options = SimulationOptions(
        backend=args.backend,
        duration=args.duration,
        laps=args.laps,
        control_period=args.control_period,
        physics=PhysicsOptions(actuation=args.actuation),
        compiled={"auto": None, "compiled": True, "python": False}[args.loop],
    )
    label = f"{vehicle.name} on {path.name}"
    # The loop's first compile leaves the vehicle's env step compiled too, on a spare core meanwhile;
    # the results print before the wait for it.
    with EnvStepWarmUp(vehicle.name) as warm_up:
        with progress_bar(enabled=not args.json and sys.stderr.isatty(), label=label) as on_progress:
            run = run_and_record(
                vehicle,
                path,
                controller,
                controller_name=args.controller,
                initial=initial,
                options=run_options,
                tolerance=args.tolerance,
                out=args.out,
                on_progress=on_progress,
                # One run: where rerun is not imported yet, its import and the writing run beside it.
                writer_process="rerun" not in sys.modules,
                on_first_compile=warm_up.start,
            )
        result = run.result
        if args.json:
            print(dumps_strict(run.summary))
        else:
            print(
                f"tflsim {__version__}: {vehicle.name} on {path.name} with {args.controller} ({args.backend}): "
                f"{result.status}, {result.reason}"
            )
            print_metrics(run.metrics)
            if run.rrd:
                print(f"  recording              {run.rrd} (watch it: tflsim play {run.rrd})")
        sys.stdout.flush()  # before a wait for the warm-up
    return 0 if result.status == "ok" else 1
