"""Page refresh benchmark: what one refresh of the workbench costs the sim-loop thread.

    python bench/page.py [--refreshes 400] [--overlays all]

A workbench (no browser) on the default lab, paused; a NavigateToPose goal across the room;
then ``--refreshes`` times: 0.05 s of simulated time (the 1× pace of a 20 Hz refresh), then
one ``Workbench._refresh`` (scene, TF, drive, BT, Nav overlays, Nav panel, status line),
timed alone. ``--overlays all`` also turns on the global costmap (off by default on the
page). Printed: refresh p50 / p95 / mean in milliseconds, and the mean of each part (scene,
TF tab, BT tab, Nav overlays, Nav tab, status line, ...).
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.server import Workbench  # noqa: E402
from core.session import Session  # noqa: E402

GOAL = (6.5, 4.0, 0.0)


PARTS = ("scene", "tf_panel", "drive_panel", "bt_panel", "nav_overlays", "nav_panel", "status")


def _timed(part: str, refresh: Callable, spent: dict[str, float]) -> Callable:
    def run(session: Session) -> None:
        t0 = time.perf_counter()
        refresh(session)
        spent[part] += time.perf_counter() - t0
    return run


def measure(refreshes: int, all_overlays: bool) -> tuple[list[float], dict[str, float]]:
    """Wall seconds of each refresh, and the seconds each part spent in all of them."""
    wb = Workbench(Session(), port=0, speed=0.0)
    spent: dict[str, float] = collections.defaultdict(float)
    for part in PARTS:
        if hasattr(wb, part):
            panel = getattr(wb, part)
            panel.refresh = _timed(part, panel.refresh, spent)
    try:
        session = wb.session
        if all_overlays:
            wb.nav_overlays.set_visibility(global_costmap=True)
        session.go_to_pose(*GOAL)
        times = []
        for _ in range(refreshes):
            session.step(0.05)
            t0 = time.perf_counter()
            wb._refresh(session)
            times.append(time.perf_counter() - t0)
        return times, spent
    finally:
        wb.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refreshes", type=int, default=400)
    parser.add_argument("--overlays", choices=("default", "all"), default="all")
    args = parser.parse_args()
    times, spent = measure(args.refreshes, args.overlays == "all")
    ms = sorted(t * 1e3 for t in times)
    p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
    print(f"[page] {len(ms)} refreshes: p50 {statistics.median(ms):.2f} ms, p95 {p95:.2f} ms, "
          f"mean {statistics.fmean(ms):.2f} ms, max {ms[-1]:.2f} ms")
    print("[page] mean per part: " + ", ".join(
        f"{part} {1e3 * seconds / len(ms):.2f} ms" for part, seconds in spent.items()))


if __name__ == "__main__":
    main()
