"""bench/page.py's forced-redraw figure measures what it says: with a frame requested on every
animation frame (viser's own ``requestRender``), three.js draws a frame on (nearly) every one
of them, so frames drawn per second is the cost of a frame; without the requests an idle
(paused) page draws only viser's heartbeat and settle frames."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[2]


def _bench_page():
    spec = importlib.util.spec_from_file_location("bench_page", ROOT / "bench" / "page.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


COUNT_RAF_AND_RENDERS = """(args) => new Promise(done => {
    const [ms, force] = args; const m = window.__viserMutable;
    const info = window.__viserTestpoints.rendererInfo; const f0 = info.render.frame;
    let n = 0; const t0 = performance.now();
    function frame(t) { n++; if (force) m.requestRender();
                        if (t - t0 < ms) requestAnimationFrame(frame);
                        else done([n, info.render.frame - f0]); }
    requestAnimationFrame(frame); })"""


def test_forced_redraw_draws_a_frame_on_every_animation_frame(workbench, page):
    bench = _bench_page()
    workbench.set_speed(0.0)  # nothing changes: on-demand rendering goes quiet
    try:
        page.wait_for_timeout(1500)  # past viser's 250 ms settle window
        idle_raf, idle_drawn = page.evaluate(COUNT_RAF_AND_RENDERS, [3000, False])
        raf, drawn = page.evaluate(COUNT_RAF_AND_RENDERS, [3000, True])
        # paused and unforced: only the 1 s heartbeat (and its settle frames), whatever the
        # machine's speed; forced: a frame for each animation frame but the first
        assert drawn >= raf - 2 and drawn >= 2, (raf, drawn)
        assert idle_drawn < idle_raf or idle_raf <= 4, (idle_raf, idle_drawn)
        figures = bench._forced_frames(page, 2.0, None)
        assert figures["fps"] > 0 and figures["calls"] > 10, figures
    finally:
        workbench.set_speed(1.0)
