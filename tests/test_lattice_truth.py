"""core.sim.lattice_truth: the world's truth on a SLAM grid's lattice.

* The floods (outside the building, reachable from the start) run on the lattice grown to hold
  the whole world: a grid whose east edge stops short of the east wall (Karto's Round(size /
  res) dropped that strip on bench/slam.py's seed 2 with a noiseless lidar) came out all
  unknown before, free IoU 0.000.
* The undecided band: the free-side neighbour of a face within 1.28 σ of a cell boundary is
  −1, nothing else changes; 1.28 σ is where Karto's rule (hits / passes > 0.1) flips for
  readings at normal incidence with Gaussian range noise σ, checked here with the SLAM node's
  own raytrace and cell rule.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from slam_support import lab_world  # noqa: E402

from core.estimation.slam.occupancy_grid import OCCUPIED, occupancy_from_counts, raytrace  # noqa: E402
from core.sim.lattice_truth import RANGE_NOISE_QUANTILE, truth_on_lattice  # noqa: E402

RES = 0.05


def _cell(origin: tuple[float, float], x: float, y: float) -> tuple[int, int]:
    return int(math.floor((y - origin[1]) / RES)), int(math.floor((x - origin[0]) / RES))


def test_a_grid_stopping_short_of_the_east_wall_still_has_the_room_free():
    # seed 2's noiseless-lidar grid: x from -0.1173 over Round(12.1173 / 0.05) = 242 cells, to
    # 11.9827, short of the east wall's inner face at x = 12.0
    origin, width, height = (-0.1173, -0.1030), 242, 163
    assert origin[0] + width * RES < 12.0
    truth = truth_on_lattice(lab_world(), origin, RES, width, height)
    assert truth[_cell(origin, 1.45, 1.0)] == 0  # the start
    assert truth[_cell(origin, 11.95, 4.0)] == 0  # the last column, inside the room
    assert (truth == 0).sum() > 30_000, (truth == 0).sum()  # the room's ~ 33 400 free cells
    assert (truth == -1).sum() == 0  # every cell of this grid is in the room or in a wall
    # and it is the same truth as on a grid that reaches past the wall, cut to this one
    wide = truth_on_lattice(lab_world(), origin, RES, width + 6, height)
    assert np.array_equal(wide[:, :width], truth)


def test_outside_the_building_stays_unknown():
    origin = (-0.6173, -0.6030)  # the same phase, half a metre further out on every side
    truth = truth_on_lattice(lab_world(), origin, RES, 262, 183)
    assert truth[_cell(origin, -0.4, 4.0)] == -1  # west of the west wall
    assert truth[_cell(origin, 12.3, 4.0)] == -1  # east of the east wall
    assert truth[_cell(origin, 1.45, 1.0)] == 0


def test_the_undecided_band_is_the_free_side_neighbour_within_1_28_sigma():
    # cell boundaries at x = 0.005 + k·0.05: the west wall's inner face (x = 0, wall x < 0) lies
    # 5 mm below the boundary of its free-side neighbour [0.005, 0.055); y boundaries 2.5 cm
    # from the south face (y = 0): no band there
    origin, width, height = (-0.095, -0.125), 60, 60
    row = _cell(origin, 0.5, 1.5)[0]
    face_col, free_col = _cell(origin, -0.001, 1.5)[1], _cell(origin, 0.03, 1.5)[1]
    noiseless = truth_on_lattice(lab_world(), origin, RES, width, height)
    assert noiseless[row, face_col] == 100 and noiseless[row, free_col] == 0
    assert RANGE_NOISE_QUANTILE == pytest.approx(1.2816, abs=1e-4)
    narrow = truth_on_lattice(lab_world(), origin, RES, width, height, range_sigma=0.0039)
    assert narrow[row, free_col] == 0  # 1.28 · 3.9 mm = 4.998 mm < 5 mm
    wide = truth_on_lattice(lab_world(), origin, RES, width, height, range_sigma=0.0040)
    assert wide[row, free_col] == -1  # 5.13 mm reaches the boundary
    changed = wide != noiseless
    assert (noiseless[changed] == 0).all() and (wide[changed] == -1).all()  # only free → −1
    assert (wide[noiseless == 100] == 100).all()
    south_row = _cell(origin, 0.5, 0.01)[0]  # the south face's cell: 2.5 cm from boundaries
    assert not changed[south_row + 1, 10:40].any()


@pytest.mark.parametrize("d_over_sigma, occupied", [(0.8, True), (1.15, True), (1.45, False),
                                                    (2.0, False)])
def test_karto_rule_flips_the_free_side_cell_at_1_28_sigma(d_over_sigma, occupied):
    """20 000 readings at normal incidence onto a face d above a cell boundary (x = 0), range
    noise σ 1 cm, raytraced and counted by the SLAM node's own code: the free-side cell
    [-0.05, 0) is occupied exactly when d < 1.28 σ."""
    sigma, n = 0.01, 20_000
    d = d_over_sigma * sigma
    rng = np.random.default_rng(7)
    laser = np.array([-1.0, 0.025])
    ends = np.stack([d + rng.normal(0.0, sigma, n), np.full(n, 0.025)], axis=1)
    cells = raytrace(laser, ends, np.ones(n, dtype=bool), RES)
    ix0 = min(cells.pass_ix.min(), cells.hit_ix.min())
    passes = np.bincount(cells.pass_ix - ix0)
    hits = np.bincount(cells.hit_ix - ix0, minlength=len(passes))
    state = occupancy_from_counts(passes, hits)
    free_side = -1 - ix0  # the cell [-0.05, 0)
    assert (state[free_side] == OCCUPIED) == occupied, (hits[free_side], passes[free_side])
    assert (d < RANGE_NOISE_QUANTILE * sigma) == occupied


def test_bad_range_sigma_is_refused():
    for bad in (-0.01, math.nan, math.inf):
        with pytest.raises(ValueError, match="range_sigma"):
            truth_on_lattice(lab_world(), (0.0, 0.0), RES, 10, 10, range_sigma=bad)


def test_map_pngs_colour_the_difference(tmp_path):
    from PIL import Image

    from core.messages import MapMetaData, OccupancyGrid, Point, Pose
    from slam_support import save_map_pngs

    def grid(rows):
        data = np.array(rows, dtype=np.int8)
        meta = MapMetaData(resolution=RES, width=data.shape[1], height=data.shape[0],
                           origin=Pose(position=Point(0.0, 0.0, 0.0)))
        return OccupancyGrid(info=meta, data=data.reshape(-1))

    slam = grid([[100, 100, 0], [0, -1, 0]])  # row 0 is the south row
    truth = grid([[100, 0, 100], [0, 0, -1]])
    paths = save_map_pngs(slam, truth, tmp_path / "x", scale=1)
    assert [p.name for p in paths] == ["x_slam.png", "x_truth.png", "x_diff.png"]
    diff = np.asarray(Image.open(paths[2]).convert("RGB"))
    assert diff.shape == (2, 3, 3)
    south = diff[1]  # north up: the south row is the image's last
    assert south[0].tolist() == [0, 0, 0] and south[1].tolist() == [255, 0, 0]
    assert south[2].tolist() == [0, 0, 255]
    assert diff[0, 0].tolist() == [255, 255, 255] and diff[0, 1].tolist() == [200, 200, 200]
