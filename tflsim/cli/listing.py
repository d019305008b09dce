"""``tflsim list``: the vehicles and their parameters, the built-in paths or the controllers."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``list`` command's arguments."""
    lst = subparsers.add_parser("list", help="list vehicles and their parameters, or the built-in paths")
    lst.add_argument("what", nargs="?", default="vehicles", choices=["vehicles", "paths", "controllers"])
    lst.add_argument("--json", action="store_true")
    lst.set_defaults(func=list_command)


def list_command(args: argparse.Namespace) -> int:
    """Print the list asked for."""
    from tflsim.atomic import dumps_strict

    if args.what == "controllers":
        from controllers import CONTROLLERS

        rows = [cls.describe() for cls in CONTROLLERS.values()]
        if args.json:
            print(dumps_strict(rows, indent=2))
        else:
            for row in rows:
                print(f"{row['name']:14s} {row['summary']}")
        return 0
    if args.what == "paths":
        from paths import NAMED

        named = [path.describe(name) for name, path in NAMED.items()]
        if args.json:
            print(dumps_strict(named, indent=2))
            return 0
        for row in named:
            options = ", ".join(f"{k}={v:g}" for k, v in row["options"].items())
            print(f"{row['name']:15s} {row['description']}" + (f"\n{'':15s} options: {options}" if options else ""))
        return 0
    from models import VEHICLES

    rows = [spec.describe() for spec in VEHICLES.values()]
    if args.json:
        print(dumps_strict(rows, indent=2))
        return 0
    for row in rows:
        print(f"{row['name']:11s} {row['title']} ({row['source']}); input {row['input']}")
        for name, p in row["parameters"].items():
            print(f"    {name:9s} = {p['default']:<8g} {p['unit']:9s} {p['range']:22s} {p['description']}")
    return 0
