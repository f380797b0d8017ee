"""The ``navlab`` command line.

    navlab serve [--host 127.0.0.1] [--port 8080] [--seed N] [--speed 1]
                 [--allow-origin ORIGIN ...] [--per-client [--max-sessions N]
                 [--idle-timeout S]] [SCENARIO]
    navlab run SCENARIO [--seed N] [--out DIR] [--duration S] [--set node.param=value ...]
               [--no-plots] [--quiet]
    navlab check FILE ...
    navlab sweep SCENARIO --set node.param=v1,v2 ... [--seeds 0-19] [--jobs N | --ray ADDRESS]
    navlab grade EXERCISE SUBMISSION ... [--out DIR] [--jobs N] [--public]
    navlab --version

``SCENARIO`` is a scenario YAML file, or the name of one in ``scenarios/`` (``lab`` →
``scenarios/lab.yaml``); without it the session uses the default lab.

Only the page itself may connect to its WebSocket (``--allow-origin`` adds origins); with
``--host`` other than this machine's loopback the page needs the random token printed in its
URL. Exit status: 0 after Ctrl-C, 2 for a bad file or argument, 70 for an internal error
while reading the files, 1 when the web server cannot start.

``run`` carries out the scenario's task headless, as fast as the CPU allows (core.run_scenario)
and writes results.json, trajectories.csv and PNG plots into DIR; exit status 0 when the task
succeeded, 1 when it failed (or timed out), 2 for a bad file or argument, 70 for an internal
error. ``check`` validates behavior trees, URDFs, maps, worlds, ROS 2 parameter files and
scenarios (core.check) and prints every problem with file:line; exit status 1 if any file has
one, 2 for no such file.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

from core import paths

SPEED_CHOICES = ("pause", "1", "2", "5", "max")
EXIT_BAD_INPUT, EXIT_NO_SERVER, EXIT_INTERNAL = 2, 1, 70  # 70: EX_SOFTWARE (sysexits.h)
EXIT_TASK_FAILED = 1  # navlab run: the task failed; navlab check: a file has problems
SUBCOMMANDS = ("serve", "run", "check", "replay", "sweep", "grade")  # replay: app/cli_recording.py
MAX_SETS = 1000  # --set options in one run


def build_parser() -> argparse.ArgumentParser:
    """The argument parser for ``navlab`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="navlab", description="navlab: a web workbench for mobile-robot navigation.",
        epilog="example: navlab run scenarios/seed_report.yaml --out runs/seed",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"navlab {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    serve = sub.add_parser(
        "serve", help="start the web workbench",
        description="Start the workbench: a simulated P3DX in the lab, in your browser.",
        epilog="example: navlab serve lab_amcl --port 8080 --speed 2",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    serve.add_argument("scenario", nargs="?", metavar="SCENARIO", default=None,
                       help="scenario YAML file, or a name from scenarios/ (default: the lab)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to listen on (default 127.0.0.1: this machine only; "
                            "0.0.0.0 exposes the page to your network)")
    serve.add_argument("--port", type=port_argument, default=8080,
                       help="port (default 8080; the next free one is taken if busy)")
    serve.add_argument("--seed", type=_seed, default=None, help="random seed (overrides the scenario)")
    serve.add_argument("--speed", choices=SPEED_CHOICES, default="1",
                       help="initial simulation speed (default 1 = real time)")
    serve.add_argument("--allow-origin", action="append", type=_origin, default=[],
                       metavar="ORIGIN", dest="allow_origins",
                       help="also accept the page's WebSocket from this origin, e.g. "
                            "https://lab.example:8443 (repeatable; by default only the page "
                            "itself may connect)")
    serve.add_argument("--per-client", action="store_true",
                       help="one session per browser, each in its own process (a class on one "
                            "server; app/per_client.py); default: one shared session")
    serve.add_argument("--max-sessions", type=_positive_int, default=8, metavar="N",
                       help="with --per-client: sessions at most (default 8)")
    serve.add_argument("--idle-timeout", type=_duration, default=120.0, metavar="S",
                       help="with --per-client: a session ends S seconds after its last tab "
                            "closed (default 120)")
    _add_run_parser(sub)
    _add_check_parser(sub)
    from app import cli_sweep  # navlab sweep: settings x seeds (core.sweep)
    cli_sweep.add_parser(sub)
    from app import cli_grade  # navlab grade: exercises (core.grading)
    cli_grade.add_grade_parser(sub)
    from app import cli_recording  # it imports this module's port_argument
    cli_recording.add_record_flags(serve)
    cli_recording.add_record_flags(sub.choices["run"])
    parser.set_defaults(_recording_handlers=cli_recording.register(sub))
    return parser


def _add_run_parser(sub) -> None:
    run = sub.add_parser(
        "run", help="run a scenario headless and write results and plots",
        description="Run the scenario's task headless, as fast as the CPU allows, with a "
                    "progress bar; write results.json, trajectories.csv and PNG plots into "
                    "DIR. Exit status: 0 the task succeeded, 1 it failed, 2 bad input.",
        epilog="example: navlab run scenarios/seed_report.yaml --seed 3 --out runs/seed3 \\\n"
               "           --set controller_server.FollowPath.desired_linear_vel=0.4",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("scenario", metavar="SCENARIO",
                     help="scenario YAML file, or a name from scenarios/ (seed_report, ...)")
    run.add_argument("--seed", type=_seed, default=None, help="random seed (overrides the scenario)")
    run.add_argument("--out", default=None, metavar="DIR",
                     help="where results.json and the plots go (default runs/<scenario>-seed<N>)")
    run.add_argument("--duration", type=_duration, default=None, metavar="S",
                     help="simulated seconds at most (overrides the scenario's duration)")
    run.add_argument("--set", action="append", type=_parameter_set, default=[], dest="sets",
                     metavar="NODE.PARAM=VALUE",
                     help="set a parameter before the run, as ros2 param set (repeatable); "
                          "the node is the text before the first dot, e.g. "
                          "amcl.max_particles=500 or local_costmap/local_costmap."
                          "inflation_layer.inflation_radius=0.4")
    run.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    run.add_argument("--quiet", action="store_true", help="no progress bar, no summary table")


def _add_check_parser(sub) -> None:
    check = sub.add_parser(
        "check", help="validate trees, parameter files, maps, URDFs and scenarios",
        description="Check each FILE as navlab would load it: behavior trees (.xml), URDFs "
                    "(.xml/.urdf), map_server maps, world descriptions, ROS 2 parameter files "
                    "(Nav2, EKF/UKF, AMCL, SLAM) and scenarios (.yaml). Every problem is "
                    "printed with file:line; exit status 1 if there is any.",
        epilog="example: navlab check trees/*.xml scenarios/params/nav2_params.yaml maps/lab.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    check.add_argument("files", nargs="+", metavar="FILE", help="files to check")
    check.add_argument("--strict", action="store_true",
                       help="every parameter a node does not declare is a problem (by default "
                            "only those that look like a typo of a declared one)")


def _version() -> str:
    """The installed navlab's version (as core.run_scenario.navlab_version, without the engine)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("navlab")
    except PackageNotFoundError:
        return "0+unknown"


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds (a number > 0), got {text!r}") from None
    if not (math.isfinite(value) and 0 < value <= 86_400):
        raise argparse.ArgumentTypeError(f"expected seconds in (0, 86400], got {text}")
    return value


def _parameter_set(text: str) -> tuple[str, str, object]:
    """``NODE.PARAM=VALUE`` → (node, param, value); the value read as a YAML scalar or list
    (``ros2 param set`` does the same), never evaluated."""
    import yaml

    name, sep, raw = text.partition("=")
    node, dot, param = name.strip().partition(".")
    if not sep or not dot or not node.strip("/") or not param:
        raise argparse.ArgumentTypeError(f"expected NODE.PARAM=VALUE, got {text!r}")
    if len(raw) > 10_000:
        raise argparse.ArgumentTypeError(f"value of {name} longer than 10000 characters")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    if isinstance(value, dict) or value is None:
        value = raw
    return node, param, value


def _origin(text: str) -> str:
    from app.security import normalize_origin  # no viser import for --help

    try:
        return normalize_origin(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def int_argument(lo: int, hi: int | None, expected: str) -> Callable[[str], int]:
    """An argparse type for an integer in [lo, hi] (hi None: no bound); ``expected`` says
    what in the error, as in "expected a port number 0-65535, got 'http'"."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value
    return parse


port_argument = int_argument(0, 65535, "a port number 0-65535")
_seed = int_argument(0, None, "a non-negative integer")
_positive_int = int_argument(1, None, "a positive integer")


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


def load_session(scenario: Path | None, seed: int | None, command: str = "serve"):
    """``(Session, 0)``, or ``(None, exit status)`` after printing why it could not be built:
    a bad file (its error names file, line and field) is 2, anything else an internal error
    (70) reported with the file being read, never a traceback."""
    from core.bt import BTError
    from core.session import Session

    try:
        return Session(scenario, seed=seed), 0
    except (ValueError, BTError) as exc:  # every file error names its file, line and field
        print(f"navlab {command}: {exc}", file=sys.stderr)
        return None, EXIT_BAD_INPUT
    except OSError as exc:
        print(f"navlab {command}: cannot read {exc.filename or scenario}: {exc.strerror or exc}",
              file=sys.stderr)
        return None, EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - reported, not a traceback
        source = scenario if scenario is not None else "the default lab"
        print(f"navlab {command}: internal error while reading {source}: "
              f"{type(exc).__name__}: {str(exc)[:500]}", file=sys.stderr)
        return None, EXIT_INTERNAL


def serve(args: argparse.Namespace) -> int:
    """Build the session and the page, print the URL, and serve until Ctrl-C."""
    if getattr(args, "per_client", False):
        from app.per_client import serve_command
        return serve_command(args)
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
    from app import cli_recording
    try:  # --record, --foxglove
        stop_extras = cli_recording.start_serve_extras(workbench, args)
    except ValueError as exc:
        print(f"navlab serve: {exc}", file=sys.stderr)
        workbench.stop()
        return EXIT_BAD_INPUT
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # `kill` stops as cleanly as Ctrl-C
    print(f"navlab is running at {workbench.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("\nnavlab: stopping", flush=True)
    finally:
        stop_extras()
        workbench.stop()
    return 0


def apply_sets(session, sets: list[tuple[str, str, object]]) -> str | None:
    """Apply ``--set`` values, one atomic set per node; the first refusal as text, or None."""
    if len(sets) > MAX_SETS:
        return f"--set: at most {MAX_SETS} values, got {len(sets)}"
    by_node: dict[str, dict[str, object]] = {}
    for node, param, value in sets:
        by_node.setdefault(node, {})[param] = value
    from core.sweep import apply_node_values

    return apply_node_values(session, by_node)


def run(args: argparse.Namespace) -> int:
    """``navlab run``: the scenario's task headless; results and plots in ``--out``."""
    from app.run_report import run_with_progress
    from core.bt import BTError
    from core.scenario import ScenarioError

    try:
        scenario = resolve_scenario(args.scenario)
    except FileNotFoundError as exc:
        print(f"navlab run: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    session, status = load_session(scenario, args.seed, "run")
    if session is None:
        return status
    for warning in session.warnings:
        print(f"navlab run: warning: {warning}", file=sys.stderr)
    refused = apply_sets(session, args.sets)
    if refused is not None:
        print(f"navlab run: {refused}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.duration is not None:
        session.scenario.duration = args.duration
    out = Path(args.out) if args.out else Path("runs") / f"{scenario.stem}-seed{session.scenario.seed}"
    record = getattr(args, "record", None)  # --record, from app/cli_recording.py
    try:
        if record is not None:
            try:
                session.record(record)
            except ValueError as exc:
                print(f"navlab run: --record: {exc}", file=sys.stderr)
                return EXIT_BAD_INPUT
        try:
            results = run_with_progress(session, quiet=args.quiet)
        finally:
            if record is not None:
                session.stop_recording()
        written = results.write(out, plots=not args.no_plots)
    except (ScenarioError, BTError) as exc:  # a task or event the session refuses
        print(f"navlab run: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"navlab run: cannot write {exc.filename or out}: {exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - reported, not a traceback
        print(f"navlab run: internal error: {type(exc).__name__}: {str(exc)[:500]}",
              file=sys.stderr)
        return EXIT_INTERNAL
    if not args.quiet:
        from app.run_report import print_summary

        print_summary(results, written)
    return 0 if results.success else EXIT_TASK_FAILED


def check(args: argparse.Namespace) -> int:
    """``navlab check``: every problem of every file, file:line first."""
    from core.check import check_files

    reports = check_files(args.files, strict=args.strict)
    problems = 0
    for report in reports:
        for finding in report.findings:
            tag = "" if finding.problem else "note: "
            print(f"{tag}{finding.text}", file=sys.stdout if finding.problem else sys.stderr)
        count = sum(f.problem for f in report.findings)
        problems += count
        print(f"{report.path}: {report.kind}: " + ("ok" if not count else f"{count} problem"
                                                   f"{'s' if count > 1 else ''}"), file=sys.stderr)
    if any(r.kind == "unknown" and not r.path.is_file() for r in reports):
        return EXIT_BAD_INPUT
    return EXIT_TASK_FAILED if problems else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``navlab`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "serve":
        return serve(args)
    if args.command == "run":
        return run(args)
    if args.command == "check":
        return check(args)
    if args.command == "sweep":
        from app.cli_sweep import sweep
        return sweep(args)
    if args.command == "grade":
        from app.cli_grade import grade_command
        return grade_command(args)
    handlers = getattr(args, "_recording_handlers", None) or {}
    if args.command in handlers:  # replay, from app/cli_recording.py
        return handlers[args.command](args)
    parser.print_help()
    return 2


if __name__ == "__main__":
    sys.exit(main())
