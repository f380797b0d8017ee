"""A 2D lidar: numpy ray casting against the world's segments, with sensor presets.

Casting works segment by segment: each segment covers a contiguous run of beam indices as seen
from the laser, so only those (beam, segment) pairs are intersected and the nearest hit per
beam is kept. The cost grows with beams × segments-per-beam rather than beams × all segments.
The robot's own body is not among the segments, so it never shadows the scan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
              angles: np.ndarray, max_range: float) -> np.ndarray:
    """True ranges (inf on no hit within ``max_range``) from (x, y) for beams at ``yaw + angles``.

    ``segments`` is (N, 4) [x1, y1, x2, y2]; ``angles`` must be evenly spaced and increasing.
    """
    n_beams = len(angles)
    ranges = np.full(n_beams, np.inf)
    if len(segments) == 0 or n_beams == 0:
        return ranges
    ax = segments[:, 0] - x
    ay = segments[:, 1] - y
    bx = segments[:, 2] - x
    by = segments[:, 3] - y
    near = _segment_distance_to_origin(ax, ay, bx, by) < max_range
    ax, ay, bx, by = ax[near], ay[near], bx[near], by[near]
    if len(ax) == 0:
        return ranges
    start = angles[0]
    inc = angles[1] - angles[0] if n_beams > 1 else 1.0
    two_pi = 2.0 * math.pi
    a1 = np.mod(np.arctan2(ay, ax) - yaw - start, two_pi)
    a2 = np.mod(np.arctan2(by, bx) - yaw - start, two_pi)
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
    seg_idx = np.repeat(np.arange(len(counts)), counts)
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    beam = first[seg_idx] + offsets
    seg_idx = seg_idx % len(lo)
    theta = start + yaw + beam * inc
    dx, dy = np.cos(theta), np.sin(theta)
    sx, sy = ax[seg_idx], ay[seg_idx]
    ex, ey = bx[seg_idx] - sx, by[seg_idx] - sy
    denom = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (sx * ey - sy * ex) / denom  # distance along the beam
        u = (sx * dy - sy * dx) / denom  # position along the segment
    hit = (np.abs(denom) > 1e-12) & (t > 0.0) & (u >= -1e-9) & (u <= 1.0 + 1e-9) & (t <= max_range)
    np.minimum.at(ranges, beam[hit], t[hit])
    return ranges


def _segment_distance_to_origin(ax, ay, bx, by) -> np.ndarray:
    ex, ey = bx - ax, by - ay
    length2 = ex * ex + ey * ey
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(-(ax * ex + ay * ey) / length2, 0.0, 1.0)
    t = np.where(length2 > 0, t, 0.0)
    px, py = ax + t * ex, ay + t * ey
    return np.hypot(px, py)


def circle_segments(cx: float, cy: float, radius: float, sides: int = 12) -> np.ndarray:
    """A circle (a person's legs and body at lidar height) as a closed polygon of segments."""
    a = np.linspace(0.0, 2 * math.pi, sides + 1)
    px, py = cx + radius * np.cos(a), cy + radius * np.sin(a)
    return np.stack([px[:-1], py[:-1], px[1:], py[1:]], axis=1)


class Lidar:
    """A scanner: true ranges from ``cast_rays`` plus the preset's noise and dropouts."""

    def __init__(self, preset: LidarPreset, rng: np.random.Generator) -> None:
        self.preset = preset
        self.angles = beam_angles(preset)
        self.rng = rng

    def scan(self, segments: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
        p = self.preset
        ranges = cast_rays(segments, x, y, yaw, self.angles, p.range_max)
        if p.range_sigma > 0:
            ranges = ranges + self.rng.normal(0.0, p.range_sigma, len(ranges))
        if p.dropout_probability > 0:
            ranges[self.rng.random(len(ranges)) < p.dropout_probability] = np.inf
        ranges[(ranges > p.range_max) | ~np.isfinite(ranges)] = np.inf
        ranges[ranges < p.range_min] = -np.inf  # REP 117: too close to measure
        return ranges.astype(np.float32)
