"""The page's floor as ONE opaque unlit GLB quad (app.floor_glb) in a real Chromium: the
material GLTFLoader made of it (opaque, one-sided, the chosen sampler, the colour factor
unclamped), its colours on screen against viser's image plane at the same camera, and the
double-buffered swap: the new picture shows and the floor is never absent in between."""

from __future__ import annotations


import numpy as np
import pytest
from support import canvas_pixels, poll

from app import floor_glb as G

pytestmark = pytest.mark.browser

# three.js's constants
LINEAR_FILTER, LINEAR_MIPMAP_NEAREST_FILTER, FRONT_SIDE = 1006, 1007, 0

FLOOR_MATERIALS = """() => { const f = window.__viserMutable.nodeRefFromName['/floor'];
    const out = []; if (!f) return out;
    f.traverse(o => { if (!o.isMesh || !o.material || !o.material.map) return;
        const m = o.material, t = m.map;
        out.push({type: m.type, transparent: m.transparent, side: m.side,
                  toneMapped: m.toneMapped, color: m.color.toArray(), minFilter: t.minFilter,
                  magFilter: t.magFilter, colorSpace: t.colorSpace,
                  loaded: !!(t.image && t.image.width), width: t.image && t.image.width,
                  node: o.parent && o.parent.parent && o.parent.parent.name, id: m.id}); });
    return out; }"""

LOADED = """(name) => { const g = window.__viserMutable.nodeRefFromName[name]; let ok = false;
    if (g) g.traverse(o => { if (o.isMesh && o.material && o.material.map
                                 && o.material.map.image) ok = true; });
    return ok; }"""

FLOOR_MESHES = """() => { const f = window.__viserMutable.nodeRefFromName['/floor']; let n = 0;
    if (f) f.traverse(o => { if (o.isMesh && o.material && o.material.map) n++; });
    return n; }"""

# every animation frame: how many floor meshes with a decoded texture the scene holds
WATCH = """() => { window.__floorWatch = []; const m = window.__viserMutable;
    function frame() { const f = m.nodeRefFromName['/floor']; let n = 0;
        if (f) f.traverse(o => { if (o.isMesh && o.visible && o.material && o.material.map
                                     && o.material.map.image) n++; });
        window.__floorWatch.push(n); m.requestRender();
        if (window.__floorWatch.length < 100000) requestAnimationFrame(frame); }
    requestAnimationFrame(frame); }"""


# viser sets a node's visibility every frame: hidden by a getter (as bench/page.py does)
HIDE_FLOOR = """() => { const f = window.__viserMutable.nodeRefFromName['/floor'];
    Object.defineProperty(f, 'visible', {get() { return false; }, set(v) {},
                                         configurable: true});
    window.__viserMutable.requestRender(); }"""
SHOW_FLOOR = """() => { const f = window.__viserMutable.nodeRefFromName['/floor'];
    if (f && Object.getOwnPropertyDescriptor(f, 'visible')?.get) { delete f.visible;
        f.visible = true; } window.__viserMutable.requestRender(); }"""


@pytest.fixture(scope="module")
def top(page, workbench):
    """The page seen from above at a fixed device pixel ratio, paused."""
    page.get_by_role("button", name="Top view").click()
    page.evaluate("() => window.__viserTestpoints.devSettings.set({fixedDpr: 1})")
    page.wait_for_timeout(2000)
    workbench.set_speed(0.0)
    poll(lambda: page.evaluate(LOADED, workbench.scene.floor.handle.name), timeout=30)
    yield page
    workbench.set_speed(1.0)


def test_the_floor_is_an_opaque_unlit_glb_with_the_chosen_filter(top, workbench):
    floor = workbench.scene.floor
    assert floor.kind == "auto" and floor.shown_as == "glb"
    assert floor.handle.name.startswith("/floor/v")
    materials = poll(lambda: [m for m in top.evaluate(FLOOR_MATERIALS) if m["loaded"]])
    m = materials[-1]
    assert m["type"] == "MeshBasicMaterial"          # KHR_materials_unlit
    assert m["transparent"] is False and m["side"] == FRONT_SIDE and m["toneMapped"] is True
    assert m["minFilter"] == LINEAR_MIPMAP_NEAREST_FILTER and m["magFilter"] == LINEAR_FILTER
    assert m["colorSpace"] == "srgb" and m["width"] == floor.n
    assert m["color"] == [G.FACTOR] * 3               # GLTFLoader does not clamp the factor


def test_the_glb_floor_shows_the_image_plane_s_colours(top, workbench):
    """Same camera, the floor as viser's image plane and as the GLB: where the image plane
    shows a flat colour (away from edges, where the GLB's filtering before the tone mapping
    differs) the two agree within a level or two, and on the whole floor by about a level."""
    floor = workbench.scene.floor
    page = top
    try:
        with workbench.loop.lock:
            floor.set_kind("image")
        poll(lambda: page.evaluate(LOADED, floor.handle.name), timeout=30)
        page.wait_for_timeout(1500)
        plane = canvas_pixels(page, "/tmp/navlab_floor_glb_image_plane.png")
        with workbench.loop.lock:
            floor.set_kind("glb")
        poll(lambda: page.evaluate(LOADED, floor.handle.name), timeout=30)
        page.wait_for_timeout(1500)
        glb = canvas_pixels(page, "/tmp/navlab_floor_glb.png")
        page.evaluate(HIDE_FLOOR)
        page.wait_for_timeout(1500)
        bare = canvas_pixels(page, "/tmp/navlab_floor_glb_hidden.png")
    finally:
        page.evaluate(SHOW_FLOOR)
        with workbench.loop.lock:
            if floor.kind != "auto":
                floor.set_kind("auto")
    on_floor = np.abs(plane - bare).max(axis=2) > 0
    assert on_floor.mean() > 0.3, on_floor.mean()
    diff = np.abs(glb - plane)[on_floor]
    assert diff.mean() <= 1.5, diff.mean(axis=0)
    # flat: the image plane's 5 × 5 neighbourhood holds one colour
    grey = plane.sum(axis=2)
    flat = np.ones_like(on_floor)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            flat &= np.roll(grey, (dy, dx), axis=(0, 1)) == grey
    flat &= on_floor
    assert flat.sum() > 0.2 * on_floor.sum()
    d_flat = np.abs(glb - plane)[flat]
    assert np.percentile(d_flat, 99) <= 2 and d_flat.mean() <= 1, (
        np.percentile(d_flat, 99, axis=0), d_flat.mean(axis=0))


def test_a_changed_layer_swaps_glbs_without_the_floor_going_missing(top, workbench):
    page, floor = top, workbench.scene.floor
    swap_delay = floor.swap_delay_s
    floor.swap_delay_s = 4.0  # long enough to look at both while they overlap
    square = np.zeros((8, 8, 4), np.uint8)
    square[...] = (200, 30, 30, 255)
    try:
        poll(lambda: not floor.pending and not floor.retiring, timeout=20)
        before = canvas_pixels(page, "/tmp/navlab_floor_swap_before.png")
        old = floor.handle.name
        page.evaluate(WATCH)
        page.wait_for_timeout(500)
        with workbench.loop.lock:
            floor.set_layer("difference", square, (floor.centre[0], floor.centre[1]), 0.0,
                            3.0, 3.0)
        poll(lambda: floor.handle.name != old, timeout=10)
        new = floor.handle.name
        poll(lambda: page.evaluate(LOADED, new), timeout=30)
        page.wait_for_timeout(700)
        assert page.evaluate(LOADED, old)   # both in the scene: the swap's overlap
        during = canvas_pixels(page, "/tmp/navlab_floor_swap_during.png")
        poll(lambda: page.evaluate(FLOOR_MESHES) == 1, timeout=15)   # the old one gone
        page.wait_for_timeout(700)
        after = canvas_pixels(page, "/tmp/navlab_floor_swap_after.png")
        watch = page.evaluate("() => window.__floorWatch")
    finally:
        floor.swap_delay_s = swap_delay
        with workbench.loop.lock:
            floor.remove_layer("difference")

    def red(px):
        return (px[..., 0] > 150) & (px[..., 1] < 90) & (px[..., 2] < 90)

    grew = red(during).sum() - red(before).sum()
    assert grew > 2000, grew                      # the newer GLB draws over the older one
    assert abs(int(red(after).sum()) - int(red(during).sum())) < 0.1 * grew
    assert len(watch) > 5 and min(watch) >= 1, watch[:50]   # never a frame without a floor
    assert max(watch) >= 2                                  # the overlap was seen
