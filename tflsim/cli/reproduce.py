"""``tflsim reproduce``: regenerate the thesis's Chapter 3 and 4 results and REPRODUCTION.md."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from tflsim.cli.options import UsageError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``reproduce`` command's arguments."""
    rep = subparsers.add_parser("reproduce", help="regenerate the thesis's Chapter 3 and 4 results and REPRODUCTION.md")
    rep.add_argument("--out", default="reproduction", help="output folder (default reproduction)")
    rep.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        help="items: example-3.1.1 examples-3.5 unicycle car hovercraft trailer formulas",
    )
    rep.add_argument("--reduced", action="store_true", help="shorter runs, coarser grids (a first look)")
    rep.add_argument("--no-record", action="store_true", help="no .rrd recordings")
    rep.add_argument("--json", action="store_true")
    rep.set_defaults(func=reproduce_command)


def reproduce_command(args: argparse.Namespace) -> int:
    """Reproduce the items asked for and print what their claims came to."""
    from tflsim.atomic import dumps_strict
    from tflsim.reproduce.items import UnknownItemError, counts, reproduce, select

    try:
        names = select(args.only)
    except UnknownItemError as error:
        raise UsageError(str(error)) from None
    progress = (lambda name: print(f"  {name} ...", file=sys.stderr, flush=True)) if not args.json else None
    items = reproduce(args.out, only=names, reduced=args.reduced, record=not args.no_record, on_item=progress)
    claims = [c for item in items for c in item.claims]
    if args.json:
        print(
            dumps_strict(
                {
                    "out": args.out,
                    "items": [i.name for i in items],
                    "numbers": {i.name: i.numbers for i in items},
                    "counts": counts(claims),
                    "claims": [dataclasses.asdict(c) for c in claims],
                }
            )
        )
    else:
        n = counts(claims)
        print(
            f"{n['claims']} claims ({n['reproduced']} reproduced, {n['differs']} differ, {n['text']} text only); "
            f"wrote {args.out}/REPRODUCTION.md, discrepancies.md, thesis-index.md and {len(items)} figures"
        )
    return 0
