"""``navlab run``'s terminal output (rich): a progress bar while it runs, a summary at the end.

The bar shows simulated time against the scenario's duration, the real-time factor (simulated
seconds per second of wall time: measured here, never in core, so results stay
deterministic) and the task's state. The summary is two tables: the run, and each estimate's
ATE / RPE against ground truth.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn
from rich.table import Table

if TYPE_CHECKING:
    from core.run_scenario import RunResults, RunState
    from core.session import Session


class _Clock:
    """Wall time of the run, for the real-time factor."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.sim_s = 0.0

    def factor(self, sim_s: float) -> float:
        self.sim_s = sim_s
        wall = time.perf_counter() - self.start
        return sim_s / wall if wall > 0 else 0.0


LAST_REAL_TIME_FACTOR: list[float] = [0.0]  # the last run's, for the summary


def run_with_progress(session: "Session", quiet: bool = False,
                      console: Console | None = None) -> "RunResults":
    """``session.run_scenario()`` with a rich progress bar on stderr (none when ``quiet``)."""
    clock = _Clock()
    if quiet:
        results = session.run_scenario()
        LAST_REAL_TIME_FACTOR[0] = clock.factor(results.sim_time_s)
        return results
    console = console or Console(stderr=True)
    columns = (TextColumn("[bold]{task.fields[scenario]}"), BarColumn(),
               TextColumn("sim {task.completed:6.1f} / {task.total:.0f} s"),
               TextColumn("x{task.fields[rtf]:5.1f} real time"),
               TextColumn("{task.fields[state]}"))
    duration = session.scenario.duration
    with Progress(*columns, console=console, transient=False) as progress:
        bar = progress.add_task("run", total=duration, scenario=session.scenario.name,
                                rtf=0.0, state="starting")

        def show(state: "RunState") -> None:
            progress.update(bar, completed=min(state.sim_time_s, duration),
                            rtf=clock.factor(state.sim_time_s), state=state.task_state)

        results = session.run_scenario(show)
        progress.update(bar, completed=min(results.sim_time_s, duration), state=results.outcome)
    LAST_REAL_TIME_FACTOR[0] = clock.factor(results.sim_time_s)
    return results


def summary_tables(results: "RunResults") -> list[Table]:
    """The run's table and the estimates' table."""
    run = Table(title=f"{results.scenario} (seed {results.seed}, navlab {results.navlab_version})",
                show_header=False)
    run.add_column("what", style="bold")
    run.add_column("value")
    outcome = f"[green]{results.outcome}" if results.success else f"[red]{results.outcome}"
    rows = [("task", results.task), ("outcome", outcome),
            ("simulated time", f"{results.sim_time_s:.1f} s"),
            ("real-time factor", f"x{LAST_REAL_TIME_FACTOR[0]:.1f}"),
            ("path length", f"{results.path_length_m:.2f} m"),
            ("collisions", str(results.collisions)), ("recoveries", str(results.recoveries))]
    if results.goals_total:
        rows.append(("goals reached", f"{results.goals_reached} / {results.goals_total}"))
    if results.final_goal_error_m is not None:
        rows.append(("true distance to the last goal", f"{results.final_goal_error_m:.2f} m"))
    if results.error_codes:
        rows.append(("error codes", ", ".join(map(str, results.error_codes))))
    for message in results.error_messages[:5]:
        rows.append(("error", message))
    if results.map_iou is not None:
        rows.append(("map IoU (free space)", f"{results.map_iou:.3f}"))
    for event in results.events[:10]:
        rows.append(("event", event))
    for row in rows:
        run.add_row(*row)
    est = Table(title="estimates against ground truth")
    for column in ("topic", "ATE m", "max m", "final m", "RPE m/1s", "RPE °/1s"):
        est.add_column(column, justify="left" if column == "topic" else "right")
    for e in results.estimates.values():
        est.add_row(e.topic, f"{e.ate_rmse_m:.3f}", f"{e.ate_max_m:.3f}",
                    f"{e.final_error_m:.3f}", f"{e.rpe_trans_rmse_m:.4f}",
                    f"{e.rpe_rot_rmse_deg:.2f}")
    return [run, est]


def print_summary(results: "RunResults", written: list[Path], console: Console | None = None) -> None:
    """The summary tables and the files written, on stdout."""
    console = console or Console()
    for table in summary_tables(results):
        console.print(table)
    if written:
        console.print("wrote " + ", ".join(str(p) for p in written))
