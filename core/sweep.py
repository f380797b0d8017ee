"""Parameter sweeps: one scenario run over the product of parameter settings × seeds.

    >>> from core.sweep import Setting, SweepPlan, run_sweep
    >>> plan = SweepPlan("scenarios/seed_report.yaml",
    ...                  [Setting("ekf_filter_node", "process_noise_covariance", (0.01, 0.05), index=0)],
    ...                  seeds=[0, 1, 2])
    >>> outcome = run_sweep(plan, "runs/sweep", jobs=2)     # or ray_address="local"
    >>> outcome.summaries[0].ate["filtered"].mean

Every run is a fresh :class:`core.session.Session` of the scenario with its seed, the
configuration's values set through the parameter system (``set_parameters_atomically``, one
atomic set per node, as ``navlab run --set``) and then ``Session.run_scenario()``: the same
runner, and so the same numbers, as ``navlab run SCENARIO --seed N --set ...``. A
:class:`Setting` with an ``index`` changes one item of an array parameter (``[0]`` of the EKF's
``process_noise_covariance`` is the variance of x), the rest staying at the scenario's value.

Runs go to a pool of processes (``jobs``; 1 runs them here, one after the other) or to a Ray
cluster (``ray_address``: ``"local"`` starts a local instance, ``"auto"`` joins the running
one, or the head's address; Ray is the optional ``navlab[cluster]`` extra). Each run is
independent and seeded, so the results do not depend on where or in what order they ran.

``OUT/results.csv`` holds one row per run: the settings, the seed, the outcome, the simulated
time, path length, collisions, recoveries, and the ATE and RPE of each estimate the run has
(empty where it has none). Rows are written as runs finish, so an interrupted sweep loses
only the runs in flight; running the same sweep into the same ``OUT`` again skips every run
whose key (settings + seed) is already there. At the end the file is rewritten sorted by key
(configurations in the order of the product, then seeds): the same sweep gives the same file.
``summary.csv`` has one row per configuration (runs, success rate, mean / median / standard
deviation of each estimate's ATE and of the simulated time); ``sweep_ate.png``,
``sweep_success.png`` and ``sweep_time.png`` compare the configurations.

No wall-clock time goes into the files ("time" is the simulated time a run took to end).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import re
import signal
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from core.run_scenario import ESTIMATES, RunResults

MAX_RUNS = 100_000  # settings × seeds in one sweep
MAX_SEED = 2**32 - 1
RESULTS_FILE, SUMMARY_FILE, MANIFEST_FILE = "results.csv", "summary.csv", "sweep.json"
RAY_EXTRA_HINT = ("--ray needs Ray, the optional 'cluster' extra: pip install 'navlab[cluster]' "
                  "(ray==2.40.0)")
RUN_COLUMNS = ["outcome", "success", "sim_time_s", "path_length_m", "collisions", "recoveries",
               "goals_reached", "goals_total", "final_goal_error_m", "map_iou"]
ESTIMATE_COLUMNS = [f"{kind}_{name}_m" for name in ESTIMATES for kind in ("ate", "rpe")]
TAIL_COLUMNS = ["error"]
_INDEXED = re.compile(r"^(?P<param>.+?)\[(?P<index>\d{1,6})\]$")


class SweepError(ValueError):
    """A sweep that cannot run as asked (bad setting, bad seeds, a results folder of another
    sweep, Ray missing); nothing has run."""


# --- the plan -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Setting:
    """One swept parameter: ``node``'s ``param`` (item ``index`` of it when given) takes each of
    ``values`` in turn."""

    node: str
    param: str
    values: tuple[Any, ...]
    index: int | None = None

    @property
    def name(self) -> str:
        """The column name: ``node.param`` or ``node.param[index]``."""
        suffix = f"[{self.index}]" if self.index is not None else ""
        return f"{self.node.strip('/')}.{self.param}{suffix}"


@dataclass(frozen=True)
class SweepRun:
    """One run of the sweep: a configuration (one value per setting) and a seed."""

    config: tuple[Any, ...]
    seed: int


@dataclass
class SweepPlan:
    """The scenario (a YAML file), the settings whose product makes the configurations, the
    seeds, and optionally a duration that overrides the scenario's."""

    scenario: str | Path
    settings: list[Setting]
    seeds: list[int]
    duration: float | None = None

    def __post_init__(self) -> None:
        self.scenario = Path(self.scenario).resolve()
        self.settings = list(self.settings)
        self.seeds = list(self.seeds)
        if not self.seeds:
            raise SweepError("a sweep needs at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise SweepError(f"seeds: each seed once, got {self.seeds}")
        names = [s.name for s in self.settings]
        for name in names:
            if names.count(name) > 1:
                raise SweepError(f"--set {name}: given twice; list its values once, "
                                 f"comma-separated")
        for s in self.settings:
            if not s.values:
                raise SweepError(f"--set {s.name}: no values")
            if len({cell(v) for v in s.values}) != len(s.values):
                raise SweepError(f"--set {s.name}: a value is listed twice "
                                 f"({', '.join(cell(v) for v in s.values)})")
        if self.run_count > MAX_RUNS:
            raise SweepError(f"a sweep of at most {MAX_RUNS} runs, got {self.run_count} "
                             f"({len(self.configurations())} configurations x {len(self.seeds)} seeds)")

    @property
    def run_count(self) -> int:
        return math.prod(len(s.values) for s in self.settings) * len(self.seeds)

    def configurations(self) -> list[tuple[Any, ...]]:
        """Every combination of the settings' values, the first setting varying slowest."""
        return list(itertools.product(*(s.values for s in self.settings)))

    def runs(self) -> list[SweepRun]:
        """Configurations × seeds, in key order."""
        return [SweepRun(c, seed) for c in self.configurations() for seed in self.seeds]

    def key(self, run: SweepRun) -> tuple[str, ...]:
        return tuple(cell(v) for v in run.config) + (str(run.seed),)

    def label(self, config: Sequence[Any]) -> str:
        """A configuration as text: ``name=value, name=value`` (``default`` with no settings)."""
        return ", ".join(f"{s.name}={cell(v)}" for s, v in zip(self.settings, config)) or "default"

    def columns(self) -> list[str]:
        return [s.name for s in self.settings] + ["seed"] + RUN_COLUMNS + ESTIMATE_COLUMNS \
            + TAIL_COLUMNS

    def manifest(self) -> dict[str, Any]:
        return {"scenario": str(self.scenario), "duration": self.duration,
                "settings": [s.name for s in self.settings]}


def cell(value: Any) -> str:
    """A value as results.csv writes it: text as it is, anything else as JSON (floats as
    Python's shortest round-trip repr), so one value always gives one key."""
    if isinstance(value, str):
        return value
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return json.dumps(value)


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: ``0-19``, ``0,3,7`` or a mix (``0-4,10``): the seeds in the order given."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d{1,10})(?:\s*-\s*(\d{1,10}))?", part)
        if m is None:
            raise SweepError(f"--seeds: expected seeds like 0-19 or 0,3,7, got {text!r}")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise SweepError(f"--seeds: range {part} runs backwards")
        if hi > MAX_SEED:
            raise SweepError(f"--seeds: a seed is at most {MAX_SEED}, got {hi}")
        if hi - lo + 1 + len(seeds) > MAX_RUNS:
            raise SweepError(f"--seeds: at most {MAX_RUNS} seeds")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        raise SweepError(f"--seeds: a seed is given twice in {text!r}")
    return seeds


def split_values(text: str) -> list[str]:
    """``v1,v2,v3`` → its values, splitting on the commas outside brackets and quotes (so
    ``[1, 2],[3, 4]`` is two lists)."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth = max(0, depth - 1)
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def split_index(param: str) -> tuple[str, int | None]:
    """``process_noise_covariance[3]`` → (``process_noise_covariance``, 3); no index → None."""
    m = _INDEXED.match(param)
    if m is None:
        return param, None
    return m.group("param"), int(m.group("index"))


# --- one run ------------------------------------------------------------------------------


def apply_settings(session: Any, items: Iterable[tuple[Setting, Any]]) -> str | None:
    """Set each (setting, value) on ``session``: one atomic ``set_parameters_atomically`` per
    node, an indexed setting replacing one item of the parameter's present value. The first
    refusal as text (the parameter system's message), or None."""
    from core.validate import CommandError

    by_node: dict[str, dict[str, Any]] = {}
    for setting, value in items:
        values = by_node.setdefault(setting.node, {})
        if setting.index is None:
            values[setting.param] = value
            continue
        try:
            current = values.get(setting.param)
            if current is None:
                current = session.get_parameters(setting.node, [setting.param])[0]
        except CommandError as exc:
            return f"--set {setting.name}: {exc}"
        if not isinstance(current, list):
            return (f"--set {setting.name}: parameter '{setting.param}' of {setting.node} is "
                    f"not an array (it is {cell(current)}); set it without an index")
        if setting.index >= len(current):
            return (f"--set {setting.name}: index {setting.index} out of range: "
                    f"{setting.param} has {len(current)} items")
        current = list(current)
        current[setting.index] = value
        values[setting.param] = current
    return apply_node_values(session, by_node)


def apply_node_values(session: Any, by_node: dict[str, dict[str, Any]]) -> str | None:
    """``set_parameters_atomically`` once per node of ``by_node`` ({node: {param: value}}),
    for ``--set`` of ``navlab run`` and ``navlab sweep``: the first refusal as text, or None."""
    from core.validate import CommandError

    for node, values in by_node.items():
        try:
            result = session.set_parameters_atomically(node, values)
        except CommandError as exc:
            return f"--set {node}.{next(iter(values))}: {exc}"
        if not result.successful:
            return f"--set on {node}: {result.reason}"
    return None


def _number(value: float | int | None) -> str:
    if value is None:
        return ""
    value = float(value)
    return repr(value) if math.isfinite(value) else ""


def results_row(plan: SweepPlan, run: SweepRun, results: RunResults | None,
                error: str = "") -> dict[str, str]:
    """A results.csv row (every value as text) of ``run``; ``results`` None for a run that
    could not be carried out (``error`` says why)."""
    row = dict(zip(plan.columns(), plan.key(run)))
    if results is None:
        row.update({c: "" for c in RUN_COLUMNS + ESTIMATE_COLUMNS})
        row.update(outcome="error", success="False", error=error[:500])
        return row
    row.update(outcome=results.outcome, success=str(bool(results.success)),
               sim_time_s=_number(results.sim_time_s), path_length_m=_number(results.path_length_m),
               collisions=str(results.collisions), recoveries=str(results.recoveries),
               goals_reached=str(results.goals_reached), goals_total=str(results.goals_total),
               final_goal_error_m=_number(results.final_goal_error_m),
               map_iou=_number(results.map_iou), error="; ".join(results.error_messages)[:500])
    for name in ESTIMATES:
        errors = results.estimates.get(name)
        row[f"ate_{name}_m"] = _number(errors.ate_rmse_m) if errors else ""
        row[f"rpe_{name}_m"] = _number(errors.rpe_trans_rmse_m) if errors else ""
    return row


def run_one(plan: SweepPlan, run: SweepRun) -> dict[str, str]:
    """Carry out one run of the sweep (in whichever process or Ray worker) and return its row.
    A run the session refuses (a task it cannot start, an event that fails) gives a row with
    outcome ``error`` and the message, not an exception."""
    from core.bt import BTError
    from core.session import Session

    try:
        session = Session(plan.scenario, seed=run.seed)
        refused = apply_settings(session, zip(plan.settings, run.config))
        if refused is not None:
            return results_row(plan, run, None, refused)
        if plan.duration is not None:
            session.scenario.duration = plan.duration
        results = session.run_scenario()
    except (ValueError, BTError) as exc:  # ScenarioError / RunError / CommandError name the field
        return results_row(plan, run, None, str(exc))
    return results_row(plan, run, results)


def validate_plan(plan: SweepPlan) -> None:
    """Build the scenario once and apply every configuration to it, so that a bad node,
    parameter, index or value is refused (SweepError, with the parameter system's message)
    before anything runs. Scenario errors (ScenarioError, OSError) propagate."""
    from core.session import Session

    session = Session(plan.scenario, seed=plan.seeds[0])
    base = _base_values(session, plan)
    for setting in plan.settings:  # each value on its own first: the message names it
        for value in setting.values:
            refused = _apply_fresh(session, base, [(setting, value)])
            if refused is not None:
                raise SweepError(f"{refused} (value {cell(value)})")
    if len(plan.settings) > 1 and len(plan.configurations()) <= 1000:
        for config in plan.configurations():  # the nodes' own cross-checks
            refused = _apply_fresh(session, base, list(zip(plan.settings, config)))
            if refused is not None:
                raise SweepError(f"{refused} (configuration {plan.label(config)})")


def _apply_fresh(session: Any, base: dict[str, dict[str, Any]],
                 items: list[tuple[Setting, Any]]) -> str | None:
    """Put every swept parameter back to the scenario's value (``base``: node -> name ->
    value), then apply ``items``: each check starts from the same state."""
    for node, values in base.items():
        session.set_parameters_atomically(node, values)
    return apply_settings(session, items)


def _base_values(session: Any, plan: SweepPlan) -> dict[str, dict[str, Any]]:
    """The scenario's values of the swept parameters, by node."""
    from core.validate import CommandError

    base: dict[str, dict[str, Any]] = {}
    for setting in plan.settings:
        try:
            value = session.get_parameters(setting.node, [setting.param])[0]
        except CommandError as exc:
            raise SweepError(f"--set {setting.name}: {exc}") from None
        base.setdefault(setting.node, {})[setting.param] = value
    return base


# --- results.csv --------------------------------------------------------------------------


def read_results(path: Path, columns: list[str]) -> dict[tuple[str, ...], dict[str, str]]:
    """The complete rows of an earlier results.csv by key (a row cut short by an interrupt is
    dropped: it runs again). A file with other columns is another sweep's: SweepError."""
    if not path.is_file():
        return {}
    text = path.read_text(encoding="utf-8")
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        return {}
    if header != columns:
        raise SweepError(f"{path}:1: results of another sweep (columns {', '.join(header[:6])}"
                         f"...); give another --out, or delete the file")
    n_keys = columns.index("seed") + 1
    rows: dict[tuple[str, ...], dict[str, str]] = {}
    complete_text = text.endswith("\n")
    lines = list(reader)
    for i, values in enumerate(lines):
        last = i == len(lines) - 1
        if len(values) != len(columns) or (last and not complete_text) or not values[n_keys]:
            continue
        key = tuple(values[:n_keys])
        rows.setdefault(key, dict(zip(columns, values)))
    return rows


def _check_manifest(out: Path, plan: SweepPlan) -> None:
    path = out / MANIFEST_FILE
    mine = plan.manifest()
    if path.is_file():
        try:
            theirs = json.loads(path.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError):
            theirs = None
        if theirs != mine:
            raise SweepError(f"{out}: holds another sweep ({path.name}: "
                             f"{json.dumps(theirs)[:300]}); this one is {json.dumps(mine)}: "
                             f"give another --out")
    path.write_text(json.dumps(mine, indent=2) + "\n", encoding="utf-8")


def _write_csv(path: Path, columns: list[str], rows: Iterable[dict[str, str]]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow([row.get(c, "") for c in columns])
    os.replace(tmp, path)


def _sorted_rows(plan: SweepPlan, rows: dict[tuple[str, ...], dict[str, str]]
                 ) -> list[dict[str, str]]:
    """The plan's runs in key order, then rows of earlier sweeps into this folder with other
    values (kept, sorted by their text)."""
    order = {plan.key(r): i for i, r in enumerate(plan.runs())}
    return [rows[k] for k in sorted(rows, key=lambda k: (k not in order, order.get(k, 0), k))]


# --- summary ------------------------------------------------------------------------------


@dataclass
class Stats:
    """mean / median / sample standard deviation (n - 1; NaN for one value) of some runs."""

    n: int
    mean: float
    median: float
    std: float

    @classmethod
    def of(cls, values: Sequence[float]) -> "Stats | None":
        v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
        if not len(v):
            return None
        return cls(int(len(v)), float(v.mean()), float(np.median(v)),
                   float(v.std(ddof=1)) if len(v) > 1 else math.nan)


@dataclass
class ConfigSummary:
    """One configuration's runs summed up."""

    config: dict[str, str]  # setting name -> value text
    label: str
    runs: int
    successes: int
    sim_time: Stats | None
    path_length: Stats | None
    ate: dict[str, Stats] = field(default_factory=dict)  # estimate -> its ATE over the runs
    ate_values: dict[str, list[float]] = field(default_factory=dict, repr=False)
    sim_times: list[float] = field(default_factory=list, repr=False)

    @property
    def success_rate(self) -> float:
        return self.successes / self.runs if self.runs else 0.0


def _float(text: str) -> float:
    try:
        return float(text) if text else math.nan
    except ValueError:
        return math.nan


def summarize(plan: SweepPlan, rows: Sequence[dict[str, str]]) -> list[ConfigSummary]:
    """One summary per configuration of ``rows`` (in the rows' order)."""
    names = [s.name for s in plan.settings]
    groups: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for row in rows:
        groups.setdefault(tuple(row[n] for n in names), []).append(row)
    out = []
    for config, group in groups.items():
        times = [_float(r["sim_time_s"]) for r in group]
        summary = ConfigSummary(
            config=dict(zip(names, config)),
            label=", ".join(f"{n}={v}" for n, v in zip(names, config)) or "default",
            runs=len(group), successes=sum(r["success"] == "True" for r in group),
            sim_time=Stats.of(times), path_length=Stats.of([_float(r["path_length_m"])
                                                            for r in group]),
            sim_times=[t for t in times if math.isfinite(t)])
        for name in ESTIMATES:
            values = [_float(r[f"ate_{name}_m"]) for r in group]
            stats = Stats.of(values)
            if stats is not None:
                summary.ate[name] = stats
                summary.ate_values[name] = [v for v in values if math.isfinite(v)]
        out.append(summary)
    return out


def summary_columns(plan: SweepPlan, summaries: Sequence[ConfigSummary]) -> list[str]:
    names = [n for n in ESTIMATES if any(n in s.ate for s in summaries)]
    stats = ("mean", "median", "std")
    return ([s.name for s in plan.settings] + ["runs", "successes", "success_rate"]
            + [f"sim_time_{k}_s" for k in stats] + ["path_length_mean_m"]
            + [f"ate_{n}_{k}_m" for n in names for k in stats])


def write_summary(path: Path, plan: SweepPlan, summaries: Sequence[ConfigSummary]) -> Path:
    """summary.csv: one row per configuration."""
    columns = summary_columns(plan, summaries)
    rows = []
    for s in summaries:
        row = dict(s.config, runs=str(s.runs), successes=str(s.successes),
                   success_rate=repr(s.success_rate),
                   path_length_mean_m=_number(s.path_length.mean if s.path_length else None))
        for k in ("mean", "median", "std"):
            row[f"sim_time_{k}_s"] = _number(getattr(s.sim_time, k) if s.sim_time else None)
            for name, st in s.ate.items():
                row[f"ate_{name}_{k}_m"] = _number(getattr(st, k))
        rows.append(row)
    _write_csv(path, columns, rows)
    return path


def write_plots(out: Path, summaries: Sequence[ConfigSummary]) -> list[Path]:
    """Box plots of each estimate's ATE and of the simulated time per configuration, and a
    bar chart of the success rate."""
    from core.io.run_plots import COLOURS, LABELS, _pyplot

    plt = _pyplot()
    labels = ["\n".join(s.config.values()) or "default" for s in summaries]  # values only
    xlabel = " / ".join(summaries[0].config) if summaries else ""  # the settings' names
    rotation = 30 if len(summaries) > 6 else 0

    def ticks(ax) -> None:
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8, rotation=rotation)
        ax.set_xlabel(xlabel, fontsize=8)
    names = [n for n in ESTIMATES if any(n in s.ate for s in summaries)]
    written = []
    width = max(6.0, 1.3 * len(summaries) + 2)
    fig, axes = plt.subplots(max(1, len(names)), 1, figsize=(width, 2.8 * max(1, len(names))),
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        data = [s.ate_values.get(name, []) for s in summaries]
        box = ax.boxplot([d if d else [math.nan] for d in data], patch_artist=True)
        for patch in box["boxes"]:
            patch.set_facecolor(COLOURS.get(name, "tab:gray"))
            patch.set_alpha(0.5)
        ax.set_ylabel("ATE (m)")
        ax.set_title(LABELS.get(name, name), fontsize=10)
        ticks(ax)
        ax.grid(axis="y", alpha=0.3)
    if not names:
        axes[0, 0].text(0.5, 0.5, "no estimate in these runs", ha="center")
    fig.tight_layout()
    written.append(out / "sweep_ate.png")
    fig.savefig(written[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(width, 3.2))
    ax.bar(range(1, len(summaries) + 1), [100 * s.success_rate for s in summaries],
           color="tab:green", alpha=0.7)
    for i, s in enumerate(summaries, start=1):
        ax.text(i, 100 * s.success_rate + 1, f"{s.successes}/{s.runs}", ha="center", fontsize=8)
    ax.set_ylim(0, 110)
    ax.set_ylabel("success rate (%)")
    ticks(ax)
    fig.tight_layout()
    written.append(out / "sweep_success.png")
    fig.savefig(written[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(width, 3.2))
    ax.boxplot([s.sim_times if s.sim_times else [math.nan] for s in summaries])
    ax.set_ylabel("simulated time to the end (s)")
    ticks(ax)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    written.append(out / "sweep_time.png")
    fig.savefig(written[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)
    return written


# --- the sweep ----------------------------------------------------------------------------


@dataclass
class SweepOutcome:
    """What ``run_sweep`` did: the rows of results.csv (sorted), how many runs it carried out
    now and how many it found done, the summaries, the files written, and whether it was
    interrupted (then results.csv holds what finished and a re-run resumes)."""

    rows: list[dict[str, str]]
    ran: int
    skipped: int
    summaries: list[ConfigSummary]
    written: list[Path]
    interrupted: bool = False


Progress = Callable[[dict[str, str], int, int], None]  # (row, runs done, runs in the plan)


def run_sweep(plan: SweepPlan, out: str | Path, jobs: int | None = None,
              ray_address: str | None = None, progress: Progress | None = None,
              plots: bool = True, validate: bool = True) -> SweepOutcome:
    """Run every run of ``plan`` not already in ``out/results.csv``, in ``jobs`` processes
    (default: the machine's cores; 1: here) or on Ray (``ray_address``), writing each row as
    it finishes; then rewrite results.csv sorted and write summary.csv and the plots.
    ``progress(row, done, total)`` after each run (done counts the skipped ones too).
    A KeyboardInterrupt (Ctrl-C, or raised by ``progress``) stops the sweep with the finished
    rows saved: the outcome says ``interrupted``."""
    if validate:
        validate_plan(plan)
    if ray_address is not None:  # refused before anything runs
        check_ray(ray_address)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    columns = plan.columns()
    results_path = out / RESULTS_FILE
    done = read_results(results_path, columns)
    _check_manifest(out, plan)
    pending = [r for r in plan.runs() if plan.key(r) not in done]
    skipped = plan.run_count - len(pending)
    _write_csv(results_path, columns, _sorted_rows(plan, done))  # drops a row cut short
    ran, interrupted = 0, False
    with results_path.open("a", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")

        def record(row: dict[str, str]) -> None:
            nonlocal ran
            writer.writerow([row.get(c, "") for c in columns])
            f.flush()
            done[tuple(row[c] for c in columns[:columns.index("seed") + 1])] = row
            ran += 1
            if progress is not None:
                progress(row, skipped + ran, plan.run_count)

        try:
            if not pending:
                pass
            elif ray_address is not None:
                _run_on_ray(plan, pending, record, ray_address, jobs)
            elif (jobs or os.cpu_count() or 1) <= 1 or len(pending) == 1:
                for run in pending:
                    record(run_one(plan, run))
            else:
                _run_in_processes(plan, pending, record, jobs or os.cpu_count() or 1)
        except KeyboardInterrupt:
            interrupted = True
    rows = _sorted_rows(plan, done)
    _write_csv(results_path, columns, rows)
    in_plan = {plan.key(r) for r in plan.runs()}
    n_keys = columns.index("seed") + 1
    summaries = summarize(plan, [r for r in rows if tuple(r[c] for c in columns[:n_keys]) in in_plan])
    written = [results_path, write_summary(out / SUMMARY_FILE, plan, summaries)]
    if plots and summaries:
        written += write_plots(out, summaries)
    return SweepOutcome(rows, ran, skipped, summaries, written, interrupted)


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops handing out runs."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_in_processes(plan: SweepPlan, pending: list[SweepRun],
                      record: Callable[[dict[str, str]], None], jobs: int) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # forkserver: the workers fork from a fresh one-thread process that has imported the
    # engine, not from this one, whose progress bar (a thread) may hold a lock at the fork
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["core.session", "core.sweep"])
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(pending)), mp_context=context,
                               initializer=_ignore_sigint)
    futures = {pool.submit(run_one, plan, run) for run in pending}
    try:
        while futures:
            finished, futures = wait(futures, return_when=FIRST_COMPLETED)
            for future in sorted(finished, key=id):
                record(future.result())
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        for future in futures:  # the runs already going finish and are kept
            if not future.cancelled():
                try:
                    record(future.result())
                except (KeyboardInterrupt, Exception):  # noqa: BLE001 - a second Ctrl-C
                    break
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise SweepError(RAY_EXTRA_HINT) from None
    return ray


def check_ray(address: str) -> None:
    """SweepError unless Ray is installed and, for a ``HOST:PORT`` address, a head answers."""
    ray = _import_ray()
    if address not in ("local", "auto") and not ray.is_initialized():
        _check_reachable(address)


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A ``HOST:PORT`` head (the GCS port, 6379 by default) must accept a TCP connection
    within ``timeout_s``: Ray itself retries an unreachable one for minutes."""
    import socket

    if "://" in address:  # ray://HOST:PORT (Ray Client): Ray's own checks
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise SweepError(f"--ray {address}: expected local, auto or HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise SweepError(f"--ray {address}: no Ray head answers there ({exc.strerror or exc}); "
                         f"start one with `ray start --head`, or use --ray local") from None


def _run_on_ray(plan: SweepPlan, pending: list[SweepRun],
                record: Callable[[dict[str, str]], None], address: str,
                jobs: int | None) -> None:
    """Each run a Ray task of one CPU. ``address``: ``local`` (a new local instance of
    ``jobs`` CPUs), ``auto`` (the cluster this machine belongs to) or the head's address.
    Where Ray is already initialised (``ray.init`` in this process) that instance is used.
    Every node of a cluster needs navlab installed and the scenario's files at the same path."""
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address == "local":
            if jobs:
                kwargs["num_cpus"] = jobs
        else:
            kwargs["address"] = address
        try:
            ray.init(**kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise SweepError(f"--ray {address}: cannot reach a Ray cluster: {exc}") from None
        started = True
    try:
        task = ray.remote(num_cpus=1)(run_one)
        plan_ref = ray.put(plan)
        refs = [task.remote(plan_ref, run) for run in pending]
        try:
            while refs:
                ready, refs = ray.wait(refs, num_returns=1)
                for ref in ready:
                    record(ray.get(ref))
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()
