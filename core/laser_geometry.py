"""laser_geometry's LaserProjection: a sensor_msgs/LaserScan as points in the laser frame.

One function for every place that turns a scan into points (costmap obstacle layer, scan
matcher, teaching leaves, the page). As laser_geometry does, a reading is valid when it is
finite and within [range_min, range_max]; callers may narrow the range further.
"""

from __future__ import annotations

import numpy as np

from core.messages import LaserScan


def beam_angles(scan: LaserScan) -> np.ndarray:
    """The angle of every beam in the laser frame (``angle_min + i * angle_increment``)."""
    return scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))


_TRIG: dict[tuple[float, float, int], tuple[np.ndarray, np.ndarray]] = {}  # beam_trig's


def beam_trig(scan: LaserScan) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of every beam angle (:func:`beam_angles`), computed once per scan geometry
    (a lidar's never changes) and kept read-only; a few geometries at most."""
    key = (scan.angle_min, scan.angle_increment, len(scan.ranges))
    held = _TRIG.get(key)
    if held is None:
        if len(_TRIG) >= 16:
            _TRIG.clear()
        angles = beam_angles(scan)
        held = (np.cos(angles), np.sin(angles))
        for a in held:
            a.flags.writeable = False
        _TRIG[key] = held
    return held


def valid_mask(scan: LaserScan, min_range: float | None = None, max_range: float | None = None,
               ranges: np.ndarray | None = None) -> np.ndarray:
    """Beams that hit something: finite and within the scan's (and the caller's) range."""
    r = np.asarray(scan.ranges, dtype=float) if ranges is None else ranges
    lo = scan.range_min if min_range is None else max(scan.range_min, min_range)
    hi = scan.range_max if max_range is None else min(scan.range_max, max_range)
    with np.errstate(invalid="ignore"):
        return np.isfinite(r) & (r >= lo) & (r <= hi)


def project_laser(scan: LaserScan, min_range: float | None = None,
                  max_range: float | None = None) -> np.ndarray:
    """The valid beams of ``scan`` as an (N, 2) array of points in the laser frame, in beam
    order (laser_geometry ``projectLaser``, planar)."""
    r = np.asarray(scan.ranges, dtype=float)
    ok = valid_mask(scan, min_range, max_range, r)
    cos, sin = beam_trig(scan)
    return np.column_stack([r[ok] * cos[ok], r[ok] * sin[ok]])
