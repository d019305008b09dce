"""The ``tflsim`` command line. A thin layer: parsing, printing, exit codes.

Exit codes: 0 success, 1 a run or write failed, 2 bad arguments. Errors are one
line on stderr naming the problem and the fix.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import sys
from collections.abc import Callable, Iterator, Sequence

from controllers.registry import UnknownControllerError, controller_defaults
from models import VEHICLES, ParameterError, PhysicsOptions, build_mjspec, get_vehicle
from paths import NAMED, PathError, get_path
from paths.registry import parse_options
from tflsim import __version__
from tflsim.atomic import write_text_atomic
from tflsim.scenarios import ScenarioError


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


def parse_params(items: Sequence[str]) -> dict[str, float]:
    """``["v=50", "l=15"]`` -> ``{"v": 50.0, "l": 15.0}``; raises :class:`UsageError`."""
    params: dict[str, float] = {}
    for item in items:
        try:
            params.update(parse_options(item, owner="--param", example="--param v=20"))
        except PathError as error:
            raise UsageError(str(error)) from None
    return params


def parse_numbers(text: str, *, option: str, example: str) -> list[float]:
    """``"6,7,8"`` -> ``[6.0, 7.0, 8.0]``; raises :class:`UsageError` naming ``option``."""
    try:
        return [float(item) for item in text.split(",")]
    except ValueError:
        raise UsageError(f"{option} {text!r}: write comma-separated numbers, e.g. {option} {example}") from None


def positive(text: str) -> float:
    """An argparse type: a positive finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def port_number(text: str) -> int:
    """An argparse type: a TCP port, 1 to 65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a port (1 to 65535)")
    return value


def _check_writable(out: str, option: str = "--out") -> None:
    import os
    from pathlib import Path

    folder = Path(out).parent
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise OSError(f"cannot write {out}: {folder} is not a writable directory; pick another {option}")


def _cmd_run(args: argparse.Namespace) -> int:
    from controllers import make_controller
    from tflsim.metrics import MetricsAccumulator
    from tflsim.result import Result
    from tflsim.simulation import InitialCondition, SimulationOptions, simulate

    vehicle = get_vehicle(args.vehicle, **parse_params(args.param))
    path = get_path(args.path)
    options = {} if args.gains is None else {"gains": parse_numbers(args.gains, option="--gains", example="6,7,8")}
    options = {**controller_defaults(args.controller, vehicle, path), **options}
    controller = make_controller(args.controller, vehicle, path, **options)
    state = None if args.state is None else tuple(parse_numbers(args.state, option="--state", example="0,0,0,0"))
    if args.out:
        _check_writable(args.out)  # before the run, not after it
    initial = InitialCondition(s=args.start, offset=args.offset, heading_offset=args.heading_offset, state=state)
    run_options = SimulationOptions(
        backend=args.backend,
        duration=args.duration,
        laps=args.laps,
        control_period=args.control_period,
        physics=PhysicsOptions(actuation=args.actuation),
        compiled={"auto": None, "compiled": True, "python": False}[args.loop],
    )
    properties = {
        "vehicle": vehicle.name,
        "path": path.name,
        "controller": args.controller,
        "params": dict(vehicle.params),
        "gains": list(getattr(controller, "gains", ())) or "n/a",
        "input": f"{vehicle.spec.input.name} [{vehicle.spec.input.unit}]",
        "backend": args.backend,
        "control_period_s": args.control_period,
        "initial": f"s {args.start} m, offset {args.offset} m, heading offset {args.heading_offset} rad"
        + (f", state {args.state}" if args.state else ""),
        "seed": "none (a run is deterministic)",
        "tflsim": __version__,
    }
    # The rows stream to the recording and the metrics as they are made: memory stays flat.
    accumulator = MetricsAccumulator()
    writer = None

    def take(chunk: Result) -> None:
        accumulator.add(chunk)
        if writer is not None:
            writer.add(chunk)

    rrd = None
    try:
        if args.out:
            from tflsim.recording import RecordingWriter  # imports rerun: only when recording

            writer = RecordingWriter(path, args.out, vehicle=vehicle, properties=properties)
        label = f"{vehicle.name} on {path.name}"
        with _progress_bar(enabled=not args.json and sys.stderr.isatty(), label=label) as bar:
            result = simulate(
                vehicle,
                path,
                controller,
                initial=initial,
                options=run_options,
                on_progress=bar,
                on_chunk=take,
                keep_rows=False,
            )
        if writer is not None:
            rrd = str(writer.close(result))
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    values = accumulator.finish(result)
    summary = {
        "vehicle": vehicle.name,
        "path": path.name,
        "controller": args.controller,
        "params": dict(vehicle.params),
        "backend": args.backend,
        "status": result.status,
        "reason": result.reason,
        "metrics": values,
        "rrd": rrd,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"tflsim {__version__}: {vehicle.name} on {path.name} with {args.controller} ({args.backend}): "
            f"{result.status}, {result.reason}"
        )
        _print_metrics(values)
        if rrd:
            print(f"  recording              {rrd} (watch it: tflsim play {rrd})")
    return 0 if result.status == "ok" else 1


@contextlib.contextmanager
def _progress_bar(*, enabled: bool, label: str) -> Iterator[Callable[[float], None] | None]:
    """A terminal progress bar fed with fractions done (None when disabled: piped or --json)."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    with tqdm(
        total=1000,
        desc=label,
        unit="",
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
        file=sys.stderr,
        leave=False,
    ) as bar:

        def update(fraction: float) -> None:
            bar.update(round(fraction * 1000) - bar.n)

        yield update


def _print_metrics(values: dict[str, float]) -> None:
    for key in (
        "e_rms_m",
        "e_max_m",
        "t_converge_s",
        "e_max_converged_m",
        "invariance_error_m",
        "completion",
        "lap_time_s",
        "u_rms",
        "saturated_steps",
        "singular_steps",
        "max_lateral_slip_mps",
        "steps_per_s",
    ):
        print(f"  {key:22s} {values[key]:.6g}")


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into KeyboardInterrupt meanwhile, so cleanup runs as on Ctrl-C."""
    import signal

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, interrupt) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _cmd_play(args: argparse.Namespace) -> int:
    from tflsim.playback import plot_recording, summarize
    from tflsim.viewer import WebViewer, has_display, open_native

    summary = summarize(args.file)  # also validates the file before any viewer starts
    headless = not (args.summary or args.json or args.plot or args.web) and not has_display()
    if args.json:
        print(json.dumps(summary))
    elif args.summary or headless:
        run = " ".join(str(summary[k]) for k in ("vehicle", "path", "controller", "backend") if k in summary)
        print(f"{args.file}: {run}: {summary['status']}, {summary['reason']} (metrics recomputed from the recording)")
        _print_metrics(summary["metrics"])
        if headless:
            print("  (no display here: `--web` serves the viewer on localhost, `--plot FILE.png` draws a figure)")
    if args.plot:
        print(f"wrote {plot_recording(args.file, args.plot)}", file=sys.stderr if args.json else sys.stdout)
    if args.web:
        import ipaddress

        try:
            address = ipaddress.ip_address(args.bind)
        except ValueError:
            raise UsageError(
                f"--bind {args.bind!r} is not an IP address; e.g. --bind 127.0.0.1 (the default)"
            ) from None
        if not address.is_loopback:
            print(f"tflsim play: warning: serving on {args.bind}, reachable from other machines", file=sys.stderr)
        with WebViewer(args.file, port=args.port, bind=args.bind) as viewer:
            print(f"Rerun web viewer: {viewer.url}", file=sys.stderr if args.json else sys.stdout, flush=True)
            ports = f"-L {viewer.port}:localhost:{viewer.port} -L {viewer.grpc_port}:localhost:{viewer.grpc_port}"
            out = sys.stderr if args.json else sys.stdout
            print(f"  over SSH: ssh {ports} HOST, then open the URL on your machine", file=out, flush=True)
            if args.open:
                import webbrowser

                webbrowser.open(viewer.url)
            with contextlib.suppress(KeyboardInterrupt), _terminate_as_interrupt():
                viewer.wait(args.timeout)  # Ctrl-C, SIGTERM or SIGHUP end serving; the server then stops
    elif not (args.summary or args.json or args.plot or headless):
        return open_native(args.file)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import csv
    import io
    import os
    from pathlib import Path

    from tflsim.bench import comparison, csv_rows, default_matrix, format_table, json_safe, run_matrix
    from tflsim.report import write_report

    if args.from_results:
        try:
            rows = json.loads(Path(args.from_results).read_text())["rows"]
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise UsageError(f"--from {args.from_results}: not a results.json of tflsim bench ({error})") from None
        if not args.report:
            raise UsageError("--from needs --report FILE.md (what to make from the results)")
        print(f"wrote {write_report(rows, args.report)}")
        return 0
    split = lambda text: [item for item in (text or "").split(",") if item] or None  # noqa: E731
    seeds = None if args.seeds is None else parse_numbers(args.seeds, option="--seeds", example="0,1,2")
    if seeds is not None and any(s != int(s) or s < 0 for s in seeds):
        raise UsageError(f"--seeds {args.seeds!r}: seeds are non-negative integers, e.g. --seeds 0,1,2")
    seeds = None if seeds is None else [int(s) for s in seeds]
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.report:
        _check_writable(args.report, "--report")  # before the run, not after it
    options = {k: v for k, v in (("duration", args.duration), ("control_period", args.control_period)) if v is not None}
    cases = default_matrix(
        vehicles=split(args.vehicles),
        paths=args.paths,
        controllers=split(args.controllers),
        **({"scenarios": args.scenarios} if args.scenarios else {}),
        **({"seeds": seeds} if seeds is not None else {}),
        quick=args.quick,
        backend=args.backend,
        **options,
    )
    if not cases:
        raise UsageError("the matrix is empty: check --vehicles, --paths and --controllers")
    _check_names(cases)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.record:
        cases = [dataclasses.replace(c, record=str(out / f"run-{i:04d}.rrd")) for i, c in enumerate(cases)]
    workers = args.workers or os.cpu_count() or 1
    print(f"tflsim bench: {len(cases)} runs on {min(workers, len(cases))} worker(s)", file=sys.stderr)
    with _progress_bar(enabled=sys.stderr.isatty(), label="bench") as bar:
        run = run_matrix(
            cases,
            workers=workers,
            on_row=(lambda done, total: bar(done / total)) if bar else None,
            executor=args.executor,
            ray_address=args.ray_address,
        )
    rows = run.finished
    table = comparison(rows)
    write_text_atomic(
        out / "results.json",  # strict JSON: NaN and inf become null
        json.dumps(
            json_safe({"rows": rows, "comparison": table, "interrupted": run.interrupted, "wall_s": run.wall_s}),
            indent=1,
            default=str,
            allow_nan=False,
        ),
    )
    header, body = csv_rows(rows)
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(header)
    writer.writerows(body)
    write_text_atomic(out / "results.csv", text.getvalue())
    print(format_table(table))
    if args.report:
        print(f"wrote {write_report(rows, args.report)}")
    failed = sum(r["status"] != "ok" for r in rows)
    print(
        f"{len(rows)} of {len(cases)} runs in {run.wall_s:.1f} s ({failed} failed); wrote {out / 'results.json'} "
        f"and {out / 'results.csv'}"
    )
    if run.interrupted:
        print("tflsim bench: interrupted; the finished rows are kept", file=sys.stderr)
        return 130
    return 0


def _check_names(cases: list) -> None:
    """Fail fast (exit 2) on an unknown vehicle, path, controller or scenario in the matrix."""
    from controllers.registry import CONTROLLERS, suggest_controller
    from tflsim.scenarios import get_scenario

    for name in {c.vehicle for c in cases}:
        get_vehicle(name)
    for spec in {c.path for c in cases}:
        get_path(spec)
    for name in {c.controller for c in cases}:
        if name not in CONTROLLERS:
            raise UnknownControllerError(suggest_controller(name))
    for spec in {c.scenario for c in cases}:
        get_scenario(spec)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from tflsim.reproduce import UnknownItemError, reproduce, select

    try:
        names = select(args.only)
    except UnknownItemError as error:
        raise UsageError(str(error)) from None
    progress = (lambda name: print(f"  {name} ...", file=sys.stderr, flush=True)) if not args.json else None
    items = reproduce(args.out, only=names, reduced=args.reduced, record=not args.no_record, on_item=progress)
    claims = [c for item in items for c in item.claims]
    if args.json:
        print(
            json.dumps(
                {
                    "out": args.out,
                    "items": [i.name for i in items],
                    "numbers": {i.name: i.numbers for i in items},
                    "claims": [c.__dict__ for c in claims],
                }
            )
        )
    else:
        differ = sum(c.verdict != "reproduced" for c in claims)
        print(
            f"{len(claims)} claims ({len(claims) - differ} reproduced, {differ} differ); wrote "
            f"{args.out}/REPRODUCTION.md and {len(items)} figures"
        )
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    if args.what == "controllers":
        from controllers import CONTROLLERS

        rows = [
            {"name": name, "tfl": cls.is_tfl, "summary": (cls.__doc__ or "").strip().splitlines()[0]}
            for name, cls in CONTROLLERS.items()
        ]
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            for row in rows:
                print(f"{row['name']:14s} {row['summary']}")
        return 0
    if args.what == "paths":
        named = [{"name": n, "description": p.description, "options": dict(p.options)} for n, p in NAMED.items()]
        if args.json:
            print(json.dumps(named, indent=2))
            return 0
        for row in named:
            options = ", ".join(f"{k}={v:g}" for k, v in row["options"].items())
            print(f"{row['name']:15s} {row['description']}" + (f"\n{'':15s} options: {options}" if options else ""))
        return 0
    rows = [
        {
            "name": spec.name,
            "title": spec.title,
            "source": spec.source,
            "states": [f"{s.name} [{s.unit}] {s.description}" for s in spec.states],
            "input": f"{spec.input.name} [{spec.input.unit}]",
            "parameters": {
                p.name: {
                    "default": p.default,
                    "unit": p.unit,
                    "range": p.valid_range,
                    "description": p.description,
                }
                for p in spec.parameters
            },
        }
        for spec in VEHICLES.values()
    ]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for row in rows:
        print(f"{row['name']:11s} {row['title']} ({row['source']}); input {row['input']}")
        for name, p in row["parameters"].items():
            print(f"    {name:9s} = {p['default']:<8g} {p['unit']:9s} {p['range']:22s} {p['description']}")
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from controllers.feasibility import analyze_vehicle  # sympy-heavy: load only for this command

    vehicle = get_vehicle(args.vehicle, **parse_params(args.param))
    path = get_path(args.path or vehicle.spec.analysis_path)
    state = None
    if args.state is not None:
        state = [float(v) for v in args.state.split(",")]
        if len(state) != vehicle.n:
            raise UsageError(
                f"--state needs {vehicle.n} numbers ({', '.join(vehicle.spec.state_names)}), got {len(state)}"
            )
    report, values = analyze_vehicle(vehicle, path, state=state)
    out = {
        "vehicle": vehicle.name,
        "path": path.name,
        "params": dict(vehicle.params),
        "relative_degree": report.relative_degree,
        "relative_degree_uniform": report.relative_degree_uniform,
        "n_star": report.n_star,
        "transverse_controllable": report.transverse_controllable,
        "involutive": report.involutive,
        "involutive_closure_rank": report.involutive_closure_rank,
        "verdict": report.verdict,
        "zero_dynamics_rows": report.zero_dynamics_rows,
        "notes": report.notes,
    }
    if values is not None:
        out.update(values)
    if args.json:
        print(json.dumps(out))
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


def _cmd_model(args: argparse.Namespace) -> int:
    vehicle = get_vehicle(args.vehicle, **parse_params(args.param))
    xml = build_mjspec(vehicle).to_xml()
    if args.out is None:
        sys.stdout.write(xml)
    else:
        write_text_atomic(args.out, xml)
        print(f"wrote {args.out} (open it with: python -m mujoco.viewer --mjcf {args.out})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tflsim", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"tflsim {__version__}")
    sub = parser.add_subparsers(dest="command")

    run = sub.add_parser("run", help="simulate a vehicle following a path (default: the car on indy with TFL)")
    run.add_argument("vehicle", nargs="?", default="car", help=f"one of {', '.join(VEHICLES)} (default car)")
    run.add_argument("path", nargs="?", default="indy", help="a path spec or file (default indy)")
    run.add_argument("--controller", default="tfl", help="tfl, pure-pursuit, stanley, lqr or tracking")
    run.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="vehicle parameter")
    run.add_argument("--gains", metavar="K1,K2,...", help="TFL gains (default: the thesis's)")
    run.add_argument("--start", type=float, default=0.0, metavar="S", help="start at this arc length, m (default 0)")
    run.add_argument("--offset", type=float, default=0.0, help="initial lateral offset, m (left +)")
    run.add_argument("--heading-offset", type=float, default=0.0, help="initial heading offset, rad")
    run.add_argument("--state", metavar="X1,X2,...", help="explicit initial state")
    run.add_argument("--duration", type=positive, help="simulated time, s (default: one lap / to the end)")
    run.add_argument("--laps", type=positive, default=1.0, help="laps of a closed path (default 1)")
    run.add_argument("--backend", default="mujoco", choices=["mujoco", "ode"])
    run.add_argument("--control-period", type=positive, default=1e-3, help="s between control updates (default 1 ms)")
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
        help="TFL runs in a compiled loop (same rows, ~25x faster); auto: for runs of 5000+ steps",
    )
    run.add_argument("--out", default="tflsim-run.rrd", help="Rerun recording to write ('' for none)")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.set_defaults(func=_cmd_run)

    play = sub.add_parser("play", help="watch a recording, or summarise or plot it headless")
    play.add_argument("file", help="a .rrd written by `tflsim run`")
    play.add_argument("--summary", action="store_true", help="print the metrics recomputed from the recording")
    play.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    play.add_argument("--plot", metavar="PNG", help="draw the trajectory over the path and the error over time")
    play.add_argument("--web", action="store_true", help="serve the web viewer (no display needed)")
    play.add_argument("--port", type=port_number, help="web viewer port (default 9090, or a free one if taken)")
    play.add_argument("--bind", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    play.add_argument("--open", action="store_true", help="open the web viewer in a browser")
    play.add_argument("--timeout", type=positive, help="stop serving after this many seconds (default: Ctrl-C)")
    play.set_defaults(func=_cmd_play)

    bench = sub.add_parser("bench", help="compare controllers over vehicles x paths x scenarios x seeds")
    bench.add_argument("--vehicles", metavar="A,B", help="default: every vehicle")
    bench.add_argument(
        "--paths", nargs="+", metavar="PATH", help="path specs (default: each vehicle's thesis path and a closed track)"
    )
    bench.add_argument("--controllers", metavar="A,B", help="default: every applicable controller")
    bench.add_argument(
        "--scenarios", nargs="+", metavar="SPEC", help="scenario specs (default: none stall stall:measured=1)"
    )
    bench.add_argument("--seeds", metavar="0,1,2", help="0 starts on the path; others draw the start (default 0,1,2)")
    bench.add_argument("--duration", type=positive, help="simulated s per run (default 20; --quick 10)")
    bench.add_argument("--control-period", type=positive, help="s (default 2 ms)")
    bench.add_argument("--backend", default="mujoco", choices=["mujoco", "ode"])
    bench.add_argument("--workers", type=int, help="worker processes (default: the core count)")
    bench.add_argument(
        "--executor", default="local", choices=["local", "ray"], help="where the runs go (default local)"
    )
    bench.add_argument("--ray-address", help="a Ray cluster's address (default: RAY_ADDRESS, else a local instance)")
    bench.add_argument("--quick", action="store_true", help="a small matrix for a first look (well under a minute)")
    bench.add_argument("--out", default="bench-results", help="folder for results.json and results.csv")
    bench.add_argument("--record", action="store_true", help="also keep an .rrd per run in --out")
    bench.add_argument("--report", metavar="FILE.md", help="also write a report with tables and figures")
    bench.add_argument("--from", dest="from_results", metavar="RESULTS.json", help="report on earlier results")
    bench.set_defaults(func=_cmd_bench)

    rep = sub.add_parser("reproduce", help="regenerate the thesis's Chapter 3 and 4 results and REPRODUCTION.md")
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
    rep.set_defaults(func=_cmd_reproduce)

    lst = sub.add_parser("list", help="list vehicles and their parameters, or the built-in paths")
    lst.add_argument("what", nargs="?", default="vehicles", choices=["vehicles", "paths", "controllers"])
    lst.add_argument("--json", action="store_true")
    lst.set_defaults(func=_cmd_list)

    analyze = sub.add_parser("analyze", help="the thesis's Chapter 3 feasibility analysis of a vehicle on a path")
    analyze.add_argument("vehicle", help=f"one of {', '.join(VEHICLES)}")
    analyze.add_argument("path", nargs="?", help="a path with a closed-form implicit function (default: the thesis's)")
    analyze.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    analyze.add_argument("--state", metavar="X1,X2,...", help="also evaluate H_k and L_g L_f^k H_0 here")
    analyze.add_argument("--json", action="store_true")
    analyze.set_defaults(func=_cmd_analyze)

    model = sub.add_parser("model", help="write a vehicle's MJCF with parameters applied (for a viewer)")
    model.add_argument("vehicle", help=f"one of {', '.join(VEHICLES)}")
    model.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    model.add_argument("--out", help="output file (default: standard output)")
    model.set_defaults(func=_cmd_model)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tflsim`` console script; returns the exit code."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version")):
        argv = ["run", *argv]  # no command: the default job, with any options given
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, ParameterError, PathError, UnknownControllerError, ScenarioError) as error:
        print(f"tflsim: error: {error}", file=sys.stderr)
        return 2
    except (ValueError, OSError, RuntimeError) as error:
        print(f"tflsim {args.command}: failed: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # Whatever was being written is left under no final name (writes are atomic).
        print(f"tflsim {args.command}: interrupted; no partial output was kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
