"""``tflsim bench``: run the controller comparison matrix, write its results and report."""

from __future__ import annotations

import argparse
import os
import sys

from tflsim.cli.options import UsageError, at_least_one, number_list, positive, split_names
from tflsim.cli.output import progress_bar


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``bench`` command's arguments."""
    bench = subparsers.add_parser("bench", help="compare controllers over vehicles x paths x scenarios x seeds")
    bench.add_argument("--vehicles", metavar="A,B", help="default: every vehicle")
    bench.add_argument(
        "--paths", nargs="+", metavar="PATH", help="path specs (default: each vehicle's thesis path and a closed track)"
    )
    bench.add_argument("--controllers", metavar="A,B", help="default: every applicable controller")
    bench.add_argument(
        "--scenarios", nargs="+", metavar="SPEC", help="scenario specs (default: none stall stall:measured=1)"
    )
    bench.add_argument(
        "--seeds",
        type=number_list("--seeds", "0,1,2"),
        metavar="0,1,2",
        help="0 starts on the path; others draw the start (default 0,1,2)",
    )
    bench.add_argument("--duration", type=positive, help="simulated s per run (default 20; --quick 10)")
    bench.add_argument("--control-period", type=positive, help="s (default 2 ms)")
    bench.add_argument("--backend", default="mujoco", choices=["mujoco", "ode"])
    bench.add_argument("--workers", type=at_least_one, help="worker processes (default: the core count)")
    bench.add_argument(
        "--executor", default="local", choices=["local", "ray"], help="where the runs go (default local)"
    )
    bench.add_argument("--ray-address", help="a Ray cluster's address (default: RAY_ADDRESS, else a local instance)")
    bench.add_argument("--quick", action="store_true", help="a small matrix for a first look (well under a minute)")
    bench.add_argument(
        "--out",
        default="bench-results",
        help="folder for results.json, results.csv and results.jsonl (each row as it finishes); "
        "a folder holding files is refused unless --resume or --overwrite",
    )
    bench.add_argument(
        "--resume",
        action="store_true",
        help="continue the results in --out: runs whose case is in them are skipped and their rows kept "
        "(after an interrupt, or to add runs to a matrix)",
    )
    bench.add_argument(
        "--overwrite", action="store_true", help="start afresh: remove the results and recordings in --out first"
    )
    bench.add_argument("--record", action="store_true", help="also keep an .rrd per run in --out")
    bench.add_argument("--report", metavar="FILE.md", help="also write a report with tables and figures")
    bench.add_argument("--from", dest="from_results", metavar="RESULTS.json", help="report on earlier results")
    bench.set_defaults(func=bench_command)


def bench_command(args: argparse.Namespace) -> int:
    """Run the matrix (or report on earlier results); exit code 130 when interrupted."""
    from tflsim.atomic import check_writable
    from tflsim.bench.matrix import check_names, default_matrix
    from tflsim.bench.report import write_report
    from tflsim.bench.results import RESULTS, RESULTS_CSV, ResultsFolder, read_rows
    from tflsim.bench.table import format_table

    if args.from_results:
        if not args.report:
            raise UsageError("--from needs --report FILE.md (what to make from the results)")
        rows = read_rows(args.from_results, option="--from")
        check_writable(args.report, option="--report")
        print(f"wrote {write_report(rows, args.report)}")
        return 0
    seeds = args.seeds
    if seeds is not None and any(s != int(s) or s < 0 for s in seeds):
        given = ",".join(f"{s:g}" for s in seeds)
        raise UsageError(f"--seeds {given}: seeds are non-negative integers, e.g. --seeds 0,1,2")
    seeds = None if seeds is None else [int(s) for s in seeds]
    if args.resume and args.overwrite:
        raise UsageError("--resume and --overwrite exclude each other: continue the results, or start afresh")
    if args.report:
        check_writable(args.report, option="--report")  # before the run, not after it
    options = {k: v for k, v in (("duration", args.duration), ("control_period", args.control_period)) if v is not None}
    cases = default_matrix(
        vehicles=split_names(args.vehicles),
        paths=args.paths,
        controllers=split_names(args.controllers),
        **({"scenarios": args.scenarios} if args.scenarios else {}),
        **({"seeds": seeds} if seeds is not None else {}),
        quick=args.quick,
        backend=args.backend,
        **options,
    )
    if not cases:
        raise UsageError("the matrix is empty: check --vehicles, --paths and --controllers")
    if not args.controllers:
        from controllers import CONTROLLERS

        for name, cls in CONTROLLERS.items():
            if not cls.available():  # say so: a matrix without it is not comparable with one with it
                print(f"tflsim bench: {name} left out: pip install 'tflsim[{cls.needs[0]}]'", file=sys.stderr)
    check_names(cases)
    folder = ResultsFolder.open(args.out, resume=args.resume, overwrite=args.overwrite)
    out = folder.path
    todo = folder.pending(cases, record=args.record)
    workers = args.workers or os.cpu_count() or 1
    skipped = f"; {len(cases) - len(todo)} already in {out / RESULTS}" if args.resume else ""
    print(f"tflsim bench: {len(todo)} runs on {min(workers, max(1, len(todo)))} worker(s){skipped}", file=sys.stderr)
    with progress_bar(enabled=sys.stderr.isatty(), label="bench") as bar:
        results = folder.run(
            todo,
            workers=workers,
            on_row=(lambda done, total: bar(done / total)) if bar else None,
            executor=args.executor,
            ray_address=args.ray_address,
        )
    run, rows = results.run, results.rows
    print(format_table(results.table))
    if args.report:
        print(f"wrote {write_report(rows, args.report)}")
    failed = sum(r["status"] != "ok" for r in run.finished)
    print(
        f"{len(run.finished)} of {len(todo)} runs in {run.wall_s:.1f} s ({failed} failed){skipped}; wrote "
        f"{out / RESULTS} and {out / RESULTS_CSV} ({len(rows)} rows)"
    )
    if run.interrupted:
        print(
            f"tflsim bench: interrupted; the finished rows are kept (continue with --resume --out {out})",
            file=sys.stderr,
        )
        return 130
    return 0
