"""``tflsim play``: watch a recording, or summarise or plot it headless."""

from __future__ import annotations

import argparse
import contextlib
import sys

from tflsim.cli.options import UsageError, port_number, positive
from tflsim.cli.output import print_metrics


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """The ``play`` command's arguments."""
    play = subparsers.add_parser("play", help="watch a recording, or summarise or plot it headless")
    play.add_argument("file", help="a .rrd written by `tflsim run`")
    play.add_argument("--summary", action="store_true", help="print the metrics recomputed from the recording")
    play.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    play.add_argument("--plot", metavar="PNG", help="draw the trajectory over the path and the error over time")
    play.add_argument("--web", action="store_true", help="serve the web viewer (no display needed)")
    play.add_argument("--port", type=port_number, help="web viewer port (default 9090, or a free one if taken)")
    play.add_argument("--bind", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    play.add_argument("--open", action="store_true", help="open the web viewer in a browser")
    play.add_argument("--timeout", type=positive, help="stop serving after this many seconds (default: Ctrl-C)")
    play.set_defaults(func=play_command)


def play_command(args: argparse.Namespace) -> int:
    """Show, summarise or plot the recording."""
    from tflsim.atomic import check_writable, dumps_strict
    from tflsim.recording.playback import plot_recording, summarize
    from tflsim.recording.viewer import WebViewer, has_display, open_native

    if args.plot:
        check_writable(args.plot, option="--plot")
    summary = summarize(args.file)  # also validates the file before any viewer starts
    headless = not (args.summary or args.json or args.plot or args.web) and not has_display()
    if args.json:
        print(dumps_strict(summary))
    elif args.summary or headless:
        run = " ".join(str(summary[k]) for k in ("vehicle", "path", "controller", "backend") if k in summary)
        print(f"{args.file}: {run}: {summary['status']}, {summary['reason']} (metrics recomputed from the recording)")
        print_metrics(summary["metrics"])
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
            with contextlib.suppress(KeyboardInterrupt):
                viewer.wait(args.timeout)  # Ctrl-C, SIGTERM or SIGHUP (see main) end serving; the server then stops
    elif not (args.summary or args.json or args.plot or headless):
        return open_native(args.file)
    return 0
