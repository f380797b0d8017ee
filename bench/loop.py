"""Loop benchmark: the real-time factor of the whole navigating loop, and where its time goes.

    python bench/loop.py [--seconds 120] [--warmup 3] [--breakdown | --profile 20]
                         [--config "ekf + amcl" ...]

The P3DX drives a fixed round of four goals across the lab (Nav2's default tree, replanning at
1 Hz, RPP, both costmaps, the people walking) for ``--seconds`` of simulated time, in three
configurations side by side in one run:

* ``wheel + truth``: odom → base from wheel odometry, map → odom from the simulator (the peer:
  navigation alone);
* ``ekf + truth``: the default lab, wheel + lidar odometry (KISS-ICP) fused by the EKF;
* ``ekf + amcl``: the seed report's setup, the same fusion with nav2_amcl on the lab map
  (target: ≥ 20× real time).

The real-time factor is simulated seconds over the process CPU seconds the loop used
(``time.process_time``: what the loop costs, not what other programs on the machine took).
``--breakdown`` adds, per configuration, each component's own CPU time per simulated second
(its update, or its topic callbacks), the way a profiler's "tottime" splits a run.
``--config`` (repeatable) runs only the named configurations; the first one run is the peer.
``--profile N`` runs each configuration under cProfile instead and prints its N heaviest
functions by own time ("tottime") and by time including callees ("cumtime"), and the own time
summed by subsystem (:data:`SUBSYSTEMS`); a profiler makes Python calls dearer, so read shares,
not the RTF, from it.
``--warmup`` (simulated seconds, default 3) first drives a throwaway session of each
configuration, untimed: numba loads its compiled kernels from the cache on their first call,
and compiles them again (seconds of CPU) when their source file has changed since, which is a
cost of editing the code, not of the loop (a first run after an edit read 17.8× where the next
read 21×). Its CPU time is printed beside the table; ``--warmup 0`` times everything.
``--repeat N`` runs the configurations N times, interleaved, and prints each one's best run and
its median and range: every run does the same work (one seed), yet on this 2-core machine the
same code reads ±25 % from run to run even when it is otherwise idle, so one run says little;
the best run is the least disturbed, and "vs peer" compares best runs.
To compare two versions of the code, run both at the same time (CPU time, so each is charged
only its own work) and compare per component.
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import pstats
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core.scenario import load_scenario  # noqa: E402
from core.session import Session  # noqa: E402

GOALS = [(8.0, 1.0, 0.0), (8.0, 3.3, 3.14), (1.0, 3.3, 3.14), (1.45, 1.0, 1.57)]
CONFIGS = {
    "wheel + truth": {"odometry": "wheel", "localization": "ground_truth"},
    "ekf + truth": {"odometry": "ekf", "localization": "ground_truth"},
    "ekf + amcl": {"scenario": "lab_amcl.yaml"},
}


# Own time (cProfile tottime) grouped by where the code lives, first match wins.
SUBSYSTEMS = [
    ("lidar odometry: KISS-ICP (C++)", ("kiss_icp",)),
    ("lidar odometry: laser_scan_matcher", ("core/estimation/laser_scan_matcher",)),
    ("EKF (robot_localization)", ("core/estimation/robot_localization",)),
    ("AMCL", ("core/estimation/amcl",)),
    ("simulator: physics (pymunk)", ("pymunk", "core/sim/p3dx", "core/sim/people",
                                     "core/sim/encoders", "core/sim/simulator")),
    ("simulator: lidar ray casting", ("core/sim/lidar", "core/sim/world")),
    ("simulator: topics (ros_interface)", ("core/sim/",)),
    ("costmaps (layers, footprint)", ("core/nav/layers", "core/nav/costmap", "core/nav/footprint",
                                      "core/laser_geometry")),
    ("planner", ("core/nav/planner",)),
    ("controller (RPP, controller_server)", ("core/nav/controller", "core/nav/checkers")),
    ("behavior tree (core/bt, nav BT plugins)", ("core/bt/", "core/nav/behavior_tree",
                                                 "core/nav/navigators", "core/nav/bt_")),
    ("action servers, other nav", ("core/nav/",)),
    ("TF (buffer, transforms, robot_state_publisher)", ("core/tf/",)),
    ("topics, messages, geometry", ("core/topics", "core/messages", "core/geometry")),
    ("scheduler, session loop", ("core/component", "core/session", "core/clock")),
]


def subsystem_of(filename: str, function: str) -> str | None:
    """The SUBSYSTEMS entry a function belongs to; None for library code (numpy, builtins,
    numba's dispatcher, the standard library) outside the named packages."""
    where = filename if filename != "~" else function
    for name, needles in SUBSYSTEMS:
        if any(n in where for n in needles):
            return name
    return None


def by_subsystem(stats: pstats.Stats) -> collections.Counter:
    """Own time per subsystem; a library function's own time goes to whoever called it (in
    proportion to the time each caller spent in it, up the callers until project code)."""
    out: collections.Counter = collections.Counter()

    def charge(key: tuple, seconds: float, depth: int) -> None:
        owner = subsystem_of(key[0], key[2])
        callers = stats.stats[key][4] if key in stats.stats else {}
        if owner is not None or not callers or depth > 8:
            out[owner or "other (library code called from outside)"] += seconds
            return
        total = sum(c[2] for c in callers.values()) or 1.0
        for caller, c in callers.items():
            charge(caller, seconds * c[2] / total, depth + 1)

    for key, row in stats.stats.items():
        charge(key, row[2], 0)
    return out


def print_profile(stats: pstats.Stats, top: int, seconds: float) -> None:
    """The top functions by tottime and by cumtime, and the own time per subsystem."""
    total = sum(row[2] for row in stats.stats.values())
    rows = [(f"{Path(f).name if f != '~' else ''}:{line}({fn})", row)
            for (f, line, fn), row in stats.stats.items()]
    for title, index in (("own time (tottime)", 2), ("time with callees (cumtime)", 3)):
        print(f"  top {top} by {title}: own and cumulative ms per simulated second (under the "
              f"profiler), calls per simulated second")
        for name, (cc, nc, tt, ct, _) in sorted(rows, key=lambda r: -r[1][index])[:top]:
            print(f"    {tt / seconds * 1e3:7.2f} {ct / seconds * 1e3:8.2f} {nc / seconds:8.0f}/s  {name}")
    print("  own time by subsystem (library calls charged to their callers)")
    for name, spent in by_subsystem(stats).most_common():
        print(f"    {100 * spent / total:5.1f}%  {spent / seconds * 1e3:7.2f} ms/s  {name}")


class Breakdown:
    """Each component's and each subscriber's own CPU time (nested calls subtracted)."""

    def __init__(self, session: Session) -> None:
        self.seconds: collections.Counter[str] = collections.Counter()
        self._stack: list[float] = []
        for entry in session.scheduler._entries:
            c = entry.component
            c.update = self._wrap(f"{c.name} (update, {c.rate_hz:g} Hz)", c.update)
        for name, topic in session.topics._topics.items():
            topic.subscribers = [
                (self._wrap(f"{name} → {getattr(cb, '__qualname__', cb)}", cb), info)
                for cb, info in topic.subscribers]

    def _wrap(self, label: str, fn: Callable) -> Callable:
        def timed(*args, **kwargs):
            start = time.process_time()
            self._stack.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                inner = self._stack.pop()
                spent = time.process_time() - start
                self.seconds[label] += spent - inner
                if self._stack:
                    self._stack[-1] += spent
        return timed


def make_session(config: dict) -> Session:
    config = dict(config)
    scenario = load_scenario(ROOT / "scenarios" / config.pop("scenario", "lab.yaml"))
    for field, value in config.items():
        setattr(scenario, field, value)
    return Session(scenario)


def drive(session: Session, seconds: float) -> tuple[float, int]:
    """The round of goals for ``seconds`` of simulated time; returns (CPU s, goals reached)."""
    start, end, sent, reached = time.process_time(), session.time + seconds, 0, 0
    while session.time < end:
        session.go_to_pose(*GOALS[sent % len(GOALS)])
        sent += 1
        while not session.is_task_complete() and session.time < end:
            session.run(1.0)
        if session.is_task_complete() and session.get_result().name == "SUCCEEDED":
            reached += 1
    return time.process_time() - start, reached


def warm_up(config: dict, seconds: float) -> float:
    """Drive a throwaway session of ``config`` for ``seconds``; returns its CPU seconds."""
    if seconds <= 0:
        return 0.0
    start = time.process_time()
    drive(make_session(config), seconds)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="simulated seconds each")
    parser.add_argument("--warmup", type=float, default=3.0,
                        help="simulated seconds of an untimed session first (numba's kernels)")
    parser.add_argument("--breakdown", action="store_true", help="CPU time per component")
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="cProfile each configuration; print its N heaviest functions")
    parser.add_argument("--config", action="append", choices=sorted(CONFIGS),
                        help="run only this configuration (repeatable); default: all three")
    parser.add_argument("--repeat", type=int, default=1, metavar="N",
                        help="run the configurations N times, interleaved; print best and median")
    args = parser.parse_args()
    if not args.seconds > 0:
        parser.error(f"--seconds: expected > 0, got {args.seconds}")
    if not 0 <= args.warmup <= 60:
        parser.error(f"--warmup: expected 0 to 60 simulated seconds, got {args.warmup}")
    if args.profile < 0 or (args.profile and args.breakdown):
        parser.error("--profile: expected N >= 1, and not together with --breakdown")
    if not 1 <= args.repeat <= 50 or (args.repeat > 1 and (args.profile or args.breakdown)):
        parser.error("--repeat: expected 1 to 50, and not together with --profile / --breakdown")
    chosen = {label: c for label, c in CONFIGS.items() if not args.config or label in args.config}
    warm = {label: warm_up(config, args.warmup) for label, config in chosen.items()}
    cpus: dict[str, list[float]] = {label: [] for label in chosen}
    goals: dict[str, int] = {}
    for _ in range(args.repeat):
        for label, config in chosen.items():
            cpu, goals[label] = timed_run(label, config, args)
            cpus[label].append(cpu)
    print_table(args, cpus, goals, warm)


def timed_run(label: str, config: dict, args: argparse.Namespace) -> tuple[float, int]:
    """One timed drive of ``config``: (process CPU seconds, goals reached), with its breakdown
    or profile printed when asked."""
    session = make_session(config)
    breakdown = Breakdown(session) if args.breakdown else None
    profiler = cProfile.Profile() if args.profile > 0 else None
    if profiler:
        profiler.enable()
    cpu, reached = drive(session, args.seconds)
    if profiler:
        profiler.disable()
        print(f"\n[{label}] cProfile, {args.seconds:g} s simulated")
        print_profile(pstats.Stats(profiler), args.profile, args.seconds)
    if breakdown:
        print(f"\n[{label}] CPU ms per simulated second, by component")
        for name, spent in breakdown.seconds.most_common(14):
            print(f"  {spent / args.seconds * 1e3:7.2f}  {name}")
    return cpu, reached


def print_table(args: argparse.Namespace, cpus: dict[str, list[float]], goals: dict[str, int],
                warm: dict[str, float]) -> None:
    """One row per configuration: its best run (the least disturbed: every run does the same
    work) and, with --repeat, the median; the ratio against the peer (the first) by best runs."""
    seconds, repeat = args.seconds, args.repeat
    print(f"\n[loop] {seconds:.0f} s simulated each, a round of goals"
          f"{' (timed with the breakdown on: slower)' if args.breakdown else ''}"
          f"{' (timed under cProfile: slower)' if args.profile > 0 else ''}"
          f", after {args.warmup:g} s of untimed warm-up"
          f"{f'; {repeat} runs each, interleaved' if repeat > 1 else ''}")
    print(f"  {'configuration':15s} {'ms/s':>7s} {'RTF':>7s}"
          f"{'  median RTF (range)':>26s}" * (repeat > 1)
          + f" {'vs peer':>8s} {'goals':>6s} {'warm-up CPU s':>14s}")
    peer = seconds / min(next(iter(cpus.values())))
    for label, runs in cpus.items():
        rtf = seconds / min(runs)
        spread = ""
        if repeat > 1:
            rtfs = sorted(seconds / c for c in runs)
            spread = f"  {statistics.median(rtfs):9.1f}× ({rtfs[0]:.1f}–{rtfs[-1]:.1f}×)"
            spread = f"{spread:>26s}"
        print(f"  {label:15s} {min(runs) / seconds * 1e3:7.1f} {rtf:6.1f}×{spread} "
              f"{rtf / peer:7.2f}  {goals[label]:5d} {warm[label]:14.2f}")
    print("  target: ekf + amcl ≥ 20× real time")


if __name__ == "__main__":
    main()
