"""Compare two behavior trees on one task: the same scenario and seed, one run per tree.

    python examples/compare_trees.py [SCENARIO] [--trees A.xml B.xml]

By default the blocked corridor (scenarios/blocked_corridor.yaml: a wall drops in front of the
robot) with Nav2's default tree (navigate_w_replanning_and_recovery.xml) and its round-robin
recovery variant; the table shows outcome, time, path length and recoveries of each.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core import Session  # noqa: E402
from core.scenario import load_scenario  # noqa: E402

TREES = [ROOT / "trees" / "navigate_w_replanning_and_recovery.xml",
         ROOT / "trees" / "navigate_round_robin_recovery.xml"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "blocked_corridor.yaml"))
    parser.add_argument("--trees", nargs="+", default=[str(t) for t in TREES])
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args()
    print(f"{'tree':45s} {'outcome':10s} {'time s':>7s} {'path m':>7s} {'recoveries':>10s}")
    for tree in args.trees:
        scenario = load_scenario(args.scenario)
        if scenario.task is None or not hasattr(scenario.task, "tree"):
            sys.exit(f"{args.scenario}: needs a navigation task (goal, goals, through_poses)")
        scenario.task = scenario.task.model_copy(update={"tree": Path(tree).resolve()})
        if args.duration is not None:
            scenario.duration = args.duration
        r = Session(scenario).run_scenario()
        print(f"{Path(tree).name:45s} {r.outcome:10s} {r.sim_time_s:7.1f} {r.path_length_m:7.2f} "
              f"{r.recoveries:10d}")


if __name__ == "__main__":
    main()
