"""Page refresh benchmark: what one refresh of the workbench costs the sim-loop thread.

    python bench/page.py [--refreshes 400] [--overlays all]

A workbench (no browser) on the default lab, paused; a NavigateToPose goal across the room;
then ``--refreshes`` times: 0.05 s of simulated time (the 1× pace of a 20 Hz refresh), then
one ``Workbench._refresh`` (scene, TF, drive, BT, Nav overlays, Nav panel, status line),
timed alone, in wall time and in the CPU time of the loop thread (``time.thread_time``, which
other processes on a busy machine barely disturb). ``--overlays all`` also turns on the
global costmap (off by default on the page). Printed: refresh p50 / p95 / mean in
milliseconds, and the mean of each part (scene, TF tab, BT tab, Nav overlays, Nav tab, status
line, ...) in thread CPU time.

    python bench/page.py --browser [--seconds 4]

The page as a student sees it: the workbench running in its loop thread at 1x, opened in a
real headless Chromium (software WebGL: SwiftShader, the flags of DESIGN.md, 1400 x 900).
Printed: frames per second (requestAnimationFrame callbacks counted over ``--seconds``) in
the default state and while navigating to a goal across the room, with the frames three.js
drew per second, its draw calls and triangles a frame and the CPU seconds per second the
browser's GPU process (SwiftShader) spent; and the latency from a click to the panel's
change: at "max" speed, a click on "1x" until the status line says "speed 1x" (the loop must
let the page's command through), and a click on the TF tab until its table shows. A click is
a mouse press at the control's centre, as a person gives it (Playwright's ``locator.click``
first waits for two steady animation frames, which at a few frames per second is most of
the figure). The machine's load average is printed too: software WebGL shares the CPU with
everything else, so on a busy machine the figures say more about the machine than the page.

viser renders on demand (``frameloop="demand"``: a frame only when something changed), so
the fps above is what the page does, not what a frame costs. The *forced* figure asks for a
frame on every animation frame (``window.__viserMutable.requestRender()``, viser's own
scheduler) in the default state, so frames per second there = 1 / cost of a frame, with the
GPU process's CPU milliseconds per frame (SwiftShader's work, steadier than wall time on a
busy machine, though its threads' spinning inflates it on a loaded one) and the renderer
process's; at a device pixel ratio of 1, which viser's adaptive DPR would otherwise have
lowered to 0.875 or 0.75 on a slow page part way through some runs and not others.

    python bench/page.py --attribute [--seconds 3]

Where a frame's cost goes: the forced-redraw figure (with the renderer process's CPU
milliseconds a frame too) of the default page, paused, at a fixed device pixel ratio of 1
(``?fixedDpr=1``: viser's adaptive DPR would otherwise drop the resolution to 0.75 part way
through the rows, and every later row would look cheaper), with one thing at a time hidden in the
browser (three.js objects forced invisible: the floor plane, the lab, the robot, the small
overlays, the lights, everything; the control panel; app.page_style's CSS off) or changed
on the server (viser's default lights off; the lab drawn lit, as it was before its lighting
was baked: app.baked_lighting). Each row is measured right after the one before it, so
compare rows of one run, and on a quiet machine.

    python bench/page.py --lab-ab [--pairs 16] [--seconds 2]

The lab's baked lighting (app.baked_lighting) against the lab lit, on ONE page load (paused,
device pixel ratio 1): ``--pairs`` times the forced-redraw figure with the lab lit and with
it baked, in alternating order, each after the switch has reached the page. Printed: the
GPU-process CPU ms a frame of each, then the quartiles of lit, baked and their paired
difference (on a shared 2-core machine single pairs vary by ±50 ms; the median does not).

    python bench/page.py --floor-ab [--pairs 4] [--seconds 3]
                         [--floor-variants image,linear_mipmap_nearest,linear]

The floor composite as viser's image plane (``image``: transparent, double-sided, trilinear)
against the opaque unlit GLB quad of app.floor_glb with each sampler filter named
(``linear_mipmap_nearest``, ``linear``, ``linear_mipmap_linear``, ``nearest``), on ONE page
load (paused, device pixel ratio 1): ``--pairs`` rounds, the variants in alternating order,
each measured once its texture has reached the page. Printed: the GPU-process CPU ms a frame
of each, then each variant's quartiles and its difference to the first variant's.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import os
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


FORCED_FPS_JS = """(ms) => new Promise(done => {
    const m = window.__viserMutable; let n = 0; const t0 = performance.now();
    function frame(t) { n++; m.requestRender();
                        if (t - t0 < ms) requestAnimationFrame(frame); else done(n); }
    requestAnimationFrame(frame); })"""


RENDER_INFO_JS = """() => { const i = window.__viserTestpoints.rendererInfo;
    return [i.render.frame, i.render.calls, i.render.triangles]; }"""


def click_latency(page, locator, changed: str) -> float:
    """Seconds from a mouse press on ``locator``'s centre until the JS predicate ``changed``
    holds on the page (polled once a frame, i.e. once the change can have been drawn)."""
    locator.scroll_into_view_if_needed()
    box = locator.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    t0 = time.perf_counter()
    page.mouse.click(x, y)
    page.wait_for_function(changed, timeout=30_000, polling="raf")
    return time.perf_counter() - t0


def _gpu_process_cpu_s(browser_pid: int | None, kind: bytes = b"--type=gpu-process") -> float:
    """CPU seconds the browser's GPU process (or, with ``kind=b"--type=renderer"``, its
    renderer processes together) has used (Linux /proc; 0 where unknown)."""
    total = 0.0
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmd = f.read()
            if kind not in cmd:
                continue
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            if browser_pid is not None and int(fields[1]) != browser_pid:  # ppid
                continue
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, IndexError, ValueError):
            continue
    return total


def _frames(page, seconds: float, browser_pid: int | None) -> dict[str, float]:
    """rAF frames per second over ``seconds``, three.js renders per second, draw calls and
    triangles of the last render, GPU-process CPU seconds per second."""
    frame0, _, _ = page.evaluate(RENDER_INFO_JS)
    cpu0, t0 = _gpu_process_cpu_s(browser_pid), time.perf_counter()
    fps = page.evaluate(FPS_JS, seconds * 1000)
    wall = time.perf_counter() - t0
    frame1, calls, triangles = page.evaluate(RENDER_INFO_JS)
    return {"fps": fps, "renders": (frame1 - frame0) / wall, "calls": calls,
            "triangles": triangles, "gpu_cpu": (_gpu_process_cpu_s(browser_pid) - cpu0) / wall}


def _forced_frames(page, seconds: float, browser_pid: int | None) -> dict[str, float]:
    """Frames three.js drew per second while one is requested every animation frame, and
    the GPU process's CPU milliseconds per frame drawn, at a device pixel ratio of 1 (viser's
    adaptive DPR, which lowers the resolution of a slow page to 0.875 or 0.75, held off for
    the measurement: the cost of a full-resolution frame, comparable between runs)."""
    before = page.evaluate(SET_FIXED_DPR_JS, 1)
    page.wait_for_timeout(500)
    try:
        return _forced_frames_now(page, seconds, browser_pid)
    finally:
        page.evaluate(SET_FIXED_DPR_JS, before)


SET_FIXED_DPR_JS = """(dpr) => { const s = window.__viserTestpoints.devSettings;
    const before = s.get().fixedDpr; s.set({fixedDpr: dpr}); return before; }"""


def _forced_frames_now(page, seconds: float, browser_pid: int | None) -> dict[str, float]:
    frame0, _, _ = page.evaluate(RENDER_INFO_JS)
    cpu0, t0 = _gpu_process_cpu_s(browser_pid), time.perf_counter()
    renderer0 = _gpu_process_cpu_s(browser_pid, b"--type=renderer")
    page.evaluate(FORCED_FPS_JS, seconds * 1000)
    wall = time.perf_counter() - t0
    frame1, calls, triangles = page.evaluate(RENDER_INFO_JS)
    drawn = max(frame1 - frame0, 1)
    renderer = _gpu_process_cpu_s(browser_pid, b"--type=renderer") - renderer0
    dpr = page.evaluate("() => { const c = window.__viserMutable.canvas; "
                        "return c.width / c.clientWidth; }")
    return {"dpr": dpr, "fps": (frame1 - frame0) / wall, "calls": calls, "triangles": triangles,
            "gpu_ms_per_frame": 1e3 * (_gpu_process_cpu_s(browser_pid) - cpu0) / drawn,
            "renderer_ms_per_frame": 1e3 * renderer / drawn}


def _browser_pid() -> int | None:
    """The newest chromium browser process of ours (its GPU process is a child of it)."""
    newest = None
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    cmd = f.read()
            except OSError:
                continue
            if cmd.startswith(b"/usr/bin/chromium") and b"--type=" not in cmd:
                newest = max(newest or 0, int(entry))
    return newest


def browse(seconds: float) -> dict[str, float]:
    """fps (default, navigating), what the renderer did, and click latencies (s) of the page
    in headless Chromium."""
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
            pid = _browser_pid()
            out["load"] = os.getloadavg()[0]
            for key, value in _frames(page, seconds, pid).items():
                out[f"default_{key}"] = value
            for key, value in _forced_frames(page, seconds, pid).items():
                out[f"forced_{key}"] = value
            with wb.loop.lock:
                wb.session.go_to_pose(*GOAL)
            page.wait_for_timeout(1000)
            for key, value in _frames(page, seconds, pid).items():
                out[f"navigating_{key}"] = value
            page.get_by_role("tab", name="Sim").click()
            page.get_by_role("button", name="max").click()
            page.wait_for_function("() => document.body.innerText.includes('speed max')",
                                   timeout=30_000)
            page.wait_for_timeout(2000)  # let the loop run flat out
            with wb.loop.lock:
                sim0 = wb.session.time
            out["click_1x_at_max_s"] = click_latency(
                page, page.get_by_role("button", name="1×"),
                "() => document.body.innerText.includes('speed 1×')")
            with wb.loop.lock:
                out["sim_s_before_1x"] = wb.session.time - sim0
            out["click_tf_tab_s"] = click_latency(
                page, page.get_by_role("tab", name="TF"),
                "() => document.body.innerText.includes('Live lookup')")
            browser.close()
    finally:
        wb.stop()
    return out


HIDE_JS = """(names) => { const m = window.__viserMutable; const done = [];
    const objs = names === '*' ? m.scene.children.slice()
        : names === 'lights' ? (() => { const l = []; m.scene.traverse(o => { if (o.isLight) l.push(o); }); return l; })()
        : names.map(n => m.nodeRefFromName[n]).filter(o => o);
    for (const o of objs) { if (o.__navlabWas !== undefined) continue; o.__navlabWas = o.visible;
        Object.defineProperty(o, 'visible', {get() { return false; }, set(v) {}, configurable: true});
        done.push(o.name || o.type); }
    window.__navlabHidden = (window.__navlabHidden || []).concat(objs); m.requestRender(); return done; }"""
SHOW_ALL_JS = """() => { for (const o of window.__navlabHidden || []) { delete o.visible;
    o.visible = o.__navlabWas; delete o.__navlabWas; } window.__navlabHidden = [];
    window.__viserMutable.requestRender(); }"""
DOM_JS = """(mode) => { const c = window.__viserMutable.canvas; let e = c;
    while (e && e.parentElement) { for (const s of e.parentElement.children)
        if (s !== e && s.tagName !== 'SCRIPT') s.style.visibility = mode === 'panel' ? 'hidden' : '';
        e = e.parentElement; }
    for (const s of document.querySelectorAll('style'))
        if (s.textContent.includes('canvas[width="0"]') && s.sheet) s.sheet.disabled = mode === 'nostyle'; }"""


# (label, viser node names to hide, or '*' for every child of the three.js scene, or
# 'lights'; '' or 'panel' (the DOM around the canvas hidden) or 'nostyle' (app.page_style's
# CSS off); a server-side change (wb, on) or None)
TOGGLES: list[tuple[str, object, str, Callable | None]] = [
    ("baseline", [], "", None),
    ("page style off (2D overlay canvas back)", [], "nostyle", None),
    ("floor (composite) hidden", ["/floor"], "", None),
    ("lab meshes hidden", ["/lab"], "", None),
    ("robot hidden", ["/robot"], "", None),
    ("scan hidden", ["/scan"], "", None),
    ("tf axes hidden", ["/tf_frames"], "", None),
    ("tf labels hidden", ["/tf_labels"], "", None),
    ("nav overlays hidden", ["/nav"], "", None),
    ("people hidden", ["/people"], "", None),
    ("lights hidden", "lights", "", None),
    ("viser's default lights off", [], "",
     lambda wb, on: wb.server.scene.configure_default_lights(not on, cast_shadow=False)),
    ("lab lit (its lighting not baked)", [], "",
     lambda wb, on: wb.scene.set_lab_baked(not on)),
    ("panel hidden only", [], "panel", None),
    ("baseline again", [], "", None),
    # last: what is hidden this way is restored as it was, but the last rows go first
    ("every scene child hidden", "*", "", None),
    ("every scene child + panel hidden", "*", "panel", None),
]


@contextlib.contextmanager
def _paused_page():
    """A workbench on the default lab and headless Chromium on its page (1400 × 900, fixed
    device pixel ratio 1, loaded, the sim paused): yields (workbench, page, browser pid)."""
    from playwright.sync_api import sync_playwright

    wb = Workbench(Session(), port=0)
    wb.start()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True,
                                        args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            yield wb, page, _open_paused(wb, page)
            browser.close()
    finally:
        wb.stop()


def attribute(seconds: float) -> list[tuple[str, dict[str, float]]]:
    """The forced-redraw figures of the default page with one thing at a time hidden in
    the browser (three.js objects forced invisible; the sim paused, so nothing else moves)."""
    rows = []
    with _paused_page() as (wb, page, pid):
        print("[page/attribute] nodes: " + ", ".join(sorted(
            {"/" + n.split("/")[1] for n in page.evaluate(
                "() => Object.keys(window.__viserMutable.nodeRefFromName)") if n})))
        for label, names, dom, change in TOGGLES:
            if change is not None:
                with wb.loop.lock:
                    change(wb, True)
                page.wait_for_timeout(1000)
            hidden = page.evaluate(HIDE_JS, names) if names else []
            page.evaluate(DOM_JS, dom)
            page.wait_for_timeout(300)
            f = _forced_frames(page, seconds, pid)
            rows.append((label, f))
            print(f"[page/attribute] {label:34s} {f['fps']:5.1f} fps  "
                  f"{f['gpu_ms_per_frame']:6.0f} GPU ms/frame  "
                  f"{f['renderer_ms_per_frame']:5.0f} renderer ms/frame  {f['calls']:3d} calls  "
                  f"load {os.getloadavg()[0]:.1f}  ({len(hidden)} hidden)", flush=True)
            page.evaluate(SHOW_ALL_JS)
            page.evaluate(DOM_JS, "")
            if change is not None:
                with wb.loop.lock:
                    change(wb, False)
                page.wait_for_timeout(1000)
    return rows


def _open_paused(wb: Workbench, page) -> int | None:
    """The default page at a fixed device pixel ratio of 1, loaded, the sim paused; the
    browser's pid (for its GPU process)."""
    url = wb.url.replace("localhost", "127.0.0.1")
    page.goto(url + ("&" if "?" in url else "?") + "fixedDpr=1")
    page.add_style_tag(content="#webgl-software-rendering{display:none !important}")
    page.wait_for_function("() => window.__viserMutable?.nodeRefFromName?.['/robot']",
                           timeout=60_000)
    page.wait_for_timeout(4000)
    wb.set_speed(0.0)
    page.wait_for_timeout(1000)
    return _browser_pid()


LAB_SHOWN_JS = """() => { const lab = window.__viserMutable.nodeRefFromName['/lab']; const t = [];
    lab.traverse(o => { if (!o.isMesh) return; let shown = true;
        for (let p = o; p && p !== lab.parent; p = p.parent) shown = shown && p.visible;
        if (shown) t.push(o.material.type); }); return [...new Set(t)].sort().join(','); }"""


def ab_rounds(tag: str, pairs: int, seconds: float, variants: list[str],
              show: Callable[[Workbench, str], str], restore: Callable[[Workbench], None]
              ) -> dict[str, list[float]]:
    """GPU-process CPU ms a frame of the paused default page with each of ``variants`` shown,
    ``pairs`` rounds on ONE page load, the variants in alternating order: ``show(wb, v)``
    (under the loop's lock) switches to ``v`` and returns a JS predicate that holds once the
    page shows it; ``restore(wb)`` puts the page back at the end."""
    out: dict[str, list[float]] = {v: [] for v in variants}
    with _paused_page() as (wb, page, pid):
        for k in range(pairs):
            for v in (variants if k % 2 == 0 else variants[::-1]):
                with wb.loop.lock:
                    shown = show(wb, v)
                page.wait_for_function(shown, timeout=30_000)
                page.wait_for_timeout(800)
                out[v].append(_forced_frames(page, seconds, pid)["gpu_ms_per_frame"])
                print(f"[page/{tag}] round {k}: {v:22s} {out[v][-1]:5.0f} GPU ms/frame  "
                      f"load {os.getloadavg()[0]:.1f}", flush=True)
        with wb.loop.lock:
            restore(wb)
    return out


def lab_ab(pairs: int, seconds: float) -> dict[str, list[float]]:
    """GPU-process CPU ms a frame with the lab "lit" and "baked", ``pairs`` rounds on one page."""
    def show(wb: Workbench, v: str) -> str:
        wb.scene.set_lab_baked(v == "baked")
        want = "MeshBasicMaterial" if v == "baked" else "MeshStandardMaterial"
        return f"() => ({LAB_SHOWN_JS})() === '{want}'"

    return ab_rounds("lab-ab", pairs, seconds, ["lit", "baked"], show,
                     lambda wb: wb.scene.set_lab_baked(True))


FLOOR_LOADED_JS = """(name) => { const g = window.__viserMutable.nodeRefFromName[name];
    let ok = false; if (g) g.traverse(o => { if (o.isMesh && o.material && o.material.map
                                             && o.material.map.image) ok = true; });
    return ok; }"""


def floor_ab(pairs: int, seconds: float, variants: list[str]) -> dict[str, list[float]]:
    """GPU-process CPU ms a frame of the page with its floor shown as each of ``variants``
    ("image" or a glTF filter name of app.floor_glb.FILTERS), ``pairs`` rounds on one page."""
    from app import floor_glb

    for v in variants:
        if v != "image" and v not in floor_glb.FILTERS:
            raise SystemExit(f"--floor-variants: {v!r} is not 'image' or one of "
                             f"{sorted(floor_glb.FILTERS)}")

    def show(wb: Workbench, v: str) -> str:
        floor = wb.scene.floor
        if v == "image":
            floor.set_kind("image")
        else:
            floor.set_kind("glb", floor_glb.FILTERS[v])
        return f"() => ({FLOOR_LOADED_JS})({json.dumps(floor.handle.name)})"

    return ab_rounds("floor-ab", pairs, seconds, variants, show,
                     lambda wb: wb.scene.floor.set_kind("auto", floor_glb.MIN_FILTER))


def print_ab(tag: str, ms: dict[str, list[float]]) -> None:
    """Each variant's quartiles, and its paired difference to the first variant's."""
    first = next(iter(ms))
    for v, values in ms.items():
        line = f"[page/{tag}] {v:22s} quartiles {_quartiles(values)} GPU ms/frame"
        if v != first:
            line += f", minus {first} {_quartiles([b - a for a, b in zip(ms[first], values)])}"
        print(line)
    print(f"[page/{tag}] load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")


def _quartiles(values: list[float]) -> str:
    q = statistics.quantiles(values, n=4) if len(values) > 1 else values * 3
    return f"{q[0]:.0f} / {q[1]:.0f} / {q[2]:.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refreshes", type=int, default=400)
    parser.add_argument("--overlays", choices=("default", "all"), default="all")
    parser.add_argument("--browser", action="store_true", help="measure the page in Chromium")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--attribute", action="store_true",
                        help="forced-redraw figures with one thing at a time hidden")
    parser.add_argument("--lab-ab", action="store_true",
                        help="the lab lit vs baked, paired on one page")
    parser.add_argument("--pairs", type=int, default=16)
    parser.add_argument("--floor-ab", action="store_true",
                        help="the floor as viser's image plane vs the GLB, on one page")
    parser.add_argument("--floor-variants", default="image,linear_mipmap_nearest",
                        help="comma-separated: image and/or glTF filter names")
    args = parser.parse_args()
    if args.floor_ab:
        variants = [v.strip() for v in args.floor_variants.split(",") if v.strip()]
        print_ab("floor-ab", floor_ab(args.pairs, args.seconds, variants))
        return
    if args.lab_ab:
        print_ab("lab-ab", lab_ab(args.pairs, args.seconds))
        return
    if args.attribute:
        attribute(args.seconds)
        return
    if args.browser:
        figures = browse(args.seconds)
        for mode in ("default", "navigating"):
            f = {k: figures[f"{mode}_{k}"] for k in ("renders", "calls", "triangles", "gpu_cpu")}
            print(f"[page/browser] {mode}: three.js drew {f['renders']:.1f} frames/s, "
                  f"{f['calls']} draw calls and {f['triangles']} triangles a frame; GPU process "
                  f"{f['gpu_cpu']:.2f} CPU s/s")
        print(f"[page/browser] forced redraw (a frame requested every animation frame, "
              f"default state): {figures['forced_fps']:.1f} fps, {figures['forced_calls']} "
              f"draw calls, GPU process {figures['forced_gpu_ms_per_frame']:.0f} CPU ms a frame, "
              f"renderer {figures['forced_renderer_ms_per_frame']:.0f} CPU ms a frame, at "
              f"{figures['forced_dpr']:.2f} device pixels a CSS pixel")
        print(f"[page/browser] fps default {figures['default_fps']:.1f}, "
              f"navigating {figures['navigating_fps']:.1f}; click latency: 1x at max "
              f"{1e3 * figures['click_1x_at_max_s']:.0f} ms "
              f"({figures['sim_s_before_1x']:.1f} sim s incl. 2 s of max), "
              f"TF tab {1e3 * figures['click_tf_tab_s']:.0f} ms; load average "
              f"{figures['load']:.1f} on {os.cpu_count()} CPUs")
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
