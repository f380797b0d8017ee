"""The Map tab in a real (headless) Chromium: the live grid on the floor grows while the robot
explores on its own (Explore button), seen from the top view as more white floor; one click
on Save map downloads ONE .zip holding a map_server YAML + PGM pair (a browser holds back a
second download from one click), a pair that loads back as the map saved; Stop exploring
cancels the task.

The workbench maps with slam_toolbox (``localization: slam``) when this navlab has it, else
with bench/explore.py's IdealScanMapper (each /scan ray-cast at the true pose), which
publishes the same growing /map."""

from __future__ import annotations

import importlib.util
import io
import zipfile
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest
from PIL import Image
from support import poll

from app.server import Workbench
from core.io.map_server import load_map
from core.scenario import Scenario
from core.session import Session

pytestmark = pytest.mark.browser
ROOT = Path(__file__).resolve().parents[2]


def _mapping_session() -> Session:
    if hasattr(Session, "serialize_map"):
        try:
            return Session(Scenario(localization="slam", map=None, people=False))
        except Exception:  # noqa: BLE001 - this navlab's slam scenario does not build
            pass
    spec = importlib.util.spec_from_file_location("bench_explore", ROOT / "bench" / "explore.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench.ideal_session(seed=0, people=False)[0]


@pytest.fixture(scope="module")
def workbench() -> Iterator[Workbench]:
    wb = Workbench(_mapping_session(), port=0)
    wb.start()
    try:
        yield wb
    finally:
        wb.stop()


def known_cells(workbench) -> int:
    with workbench.loop.lock:
        grid = workbench.session.latest("/map")
        return 0 if grid is None else int(np.count_nonzero(np.asarray(grid.data) >= 0))


def floor_white(page, path: str) -> np.ndarray:
    """Where the canvas is near-white (the grid's free cells, and the sky around the lab)."""
    box = page.locator("canvas").first.bounding_box()
    png = page.screenshot(path=path, clip=box)
    px = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return px.min(axis=2) > 245


def grid_in_scene(page, workbench) -> bool:
    """The map panel's grid is painted into the floor composite and that composite is sent
    (the one floor plane is in the browser's scene)."""
    floor = workbench.scene.floor
    return (floor.shows("map_panel") and not floor.pending
            and page.evaluate("() => window.__viserMutable?.nodeRefFromName?.['/floor'] !== undefined"))


@pytest.fixture(scope="module")
def map_tab(page, workbench):
    page.get_by_role("tab", name="Map").click()
    page.get_by_role("button", name="Save map", exact=True).wait_for()
    page.get_by_role("button", name="Top view").click()
    poll(lambda: grid_in_scene(page, workbench), timeout=20)
    return page


def test_the_grid_grows_while_the_robot_explores(map_tab, workbench):
    page = map_tab
    page.wait_for_timeout(2500)
    before_cells, before_updates = known_cells(workbench), workbench.map_panel.updates
    before_white = floor_white(page, "/tmp/navlab_map_panel_before.png")
    with workbench.loop.lock:
        start = workbench.session.ground_truth_pose()
    page.get_by_role("button", name="Explore", exact=True).click()
    poll(lambda: workbench.session.current_task is not None
         and workbench.session.current_task.action == "explore")
    poll(lambda: known_cells(workbench) > before_cells * 1.3 + 500, timeout=90)
    poll(lambda: workbench.map_panel.updates >= before_updates + 1, timeout=20)
    page.wait_for_timeout(2500)  # the newest image reaches the page (≤ 1 s) and is drawn
    after_white = floor_white(page, "/tmp/navlab_map_panel_after.png")
    with workbench.loop.lock:
        end = workbench.session.ground_truth_pose()
    assert abs(end.x - start.x) + abs(end.y - start.y) > 0.3  # it drove
    newly_white = int(np.count_nonzero(after_white & ~before_white))
    assert newly_white > 15_000, newly_white  # free floor drawn where it was grey before
    assert "frontiers" in workbench.map_panel.info.content
    assert grid_in_scene(page, workbench)


def test_save_downloads_a_yaml_and_pgm_pair(map_tab, workbench, tmp_path):
    page = map_tab
    downloads = []
    page.on("download", downloads.append)
    with page.expect_download(timeout=20_000) as archive_info:
        page.get_by_role("button", name="Save map", exact=True).click()
    page.wait_for_timeout(1500)  # a second download from the same click would arrive by now
    assert len(downloads) == 1, [d.suggested_filename for d in downloads]
    archive = archive_info.value
    assert archive.suggested_filename.endswith(".zip")
    archive.save_as(tmp_path / archive.suggested_filename)
    with zipfile.ZipFile(tmp_path / archive.suggested_filename) as z:
        names = sorted(z.namelist())
        assert len(names) == 2 and names[0].endswith(".pgm") and names[1].endswith(".yaml"), names
        assert Path(names[0]).stem == Path(names[1]).stem
        z.extractall(tmp_path / "unzipped")
    loaded = load_map(tmp_path / "unzipped" / names[1])
    saved_from = workbench.map_panel.last_saved
    assert [p.name for p in saved_from] == [names[1], names[0]]
    reference = load_map(saved_from[0])  # what map_saver wrote from /map, in the server's temp dir
    assert (loaded.info.width, loaded.info.height) == (reference.info.width, reference.info.height)
    assert np.array_equal(np.asarray(loaded.data), np.asarray(reference.data))
    assert np.count_nonzero(np.asarray(loaded.data) == 0) > 1000   # free cells mapped
    assert np.count_nonzero(np.asarray(loaded.data) == 100) > 100  # and walls
    assert str(saved_from[0]).startswith("/tmp/navlab_maps_")


def test_stop_exploring_cancels_the_task(map_tab, workbench):
    page = map_tab
    task = workbench.session.current_task
    assert task is not None and task.action == "explore"
    page.get_by_role("button", name="Stop exploring", exact=True).click()
    poll(lambda: not task.is_active, timeout=10)
    poll(lambda: "cancel" in workbench.map_panel.info.content.lower()
         or "canceled" in str(task.status).lower(), timeout=10)
    page.wait_for_timeout(1000)
    page.screenshot(path="/tmp/navlab_map_panel_stopped.png")


def test_difference_overlay_and_ground_truth_selector(map_tab, workbench):
    page = map_tab
    page.get_by_text("Difference to ground truth", exact=True).click()
    poll(lambda: workbench.map_panel.diff.value, timeout=10)
    floor = workbench.scene.floor
    poll(lambda: floor.shows("difference") and not floor.pending, timeout=20)
    assert "IoU free" in workbench.map_panel.info.content
    page.wait_for_timeout(1500)
    page.screenshot(path="/tmp/navlab_map_panel_difference.png")
    dropdown = page.locator(f"[id='{workbench.map_panel.source._impl.uuid}']")
    dropdown.click()
    page.get_by_role("option", name="Ground truth", exact=True).click()
    poll(lambda: workbench.map_panel.source.value == "Ground truth", timeout=10)
    poll(lambda: workbench.map_panel._diff_image is None, timeout=10)  # nothing to compare
    poll(lambda: not floor.shows("difference") and not floor.pending, timeout=10)
    page.wait_for_timeout(2000)
    page.screenshot(path="/tmp/navlab_map_panel_truth.png")
