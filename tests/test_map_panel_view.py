"""app/map_panel without a browser: the grid's pixels (palette, crisp cells), resampling two
maps onto one geometry, IoU and the difference overlay, reading slam_toolbox's graph markers,
the panel's throttled, change-only image updates and loop-closure flash, map files written
only into the server's temporary directory, and the AMCL scenario built on a saved map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app import map_panel as mp
from app.server import Workbench
from core.geometry import Pose2D
from core.messages import Header, MapMetaData, Marker, MarkerArray, OccupancyGrid, Point
from core.session import Session


def grid(cells: np.ndarray, res: float = 0.1, origin=(0.0, 0.0, 0.0)) -> OccupancyGrid:
    h, w = cells.shape
    return OccupancyGrid(header=Header(frame_id="map"),
                         info=MapMetaData(resolution=res, width=w, height=h,
                                          origin=Pose2D(*origin).to_pose()),
                         data=np.asarray(cells, dtype=np.int8).ravel())


def test_map_rgb_white_free_black_occupied_grey_unknown_in_crisp_blocks():
    cells = np.array([[0, 100], [-1, 50]])
    rgb = mp.map_rgb(cells, 3)
    assert rgb.shape == (6, 6, 3) and rgb.dtype == np.uint8
    assert (rgb[:3, :3] == 254).all() and (rgb[:3, 3:] == 0).all()
    assert (rgb[3:, :3] == 205).all() and (rgb[3:, 3:] == 127).all()


def test_resample_aligns_maps_of_different_extent():
    src = np.zeros((10, 10), dtype=np.int16)
    src[5, 7] = 100
    g = grid(src, origin=(1.0, 2.0, 0.0))   # cell (5, 7) is at x 1.75, y 2.55
    dst = grid(np.zeros((40, 40)), res=0.1).info
    out = mp.resample(g, dst)
    assert out[25, 17] == 100
    assert out[0, 0] == -1 and out[25, 12] == 0   # outside the source: unknown
    assert np.count_nonzero(out == 100) == 1


def test_compare_and_difference_over_known_cells():
    truth = np.zeros((4, 4), dtype=np.int16)
    truth[:, 3] = 100
    cells = truth.copy()
    cells[0, 0] = 100      # wrong: occupied, free in truth
    cells[1, 3] = 0        # wrong: free, occupied in truth
    cells[2:, :2] = -1     # unknown: not judged
    c = mp.compare(cells, truth)
    assert (c.wrong_occupied, c.wrong_free) == (1, 1)
    assert c.iou_occupied == pytest.approx(3 / 5)   # 3 shared of 4 + 4 occupied
    assert c.iou_free == pytest.approx(7 / 9)     # 7 shared of 8 + 8 free
    rgba = mp.difference_rgba(cells, truth, 2)
    assert tuple(rgba[0, 0]) == mp.WRONG_OCCUPIED and tuple(rgba[2, 6]) == mp.WRONG_FREE
    assert rgba[4:, :4, 3].max() == 0 and rgba[..., 3].astype(bool).sum() == 8


def _markers(loops: int) -> MarkerArray:
    nodes = Marker(ns="nodes", type=Marker.SPHERE_LIST,
                   points=[Point(0, 0, 0), Point(1, 0, 0), Point(1, 1, 0)])
    edges = Marker(ns="edges", type=Marker.LINE_LIST,
                   points=[Point(0, 0, 0), Point(1, 0, 0), Point(1, 0, 0), Point(1, 1, 0)])
    closing = Marker(ns="loop_closures", type=Marker.LINE_LIST,
                     points=[Point(1, 1, 0), Point(0, 0, 0)] * loops)
    return MarkerArray([Marker(action=Marker.DELETEALL), nodes, edges, closing])


def test_pose_graph_reads_nodes_edges_and_loop_closures():
    view = mp.pose_graph(_markers(1))
    assert view.nodes.shape == (3, 3) and view.edges.shape == (2, 2, 3)
    assert view.loops.shape == (1, 2, 3)
    assert np.allclose(view.loops[0, :, :2], [[1, 1], [0, 0]])
    one_per_node = MarkerArray([Marker(ns="nodes", type=Marker.SPHERE, pose=Pose2D(2, 3).to_pose())])
    assert np.allclose(mp.pose_graph(one_per_node).nodes[0, :2], (2, 3))
    assert len(mp.pose_graph(None).nodes) == 0


@pytest.fixture(scope="module")
def bench():
    wb = Workbench(Session(), port=0)
    yield wb
    wb.stop()


def refresh(wb, force: bool = True) -> None:
    if force:
        wb.map_panel._checked_at = -math.inf
    with wb.loop.lock:
        wb.map_panel.refresh(wb.session)


def test_image_sent_only_when_the_grid_changed_and_at_most_once_a_second(bench):
    panel, s = bench.map_panel, bench.session
    refresh(bench)
    sent = panel.updates
    assert sent >= 1 and panel._image is not None
    refresh(bench)
    assert panel.updates == sent               # same grid: nothing re-sent
    g = s.latest("/map")
    data = np.asarray(g.data, dtype=np.int8).copy()
    data[np.flatnonzero(data == 0)[0]] = 100
    s.topics.publish("/map", OccupancyGrid(g.header, g.info, data), "test")
    refresh(bench, force=False)                # checked less than a second ago: waits
    assert panel.updates == sent
    refresh(bench)
    assert panel.updates == sent + 1
    assert not bench.scene.show_map            # one grid on the floor: the panel's


def test_source_selector_and_difference_overlay(bench):
    panel = bench.map_panel
    panel.source.value = mp.SOURCE_TRUTH
    refresh(bench)
    assert panel._image is not None
    panel.source.value = mp.SOURCE_AMCL
    panel.diff.value = True
    refresh(bench)
    assert panel._diff_image is not None
    assert "IoU free" in panel.info.content
    panel.diff.value = False
    panel.source.value = mp.SOURCE_SLAM
    refresh(bench)


def test_a_new_loop_closure_flashes(bench):
    panel, s = bench.map_panel, bench.session
    s.topics.publish(mp.GRAPH_TOPIC, _markers(1), "test")
    refresh(bench)
    assert panel.flashes == 1 and panel._loops_flash.visible and panel._flash_label.visible
    s.topics.publish(mp.GRAPH_TOPIC, _markers(1), "test")   # same count: no new flash
    refresh(bench)
    assert panel.flashes == 1
    panel._flash_until = 0.0
    refresh(bench)
    assert not panel._loops_flash.visible and panel._loops.visible
    s.topics.publish(mp.GRAPH_TOPIC, _markers(2), "test")
    refresh(bench)
    assert panel.flashes == 2
    assert "2 loop closures" in panel.info.content


def test_saved_files_go_to_the_server_temp_dir_and_amcl_runs_on_them(bench):
    panel, s = bench.map_panel, bench.session
    with bench.loop.lock:
        yaml_path, image = panel.save_files(s)
    assert yaml_path.parent == image.parent and yaml_path.parent.name.startswith("navlab_maps_")
    assert yaml_path.suffix == ".yaml" and image.suffix == ".pgm"
    assert f"image: {image.name}" in yaml_path.read_text()
    scenario = mp.amcl_scenario(s, yaml_path)
    assert scenario.localization == "amcl" and scenario.map == yaml_path
    assert scenario.parameters["amcl"]["initial_pose"] == pytest.approx(
        {"x": 1.45, "y": 1.0, "yaw": math.pi / 2})
    amcl = Session(scenario)
    assert amcl.amcl is not None
    assert np.array_equal(np.asarray(amcl.map.data), np.asarray(s.latest("/map").data))


def test_save_map_archive_holds_the_pair_that_loads_as_saved(bench, tmp_path):
    import io
    import zipfile

    from core.io.map_server import load_map
    panel, s = bench.map_panel, bench.session
    with bench.loop.lock:
        files = panel.save_files(s)
    with zipfile.ZipFile(io.BytesIO(mp.map_archive(files))) as z:
        assert z.namelist() == [files[0].name, files[1].name]  # the YAML, then its image
        z.extractall(tmp_path)
    loaded, saved = load_map(tmp_path / files[0].name), load_map(files[0])
    assert (loaded.info.width, loaded.info.height) == (saved.info.width, saved.info.height)
    assert np.array_equal(np.asarray(loaded.data), np.asarray(saved.data))


def test_switch_to_amcl_restarts_the_workbench_on_the_saved_map():
    import time
    from types import SimpleNamespace

    wb = Workbench(Session(), port=0)
    wb.start()
    try:
        old = wb.session
        wb.map_panel._on_to_amcl(SimpleNamespace(client=None))
        deadline = time.monotonic() + 30
        while wb.session is old and time.monotonic() < deadline:
            time.sleep(0.1)
        assert wb.session is not old, wb.sim_panel.scenario_note.content
        new = wb.session
        assert new.amcl is not None and new.scenario.localization == "amcl"
        assert new.scenario.map.parent.name.startswith("navlab_maps_")  # the server's temp dir
        assert new.map is not None and new.map.info.width == old.map.info.width
    finally:
        wb.stop()


def test_frontiers_drawn_from_explore_lite_markers(bench):
    from types import SimpleNamespace

    panel, s = bench.map_panel, bench.session
    panel.frontiers.value = True
    panel._on_frontiers(SimpleNamespace(client=object()))   # as a click: sets visualize
    with bench.loop.lock:
        s.apply_pending()
    assert s.get_parameters("/explore", ["visualize"])[0] is True
    with bench.loop.lock:
        s.explore()
        s.run(1.5)
    refresh(bench)
    pts, colors = mp.frontier_points(s.latest(mp.FRONTIERS_TOPIC))
    assert len(pts) > 10 and (colors == (0, 255, 0)).all(axis=1).any()   # the chosen one green
    assert panel._frontier_cloud.visible
    with bench.loop.lock:
        s.cancel_task()
        s.run(0.2)
