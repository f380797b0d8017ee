"""bench/localization.py's helpers: the map AMCL gets with the shut outer doors drawn in, and
the diagnosis of a global localization run and of the tracking error."""

from __future__ import annotations

import contextlib
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from core.estimation.amcl.params import LAB_PROFILE
from core.geometry import Pose2D
from core.messages import OccupancyGrid

_PATH = Path(__file__).resolve().parent.parent / "bench" / "localization.py"
_spec = importlib.util.spec_from_file_location("bench_localization", _PATH)
bench = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = bench  # dataclasses look their module up there
_spec.loader.exec_module(bench)


def _grid(width: int = 10, height: int = 8, res: float = 0.1, origin=(-0.35, 0.2)) -> OccupancyGrid:
    grid = OccupancyGrid()
    grid.info.width, grid.info.height, grid.info.resolution = width, height, res
    grid.info.origin.position.x, grid.info.origin.position.y = origin
    grid.data = [0] * (width * height)
    return grid


@contextlib.contextmanager
def configured(odometry: str, doors_shut_in_map: bool = False):
    """The bench's module settings for a block, its defaults (EKF, lab map as it is) after."""
    bench._configure(odometry, False, doors_shut_in_map)
    try:
        yield
    finally:
        bench._configure("ekf", False, False)


def test_map_with_boxes_marks_the_cells_whose_centres_lie_in_a_box():
    grid = _grid()
    ox, oy = -0.35, 0.2
    # cell (i, j) has its centre at (ox + 0.1 i + 0.05, oy + 0.1 j + 0.05): i = 2..4, j = 1..2
    x0, x1, y0, y1 = ox + 0.21, ox + 0.49, oy + 0.11, oy + 0.29
    box = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    for polygon in (box, box[::-1]):  # either winding
        out = bench.map_with_boxes(grid, [polygon])
        cells = np.asarray(out.data).reshape(8, 10)
        expected = np.zeros((8, 10), dtype=int)
        expected[1:3, 2:5] = 100
        assert (cells == expected).all()
    assert set(grid.data) == {0}  # the input is not changed


def test_doors_shut_in_map_draws_the_shut_outer_doors_into_amcls_map_only():
    with configured("ekf", doors_shut_in_map=True):
        run = bench.start(0, dict(LAB_PROFILE))
    m = run.node.map
    # the main door (south wall, x 1.0-1.9) and the emergency door (west wall, y 6.0-6.9),
    # on the wall's two rows of cells
    i, j = m.world_to_grid(np.array([1.45, 1.10, -0.04]), np.array([-0.04, -0.09, 6.45]))
    assert (m.occ_state[j, i] == 1).all()
    session = np.asarray(run.session.map.data).reshape(m.size_y, m.size_x)
    assert (session[j, i] == 0).all()
    # elsewhere AMCL's map is the lab map: only the two doorways' 2 × 18 cells changed
    lab = np.where(session == 100, 1, np.where(session == 0, -1, 0))
    assert len(np.argwhere(np.asarray(m.occ_state) != lab)) == 2 * 2 * 18
    run = bench.start(0, dict(LAB_PROFILE))  # the default: maps/lab.yaml as it is
    assert run.node.map.occ_state[j, i].tolist() == [-1, -1, -1]


def test_every_amcl_pose_finds_the_truth_at_its_scan_with_wheel_odometry():
    # with the wheel odometry's TF already there, AMCL handles a scan inside its publication:
    # the truth recorder must be subscribed before AMCL (it was after: no pose was scored)
    with configured("wheel"):
        run = bench.start(2, dict(LAB_PROFILE))
    stamps: list[int] = []
    run.session.topics.subscribe("/amcl_pose", lambda msg: stamps.append(
        (msg.header.stamp.nanoseconds(), msg.header.stamp.nanoseconds() in run.truth_at)))
    bench.initial_pose(run, 0.0, 0.0, 0.0, (0.01, 0.01, 0.01))
    for _ in run.drive(2.0):
        pass
    assert len(stamps) >= 3 and all(found for _, found in stamps)


def test_particles_near_wraps_yaw_and_counts_position_and_yaw():
    truth = Pose2D(1.0, 2.0, math.pi - 0.05)
    poses = np.array([
        [1.0, 2.0, -math.pi + 0.05],        # 0.1 rad away across ±π: near
        [1.1, 2.1, truth.yaw + 4 * math.pi],  # unwrapped yaw (the motion model does not wrap)
        [1.0, 2.35, truth.yaw],              # 0.35 m away: not near
        [1.0, 2.0, truth.yaw + math.radians(20)],  # 20° away: not near
    ])
    assert bench.particles_near(poses, truth) == 2


def test_global_run_alias_names_the_turn_and_its_centre():
    truth = Pose2D(1.4, 3.1, math.radians(92))
    # the lab's 180° alias about (5.95, 3.65)
    est = Pose2D(2 * 5.95 - truth.x, 2 * 3.65 - truth.y, truth.yaw + math.pi)
    text = bench.GlobalRun(None, 4.0, est, truth).alias()
    assert "turned +180°" in text or "turned -180°" in text
    assert "about (5.95, 3.65)" in text
    assert "truth (1.40, 3.10, 92°)" in text
    assert bench.GlobalRun(None).alias() == "no estimate"


def test_decomposition_separates_the_constant_part_a_lag_and_turning():
    n = 4000
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    heading = np.where(np.arange(n) % 4 < 2, 0.0, math.pi / 2)  # east, then north
    errors = np.zeros((n, 5))
    # the half-cell quirk's constant (-2.5, -2.5) cm, 1 cm behind the robot, ± 3 cm across
    lag, across = -0.01, 0.03 * sign
    errors[:, 0] = -0.025 + lag * np.cos(heading) - across * np.sin(heading)
    errors[:, 1] = -0.025 + lag * np.sin(heading) + across * np.cos(heading)
    errors[:, 2] = heading
    errors[:, 3] = np.radians(1.0)
    errors[n // 2:, 3] = np.radians(3.0)  # yaw lags while turning
    errors[n // 2:, 4] = 1.0
    lines = bench.decomposition(errors)
    # the map-frame constant and the lag are told apart although the mean error is (-3.0, -3.0)
    assert lines[0].startswith("4000 poses: constant (-2.5, -2.5) cm in map, -1.0 cm along the "
                               "heading, ")
    assert lines[0].split("heading, ")[1].lstrip("+-").startswith("0.0 cm across")
    assert "0.0 ± 0.0 cm, across " in lines[1] and "0.0 ± 3.0 cm" in lines[1]
    assert lines[1].lstrip().startswith("straight, 2000 poses") and "yaw +1.00 ± 0.00°" in lines[1]
    assert lines[2].lstrip().startswith("turning") and "yaw +3.00 ± 0.00°" in lines[2]


def test_decomposition_gives_the_lag_by_speed_and_the_across_part_by_turn_side():
    n = 4000
    k = np.arange(n)
    heading = np.where(k % 4 < 2, 0.0, math.pi / 2)
    fast = k % 2 == 0
    # 1 cm behind at 0.5 m/s, 2 cm behind at 0.25 m/s (not v·τ); 1 cm left turning right,
    # 1 cm right turning left; over the half-cell constant (-2.5, -2.5) cm
    lag = np.where(fast, -0.01, -0.02)
    rate = np.where(k < n // 2, 0.0, np.where(k % 8 < 4, 1.0, -1.0))
    across = np.where(rate > 0, -0.01, np.where(rate < 0, 0.01, 0.0))
    errors = np.zeros((n, 6))
    errors[:, 0] = -0.025 + lag * np.cos(heading) - across * np.sin(heading)
    errors[:, 1] = -0.025 + lag * np.sin(heading) + across * np.cos(heading)
    errors[:, 2], errors[:, 4] = heading, rate
    errors[:, 5] = np.where(fast, 0.5, 0.25)
    lines = bench.decomposition(errors)
    assert lines[0].startswith("4000 poses: constant (-2.5, -2.5) cm in map, -1.5 cm along")
    by_speed = next(line for line in lines if "by speed" in line)
    assert "0.20-0.35 m/s (2000): -2.0 / " in by_speed and "0.45-0.70 m/s (2000): -1.0 / " in by_speed
    assert "0.00-0.20" not in by_speed  # empty bins are left out
    turning = next(line for line in lines if "turning, along" in line)
    assert "left (1000): -1.5 / -1.0" in turning and "right (1000): -1.5 / +1.0" in turning
    # five columns (no speed): the lines of before, nothing more
    assert len(bench.decomposition(errors[:, :5])) == 3


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
