"""Helpers shared by the slam_toolbox tests and bench/slam.py: a scripted cmd_vel tour (a
teleop operator who sees the true pose) and the map / trajectory metrics.

The ground truth of a SLAM map is :func:`lattice_truth`: the lab world's geometry rasterised
on the SLAM grid's own lattice (its origin, resolution and size; core.sim.lattice_truth says
exactly what counts as occupied, free and unknown), not maps/lab.yaml, whose 5 cm lattice has
the lab's wall faces on cell boundaries where slam_toolbox's raw origin does not."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import ndimage

from core.estimation.slam.occupancy_grid import karto_dimensions
from core.geometry import Pose2D, normalize_angle
from core.io.map_server import load_map
from core.messages import MapMetaData, OccupancyGrid, Point, Pose
from core.scenario import Scenario
from core.session import Session
from core.sim.lattice_truth import truth_on_lattice
from core.sim.lidar import LIDAR_PRESETS
from core.sim.world import World, load_world

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "ros_params"
ONLINE_ASYNC = REFERENCE / "slam_toolbox__config__mapper_params_online_async.yaml"
# a loop through the lab's free middle: start (1.45, 1.0) facing north, round the tables and back
LOOP_TOUR = [(1.45, 3.5), (8.5, 3.5), (8.5, 1.0), (1.45, 1.0), (1.45, 3.5), (4.0, 3.5)]
# the range noise of the scenario's default lidar (σ 1 cm): the truth's undecided band
LAB_RANGE_SIGMA = LIDAR_PRESETS[Scenario().lidar].range_sigma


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
    """maps/lab.yaml: the world on its own 5 cm lattice (origin -0.35, -0.35)."""
    return load_map(ROOT / "maps" / "lab.yaml")


_WORLD: list[World] = []


def lab_world() -> World:
    if not _WORLD:
        _WORLD.append(load_world(ROOT / "maps" / "lab_world.yaml"))
    return _WORLD[0]


def lattice_truth(grid: OccupancyGrid, world: World | None = None,
                  range_sigma: float = LAB_RANGE_SIGMA) -> OccupancyGrid:
    """The world's ground truth on ``grid``'s lattice (same info: origin, resolution, size):
    occupied where an obstacle overlaps the cell or a noiseless beam's end point on a face
    falls in it, unknown where the start pose cannot reach, undecided (−1 too) on the free
    side of a face within 1.28 ``range_sigma`` of a cell boundary (where the lidar's range
    noise alone decides Karto's rule; ``range_sigma=0``: the noiseless truth, no such cells),
    free otherwise (core.sim.lattice_truth.truth_on_lattice)."""
    info = grid.info
    data = truth_on_lattice(world or lab_world(), (info.origin.position.x, info.origin.position.y),
                            info.resolution, info.width, info.height, range_sigma)
    meta = MapMetaData(resolution=info.resolution, width=info.width, height=info.height,
                       origin=Pose(position=Point(info.origin.position.x, info.origin.position.y, 0.0)))
    return OccupancyGrid(header=grid.header, info=meta, data=data.reshape(-1))


def grid_on_lattice(s: Session, lattice: tuple[float, float]) -> OccupancyGrid:
    """The SLAM node's grid rebuilt from the same scans at the same poses on another lattice
    (cell boundaries at ``lattice + k·resolution``), over the box of the scans; the node's own
    counts are rebuilt on its lattice afterwards."""
    node = s.slam
    own = node.counts.lattice
    res = node.resolution
    x0, y0, w, h = karto_dimensions([r.cells.extent for r in node.records], res)
    width = int(math.ceil((x0 + w * res - lattice[0]) / res))
    height = int(math.ceil((y0 + h * res - lattice[1]) / res))
    node._retrace_all(tuple(lattice))
    data = node.counts.occupancy((0, 0, width - 1, height - 1))
    node._retrace_all(own)
    meta = MapMetaData(resolution=res, width=width, height=height,
                       origin=Pose(position=Point(float(lattice[0]), float(lattice[1]), 0.0)))
    return OccupancyGrid(info=meta, data=data.reshape(-1))


def grid_array(grid: OccupancyGrid) -> np.ndarray:
    return np.asarray(grid.data, dtype=np.int16).reshape(grid.info.height, grid.info.width)


def on_truth_lattice(slam: OccupancyGrid, truth: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    """The SLAM grid laid on the truth's lattice (same resolution; the origins' offset rounded
    to whole cells: none for a truth from :func:`lattice_truth`, a shift of under half a cell
    onto maps/lab.yaml's lattice; -1 where the SLAM grid does not reach), and the truth's
    cells."""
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
    is missed only with no SLAM wall cell beside it. It forgives what the strict IoU of
    :func:`map_iou` counts when a wall face lies near a cell boundary: the lidar's range
    noise puts end points on both sides, Karto's rule (hits / passes > 0.1) marks both cells."""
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


def wall_face_analysis(s: Session, truth: TruthRecorder, slam: OccupancyGrid,
                       ref: OccupancyGrid) -> dict[str, float]:
    """Where the strict occupied IoU's mismatches lie, ``ref`` the truth on some lattice.

    * ``free_side_share``: the share of scan end points, placed at the simulator's TRUE pose of
      their scan, that land in cells ``ref`` calls free: with the range noise (σ 1 cm) about
      half when the wall faces lie on ``ref``'s cell boundaries, few when they lie inside cells;
    * ``missed``: true occupied cells the SLAM map knows but does not mark occupied;
    * ``extra``, ``extra_beside_wall``: SLAM-occupied cells the truth calls free, and those of
      them 4-adjacent to a true occupied cell; ``true_occupied``: true occupied cells known."""
    full, b = on_truth_lattice(slam, ref)
    known = (full >= 0) & (b >= 0)
    s_occ, t_occ = (full == 100) & known, (b == 100) & known
    extra = s_occ & ~t_occ
    beside = ndimage.binary_dilation(b == 100, structure=ndimage.generate_binary_structure(2, 1))
    res = ref.info.resolution
    ox, oy = ref.info.origin.position.x, ref.info.origin.position.y
    node = s.slam
    free = total = 0
    for rec in node.records:
        g = truth.poses.get(rec.stamp_ns)
        if g is None:
            continue
        lo = node.laser_offset
        lx = g.x + math.cos(g.yaw) * lo[0] - math.sin(g.yaw) * lo[1]
        ly = g.y + math.sin(g.yaw) * lo[0] + math.cos(g.yaw) * lo[1]
        r = rec.ranges.astype(float)
        a = g.yaw + lo[2] + rec.angle_min + rec.angle_increment * np.arange(len(r))
        ok = np.isfinite(r) & (r > rec.range_min) & (r < rec.range_max)
        ix = np.floor((lx + r[ok] * np.cos(a[ok]) - ox) / res).astype(np.int64)
        iy = np.floor((ly + r[ok] * np.sin(a[ok]) - oy) / res).astype(np.int64)
        inside = (ix >= 0) & (ix < b.shape[1]) & (iy >= 0) & (iy < b.shape[0])
        free += int((b[iy[inside], ix[inside]] == 0).sum())
        total += int(inside.sum())
    return {"free_side_share": free / max(total, 1), "missed": float((t_occ & ~s_occ).sum()),
            "extra": float(extra.sum()), "extra_beside_wall": float((extra & beside).sum()),
            "true_occupied": float(t_occ.sum())}


def save_map_pngs(slam: OccupancyGrid, truth: OccupancyGrid, stem: str | Path,
                  scale: int = 4) -> list[Path]:
    """``<stem>_slam.png``, ``<stem>_truth.png`` and ``<stem>_diff.png`` (north up, ``scale``
    pixels a cell), the SLAM grid laid on the truth's lattice. Grids: white free, black
    occupied, grey unknown (the truth's undecided cells too). Difference over the cells both
    know: black both occupied, white both free, red occupied in the SLAM map only, blue in the
    truth only; light grey where either does not know. Returns the paths written."""
    from PIL import Image

    full, b = on_truth_lattice(slam, truth)

    def grid_rgb(a: np.ndarray) -> np.ndarray:
        out = np.full(a.shape + (3,), 128, np.uint8)
        out[a == 0], out[a == 100] = 255, 0
        return out

    known = (full >= 0) & (b >= 0)
    diff = np.full(full.shape + (3,), 200, np.uint8)
    diff[known & (full == 0) & (b == 0)] = 255
    diff[known & (full == 100) & (b == 100)] = 0
    diff[known & (full == 100) & (b != 100)] = (255, 0, 0)
    diff[known & (full != 100) & (b == 100)] = (0, 0, 255)
    paths = []
    for name, rgb in (("slam", grid_rgb(full)), ("truth", grid_rgb(b)), ("diff", diff)):
        path = Path(f"{stem}_{name}.png")
        path.parent.mkdir(parents=True, exist_ok=True)
        img = Image.fromarray(np.ascontiguousarray(rgb[::-1]))
        img.resize((rgb.shape[1] * scale, rgb.shape[0] * scale), Image.NEAREST).save(path)
        paths.append(path)
    return paths
