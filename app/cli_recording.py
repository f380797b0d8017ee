"""The recording side of the ``navlab`` command line (app/cli.py calls these).

- ``register(subparsers)`` adds ``navlab replay FILE.mcap [--host H] [--port P]`` and returns
  ``{"replay": handler}``;
- ``add_record_flags(parser)`` adds ``--record FILE.mcap`` to ``run`` and ``serve``, and
  ``--foxglove [PORT]`` (default 8765) to ``serve``;
- ``start_serve_extras(workbench, args)`` starts what those flags ask of a served session (the
  recording, the Foxglove bridge fed after each batch of steps) and returns a function that
  stops them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Callable

from app.cli import port_argument

DEFAULT_FOXGLOVE_PORT = 8765


def _mcap_path(text: str) -> str:
    if not text.endswith(".mcap"):
        raise argparse.ArgumentTypeError(f"expected a file name ending in .mcap, got {text!r}")
    parent = Path(text).parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: the folder {parent} does not exist")
    return text


def register(subparsers: Any) -> dict[str, Callable[[argparse.Namespace], int]]:
    """Add ``replay`` to ``navlab``'s subcommands; return its handler by name."""
    replay = subparsers.add_parser(
        "replay", help="open a recording (MCAP) in the page, with a timeline",
        description="Serve the page over a recording made with --record (or any MCAP in ROS 2 "
                    "types with navlab's topics): the robot, scan, TF, the map, plans, "
                    "particles and the behavior tree's statuses at each instant, with play, "
                    "pause, speed and a time slider. A file cut short by a crash replays as far "
                    "as it goes. Exit status: 0 after Ctrl-C, 2 for a file that cannot be read.",
        epilog="example: navlab run scenarios/seed_report.yaml --record run.mcap && "
               "navlab replay run.mcap --port 8081",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    replay.add_argument("file", metavar="FILE.mcap", help="the recording")
    replay.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1: this machine only)")
    replay.add_argument("--port", type=port_argument, default=8080,
                        help="port (default 8080; the next free one is taken if busy)")
    return {"replay": replay_command}


def add_record_flags(parser: argparse.ArgumentParser) -> None:
    """``--record FILE.mcap`` (run, serve) and, on serve, ``--foxglove [PORT]``."""
    parser.add_argument("--record", type=_mcap_path, default=None, metavar="FILE.mcap",
                        help="record the session's topics into FILE.mcap in ROS 2 types (cdr), "
                             "for Foxglove, ros2 bag and navlab replay")
    if parser.prog.split()[-1] == "serve":
        parser.add_argument("--foxglove", type=port_argument, nargs="?", const=DEFAULT_FOXGLOVE_PORT,
                            default=None, metavar="PORT",
                            help=f"also serve the topics live to Foxglove / Lichtblick over the "
                                 f"Foxglove WebSocket protocol on 127.0.0.1:PORT (default "
                                 f"{DEFAULT_FOXGLOVE_PORT})")


def replay_command(args: argparse.Namespace) -> int:
    from app.replay import serve_replay

    return serve_replay(args.file, host=args.host, port=args.port)


def start_serve_extras(workbench: Any, args: argparse.Namespace) -> Callable[[], None]:
    """Start ``--record`` and ``--foxglove`` for a served workbench; returns the stopper.
    Raises ValueError (with the flag) when one cannot start."""
    stoppers: list[Callable[[], None]] = []
    loop = workbench.loop
    record = getattr(args, "record", None)
    port = getattr(args, "foxglove", None)
    with loop.lock:
        if record is not None:
            try:
                loop.session.record(record)
            except ValueError as exc:
                raise ValueError(f"--record: {exc}") from None

            def stop_recording() -> None:
                with loop.lock:
                    loop.session.stop_recording()
            stoppers.append(stop_recording)
        if port is not None:
            from app.foxglove_bridge import FoxgloveBridge

            try:
                bridge = FoxgloveBridge(port=port)
            except Exception as exc:  # noqa: BLE001 - the SDK's errors are not typed
                raise ValueError(f"--foxglove: cannot listen on 127.0.0.1:{port}: {exc}") from None
            bridge.attach(loop.session)
            loop.after_steps.append(bridge.after_step)
            print(f"navlab: Foxglove bridge at {bridge.url}", flush=True)

            def stop_bridge() -> None:
                with loop.lock:
                    if bridge.after_step in loop.after_steps:
                        loop.after_steps.remove(bridge.after_step)
                    bridge.stop()
            stoppers.append(stop_bridge)

    def stop() -> None:
        for fn in reversed(stoppers):
            try:
                fn()
            except Exception as exc:  # noqa: BLE001 - stopping must go on
                print(f"navlab: while stopping: {type(exc).__name__}: {exc}", file=sys.stderr)
    return stop
