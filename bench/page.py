"""Page refresh benchmark: what one refresh of the workbench costs the sim-loop thread.

    python bench/page.py [--refreshes 400] [--overlays all]

A workbench (no browser) on the default lab, paused; a NavigateToPose goal across the room;
then ``--refreshes`` times: 0.05 s of simulated time (the 1× pace of a 20 Hz refresh), then
one ``Workbench._refresh`` (scene, TF, drive, BT, Nav overlays, Nav panel, status line),
timed alone, in wall time and in the CPU time of the loop thread (``time.thread_time``, which
other processes on a busy machine barely disturb). ``--overlays all`` also turns on the global costmap (off by default on the
page). Printed: refresh p50 / p95 / mean in milliseconds, and the mean of each part (scene,
TF tab, BT tab, Nav overlays, Nav tab, status line, ...) in thread CPU time.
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
        t0 = time.thread_time()
        refresh(session)
        spent[part] += time.thread_time() - t0
    return run


def measure(refreshes: int, all_overlays: bool
            ) -> tuple[list[float], list[float], dict[str, float]]:
    """Wall and CPU seconds of each refresh, and the CPU seconds of each part in all."""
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
        wall, cpu = [], []
        for _ in range(refreshes):
            session.step(0.05)
            t0, c0 = time.perf_counter(), time.thread_time()
            wb._refresh(session)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
        return wall, cpu, spent
    finally:
        wb.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refreshes", type=int, default=400)
    parser.add_argument("--overlays", choices=("default", "all"), default="all")
    args = parser.parse_args()
    wall, cpu, spent = measure(args.refreshes, args.overlays == "all")
    for what, times in (("wall", wall), ("cpu", cpu)):
        ms = sorted(t * 1e3 for t in times)
        p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
        print(f"[page] {len(ms)} refreshes, {what}: p50 {statistics.median(ms):.2f} ms, "
              f"p95 {p95:.2f} ms, mean {statistics.fmean(ms):.2f} ms, max {ms[-1]:.2f} ms")
    print("[page] cpu mean per part: " + ", ".join(
        f"{part} {1e3 * seconds / len(wall):.2f} ms" for part, seconds in spent.items()))


if __name__ == "__main__":
    main()
