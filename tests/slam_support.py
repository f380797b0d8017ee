"""Helpers shared by the slam_toolbox tests and bench/slam.py: a scripted cmd_vel tour (a
teleop operator who sees the true pose) and the map / trajectory metrics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import ndimage

from core.geometry import Pose2D, normalize_angle
from core.io.map_server import load_map
from core.messages import OccupancyGrid
from core.scenario import Scenario
from core.session import Session

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "ros_params"
ONLINE_ASYNC = REFERENCE / "slam_toolbox__config__mapper_params_online_async.yaml"
# a loop through the lab's free middle: start (1.45, 1.0) facing north, round the tables and back
LOOP_TOUR = [(1.45, 3.5), (8.5, 3.5), (8.5, 1.0), (1.45, 1.0), (1.45, 3.5), (4.0, 3.5)]


def slam_scenario(seed: int = 0, encoder_noise: str = "low", people: bool = False,
                  navigation: bool = False, parameters: dict | None = None) -> Scenario:
    sc = Scenario()
    sc.localization, sc.map, sc.navigation = "slam", None, navigation
    sc.encoder_noise, sc.people, sc.seed = encoder_noise, people, seed
    if parameters:
        sc.parameters = {"slam_toolbox": dict(parameters)}
    return sc


class TruthRecorder:
    """The simulator's pose at each /scan stamp (ns → Pose2D)."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self.poses: dict[int, Pose2D] = {0: session.ground_truth_pose()}
        session.topics.subscribe("/scan", self._on_scan)

    def _on_scan(self, scan) -> None:
        self.poses[scan.header.stamp.nanoseconds()] = self.session.ground_truth_pose()


def drive_to(s: Session, x: float, y: float, speed: float = 0.4, timeout: float = 60.0) -> None:
    """Turn towards (x, y) on the spot, then drive there steering on the true pose."""
    t_end = s.time + timeout
    while s.time < t_end:
        p = s.ground_truth_pose()
        dx, dy = x - p.x, y - p.y
        dist = math.hypot(dx, dy)
        if dist < 0.08:
            break
        err = normalize_angle(math.atan2(dy, dx) - p.yaw)
        if abs(err) > 0.25:
            s.send_cmd_vel(0.0, math.copysign(min(0.6, 1.5 * abs(err) + 0.1), err))
        else:
            s.send_cmd_vel(min(speed, 0.8 * dist + 0.05), 1.5 * err)
        s.run(0.1)
    s.send_cmd_vel(0.0, 0.0)
    s.run(1.0)


def drive_tour(s: Session, waypoints=LOOP_TOUR, speed: float = 0.4) -> None:
    for x, y in waypoints:
        drive_to(s, x, y, speed)


def truth_grid() -> OccupancyGrid:
    return load_map(ROOT / "maps" / "lab.yaml")


def grid_array(grid: OccupancyGrid) -> np.ndarray:
    return np.asarray(grid.data, dtype=np.int16).reshape(grid.info.height, grid.info.width)


def on_truth_lattice(slam: OccupancyGrid, truth: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    """The SLAM grid laid on the truth's lattice (both have 5 cm cells on multiples of 5 cm;
    -1 where the SLAM grid does not reach), and the truth's cells."""
    res = truth.info.resolution
    assert abs(slam.info.resolution - res) < 1e-9
    a, b = grid_array(slam), grid_array(truth)
    ox = int(round((slam.info.origin.position.x - truth.info.origin.position.x) / res))
    oy = int(round((slam.info.origin.position.y - truth.info.origin.position.y) / res))
    full = np.full(b.shape, -1, dtype=np.int16)
    ys, xs = np.mgrid[0:a.shape[0], 0:a.shape[1]]
    tx, ty = xs + ox, ys + oy
    inside = (tx >= 0) & (tx < b.shape[1]) & (ty >= 0) & (ty < b.shape[0])
    full[ty[inside], tx[inside]] = a[inside]
    return full, b


def map_iou(slam: OccupancyGrid, truth: OccupancyGrid) -> tuple[float, float, int]:
    """IoU of occupied and of free cells over the cells both grids know, and that count."""
    full, b = on_truth_lattice(slam, truth)
    known = (full >= 0) & (b >= 0)
    s_occ, t_occ = (full == 100) & known, (b == 100) & known
    s_free, t_free = (full == 0) & known, (b == 0) & known
    iou = lambda p, q: float((p & q).sum()) / max(float((p | q).sum()), 1.0)
    return iou(s_occ, t_occ), iou(s_free, t_free), int(known.sum())


def occupied_iou_within_one_cell(slam: OccupancyGrid, truth: OccupancyGrid) -> float:
    """Occupied IoU with one cell (5 cm) of tolerance, over the cells the SLAM grid knows: a
    SLAM wall cell next to a true wall cell matches it, and a true wall cell the SLAM map knows
    is missed only with no SLAM wall cell beside it. The lab's walls lie on cell boundaries,
    where a beam's end point falls on either side with the range noise, so slam_toolbox's rule
    (hits / (hits + misses) ≥ 0.1) marks both cells; the strict IoU of :func:`map_iou` then
    counts the free-side one as wrong and cannot pass about 0.5."""
    full, b = on_truth_lattice(slam, truth)
    s_occ, t_occ = full == 100, (b == 100) & (full >= 0)
    grow = lambda m: ndimage.binary_dilation(m, structure=np.ones((3, 3), bool))
    matched = (s_occ & grow(t_occ)).sum()
    missed = (t_occ & ~grow(s_occ)).sum()
    return float(matched) / max(float(s_occ.sum() + missed), 1.0)


def trajectory_errors(s: Session, truth: TruthRecorder) -> np.ndarray:
    """Position error (m) of every SLAM vertex against the true pose at its scan."""
    out = []
    for rec, pose in zip(s.slam.records, s.slam.graph.poses):
        g = truth.poses.get(rec.stamp_ns)
        if g is not None:
            out.append(math.hypot(pose[0] - g.x, pose[1] - g.y))
    return np.array(out)
