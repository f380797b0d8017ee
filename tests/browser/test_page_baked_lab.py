"""The lab in a real Chromium: drawn unlit with its lighting baked on the server
(app.baked_lighting), looking as the lit meshes do under the page's plain lights; lit again
with fancy lighting. Also checks the facts the bake assumes about viser's page (its root
rotation and its lights)."""

from __future__ import annotations


import numpy as np
import pytest
import support
from support import poll

from app.baked_lighting import DEFAULT_DIRECTIONAL, R_THREE_WORLD_WXYZ
from app.scene import BAKED_LAB, SKY_LIGHT

pytestmark = pytest.mark.browser

# every mesh under /lab that three.js draws (it and its ancestors visible): material, colours
LAB_MESHES = """() => { const lab = window.__viserMutable.nodeRefFromName['/lab']; const out = [];
    lab.traverse(o => { if (!o.isMesh) return; let shown = true;
        for (let p = o; p && p !== lab.parent; p = p.parent) shown = shown && p.visible;
        out.push({type: o.material.type, vertexColors: o.material.vertexColors,
                  toneMapped: o.material.toneMapped, shown}); });
    return out; }"""
PAGE_LIGHTS = """() => { const m = window.__viserMutable; const out = [];
    m.scene.updateMatrixWorld(true);
    m.scene.traverse(o => { if (!o.isLight) return;
        const p = o.position.clone().setFromMatrixPosition(o.matrixWorld);
        out.push({type: o.type, intensity: o.intensity, position: p.toArray(),
                  target: o.target ? o.target.position.toArray() : null, visible: o.visible}); });
    const q = m.nodeRefFromName[''].quaternion;
    return {lights: out, root: [q.w, q.x, q.y, q.z]}; }"""
FIX_DPR = """(dpr) => { const s = window.__viserTestpoints.devSettings;
    const before = s.get().fixedDpr; s.set({fixedDpr: dpr}); return before; }"""
HIDE_LAB = """(hide) => { const lab = window.__viserMutable.nodeRefFromName['/lab'];
    if (hide) Object.defineProperty(lab, 'visible', {get() { return false; }, set(v) {},
                                                      configurable: true});
    else { delete lab.visible; lab.visible = true; }
    window.__viserMutable.requestRender(); }"""


@pytest.fixture(scope="module")
def still(page, workbench):
    """The default page at its start view, paused."""
    page.wait_for_function(f"() => window.__viserMutable.nodeRefFromName['{BAKED_LAB}']",
                           timeout=30_000)
    page.wait_for_timeout(3000)
    workbench.set_speed(0.0)
    # at a fixed resolution: viser's adaptive DPR lowering it between two screenshots moves
    # every edge on screen (the comparison below read mean 2, p99 50 levels then)
    before = page.evaluate(FIX_DPR, 1)
    page.wait_for_timeout(1000)
    yield page
    page.evaluate(FIX_DPR, before)
    workbench.set_speed(1.0)


def canvas_pixels(page, path: str) -> np.ndarray:
    """support.canvas_pixels after a fresh frame."""
    page.evaluate("() => window.__viserMutable.requestRender()")
    page.wait_for_timeout(700)
    return support.canvas_pixels(page, path)


def set_baked(workbench, baked: bool) -> None:
    with workbench.loop.lock:
        workbench.scene.set_lab_baked(baked)


def test_the_page_is_as_the_bake_assumes(still):
    got = still.evaluate(PAGE_LIGHTS)
    assert got["root"] == pytest.approx(list(R_THREE_WORLD_WXYZ), abs=1e-6)
    directional = sorted((l["intensity"], tuple(l["position"])) for l in got["lights"]
                         if l["type"] == "DirectionalLight" and l["visible"])
    assert directional == sorted((d.intensity, d.position_three) for d in DEFAULT_DIRECTIONAL)
    assert all(l["target"] == [0, 0, 0] for l in got["lights"] if l["target"] is not None)
    hemi = [l for l in got["lights"] if l["type"] == "HemisphereLight" and l["visible"]]
    assert [(h["intensity"], h["position"]) for h in hemi] == [(SKY_LIGHT.intensity,
                                                               [0, 0, 0])]


def test_the_lab_is_unlit_in_the_default_page(still):
    meshes = still.evaluate(LAB_MESHES)
    assert meshes, "no mesh under /lab"
    assert {m["type"] for m in meshes} == {"MeshBasicMaterial"}, meshes
    assert all(m["vertexColors"] and m["toneMapped"] and m["shown"] for m in meshes)


def test_the_baked_lab_looks_as_the_lit_one(still, workbench):
    """Same camera, same page: baked, lit, and without the lab (where the lab is on screen)."""
    baked = canvas_pixels(still, "/tmp/navlab_baked_lab_baked.png")
    try:
        set_baked(workbench, False)
        # every lit mesh arrived (one a colour), not only the first: a screenshot taken
        # while some are still on their way misses boxes
        poll(lambda: sorted(m["type"] for m in still.evaluate(LAB_MESHES) if m["shown"])
             == ["MeshStandardMaterial"] * len(workbench.scene._lit_lab), timeout=20)
        lit = canvas_pixels(still, "/tmp/navlab_baked_lab_lit.png")
        still.evaluate(HIDE_LAB, True)
        empty = canvas_pixels(still, "/tmp/navlab_baked_lab_none.png")
    finally:
        still.evaluate(HIDE_LAB, False)
        set_baked(workbench, True)
    lab = np.abs(lit - empty).max(axis=2) > 0
    assert lab.mean() > 0.2, "the lab covers little of the start view"
    diff = np.abs(baked - lit)[lab]                     # pixels × 3 channels
    mean, p99 = diff.mean(axis=0), np.percentile(diff, 99, axis=0)
    print(f"lab pixels {lab.sum()}: mean |Δ| {mean.round(2)}, p99 {p99}")
    # What the bake leaves out: the view-dependent terms (Fresnel, the GGX lobe of a
    # roughness-1 surface) are evaluated for the start camera at each face's centre, not
    # per pixel, which moves a pixel by at most a few 8-bit levels; rasterisation is the
    # same geometry, so edges agree. Leaving out the hemisphere light or the second
    # directional light, or a colour-space slip, moves the mean by tens of levels.
    assert (mean <= 1.0).all() and (p99 <= 4).all(), (mean, p99)


def test_fancy_lighting_draws_the_lab_lit_again(still, workbench):
    try:
        with workbench.loop.lock:
            workbench.scene.set_fancy_lighting(True)
        # every lit mesh arrived (one a colour), not only the first: a screenshot taken
        # while some are still on their way misses boxes
        poll(lambda: sorted(m["type"] for m in still.evaluate(LAB_MESHES) if m["shown"])
             == ["MeshStandardMaterial"] * len(workbench.scene._lit_lab), timeout=20)
    finally:
        with workbench.loop.lock:
            workbench.scene.set_fancy_lighting(False)
    poll(lambda: {m["type"] for m in still.evaluate(LAB_MESHES) if m["shown"]}
         == {"MeshBasicMaterial"}, timeout=20)
