"""``tflsim analyze``: the thesis's Chapter 3 feasibility analysis of a vehicle on a path."""

from __future__ import annotations

import argparse

from tflsim.cli.options import UsageError, add_param, number_list, parse_params


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``analyze`` command's arguments."""
    from models import VEHICLES

    analyze = subparsers.add_parser(
        "analyze", help="the thesis's Chapter 3 feasibility analysis of a vehicle on a path"
    )
    analyze.add_argument("vehicle", help=f"one of {', '.join(VEHICLES)}")
    analyze.add_argument("path", nargs="?", help="a path with a closed-form implicit function (default: the thesis's)")
    add_param(analyze)
    analyze.add_argument(
        "--state",
        type=number_list("--state", "0,0,0,0"),
        metavar="X1,X2,...",
        help="also evaluate H_k and L_g L_f^k H_0 here",
    )
    analyze.add_argument("--json", action="store_true")
    analyze.set_defaults(func=analyze_command)


def analyze_command(args: argparse.Namespace) -> int:
    """Analyse the vehicle on the path and print the report."""
    from controllers.feasibility import analyze_vehicle  # sympy-heavy: load only for this command
    from models import get_vehicle
    from paths import get_path
    from tflsim.atomic import dumps_strict

    vehicle = get_vehicle(args.vehicle, **parse_params(args.param))
    path = get_path(args.path or vehicle.spec.analysis_path)
    state = args.state
    if state is not None and len(state) != vehicle.n:
        raise UsageError(f"--state needs {vehicle.n} numbers ({', '.join(vehicle.spec.state_names)}), got {len(state)}")
    report, values = analyze_vehicle(vehicle, path, state=state)
    out = {"vehicle": vehicle.name, "path": path.name, "params": dict(vehicle.params), **report.as_dict()}
    if values is not None:
        out.update(values)
    if args.json:
        print(dumps_strict(out))
        return 0
    print(f"{vehicle.name} on {path.name}: {report.verdict}")
    for key in (
        "n_star",
        "relative_degree",
        "relative_degree_uniform",
        "transverse_controllable",
        "involutive",
        "involutive_closure_rank",
    ):
        print(f"  {key:25s} {out[key]}")
    for note in report.notes:
        print(f"  - {note}")
    if values is not None:
        print(f"  H_k at the state       {values['H']}")
        print(f"  L_g L_f^k H_0          {values['LgLfH']}")
    return 0
