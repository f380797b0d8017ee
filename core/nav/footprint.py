"""Robot footprints and footprint collision checks against a costmap (nav2_costmap_2d footprint
utilities and FootprintCollisionChecker semantics).

A footprint is an ``(N, 2)`` float array of polygon vertices in the robot frame (``base_link``),
x forward, y left. Nav2 takes it from the ``footprint`` parameter (a string such as
``"[[0.2, 0.2], [0.2, -0.2], [-0.2, -0.2], [-0.2, 0.2]]"``) or, when that is empty, from
``robot_radius`` as a 16-gon, and pads it by ``footprint_padding``.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numba import njit

from core.io.yaml_files import YamlFileError, parse_yaml
from core.nav.costmap_2d import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D

# P3DX footprint: body 0.511 m long (0.210 m ahead of and 0.301 m behind the rotation centre,
# ARIA p3dx-sh.p LengthFront/LengthRear) and 0.400 m wide (MobileSim octagon), see
# shared/reference/p3dx.md. The corner chamfers (0.07 m) are navlab's choice.
P3DX_FOOTPRINT = np.array([
    [0.210, 0.130], [0.140, 0.200], [-0.231, 0.200], [-0.301, 0.130],
    [-0.301, -0.130], [-0.231, -0.200], [0.140, -0.200], [0.210, -0.130],
])


MAX_FOOTPRINT_POINTS = 1000
MAX_FOOTPRINT_EXTENT = 100.0  # m from the robot's origin: a footprint is checked cell by cell


def _excerpt(value: object, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def p3dx_footprint() -> np.ndarray:
    """The P3DX footprint polygon (a copy of :data:`P3DX_FOOTPRINT`)."""
    return P3DX_FOOTPRINT.copy()


def footprint_to_string(footprint: np.ndarray) -> str:
    """The Nav2 ``footprint`` parameter string for a polygon (exact: it parses back to the
    same floats)."""
    return "[" + ", ".join(f"[{float(x)!r}, {float(y)!r}]" for x, y in footprint) + "]"


def parse_footprint(value: str | Sequence[Sequence[float]], where: str = "footprint") -> np.ndarray:
    """A Nav2 ``footprint`` parameter (string ``"[[x, y], ...]"`` or a list of pairs) as an
    ``(N, 2)`` array. Raises ``ValueError`` naming ``where`` for anything else, fewer than 3 or
    more than :data:`MAX_FOOTPRINT_POINTS` points, or a point further than
    :data:`MAX_FOOTPRINT_EXTENT` m out. A string is read by navlab's one YAML reader (so an
    alias bomb in it is refused too)."""
    points = value
    if isinstance(value, str):
        try:
            points = parse_yaml(value, where)
        except YamlFileError as exc:
            raise ValueError(f"{exc} (reading footprint {_excerpt(value)})") from None
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{where}: expected a list of [x, y] points, got {_excerpt(value)}") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: expected a list of [x, y] points, got {_excerpt(value)}")
    if len(arr) < 3:
        raise ValueError(f"{where}: a footprint needs at least 3 points, got {len(arr)}")
    if len(arr) > MAX_FOOTPRINT_POINTS:
        raise ValueError(f"{where}: a footprint may have at most {MAX_FOOTPRINT_POINTS} points, "
                         f"got {len(arr)}")
    if np.abs(arr).max() > MAX_FOOTPRINT_EXTENT:
        raise ValueError(f"{where}: expected footprint points within {MAX_FOOTPRINT_EXTENT:g} m "
                         f"of the robot, got {_excerpt(arr[np.abs(arr).max(axis=1).argmax()].tolist())}")
    return arr


def footprint_from_radius(radius: float, points: int = 16) -> np.ndarray:
    """A circle of ``radius`` as a polygon of ``points`` vertices (Nav2 uses 16)."""
    angles = np.arange(points) * (2.0 * math.pi / points)
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])


def pad_footprint(footprint: np.ndarray, padding: float) -> np.ndarray:
    """Push every vertex ``padding`` outwards along each axis (Nav2 ``padFootprint``)."""
    return footprint + np.sign(footprint) * padding


def _segment_distances(footprint: np.ndarray) -> np.ndarray:
    a = footprint
    b = np.roll(footprint, -1, axis=0)
    ab = b - a
    t = np.clip(-(a * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-18), 0.0, 1.0)
    closest = a + ab * t[:, None]
    return np.hypot(closest[:, 0], closest[:, 1])


def inscribed_radius(footprint: np.ndarray) -> float:
    """Distance from the robot origin to the nearest footprint edge or vertex."""
    vertex = np.hypot(footprint[:, 0], footprint[:, 1])
    return float(min(vertex.min(), _segment_distances(footprint).min()))


def circumscribed_radius(footprint: np.ndarray) -> float:
    """Distance from the robot origin to the farthest footprint vertex."""
    return float(np.hypot(footprint[:, 0], footprint[:, 1]).max())


def transform_footprint(footprint: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """The footprint placed at pose (x, y, yaw) in the costmap frame."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([x + c * footprint[:, 0] - s * footprint[:, 1],
                            y + s * footprint[:, 0] + c * footprint[:, 1]])


def _points_in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule, vectorised over the points."""
    inside = np.zeros(px.shape, dtype=bool)
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    for ax, ay, bx, by in zip(x0, y0, x1, y1):
        crosses = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (py - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (px < xint)
    return inside


_SAMPLES: dict[tuple[bytes, float], np.ndarray] = {}


def footprint_samples(footprint: np.ndarray, resolution: float) -> np.ndarray:
    """Points (robot frame) covering the footprint at half-cell spacing: its outline, vertices
    included, and its interior. Every cell the polygon overlaps by more than a sliver holds one,
    so mapping the placed points to cells gives the covered cells. Cached per footprint."""
    key = (np.ascontiguousarray(footprint, dtype=float).tobytes(), float(resolution))
    if key in _SAMPLES:
        return _SAMPLES[key]
    step = 0.5 * resolution
    a = footprint
    b = np.roll(footprint, -1, axis=0)
    lengths = np.hypot(*(b - a).T)
    outline = [np.linspace(a[i], b[i], max(1, int(math.ceil(n / step))), endpoint=False)
               for i, n in enumerate(lengths)]
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0] + step / 2, hi[0], step), np.arange(lo[1] + step / 2, hi[1], step))
    gx, gy = gx.ravel(), gy.ravel()
    inside = _points_in_polygon(gx, gy, footprint)
    pts = np.vstack(outline + [np.column_stack([gx[inside], gy[inside]])])
    _SAMPLES[key] = pts
    return pts


def footprint_cells(costmap: Costmap2D, footprint: np.ndarray, x: float, y: float,
                    yaw: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Cells covered by the footprint placed at (x, y, yaw): outline and interior.
    Returns (mx, my, fully_inside_map); off-map cells are dropped."""
    pts = footprint_samples(footprint, costmap.resolution)
    c, s = math.cos(yaw), math.sin(yaw)
    wx = x + c * pts[:, 0] - s * pts[:, 1]
    wy = y + s * pts[:, 0] + c * pts[:, 1]
    mx, my, inside = costmap.world_to_map_array(wx, wy)
    return mx[inside], my[inside], bool(inside.all())


def footprint_cost(costmap: Costmap2D, x: float, y: float, yaw: float, footprint: np.ndarray,
                   off_map_cost: int = LETHAL_OBSTACLE) -> int:
    """The highest cost under the footprint at pose (x, y, yaw), outline and interior.

    Nav2's FootprintCollisionChecker checks only the outline; navlab also checks the interior so
    a small obstacle wholly under the robot is not missed. A footprint that leaves the map gets
    ``off_map_cost`` (Nav2: lethal)."""
    mx, my, inside = footprint_cells(costmap, footprint, x, y, yaw)
    worst = int(costmap.data[my, mx].max()) if len(mx) else 0
    if not inside:
        worst = max(worst, off_map_cost)
    return worst


def in_collision(costmap: Costmap2D, x: float, y: float, yaw: float, footprint: np.ndarray,
                 track_unknown_space: bool = False) -> bool:
    """True when the footprint at (x, y, yaw) touches a lethal cell (RPP's ``inCollision``).

    Unknown cells count as collision unless ``track_unknown_space`` (then the robot may enter
    unknown space, as Nav2). A pose whose centre is off the map is not a collision (Nav2 warns
    that the costmap is too small and lets it pass); a footprint partly off the map is."""
    if costmap.world_to_map(x, y) is None:
        return False
    mx, my, inside = footprint_cells(costmap, footprint, x, y, yaw)
    costs = costmap.data[my, mx]
    if np.any(costs == LETHAL_OBSTACLE):
        return True
    if not inside:
        return True
    return bool(not track_unknown_space and np.any(costs == NO_INFORMATION))


@njit(cache=True)
def _first_collision_kernel(x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray,
                            px: np.ndarray, py: np.ndarray, data: np.ndarray, origin_x: float,
                            origin_y: float, resolution: float, unknown_is_bad: bool) -> int:
    """:func:`first_collision` over precomputed cos / sin of the poses' yaws: the same
    arithmetic as the numpy version, pose by pose, stopping at the first collision (-1: none)."""
    size_y, size_x = data.shape
    for k in range(x.shape[0]):
        cx = np.floor((x[k] - origin_x) / resolution)
        cy = np.floor((y[k] - origin_y) / resolution)
        if not (cx >= 0 and cy >= 0 and cx < size_x and cy < size_y):
            continue  # centre off the map: not a collision (Nav2 warns and lets it pass)
        for j in range(px.shape[0]):
            wx = x[k] + c[k] * px[j] - s[k] * py[j]
            wy = y[k] + s[k] * px[j] + c[k] * py[j]
            mx = np.floor((wx - origin_x) / resolution)
            my = np.floor((wy - origin_y) / resolution)
            if not (mx >= 0 and my >= 0 and mx < size_x and my < size_y):
                return k  # the footprint leaves the map
            cost = data[int(my), int(mx)]
            if cost == LETHAL_OBSTACLE or (unknown_is_bad and cost == NO_INFORMATION):
                return k
    return -1


def first_collision(costmap: Costmap2D, poses: np.ndarray, footprint: np.ndarray,
                    track_unknown_space: bool = False) -> int | None:
    """The index of the first of ``poses`` ((K, 3): x, y, yaw) at which :func:`in_collision`
    holds, or None: the same test for a whole forward-simulated trajectory at once (compiled;
    it stops at the first colliding pose)."""
    if len(poses) == 0:
        return None
    pts = footprint_samples(footprint, costmap.resolution)
    poses = np.asarray(poses, dtype=np.float64)
    yaw = poses[:, 2]
    hit = _first_collision_kernel(np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]),
                                  np.cos(yaw), np.sin(yaw), np.ascontiguousarray(pts[:, 0]),
                                  np.ascontiguousarray(pts[:, 1]), costmap.data,
                                  float(costmap.origin_x), float(costmap.origin_y),
                                  float(costmap.resolution), not track_unknown_space)
    return None if hit < 0 else int(hit)
