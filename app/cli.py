"""The ``navlab`` command line.

    navlab serve [--host 127.0.0.1] [--port 8080] [--seed N] [--speed 1]
                 [--allow-origin ORIGIN ...] [SCENARIO]

``SCENARIO`` is a scenario YAML file, or the name of one in ``scenarios/`` (``lab`` →
``scenarios/lab.yaml``); without it the session uses the default lab.

Only the page itself may connect to its WebSocket (``--allow-origin`` adds origins); with
``--host`` other than this machine's loopback the page needs the random token printed in its
URL. Exit status: 0 after Ctrl-C, 2 for a bad file or argument, 70 for an internal error
while reading the files, 1 when the web server cannot start.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from pathlib import Path
from typing import Sequence

from core import paths

SPEED_CHOICES = ("pause", "1", "2", "5", "max")
EXIT_BAD_INPUT, EXIT_NO_SERVER, EXIT_INTERNAL = 2, 1, 70  # 70: EX_SOFTWARE (sysexits.h)
SUBCOMMANDS = ("serve",)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser for ``navlab`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="navlab", description="navlab: a web workbench for mobile-robot navigation.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    serve = sub.add_parser(
        "serve", help="start the web workbench",
        description="Start the workbench: a simulated P3DX in the lab, in your browser.")
    serve.add_argument("scenario", nargs="?", metavar="SCENARIO", default=None,
                       help="scenario YAML file, or a name from scenarios/ (default: the lab)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to listen on (default 127.0.0.1: this machine only; "
                            "0.0.0.0 exposes the page to your network)")
    serve.add_argument("--port", type=_port, default=8080,
                       help="port (default 8080; the next free one is taken if busy)")
    serve.add_argument("--seed", type=_seed, default=None, help="random seed (overrides the scenario)")
    serve.add_argument("--speed", choices=SPEED_CHOICES, default="1",
                       help="initial simulation speed (default 1 = real time)")
    serve.add_argument("--allow-origin", action="append", type=_origin, default=[],
                       metavar="ORIGIN", dest="allow_origins",
                       help="also accept the page's WebSocket from this origin, e.g. "
                            "https://lab.example:8443 (repeatable; by default only the page "
                            "itself may connect)")
    return parser


def _origin(text: str) -> str:
    from app.security import normalize_origin  # no viser import for --help

    try:
        return normalize_origin(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number 0-65535, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port number 0-65535, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def resolve_scenario(name: str | None) -> Path | None:
    """A scenario argument as a file path: an existing file, or ``scenarios/<name>.yaml``."""
    if name is None:
        return None
    path = Path(name)
    if path.is_file():
        return path
    for candidate in (paths.SCENARIOS / name, paths.SCENARIOS / f"{name}.yaml"):
        if candidate.is_file():
            return candidate
    known = sorted(p.stem for p in paths.SCENARIOS.glob("*.yaml"))
    raise FileNotFoundError(f"scenario {name!r}: no such file, and no scenarios/{name}.yaml "
                            f"(known scenarios: {', '.join(known) or 'none'})")


def speed_value(choice: str) -> float:
    """``--speed`` text as a speed factor: 0 = paused, ``inf`` = as fast as possible."""
    named = {"pause": 0.0, "max": math.inf}
    return named[choice] if choice in named else float(choice)


def load_session(scenario: Path | None, seed: int | None):
    """``(Session, 0)``, or ``(None, exit status)`` after printing why it could not be built:
    a bad file (its error names file, line and field) is 2, anything else an internal error
    (70) reported with the file being read, never a traceback."""
    from core.bt import BTError
    from core.session import Session

    try:
        return Session(scenario, seed=seed), 0
    except (ValueError, BTError) as exc:  # every file error names its file, line and field
        print(f"navlab serve: {exc}", file=sys.stderr)
        return None, EXIT_BAD_INPUT
    except OSError as exc:
        print(f"navlab serve: cannot read {exc.filename or scenario}: {exc.strerror or exc}",
              file=sys.stderr)
        return None, EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - reported, not a traceback
        source = scenario if scenario is not None else "the default lab"
        print(f"navlab serve: internal error while reading {source}: "
              f"{type(exc).__name__}: {str(exc)[:500]}", file=sys.stderr)
        return None, EXIT_INTERNAL


def serve(args: argparse.Namespace) -> int:
    """Build the session and the page, print the URL, and serve until Ctrl-C."""
    from app.server import Workbench  # viser is imported only when serving

    try:
        scenario = resolve_scenario(args.scenario)
    except FileNotFoundError as exc:
        print(f"navlab serve: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    session, status = load_session(scenario, args.seed)
    if session is None:
        return status
    for warning in session.warnings:
        print(f"navlab serve: warning: {warning}", file=sys.stderr)
    try:
        workbench = Workbench(session, host=args.host, port=args.port,
                              speed=speed_value(args.speed), allow_origins=args.allow_origins)
    except OSError as exc:
        print(f"navlab serve: cannot start the web server on {args.host}:{args.port}: {exc}",
              file=sys.stderr)
        return EXIT_NO_SERVER
    workbench.start()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # `kill` stops as cleanly as Ctrl-C
    print(f"navlab is running at {workbench.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("\nnavlab: stopping", flush=True)
    finally:
        workbench.stop()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``navlab`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "serve":
        return serve(args)
    parser.print_help()
    return 2


if __name__ == "__main__":
    sys.exit(main())
