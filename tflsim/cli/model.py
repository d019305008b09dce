"""``tflsim model``: write a vehicle's MJCF with its parameters applied (for a viewer)."""

from __future__ import annotations

import argparse
import sys

from tflsim.cli.options import add_param, parse_params


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``model`` command's arguments."""
    from models import VEHICLES

    model = subparsers.add_parser("model", help="write a vehicle's MJCF with parameters applied (for a viewer)")
    model.add_argument("vehicle", help=f"one of {', '.join(VEHICLES)}")
    add_param(model)
    model.add_argument("--out", help="output file (default: standard output)")
    model.set_defaults(func=model_command)


def model_command(args: argparse.Namespace) -> int:
    """Write the MJCF to --out or standard output."""
    from models import build_mjspec, get_vehicle
    from tflsim.atomic import check_writable, write_text_atomic

    if args.out is not None:
        check_writable(args.out, option="--out")
    vehicle = get_vehicle(args.vehicle, **parse_params(args.param))
    xml = build_mjspec(vehicle).to_xml()
    if args.out is None:
        sys.stdout.write(xml)
    else:
        write_text_atomic(args.out, xml)
        print(f"wrote {args.out} (open it with: python -m mujoco.viewer --mjcf {args.out})")
    return 0
