"""``navlab sweep``: a scenario over the product of parameter settings × seeds (core.sweep).

    navlab sweep SCENARIO --set NODE.PARAM=v1,v2,v3 [--set ...] [--seeds 0-19 | 0,3,7]
                 [--jobs N | --ray ADDRESS] [--out DIR] [--duration S] [--no-plots] [--quiet]

Each ``--set`` is parsed as ``navlab run --set`` parses one (app.cli: the value read as a YAML
scalar or list, never evaluated), once per comma-separated value; several ``--set`` multiply.
``PARAM[i]`` sets item i of an array parameter. Every setting is checked against the scenario's
nodes before anything runs. A rich progress bar runs while the sweep does; at the end a table
per configuration, and results.csv, summary.csv and the plots in DIR. Ctrl-C stops it with the
finished runs saved; the same command resumes. Exit status: 0 done, 2 bad input, 130
interrupted (resume with the same command).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from app.cli import int_argument

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C
MAX_JOBS = 1024


def add_parser(sub) -> None:
    """Register ``navlab sweep`` on the ``navlab`` subparsers."""
    sweep = sub.add_parser(
        "sweep", help="run a scenario over parameter settings x seeds, in parallel or on Ray",
        description="Run the scenario once per combination of the --set values and per seed, "
                    "in parallel processes (or on a Ray cluster with --ray); write "
                    "results.csv (one row per run), summary.csv (one per configuration) and "
                    "box plots into DIR. Re-running into the same DIR skips the runs done.",
        epilog="example: navlab sweep seed_report --seeds 0-19 \\\n"
               "           --set ekf_filter_node.process_noise_covariance[0]=0.01,0.05,0.1",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sweep.add_argument("scenario", metavar="SCENARIO",
                       help="scenario YAML file, or a name from scenarios/ (seed_report, ...)")
    sweep.add_argument("--set", action="append", default=[], dest="sets",
                       metavar="NODE.PARAM=V1,V2,...",
                       help="the values a parameter takes (repeatable: the sets multiply); "
                            "PARAM[i] sets item i of an array, e.g. "
                            "ekf_filter_node.process_noise_covariance[0]=0.01,0.05")
    sweep.add_argument("--seeds", default=None, metavar="SEEDS",
                       help="seeds: 0-19, 0,3,7 or a mix (default: the scenario's seed)")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                       help="parallel processes (default: the machine's cores; 1: one at a time)")
    where.add_argument("--ray", default=None, metavar="ADDRESS",
                       help="run on Ray: 'local' starts a local instance, 'auto' joins this "
                            "machine's cluster, or the head's address (needs navlab[cluster])")
    sweep.add_argument("--out", default=None, metavar="DIR",
                       help="where results.csv, summary.csv and the plots go "
                            "(default runs/sweep-<scenario>)")
    sweep.add_argument("--duration", type=_duration, default=None, metavar="S",
                       help="simulated seconds at most per run (overrides the scenario's)")
    sweep.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar, no summary table")


_jobs = int_argument(1, MAX_JOBS, f"1 to {MAX_JOBS} processes")


def _duration(text: str) -> float:
    from app.cli import _duration as run_duration  # navlab run's --duration

    return run_duration(text)


def parse_settings(texts: list[str]):
    """``--set`` texts → core.sweep.Setting list; ValueError naming the bad one."""
    from app.cli import _parameter_set
    from core.sweep import Setting, split_index, split_values

    settings = []
    for text in texts:
        name, sep, raw = text.partition("=")
        if not sep:
            raise ValueError(f"--set: expected NODE.PARAM=V1,V2,..., got {text!r}")
        parsed = []
        for value_text in split_values(raw):
            if not value_text:
                raise ValueError(f"--set {name.strip()}: an empty value in {raw!r}")
            try:
                parsed.append(_parameter_set(f"{name}={value_text}"))
            except argparse.ArgumentTypeError as exc:
                raise ValueError(f"--set: {exc}") from None
        node, param = parsed[0][0], parsed[0][1]
        param, index = split_index(param)
        settings.append(Setting(node, param, tuple(v for _, _, v in parsed), index=index))
    return settings


def sweep(args: argparse.Namespace) -> int:
    """``navlab sweep``: check everything, run what is not done yet, report."""
    from app.cli import EXIT_BAD_INPUT, EXIT_INTERNAL, resolve_scenario
    from core.bt import BTError
    from core.scenario import load_scenario
    from core.sweep import SweepError, SweepPlan, parse_seeds, validate_plan

    def refuse(message: str) -> int:
        print(f"navlab sweep: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT

    scenario = None
    try:
        scenario = resolve_scenario(args.scenario)
        settings = parse_settings(args.sets)
        seeds = parse_seeds(args.seeds) if args.seeds is not None else [load_scenario(scenario).seed]
        plan = SweepPlan(scenario, settings, seeds, duration=args.duration)
        validate_plan(plan)
        if args.ray is not None:
            from core.sweep import check_ray

            check_ray(args.ray)
    except FileNotFoundError as exc:
        return refuse(str(exc))
    except (ValueError, BTError) as exc:  # SweepError, ScenarioError: file:line:field
        return refuse(str(exc))
    except OSError as exc:
        return refuse(f"cannot read {exc.filename or scenario}: {exc.strerror or exc}")
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{scenario.stem}"
    try:
        outcome = _run(plan, out, args)
    except SweepError as exc:
        return refuse(str(exc))
    except OSError as exc:
        return refuse(f"cannot write {exc.filename or out}: {exc.strerror or exc}")
    except Exception as exc:  # noqa: BLE001 - reported, not a traceback
        print(f"navlab sweep: internal error: {type(exc).__name__}: {str(exc)[:500]}",
              file=sys.stderr)
        return EXIT_INTERNAL
    if not args.quiet:
        print_summary(plan, outcome)
    if outcome.interrupted:
        print(f"navlab sweep: interrupted: {len(outcome.rows)} of {plan.run_count} runs in "
              f"{out / 'results.csv'}; the same command resumes", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def _run(plan, out: Path, args: argparse.Namespace):
    from core.sweep import run_sweep

    kwargs = dict(jobs=args.jobs, ray_address=args.ray, plots=not args.no_plots, validate=False)
    if args.quiet:
        return run_sweep(plan, out, **kwargs)
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    console = Console(stderr=True)
    where = f"Ray {args.ray}" if args.ray else f"{args.jobs or 'all'} jobs"
    columns = (TextColumn(f"[bold]sweep {plan.scenario.stem}[/] ({where})"), BarColumn(),
               MofNCompleteColumn(), TextColumn("runs"), TimeElapsedColumn(),
               TimeRemainingColumn(), TextColumn("{task.fields[last]}"))
    with Progress(*columns, console=console) as progress:
        bar = progress.add_task("sweep", total=plan.run_count, last="")

        def show(row: dict[str, str], done: int, total: int) -> None:
            progress.update(bar, completed=done, last=f"seed {row['seed']}: {row['outcome']}")

        return run_sweep(plan, out, progress=show, **kwargs)


def _fmt(stats, digits: int = 3, unit: str = "") -> str:
    if stats is None:
        return "-"
    text = f"{stats.mean:.{digits}f}"
    if not math.isnan(stats.std):
        text += f" ± {stats.std:.{digits}f}"
    return f"{text} ({stats.median:.{digits}f}){unit}"


def print_summary(plan, outcome) -> None:
    """The per-configuration table (rich) and the files written."""
    from rich.console import Console
    from rich.table import Table

    from core.io.run_plots import LABELS

    console = Console() if sys.stdout.isatty() else Console(width=200)  # a file: no wrapping
    names = [n for n in LABELS if any(n in s.ate for s in outcome.summaries)]
    table = Table(title=f"sweep of {plan.scenario.name}: {outcome.ran} runs now, "
                        f"{outcome.skipped} found done (mean ± std, median)")
    table.add_column("configuration", style="bold")
    table.add_column("runs", justify="right")
    table.add_column("success", justify="right")
    table.add_column("sim time (s)", justify="right")
    for name in names:
        table.add_column(f"ATE {name} (m)", justify="right")
    for s in outcome.summaries:
        rate = f"{100 * s.success_rate:.0f}%"
        table.add_row(s.label, str(s.runs), f"[green]{rate}" if s.successes == s.runs else
                      f"[red]{rate}", _fmt(s.sim_time, 1),
                      *(_fmt(s.ate.get(n)) for n in names))
    console.print(table)
    errors = [r for r in outcome.rows if r["outcome"] == "error"]
    for row in errors[:5]:
        console.print(f"seed {row['seed']}: error: {row['error']}", style="red", markup=False)
    for path in outcome.written:
        console.print(f"wrote {path}", markup=False)
