"""The page's floor in a real Chromium: ONE plane holds the floor, the map and the floor
overlays (app.floor_composite), a costmap toggle changes its pixels on screen, and no
window-sized compositing layer sits over the 3D view (app.page_style)."""

from __future__ import annotations


import numpy as np
import pytest
from support import canvas_pixels, poll

pytestmark = pytest.mark.browser

OLD_PLANES = ("/occupancy_map", "/map_panel/grid", "/map_panel/difference",
              "/localization/likelihood_field", "/nav/tf/map/global_costmap")

FLOOR_TEXTURE_SIZE = """() => { const g = window.__viserMutable.nodeRefFromName['/floor'];
    let size = null; g.traverse(o => { const t = o.material && o.material.map;
        if (t && t.image) size = [t.image.width, t.image.height]; }); return size; }"""


@pytest.fixture(scope="module")
def top(page, workbench):
    """The page seen from above, paused (nothing moves but what a test changes)."""
    page.get_by_role("button", name="Top view").click()
    page.wait_for_timeout(2000)
    workbench.set_speed(0.0)
    yield page
    workbench.set_speed(1.0)


def test_one_floor_plane_holds_the_floor_and_the_map(top, workbench):
    page, floor = top, workbench.scene.floor
    poll(lambda: not floor.pending and (floor.shows("map") or floor.shows("map_panel")))
    present = page.evaluate("(names) => names.filter(n => n in window.__viserMutable"
                            ".nodeRefFromName)", list(OLD_PLANES))
    assert present == [], present
    # the browser's floor texture is the composite the server sent
    poll(lambda: page.evaluate(FLOOR_TEXTURE_SIZE) == [floor.n, floor.n], timeout=20)
    image = floor.image
    assert (image == 0).all(axis=2).any()                 # occupied cells: black
    assert (image == 254).all(axis=2).mean() > 0.2        # free cells: white (RViz's 254)
    assert (image == (238, 238, 233)).all(axis=2).any()   # the floor's ground beyond the map


# [transparent, toneMapped] of the textured material under a scene node, once it has loaded
NODE_MATERIAL = """(name) => { const g = window.__viserMutable.nodeRefFromName[name]; let r = null;
    if (g) g.traverse(o => { if (o.isMesh && o.material && o.material.map && o.material.map.image)
        r = [o.material.transparent, o.material.toneMapped]; });
    return r; }"""


def test_a_costmap_toggle_changes_the_floor_on_screen(top, workbench):
    page, floor = top, workbench.scene.floor
    page.get_by_role("tab", name="Nav").click()
    page.wait_for_timeout(1500)
    before = canvas_pixels(page, "/tmp/navlab_page_floor_before.png")
    sends = floor.sends
    page.get_by_label("Global costmap").click()
    poll(lambda: floor.shows("global_costmap") and not floor.pending and floor.sends > sends)
    # its saturated cyans are beyond the GLB's tone mapping: the floor goes as viser's image
    poll(lambda: floor.shown_as == "image")  # (the loop thread may still be sending)
    poll(lambda: page.evaluate(NODE_MATERIAL, floor.handle.name) == [True, False])
    page.wait_for_timeout(2500)  # the texture decoded and drawn
    after = canvas_pixels(page, "/tmp/navlab_page_floor_global_costmap.png")
    changed = np.abs(after - before).max(axis=2) > 40
    assert changed.mean() > 0.03, changed.mean()   # inflation around every wall and table
    page.get_by_label("Global costmap").click()
    poll(lambda: not floor.shows("global_costmap") and not floor.pending)
    poll(lambda: floor.shown_as == "glb")          # the cheaper floor again
    poll(lambda: page.evaluate(NODE_MATERIAL, floor.handle.name) == [False, True])
    page.wait_for_timeout(2500)
    again = canvas_pixels(page, "/tmp/navlab_page_floor_after.png")
    back = np.abs(again - before).max(axis=2) > 40
    assert back.mean() < 0.2 * changed.mean(), (back.mean(), changed.mean())


def test_no_window_sized_layer_over_the_3d_view(page):
    """viser's idle 0 × 0 overlay canvas no longer makes Chromium composite a layer the size
    of the window over the 3D view at every frame (app.page_style)."""
    cdp = page.context.new_cdp_session(page)
    trees: list = []
    cdp.on("LayerTree.layerTreeDidChange", lambda e: trees.append(e.get("layers") or []))
    cdp.send("LayerTree.enable")
    # a change of the layer tree (a small layer of its own), so Chromium reports the tree
    page.evaluate("""() => { const d = document.createElement('div'); d.id = 'navlab-probe';
        d.style.cssText = 'position:fixed;left:0;top:0;width:4px;height:4px;will-change:transform';
        document.body.appendChild(d); window.__viserMutable.requestRender(); }""")
    for _ in range(100):  # Playwright delivers CDP events while it waits
        page.wait_for_timeout(200)
        if any(trees):
            break
    page.evaluate("() => document.getElementById('navlab-probe').remove()")
    assert any(trees), "Chromium reported no layer tree"
    layers = [t for t in trees if t][-1]
    view = page.viewport_size
    canvas = page.locator("canvas").first.bounding_box()
    assert canvas is not None and canvas["width"] > 0.5 * view["width"]
    cdp.send("DOM.getDocument", {"depth": 1})
    window_sized = []
    for layer in layers:
        if not layer.get("drawsContent"):
            continue
        if layer["width"] >= view["width"] and layer["height"] >= view["height"]:
            node_id = layer.get("backendNodeId")
            window_sized.append(cdp.send("DOM.describeNode", {"backendNodeId": node_id})["node"]
                                .get("nodeName") if node_id else None)
    cdp.send("LayerTree.disable")
    assert window_sized == ["#document"], window_sized  # only the page itself
