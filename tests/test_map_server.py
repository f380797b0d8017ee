"""nav2_map_server map files (core.io.map_server): Nav2's test map, modes, round trips, errors."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.io.map_server import MapError, grid_array, load_map, save_map
from core.messages import MapMetaData, OccupancyGrid, Point, Pose, Quaternion
from core.paths import MAPS

REF = Path("/work/shared/reference/ros_params")
for _parent in Path(__file__).resolve().parents:
    if (_parent / "shared" / "reference" / "ros_params").is_dir():
        REF = _parent / "shared" / "reference" / "ros_params"
        break
needs_ref = pytest.mark.skipif(not REF.is_dir(), reason="reference files not present")

# nav2_map_server test/test_constants.cpp (navigation2 main): the 10x10 test map as loaded,
# row-major with the lower-left cell first.
NAV2_TESTMAP = np.array([
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 100, 100, 100, 0, 0, 100, 100, 100, 0],
    [100, 100, 100, 100, 0, 0, 100, 100, 100, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
], dtype=np.int8)


def map_yaml(tmp_path: Path, image: str = "map.png", name: str = "map.yaml", **fields) -> Path:
    doc = {"image": image, "resolution": 0.05, "origin": "[0.0, 0.0, 0.0]", "negate": 0,
           "occupied_thresh": 0.65, "free_thresh": 0.196, **fields}
    text = "".join(f"{k}: {v}\n" for k, v in doc.items() if v is not None)
    path = tmp_path / name
    path.write_text(text)
    return path


def write_image(tmp_path: Path, pixels: np.ndarray, name: str = "map.png", mode: str | None = None) -> None:
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode=mode).save(tmp_path / name)


def make_grid(cells: np.ndarray, resolution: float = 0.05, origin=(0.0, 0.0, 0.0)) -> OccupancyGrid:
    h, w = cells.shape
    info = MapMetaData(resolution=resolution, width=w, height=h,
                       origin=Pose(position=Point(origin[0], origin[1], 0.0),
                                   orientation=Quaternion.from_yaw(origin[2])))
    return OccupancyGrid(info=info, data=cells.astype(np.int8).reshape(-1))


@needs_ref
def test_nav2_test_map_loads_as_map_server_does(tmp_path: Path) -> None:
    # testmap.yaml names "testmap.png"; Nav2's folder has it next to the pgm with the same
    # pixels. The image is read by content, so the pgm under that name is the same map.
    shutil.copy(REF / "nav2_map_server__test__testmap.yaml", tmp_path / "testmap.yaml")
    shutil.copy(REF / "nav2_map_server__test__testmap.pgm", tmp_path / "testmap.png")
    grid = load_map(tmp_path / "testmap.yaml")
    assert (grid.info.width, grid.info.height) == (10, 10)
    assert grid.info.resolution == pytest.approx(0.1)
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == (2.0, 3.0)
    assert grid.info.origin.orientation.yaw() == pytest.approx(1.0)
    assert grid.header.frame_id == "map"
    assert grid.data.dtype == np.int8 and grid.data.shape == (100,)
    np.testing.assert_array_equal(grid.data, NAV2_TESTMAP.reshape(-1))


@needs_ref
def test_reference_yaml_as_shipped_names_its_missing_image() -> None:
    with pytest.raises(MapError, match=r"field 'image': file .*testmap.png not found"):
        load_map(REF / "nav2_map_server__test__testmap.yaml")


def test_rows_flip_image_top_is_max_y(tmp_path: Path) -> None:
    pixels = np.full((3, 4), 254)
    pixels[0, 0] = 0  # top-left pixel of the image
    write_image(tmp_path, pixels)
    cells = grid_array(load_map(map_yaml(tmp_path)))
    assert cells[2, 0] == 100 and (cells == 100).sum() == 1  # last row = largest y


def test_jazzy_threshold_comparisons_are_inclusive(tmp_path: Path) -> None:
    # occ == occupied_thresh is occupied and occ == free_thresh is free (Jazzy); Humble's
    # strict comparisons would make both unknown.
    occ_t, free_t = 1.0 - 89 / 255.0, 1.0 - 204 / 255.0
    write_image(tmp_path, np.array([[89, 204, 90, 203]]))
    grid = load_map(map_yaml(tmp_path, occupied_thresh=repr(occ_t), free_thresh=repr(free_t)))
    assert grid_array(grid).tolist() == [[100, 0, -1, -1]]


def test_trinary_nav2_saved_unknown_205_reloads_unknown(tmp_path: Path) -> None:
    write_image(tmp_path, np.array([[254, 205, 0]]))
    assert grid_array(load_map(map_yaml(tmp_path))).tolist() == [[0, -1, 100]]


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    write_image(tmp_path, np.array([[254, 128, 0, 205]]))
    assert grid_array(load_map(map_yaml(tmp_path))).tolist() == [[0, -1, 100, -1]]
    # negated, occ = p: 205 (p 0.804) is now occupied, not unknown
    assert grid_array(load_map(map_yaml(tmp_path, negate=1))).tolist() == [[100, -1, 0, 100]]
    assert grid_array(load_map(map_yaml(tmp_path, negate="true"))).tolist() == [[100, -1, 0, 100]]


def test_colour_is_luminance_not_rgb_average(tmp_path: Path) -> None:
    # pure green: luma 0.587 → occ 0.413 → unknown; an RGB average (85) would give occ 0.667
    rgb = np.zeros((1, 2, 3))
    rgb[0, 0] = (0, 255, 0)
    rgb[0, 1] = (255, 255, 255)
    write_image(tmp_path, rgb)
    assert grid_array(load_map(map_yaml(tmp_path))).tolist() == [[-1, 0]]


def test_alpha_below_255_is_unknown_in_trinary_and_scale_not_raw(tmp_path: Path) -> None:
    la = np.array([[[0, 255], [0, 254], [255, 0], [60, 128]]])
    write_image(tmp_path, la, mode="LA")
    assert grid_array(load_map(map_yaml(tmp_path))).tolist() == [[100, -1, -1, -1]]
    assert grid_array(load_map(map_yaml(tmp_path, mode="Scale"))).tolist() == [[100, -1, -1, -1]]
    assert grid_array(load_map(map_yaml(tmp_path, mode="raw"))).tolist() == [[0, 0, -1, 60]]


def test_scale_mode_interpolates_between_thresholds(tmp_path: Path) -> None:
    write_image(tmp_path, np.array([[255, 128, 0, 200]]))
    grid = load_map(map_yaml(tmp_path, mode="scale", free_thresh=0.25))
    mid = round((1 - 128 / 255 - 0.25) / (0.65 - 0.25) * 100)  # 62
    assert grid_array(grid).tolist() == [[0, mid, 100, 0]] and mid == 62


def test_raw_mode_keeps_grey_values(tmp_path: Path) -> None:
    write_image(tmp_path, np.array([[0, 1, 57, 100, 101, 255]]))
    assert grid_array(load_map(map_yaml(tmp_path, mode="raw"))).tolist() == [[0, 1, 57, 100, -1, -1]]


@pytest.mark.parametrize("mode, fmt", [("trinary", "pgm"), ("trinary", "png"), ("trinary", "bmp"),
                                       ("scale", "png"), ("raw", "pgm"), ("raw", "png")])
def test_round_trip_all_modes(tmp_path: Path, mode: str, fmt: str) -> None:
    rng = np.random.default_rng(7)
    values = {"trinary": [-1, 0, 100], "scale": [-1, 0, 100], "raw": list(range(-1, 101))}[mode]
    cells = rng.choice(values, size=(13, 17))
    grid = make_grid(cells, resolution=0.1, origin=(-1.25, 2.5, 0.5))
    image = save_map(grid, tmp_path / "saved.yaml", image_format=fmt, mode=mode)
    assert image == tmp_path / f"saved.{fmt}"
    loaded = load_map(tmp_path / "saved.yaml")
    np.testing.assert_array_equal(grid_array(loaded), cells)
    assert (loaded.info.width, loaded.info.height) == (17, 13)
    assert loaded.info.origin.position.x == -1.25 and loaded.info.origin.position.y == 2.5
    assert loaded.info.origin.orientation.yaw() == pytest.approx(0.5)


def test_saver_pixels_and_yaml_match_map_saver(tmp_path: Path) -> None:
    cells = np.array([[0, 25, 26, 64], [65, 100, -1, 120]])
    save_map(make_grid(cells), tmp_path / "m.yaml")  # trinary, pgm, 0.65 / 0.25
    pixels = np.asarray(Image.open(tmp_path / "m.pgm"))
    # image row 0 is the grid's last row
    assert pixels.tolist() == [[0, 0, 205, 205], [254, 254, 205, 205]]
    text = (tmp_path / "m.yaml").read_text()
    assert "image: m.pgm\n" in text and "mode: trinary\n" in text and "negate: 0\n" in text
    assert "occupied_thresh: 0.650\n" in text and "free_thresh: 0.196\n" in text
    assert "resolution: 0.050\n" in text
    save_map(make_grid(cells), tmp_path / "s.yaml", mode="scale", occupied_thresh=0.7, free_thresh=0.2)
    assert "free_thresh: 0.200\n" in (tmp_path / "s.yaml").read_text()
    la = np.asarray(Image.open(tmp_path / "s.png"))
    assert la[1, 0].tolist() == [255, 255] and la[1, 1].tolist() == [191, 255]  # v=0, v=25
    assert la[0, 2, 1] == 0 and la[0, 3, 1] == 0  # unknown and out-of-range: transparent
    save_map(make_grid(cells), tmp_path / "r.yaml", mode="raw")
    assert np.asarray(Image.open(tmp_path / "r.pgm")).tolist() == [[65, 100, 255, 255],
                                                                   [0, 25, 26, 64]]


def test_save_refuses_bad_parameters(tmp_path: Path) -> None:
    grid = make_grid(np.zeros((2, 2)))
    with pytest.raises(MapError, match="occupied_thresh must be 1.0 or less"):
        save_map(grid, tmp_path / "a.yaml", occupied_thresh=1.2)
    with pytest.raises(MapError, match="free_thresh must be 0.0 or greater"):
        save_map(grid, tmp_path / "a.yaml", free_thresh=-0.1)
    with pytest.raises(MapError, match="must be smaller than occupied_thresh"):
        save_map(grid, tmp_path / "a.yaml", occupied_thresh=0.3, free_thresh=0.4)
    with pytest.raises(MapError, match="transparency"):
        save_map(grid, tmp_path / "a.yaml", mode="scale", image_format="pgm")
    with pytest.raises(MapError, match="mode"):
        save_map(grid, tmp_path / "a.yaml", mode="fuzzy")
    with pytest.raises(MapError, match="width\\*height"):
        save_map(OccupancyGrid(info=MapMetaData(width=3, height=3), data=np.zeros(4)), tmp_path / "a.yaml")
    # map_saver treats 0 as "unspecified" and uses its defaults 0.65 / 0.25
    save_map(grid, tmp_path / "d.yaml", mode="raw", occupied_thresh=0.0, free_thresh=0.0)
    assert "occupied_thresh: 0.650\nfree_thresh: 0.250\n" in (tmp_path / "d.yaml").read_text()


@pytest.mark.parametrize("fields, line, pattern", [
    ({"image": None}, 1, r"missing required field 'image'"),
    ({"image": '""'}, 1, r"field 'image': expected a non-empty file name"),
    ({"resolution": None}, 1, r"missing required field 'resolution'"),
    ({"resolution": -0.05}, 2, r"field 'resolution': expected > 0"),
    ({"resolution": "fine"}, 2, r"field 'resolution': expected a finite number"),
    ({"origin": "[1.0, 2.0]"}, 3, r"field 'origin': expected 3 numbers"),
    ({"origin": None}, 1, r"missing required field 'origin'"),
    ({"negate": "maybe"}, 4, r"field 'negate': expected 0, 1 or a bool"),
    ({"negate": None}, 1, r"missing required field 'negate'"),
    ({"occupied_thresh": None}, 1, r"missing required field 'occupied_thresh'"),
    ({"free_thresh": 0.9}, 6, r"expected 0 <= free_thresh <= occupied_thresh <= 1"),
    ({"mode": "fancy"}, 7, r"field 'mode': expected one of trinary, scale, raw"),
])
def test_bad_map_yaml_names_file_line_and_field(tmp_path: Path, fields: dict, line: int,
                                                pattern: str) -> None:
    write_image(tmp_path, np.zeros((2, 2)))
    path = map_yaml(tmp_path, **fields)
    with pytest.raises(MapError, match=pattern) as err:
        load_map(path)
    assert f"{path}:{line}:" in str(err.value)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(MapError, match=r"missing.yaml: file not found"):
        load_map(tmp_path / "missing.yaml")
    bad = tmp_path / "syntax.yaml"
    bad.write_text("image: map.png\nresolution: [0.05\n")
    with pytest.raises(MapError, match=r"syntax.yaml:\d+: not valid YAML"):
        load_map(bad)
    listy = tmp_path / "list.yaml"
    listy.write_text("- image\n")
    with pytest.raises(MapError, match="expected a mapping"):
        load_map(listy)
    path = map_yaml(tmp_path, image="nothere.pgm")
    with pytest.raises(MapError, match=r"field 'image': file .*nothere.pgm not found"):
        load_map(path)
    (tmp_path / "garbage.pgm").write_bytes(b"P5\n10 10\n255\n\x00\x01")  # truncated
    with pytest.raises(MapError, match=r"garbage.pgm is not a readable image"):
        load_map(map_yaml(tmp_path, image="garbage.pgm"))
    (tmp_path / "text.png").write_text("not an image")
    with pytest.raises(MapError, match=r"text.png is not a readable image"):
        load_map(map_yaml(tmp_path, image="text.png"))


def test_image_path_absolute_and_relative(tmp_path: Path) -> None:
    sub = tmp_path / "maps"
    sub.mkdir()
    write_image(sub, np.zeros((2, 2)), name="m.pgm")
    assert load_map(map_yaml(sub, image="m.pgm")).info.width == 2
    assert load_map(map_yaml(tmp_path, image=str(sub / "m.pgm"))).info.width == 2


def test_committed_lab_map_loads() -> None:
    grid = load_map(MAPS / "lab.yaml")
    assert grid.info.resolution == pytest.approx(0.05)
    cells = grid_array(grid)
    assert set(np.unique(cells).tolist()) == {-1, 0, 100}
    # the room (12.2 m x 8.2 m with walls) fits, with its origin slightly negative
    assert grid.info.width * 0.05 >= 12.2 and grid.info.height * 0.05 >= 8.2
    assert -1.0 < grid.info.origin.position.x < 0 and -1.0 < grid.info.origin.position.y < 0
    assert math.isclose(grid.info.origin.orientation.yaw(), 0.0, abs_tol=1e-12)
