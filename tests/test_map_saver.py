"""map_saver (core/io/map_saver): ``map_saver_cli -f`` files as nav2's map_io writes them, and
that map_server (core/io/map_server.load_map) reads them back to the same grid."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.io.map_saver import MapSaveError, MapSaver, save_map
from core.io.map_server import grid_array, load_map
from core.io.params import load_params, parameters_for
from core.messages import Header, MapMetaData, OccupancyGrid, Point, Pose, Quaternion
from core.paths import MAPS
from core.topics import TopicBus

REF = Path(__file__).resolve().parents[2] / "shared" / "reference" / "ros_params"


def grid(cells: np.ndarray, resolution: float = 0.05, origin=(-1.25, 2.5, 0.0)) -> OccupancyGrid:
    h, w = cells.shape
    info = MapMetaData(resolution=resolution, width=w, height=h,
                       origin=Pose(Point(origin[0], origin[1], 0.0), Quaternion.from_yaw(origin[2])))
    return OccupancyGrid(header=Header(frame_id="map"), info=info,
                         data=np.asarray(cells, dtype=np.int8).reshape(-1))


def trinary_cells(seed: int = 0, shape=(17, 23)) -> np.ndarray:
    return np.random.default_rng(seed).choice(np.array([-1, 0, 100], dtype=np.int8), shape)


def test_lab_map_saves_as_map_saver_cli_and_reloads_identical(tmp_path):
    lab = load_map(MAPS / "lab.yaml")
    saved = save_map(lab, tmp_path / "lab")  # map_saver_cli -f lab
    assert (saved.yaml_path, saved.image_path) == (tmp_path / "lab.yaml", tmp_path / "lab.pgm")
    assert saved.warnings == []
    assert saved.yaml_path.read_text() == (
        "image: lab.pgm\nmode: trinary\nresolution: 0.050\norigin: [-0.350, -0.350, 0.000]\n"
        "negate: 0\noccupied_thresh: 0.650\nfree_thresh: 0.196\n")
    back = load_map(saved.yaml_path)
    np.testing.assert_array_equal(grid_array(back), grid_array(lab))
    assert (back.info.width, back.info.height, back.info.resolution) == (
        lab.info.width, lab.info.height, lab.info.resolution)
    assert back.info.origin == lab.info.origin
    raw = saved.image_path.read_bytes()
    assert raw.startswith(b"P5\n254 174\n255\n")  # binary 8-bit PGM
    assert set(np.unique(np.asarray(Image.open(saved.image_path)))) <= {0, 205, 254}


def test_trinary_round_trip_and_pixels(tmp_path):
    cells = trinary_cells()
    g = grid(cells)
    saved = save_map(g, tmp_path / "m")
    img = np.asarray(Image.open(saved.image_path))
    top_row_is_last_grid_row = cells[::-1]
    expected = np.select([top_row_is_last_grid_row == 0, top_row_is_last_grid_row == 100], [254, 0], 205)
    np.testing.assert_array_equal(img, expected)
    # 205 reloads as occ = 50/255 = 0.196 08 > free_thresh 0.196: unknown (reference §4)
    np.testing.assert_array_equal(grid_array(load_map(saved.yaml_path)), cells)


def test_trinary_thresholds_are_integer_percents(tmp_path):
    values = np.array([[-1, 0, 24, 25, 26, 50, 64, 65, 66, 100, 101, -128]], dtype=np.int8)
    saved = save_map(grid(values), tmp_path / "t", free_thresh=0.25, occupied_thresh=0.65)
    assert np.asarray(Image.open(saved.image_path))[0].tolist() == [
        205, 254, 254, 254, 205, 205, 205, 0, 0, 0, 205, 205]
    text = saved.yaml_path.read_text()
    assert "occupied_thresh: 0.650\nfree_thresh: 0.196\n" in text  # trinary always writes these


def test_raw_round_trip_is_identical(tmp_path):
    cells = np.arange(-1, 101, dtype=np.int8).reshape(6, 17)
    saved = save_map(grid(cells), tmp_path / "raw", mode="raw")
    img = np.asarray(Image.open(saved.image_path))
    assert img[-1, 0] == 255 and img[-1, 1] == 0 and img[0, -1] == 100  # unknown 255, v as is
    text = saved.yaml_path.read_text()
    assert "mode: raw" in text and "occupied_thresh: 0.650\nfree_thresh: 0.250\n" in text
    np.testing.assert_array_equal(grid_array(load_map(saved.yaml_path)), cells)


def test_scale_mode_grey_levels_transparency_and_reload(tmp_path):
    cells = np.array([[-1, 0, 10, 50, 90, 100]], dtype=np.int8)
    saved = save_map(grid(cells), tmp_path / "s", mode="scale", free_thresh=0.1, occupied_thresh=0.9)
    assert saved.image_path.suffix == ".png"  # the default for scale mode
    la = np.asarray(Image.open(saved.image_path))
    assert la[0, :, 1].tolist() == [0, 255, 255, 255, 255, 255]  # unknown is transparent
    assert la[0, 1:, 0].tolist() == [255, 230, 128, 26, 0]  # grey (100 - v) / 100
    back = grid_array(load_map(saved.yaml_path))[0].tolist()
    assert back[0] == -1 and back[1:3] == [0, 0] and back[4:] == [100, 100] and back[3] == 50


def test_formats_and_the_file_name_rule(tmp_path):
    g = grid(trinary_cells(1))
    bmp = save_map(g, tmp_path / "b", image_format="BMP")
    assert bmp.image_path == tmp_path / "b.bmp" and "image: b.bmp" in bmp.yaml_path.read_text()
    np.testing.assert_array_equal(grid_array(load_map(bmp.yaml_path)), grid_array(g))
    jpg = save_map(g, tmp_path / "j", image_format="jpg")
    assert jpg.image_path.suffix == ".png" and "Falling back to 'png'" in jpg.warnings[0]
    scale_pgm = save_map(g, tmp_path / "sp", mode="scale", image_format="pgm")
    assert "requires transparency" in scale_pgm.warnings[0] and scale_pgm.image_path.suffix == ".pgm"
    # the name is taken as given: -f map.yaml writes map.yaml.yaml, as nav2 does
    odd = save_map(g, tmp_path / "map.yaml")
    assert odd.yaml_path == tmp_path / "map.yaml.yaml" and odd.image_path == tmp_path / "map.yaml.pgm"


@pytest.mark.parametrize("kwargs, words", [
    ({"occupied_thresh": 1.5}, "must be 1.0 or less"),
    ({"free_thresh": -0.1}, "must be 0.0 or greater"),
    ({"free_thresh": 0.7, "occupied_thresh": 0.6}, "Threshold_free must be smaller than threshold_occupied"),
    ({"free_thresh": float("nan")}, "free_thresh: expected a finite number"),
    ({"mode": "binary"}, "map_mode: expected one of trinary, scale, raw"),
])
def test_bad_save_parameters_are_refused_and_nothing_is_written(tmp_path, kwargs, words):
    with pytest.raises(MapSaveError, match=words):
        save_map(grid(trinary_cells()), tmp_path / "x", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_zero_thresholds_take_the_defaults(tmp_path):
    saved = save_map(grid(trinary_cells()), tmp_path / "z", mode="raw", free_thresh=0.0, occupied_thresh=0.0)
    assert len(saved.warnings) == 2 and "free_thresh: 0.250" in saved.yaml_path.read_text()
    with pytest.raises(MapSaveError, match="map_url"):
        save_map(grid(trinary_cells()), "")


def test_nav2_saved_test_map_is_reproduced_byte_for_byte(tmp_path):
    shutil.copy(REF / "nav2_map_server__test__testmap.yaml", tmp_path / "testmap.yaml")
    shutil.copy(REF / "nav2_map_server__test__testmap.pgm", tmp_path / "testmap.png")
    nav2_map = load_map(tmp_path / "testmap.yaml")
    ours = save_map(nav2_map, tmp_path / "again")
    assert ours.image_path.read_bytes() == (REF / "nav2_map_server__test__testmap.pgm").read_bytes()
    assert "origin: [2.000, 3.000, 1.000]" in ours.yaml_path.read_text()


def test_map_saver_node_saves_the_latest_map_with_its_default_thresholds(tmp_path):
    topics = TopicBus()
    block = parameters_for(load_params(REF / "nav2_params__map_server_map_saver_sections__main.yaml"),
                           "map_saver")
    saver = MapSaver(topics, block)
    assert saver.parameters.get_parameter("save_map_timeout") == 5.0
    with pytest.raises(MapSaveError, match="no map received on /map"):
        saver.save_map(tmp_path / "none")
    cells = trinary_cells(2)
    topics.publish("/map", grid(cells), "map_server")
    saved = saver.save_map(tmp_path / "from_topic", map_topic="map", map_mode="raw")
    assert "free_thresh: 0.250" in saved.yaml_path.read_text()  # free_thresh_default
    np.testing.assert_array_equal(grid_array(load_map(saved.yaml_path)), cells)
