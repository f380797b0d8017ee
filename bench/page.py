"""Page refresh benchmark: what one refresh of the workbench costs the sim-loop thread.

    python bench/page.py [--refreshes 400] [--overlays all]

A workbench (no browser) on the default lab, paused; a NavigateToPose goal across the room;
then ``--refreshes`` times: 0.05 s of simulated time (the 1× pace of a 20 Hz refresh), then
one ``Workbench._refresh`` (scene, TF, drive, BT, Nav overlays, Nav panel, status line),
timed alone, in wall time and in the CPU time of the loop thread (``time.thread_time``, which
other processes on a busy machine barely disturb). ``--overlays all`` also turns on the global costmap (off by default on the
page). Printed: refresh p50 / p95 / mean in milliseconds, and the mean of each part (scene,
TF tab, BT tab, Nav overlays, Nav tab, status line, ...) in thread CPU time.

    python bench/page.py --browser [--seconds 4]

The page as a student sees it: the workbench running in its loop thread at 1x, opened in a
real headless Chromium (software WebGL: SwiftShader, the flags of DESIGN.md, 1400 x 900).
Printed: frames per second (requestAnimationFrame callbacks counted over ``--seconds``) in
the default state and while navigating to a goal across the room, and the latency from a
click to the panel's change: at "max" speed, a click on "1x" until the status line says
"speed 1x" (the loop must let the page's command through), and a click on the TF tab until
its table shows.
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


CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
FPS_JS = """(ms) => new Promise(done => {
    let n = 0; const t0 = performance.now();
    function frame(t) { n++; if (t - t0 < ms) requestAnimationFrame(frame);
                        else done(1000 * n / (t - t0)); }
    requestAnimationFrame(frame); })"""


def click_latency(page, click: Callable[[], None], changed: str) -> float:
    """Seconds from ``click()`` until the JS predicate ``changed`` holds on the page."""
    t0 = time.perf_counter()
    click()
    page.wait_for_function(changed, timeout=30_000, polling="raf")
    return time.perf_counter() - t0


def browse(seconds: float) -> dict[str, float]:
    """fps (default, navigating) and click latencies (s) of the page in headless Chromium."""
    import tempfile

    from playwright.sync_api import sync_playwright

    wb = Workbench(Session(), port=0)
    wb.start()
    out: dict[str, float] = {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True,
                                        args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(wb.url.replace("localhost", "127.0.0.1"))
            page.add_style_tag(content="#webgl-software-rendering{display:none !important}")
            page.wait_for_function("() => window.__viserMutable?.nodeRefFromName?.['/robot']",
                                   timeout=60_000)
            page.wait_for_timeout(3000)  # the first frames, the map image
            out["fps_default"] = page.evaluate(FPS_JS, seconds * 1000)
            with wb.loop.lock:
                wb.session.go_to_pose(*GOAL)
            page.wait_for_timeout(1000)
            out["fps_navigating"] = page.evaluate(FPS_JS, seconds * 1000)
            page.get_by_role("tab", name="Sim").click()
            page.get_by_role("button", name="max").click()
            page.wait_for_function("() => document.body.innerText.includes('speed max')",
                                   timeout=30_000)
            page.wait_for_timeout(2000)  # let the loop run flat out
            with wb.loop.lock:
                sim0 = wb.session.time
            out["click_1x_at_max_s"] = click_latency(
                page, lambda: page.get_by_role("button", name="1×").click(),
                "() => document.body.innerText.includes('speed 1×')")
            with wb.loop.lock:
                out["sim_s_before_1x"] = wb.session.time - sim0
            out["click_tf_tab_s"] = click_latency(
                page, lambda: page.get_by_role("tab", name="TF").click(),
                "() => document.body.innerText.includes('Live lookup')")
            browser.close()
    finally:
        wb.stop()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refreshes", type=int, default=400)
    parser.add_argument("--overlays", choices=("default", "all"), default="all")
    parser.add_argument("--browser", action="store_true", help="measure the page in Chromium")
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    if args.browser:
        figures = browse(args.seconds)
        print(f"[page/browser] fps default {figures['fps_default']:.1f}, "
              f"navigating {figures['fps_navigating']:.1f}; click latency: 1x at max "
              f"{1e3 * figures['click_1x_at_max_s']:.0f} ms "
              f"({figures['sim_s_before_1x']:.1f} sim s incl. 2 s of max), "
              f"TF tab {1e3 * figures['click_tf_tab_s']:.0f} ms")
        return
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
