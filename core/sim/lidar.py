"""A 2D lidar: numpy ray casting against the world's segments, with sensor presets.

Casting works segment by segment: each segment covers a contiguous run of beam indices as seen
from the laser, so only those (beam, segment) pairs are intersected and the nearest hit per
beam is kept. The cost grows with beams × segments-per-beam rather than beams × all segments.
The robot's own body is not among the segments, so it never shadows the scan.

:func:`cast_rays` runs that as one compiled loop (numba, :func:`_cast`); :func:`cast_rays_numpy`
is the same computation as numpy array operations, the reference it is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class LidarPreset:
    """A scanner model. Sources: p3dx.md §3 (datasheets, MVSim and Gazebo conventions)."""

    name: str
    angle_min: float
    angle_max: float
    beams: int
    range_min: float
    range_max: float
    rate_hz: float
    range_sigma: float  # Gaussian range noise, m
    dropout_probability: float  # a beam returns no echo (reported as +inf, as REP 117)

    @property
    def angle_increment(self) -> float:
        return (self.angle_max - self.angle_min) / max(1, self.beams - 1) \
            if not self.full_circle else 2 * math.pi / self.beams

    @property
    def full_circle(self) -> bool:
        return self.angle_max - self.angle_min >= 2 * math.pi - 1e-9


LIDAR_PRESETS: dict[str, LidarPreset] = {
    # Slamtec RPLIDAR A2: 360°, 0.45° at 10 Hz (800 samples), 0.15–12 m, σ 1 cm (MVSim).
    "rplidar_a2": LidarPreset("rplidar_a2", -math.pi, math.pi, 800, 0.15, 12.0, 10.0, 0.01, 0.002),
    # SICK LMS200: 180° at 1° (181 beams), 8.19 m in mm mode, σ ≈ 5 mm.
    "sick_lms200": LidarPreset("sick_lms200", -math.pi / 2, math.pi / 2, 181, 0.0, 8.19, 10.0,
                               0.005, 0.0),
    # Hokuyo UTM-30LX: 270.25° at 0.25° (1081 beams), 0.1–30 m, 40 Hz, ±30 mm.
    "hokuyo_utm30lx": LidarPreset("hokuyo_utm30lx", -math.radians(135.125), math.radians(135.125),
                                  1081, 0.1, 30.0, 40.0, 0.01, 0.001),
}


def beam_angles(preset: LidarPreset) -> np.ndarray:
    return preset.angle_min + preset.angle_increment * np.arange(preset.beams)


def cast_rays(segments: np.ndarray, x: float, y: float, yaw: float,
              angles: np.ndarray, max_range: float, oriented: bool = False) -> np.ndarray:
    """True ranges (inf on no hit within ``max_range``) from (x, y) for beams at ``yaw + angles``.

    ``segments`` is (N, 4) [x1, y1, x2, y2]; ``angles`` must be evenly spaced and increasing.
    With ``oriented``, segments are edges of counter-clockwise polygons and the edges facing
    away from the laser are skipped (back-face culling: they can never be the first hit).
    """
    n_beams = len(angles)
    if len(segments) == 0 or n_beams == 0:
        return np.full(n_beams, np.inf)
    start = float(angles[0])
    inc = float(angles[1] - angles[0]) if n_beams > 1 else 1.0
    cos_table, sin_table = _direction_table(start, inc, n_beams)
    return _cast(np.ascontiguousarray(segments, dtype=np.float64), float(x), float(y), float(yaw),
                 start, inc, cos_table, sin_table, float(max_range), bool(oriented))


@njit(cache=True, error_model="numpy")
def _cast(segments: np.ndarray, x: float, y: float, yaw: float, start: float, inc: float,
          cos_table: np.ndarray, sin_table: np.ndarray, max_range: float,
          oriented: bool) -> np.ndarray:
    """cast_rays_numpy's steps, one segment at a time (division by zero gives inf/nan and no
    hit, as numpy's does)."""
    n_beams = cos_table.shape[0]
    ranges = np.full(n_beams, np.inf)
    c, s = math.cos(yaw), math.sin(yaw)
    two_pi = 2.0 * math.pi
    for k in range(segments.shape[0]):
        px, py = segments[k, 0] - x, segments[k, 1] - y
        qx, qy = segments[k, 2] - x, segments[k, 3] - y
        ax, ay = c * px + s * py, c * py - s * px
        bx, by = c * qx + s * qy, c * qy - s * qx
        if oriented and not (bx - ax) * ay - (by - ay) * ax > 0.0:
            continue
        a1 = (math.atan2(ay, ax) - start) % two_pi
        a2 = (math.atan2(by, bx) - start) % two_pi
        diff = (a2 - a1) % two_pi
        if diff <= math.pi:
            lo, span = a1, diff
        else:
            lo, span = a2, two_pi - diff
        ex, ey = bx - ax, by - ay
        for wrap in range(2):
            low = lo if wrap == 0 else lo - two_pi
            high = low + span
            first = max(int(math.ceil(low / inc)), 0)
            last = min(int(math.floor(high / inc)), n_beams - 1)
            for beam in range(first, last + 1):
                dx, dy = cos_table[beam], sin_table[beam]
                denom = dx * ey - dy * ex
                t = (ax * ey - ay * ex) / denom
                u = (ax * dy - ay * dx) / denom
                if t > 0.0 and u >= -1e-9 and u <= 1.0 + 1e-9 and t <= max_range:
                    if t < ranges[beam]:
                        ranges[beam] = t
    return ranges


def cast_rays_numpy(segments: np.ndarray, x: float, y: float, yaw: float,
                    angles: np.ndarray, max_range: float, oriented: bool = False) -> np.ndarray:
    """:func:`cast_rays` as numpy array operations (the reference of the compiled loop)."""
    n_beams = len(angles)
    ranges = np.full(n_beams, np.inf)
    if len(segments) == 0 or n_beams == 0:
        return ranges
    # Endpoints in the laser frame (x forward), so beam directions come from a fixed table.
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = segments[:, 0] - x, segments[:, 1] - y
    qx, qy = segments[:, 2] - x, segments[:, 3] - y
    ax, ay = c * px + s * py, c * py - s * px
    bx, by = c * qx + s * qy, c * qy - s * qx
    if oriented:
        facing = (bx - ax) * ay - (by - ay) * ax > 0.0
        ax, ay, bx, by = ax[facing], ay[facing], bx[facing], by[facing]
        if len(ax) == 0:
            return ranges
    start = float(angles[0])
    inc = float(angles[1] - angles[0]) if n_beams > 1 else 1.0
    cos_table, sin_table = _direction_table(start, inc, n_beams)
    two_pi = 2.0 * math.pi
    a1 = np.mod(np.arctan2(ay, ax) - start, two_pi)
    a2 = np.mod(np.arctan2(by, bx) - start, two_pi)
    # The segment subtends the shorter arc between its endpoints (it never passes through
    # the laser). Order the endpoints so the arc runs counter-clockwise from lo to lo + span.
    diff = np.mod(a2 - a1, two_pi)
    ccw = diff <= math.pi
    lo = np.where(ccw, a1, a2)
    span = np.where(ccw, diff, two_pi - diff)
    # Beam k looks at offset k * inc; the arc [lo, lo + span] may also reach past 2π, which
    # is the same as [lo - 2π, lo + span - 2π]. Take both intervals, clamped to the beams.
    lo2 = np.concatenate([lo, lo - two_pi])
    hi2 = lo2 + np.concatenate([span, span])
    first = np.maximum(np.ceil(lo2 / inc).astype(np.int64), 0)
    last = np.minimum(np.floor(hi2 / inc).astype(np.int64), n_beams - 1)
    counts = np.maximum(last - first + 1, 0)
    total = int(counts.sum())
    if total == 0:
        return ranges
    n_seg = len(lo)
    seg_idx = np.repeat(np.arange(2 * n_seg), counts)
    beam = np.arange(total) + np.repeat(first - (np.cumsum(counts) - counts), counts)
    seg_idx[seg_idx >= n_seg] -= n_seg
    dx, dy = cos_table[beam], sin_table[beam]
    sx, sy = ax[seg_idx], ay[seg_idx]
    ex, ey = bx[seg_idx] - sx, by[seg_idx] - sy
    denom = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (sx * ey - sy * ex) / denom  # distance along the beam
        u = (sx * dy - sy * dx) / denom  # position along the segment
    hit = (t > 0.0) & (u >= -1e-9) & (u <= 1.0 + 1e-9) & (t <= max_range)
    np.minimum.at(ranges, beam[hit], t[hit])
    return ranges


_TABLES: dict[tuple[float, float, int], tuple[np.ndarray, np.ndarray]] = {}


def _direction_table(start: float, inc: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    key = (start, inc, n)
    table = _TABLES.get(key)
    if table is None:
        a = start + inc * np.arange(n)
        table = _TABLES[key] = (np.cos(a), np.sin(a))
    return table


def polygon_edges(polygons: list[np.ndarray]) -> np.ndarray:
    """Edges of the polygons as (N, 4) segments, each polygon counter-clockwise."""
    rows = []
    for poly in polygons:
        poly = np.asarray(poly, dtype=float)
        x, y = poly[:, 0], poly[:, 1]
        if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:  # clockwise: flip
            poly = poly[::-1]
        nxt = np.roll(poly, -1, axis=0)
        rows.append(np.hstack([poly, nxt]))
    return np.vstack(rows) if rows else np.zeros((0, 4))


_UNIT_CIRCLES: dict[int, np.ndarray] = {}


def circle_segments(cx: float, cy: float, radius: float, sides: int = 12) -> np.ndarray:
    """A circle (a person's legs and body at lidar height) as a counter-clockwise polygon."""
    unit = _UNIT_CIRCLES.get(sides)
    if unit is None:
        a = np.linspace(0.0, 2 * math.pi, sides + 1)
        c, s = np.cos(a), np.sin(a)
        unit = _UNIT_CIRCLES[sides] = np.stack([c[:-1], s[:-1], c[1:], s[1:]], axis=1)
    return unit * radius + np.array([cx, cy, cx, cy])


class Lidar:
    """A scanner: true ranges from ``cast_rays`` plus the preset's noise and dropouts."""

    def __init__(self, preset: LidarPreset, rng: np.random.Generator) -> None:
        self.preset = preset
        self.angles = beam_angles(preset)
        self.rng = rng

    def scan(self, segments: np.ndarray, x: float, y: float, yaw: float,
             oriented: bool = False) -> np.ndarray:
        p = self.preset
        ranges = cast_rays(segments, x, y, yaw, self.angles, p.range_max, oriented)
        if p.range_sigma > 0:
            ranges = ranges + self.rng.normal(0.0, p.range_sigma, len(ranges))
        if p.dropout_probability > 0:
            ranges[self.rng.random(len(ranges)) < p.dropout_probability] = np.inf
        ranges[(ranges > p.range_max) | ~np.isfinite(ranges)] = np.inf
        ranges[ranges < p.range_min] = -np.inf  # REP 117: too close to measure
        return ranges.astype(np.float32)
