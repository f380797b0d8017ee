"""laser_scan_matcher: lidar odometry from ``/scan``, as ros2_laser_scan_matcher, on KISS-ICP.

ros2_laser_scan_matcher (AlexKaravaev) matches each scan against a keyframe with Censi's PL-ICP
and publishes odom → base and, optionally, nav_msgs/Odometry without covariance
(../shared/reference/localization.md §5.1). navlab keeps its interface — ``base_frame``,
``odom_frame``, ``laser_frame``, ``publish_odom`` (the topic, "" = none), ``publish_tf`` — and
registers with KISS-ICP (§5.2) instead: each scan's valid beams become 3D points with z = 0 in
the laser frame, and ``KissICP.register_frame`` aligns them to its voxel-hash local map (with all
z = 0 the solve stays planar). The laser pose it tracks is turned into the base frame pose
B = L·T·L⁻¹ with L = base←laser from TF.

The published Odometry carries a covariance that means something (:class:`PlanarIcpOdometry`):
per scan, σ²·H⁻¹ with H = Σ JᵀJ the point-to-line information of the scan, thinned as KISS-ICP
thins its source (J = [n_x, n_y, p × n], n the surface normal from neighbouring beams) and σ the residual against
the previous scan, plus a floor (KISS-ICP's step-to-step jitter and a share of the motion),
calibrated on the simulator so that the normalised error eᵀΣ⁻¹e averages about 3 per scan;
then inflated where scan matching is known to fail:

* **long featureless walls**: a small eigenvalue of the translation block of H (the normals all
  point one way) adds ``degenerate_variance`` along that direction;
* **rotation in place**: KISS-ICP's weak case; the rotation and translation terms take the
  ``spin_*_noise`` factors;
* **people (dynamic points)**: the share of points that moved against the previous scan (a
  point-to-line residual beyond ``dynamic_distance``) scales the whole covariance up.

A registration the previous scan does not confirm (``min_agreement``: the robot was picked
up and put down elsewhere) is refused: the motion prediction stands in for it and KISS-ICP's
local map is re-seeded from that scan (:meth:`PlanarIcpOdometry.register` says why).

The pose covariance is the per-scan covariance compounded along the path (conservative: KISS-ICP
registers to a local map, so its errors do not add up as a random walk); the twist covariance is
the per-scan one over dt².

The analysis (normals, the association with the previous scan, the thinning and the information
matrix, its inverse and the 2×2 eigen-decomposition) runs as one compiled pass (numba,
:func:`_analyse`) beside KISS-ICP: as numpy calls it cost more than the registration itself.
:func:`scan_normals`, :func:`information_matrix`, :func:`voxel_thin` and
``PlanarIcpOdometry(compiled=False)`` keep the numpy statement of the same steps, the reference
tests/test_laser_scan_matcher_kernels.py holds the compiled pass to.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.config.config import (AdaptiveThresholdConfig, DataConfig, MappingConfig,
                                    RegistrationConfig)
from kiss_icp.kiss_icp import KissICP
from numba import njit

from core.geometry import Pose2D, normalize_angle
from core.laser_geometry import beam_trig
from core.messages import Header, LaserScan, Odometry, TFMessage, Time, Twist, Vector3
from core.parameters import NodeParameters, ParameterError, declare_dataclass, param, undeclared_in
from core.parameters.rcl_interfaces import SetParametersResult
from core.tf import Buffer, TransformException
from core.topics import TopicBus

_EYE_EPSILON = np.eye(3) * 1e-9  # the regulariser added to the information before inverting
_PLANAR_VARIANCE = 1e-6  # z, roll, pitch: exactly 0 by construction, reported as near-certain
_BEARING_BINS = 1440  # 0.25° bearing slots for projective association (finer than any lidar here)
_ASSOCIATION_DISTANCE = 0.5  # m: farther than this is no correspondence


@dataclass
class LaserScanMatcherParameters:
    """ros2_laser_scan_matcher's frame parameters, and KISS-ICP's configuration for planar
    indoor scans (voxels of 20 cm, one thread so a run is repeatable, no deskew: a simulated
    scan is taken from one pose)."""

    base_frame: str = param("base_link", "The robot frame the odometry is of", read_only=True)
    odom_frame: str = param("odom", "The odometry frame (the first scan's base pose)",
                            read_only=True)
    laser_frame: str = param("laser", "The scanner's frame, used when a scan names none",
                             read_only=True)
    publish_odom: str = param("", "Topic for nav_msgs/Odometry ('' = none)", read_only=True)
    publish_tf: bool = param(False, "Publish odom_frame → base_frame on /tf")
    use_sim_time: bool = param(True, "rclcpp: take time from /clock. navlab always runs on the "
                               "simulated clock; the value is kept for files that set it",
                               read_only=True)
    max_range: float = param(0.0, "Farthest range used (m); 0 = the scan's range_max",
                             range=(0.0, 1000.0), read_only=True)
    min_range: float = param(0.0, "Nearest range used (m); 0 = the scan's range_min",
                             range=(0.0, 1000.0), read_only=True)
    voxel_size: float = param(0.2, "KISS-ICP map voxel (m): the map keeps 0.5×, the scan 1.5×",
                              range=(0.01, 5.0), read_only=True)
    max_points_per_voxel: int = param(20, "KISS-ICP points per map voxel", range=(1, 1000),
                                      read_only=True)
    initial_threshold: float = param(2.0, "KISS-ICP adaptive threshold at start (m)",
                                     range=(0.01, 100.0), read_only=True)
    min_motion_th: float = param(0.1, "KISS-ICP: motion below this does not adapt the threshold",
                                 range=(0.0, 100.0), read_only=True)
    fixed_threshold: float = param(0.0, "KISS-ICP fixed correspondence threshold (m); 0 = adaptive",
                                   range=(0.0, 100.0), read_only=True)
    max_num_iterations: int = param(500, "KISS-ICP ICP iterations", range=(1, 10000), read_only=True)
    convergence_criterion: float = param(1e-4, "KISS-ICP convergence", range=(1e-12, 1.0),
                                         read_only=True)
    max_num_threads: int = param(1, "KISS-ICP threads (1: repeatable runs)", range=(0, 64),
                                 read_only=True)
    deskew: bool = param(False, "Deskew with a constant-velocity model (per-beam time_increment)",
                         read_only=True)
    range_sigma: float = param(0.01, "Range noise floor for the ICP information term (m)",
                               range=(1e-4, 1.0))
    translation_jitter: float = param(0.004, "σ of every scan's translation, moving or not (m): "
                                      "KISS-ICP's step-to-step jitter on its voxel map",
                                      range=(0.0, 1.0))
    rotation_jitter: float = param(0.001, "σ of every scan's rotation (rad)", range=(0.0, 1.0))
    translation_noise: float = param(0.005, "σ per metre driven (m/m)", range=(0.0, 1.0))
    rotation_noise: float = param(0.01, "σ per radian turned (rad/rad)", range=(0.0, 1.0))
    degenerate_ratio: float = param(0.1, "Translation information ratio λmin/λmax below which "
                                    "a direction counts as unobserved", range=(0.0, 1.0))
    degenerate_variance: float = param(0.25, "Variance added along an unobserved direction per "
                                       "scan (m²): 0.5 m per scan, no information at all",
                                       range=(0.0, 100.0))
    spin_min_rotation: float = param(0.02, "Rotation per scan above which, with little "
                                     "translation, the scan counts as a spin in place (rad)",
                                     range=(0.0, 3.2))
    spin_max_translation: float = param(0.01, "Translation per scan below which a rotation "
                                        "counts as in place (m)", range=(0.0, 10.0))
    spin_rotation_noise: float = param(0.05, "σ per radian while spinning in place (rad/rad)",
                                       range=(0.0, 10.0))
    spin_translation_noise: float = param(0.1, "Translation σ per radian while spinning in "
                                          "place (m/rad)", range=(0.0, 10.0))
    dynamic_distance: float = param(0.05, "Point-to-line distance to the previous scan beyond "
                                    "which a point counts as moved (m)", range=(0.001, 10.0))
    dynamic_ratio: float = param(0.03, "Share of moved points that doubles the covariance",
                                 range=(1e-4, 1.0))
    min_agreement: float = param(0.5, "Share of the scan's points on the previous scan's "
                                 "lines (at the registered step) below which the registration "
                                 "is rejected and the local map re-seeded; 0 = take every one, "
                                 "as KISS-ICP", range=(0.0, 1.0))
    rejected_translation_sigma: float = param(0.1, "σ of a rejected scan's step, the motion "
                                              "prediction taken instead (m)", range=(0.0, 10.0))
    rejected_rotation_sigma: float = param(0.1, "σ of a rejected scan's rotation (rad)",
                                           range=(0.0, 10.0))


@dataclass
class MatchQuality:
    """How well one scan registered, and why its covariance was inflated."""

    points: int = 0
    residual_rms: float = 0.0
    translation_ratio: float = 1.0  # λmin/λmax of the translation information
    weak_direction: tuple[float, float] | None = None  # base frame, when degenerate
    dynamic_ratio: float = 0.0
    agreement: float = 1.0  # share of the matched points on the previous scan's lines
    rejected: bool = False  # the registration was refused (see PlanarIcpOdometry.register)
    spinning: bool = False
    flags: tuple[str, ...] = ()
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # x, y, yaw
    seconds: float = 0.0  # CPU time of this scan (register + analysis)


def scan_points(scan: LaserScan, min_range: float, max_range: float) -> np.ndarray:
    """The valid beams of ``scan`` as (N, 2) points in the laser frame, in beam order."""
    ranges = np.asarray(scan.ranges, dtype=float)
    cos, sin = beam_trig(scan)
    lo = max(scan.range_min, min_range)
    hi = min(scan.range_max, max_range) if max_range > 0 else scan.range_max
    ok = np.isfinite(ranges) & (ranges > lo) & (ranges < hi)
    r = ranges[ok]
    out = np.empty((r.size, 2))
    np.multiply(r, cos[ok], out=out[:, 0])
    np.multiply(r, sin[ok], out=out[:, 1])
    return out


def scan_normals(points: np.ndarray, half_window: int = 3,
                 max_gap: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals of beam-ordered points, from the chord between the neighbours
    ``half_window`` beams away on each side; valid where no gap between neighbours exceeds
    ``max_gap`` (a surface, not a jump between two)."""
    n, k = len(points), half_window
    if n < 2 * k + 1:
        return np.zeros_like(points), np.zeros(n, dtype=bool)
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)  # gap between beam i and i + 1
    jumps = np.concatenate([[0], np.cumsum(step > max_gap)])  # jumps before each beam
    valid = np.zeros(n, dtype=bool)
    valid[k:n - k] = jumps[2 * k:] == jumps[:n - 2 * k]
    tangent = np.zeros_like(points)
    tangent[k:n - k] = points[2 * k:] - points[:n - 2 * k]
    length = np.linalg.norm(tangent, axis=1)
    valid &= length > 1e-6
    normals = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    return normals, valid


def information_matrix(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Point-to-line ICP information Σ JᵀJ for (x, y, yaw), J = [n_x, n_y, p × n]."""
    cross = points[:, 0] * normals[:, 1] - points[:, 1] * normals[:, 0]
    j = np.column_stack([normals, cross])
    return j.T @ j


def voxel_thin(points: np.ndarray, cell: float) -> np.ndarray:
    """Indices keeping the first point of each ``cell``-sized square (KISS-ICP's
    voxel_down_sample, in the plane)."""
    keys = np.floor(points / cell).astype(np.int64)
    _, first = np.unique(keys[:, 0] * 1_000_003 + keys[:, 1], return_index=True)
    return np.sort(first)


class _BearingIndex:
    """One scan's points (base frame) with normals, looked up by their bearing from the laser."""

    def __init__(self, points: np.ndarray, normals: np.ndarray, laser: Pose2D,
                 slots: np.ndarray | None = None) -> None:
        self.points, self.normals, self.laser = points, normals, laser
        if slots is None:
            slots = np.full(_BEARING_BINS, -1, dtype=np.int64)
            slots[self._bins(points)] = np.arange(len(points))
        self.slots = slots

    def _bins(self, base_points: np.ndarray) -> np.ndarray:
        o = self.laser
        d = base_points - (o.x, o.y)
        bearing = np.arctan2(d[:, 1], d[:, 0]) - o.yaw
        return np.round(bearing * (_BEARING_BINS / (2 * math.pi))).astype(np.int64) % _BEARING_BINS

    def lookup(self, base_points: np.ndarray) -> np.ndarray:
        """For each point, the index of the point on the same bearing, or -1."""
        return self.slots[self._bins(base_points)]


# --- the compiled analysis ------------------------------------------------------------------------


@njit(cache=True)
def _bin(px: float, py: float, ox: float, oy: float, oyaw: float) -> int:
    """The bearing slot of a base-frame point seen from the laser at (ox, oy, oyaw)."""
    bearing = math.atan2(py - oy, px - ox) - oyaw
    k = int(np.rint(bearing * (_BEARING_BINS / (2 * math.pi))))
    return k % _BEARING_BINS


@njit(cache=True)
def _normals(points: np.ndarray, half_window: int, max_gap: float) -> tuple[np.ndarray, np.ndarray]:
    """scan_normals, as loops."""
    n, k = points.shape[0], half_window
    normals = np.zeros((n, 2))
    valid = np.zeros(n, dtype=np.bool_)
    if n < 2 * k + 1:
        return normals, valid
    jumps = np.zeros(n, dtype=np.int64)  # gaps > max_gap before each beam
    for i in range(1, n):
        dx, dy = points[i, 0] - points[i - 1, 0], points[i, 1] - points[i - 1, 1]
        jumps[i] = jumps[i - 1] + (1 if math.sqrt(dx * dx + dy * dy) > max_gap else 0)
    for i in range(k, n - k):
        if jumps[i + k] != jumps[i - k]:
            continue
        tx, ty = points[i + k, 0] - points[i - k, 0], points[i + k, 1] - points[i - k, 1]
        length = math.sqrt(tx * tx + ty * ty)
        if length > 1e-6:
            valid[i] = True
            normals[i, 0], normals[i, 1] = -ty / length, tx / length
    return normals, valid


@njit(cache=True)
def _analyse(points: np.ndarray, laser: np.ndarray, step: np.ndarray, prev_points: np.ndarray,
             prev_normals: np.ndarray, prev_slots: np.ndarray, prev_laser: np.ndarray,
             has_previous: bool, cell: float, dynamic_distance: float, half_window: int,
             max_gap: float):
    """One scan's analysis. ``points``: the scan in the base frame, beam order; ``laser``: the
    laser's (x, y, yaw) in the base frame (``prev_laser`` at the previous scan); ``step``:
    (x, y, yaw) since the previous scan.
    Returns (points with normals, their normals, their bearing slots, residual RMS against the
    previous scan, share of moved points, share of agreeing points, information of the thinned
    points). A point is matched when the previous scan has a point on its bearing, close when
    that point is within _ASSOCIATION_DISTANCE, moved when it is farther than
    ``dynamic_distance`` from its line; the moved share is of the close points, the agreeing
    share (close and not moved) of the matched ones (1.0 with nothing to compare)."""
    normals, valid = _normals(points, half_window, max_gap)
    m = 0
    for i in range(points.shape[0]):
        if valid[i]:
            m += 1
    pts = np.empty((m, 2))
    nrm = np.empty((m, 2))
    j = 0
    for i in range(points.shape[0]):
        if valid[i]:
            pts[j, 0], pts[j, 1] = points[i, 0], points[i, 1]
            nrm[j, 0], nrm[j, 1] = normals[i, 0], normals[i, 1]
            j += 1
    ox, oy, oyaw = laser[0], laser[1], laser[2]
    # against the previous scan: each point into the previous base frame, met on its bearing
    rms, moved_share, agreement = 0.0, 0.0, 1.0
    if has_previous and m > 0 and prev_points.shape[0] > 0:
        c, s = math.cos(step[2]), math.sin(step[2])
        matched, close, moved, still2 = 0, 0, 0, 0.0
        for i in range(m):
            cx = c * pts[i, 0] - s * pts[i, 1] + step[0]
            cy = s * pts[i, 0] + c * pts[i, 1] + step[1]
            index = prev_slots[_bin(cx, cy, prev_laser[0], prev_laser[1], prev_laser[2])]
            if index < 0:
                continue
            matched += 1
            dx, dy = cx - prev_points[index, 0], cy - prev_points[index, 1]
            if dx * dx + dy * dy >= _ASSOCIATION_DISTANCE ** 2:
                continue
            close += 1
            along = abs(dx * prev_normals[index, 0] + dy * prev_normals[index, 1])
            if along > dynamic_distance:
                moved += 1
            else:
                still2 += along * along
        if close > 0:
            still = close - moved
            rms = math.sqrt(still2 / still) if still > 0 else 0.0
            moved_share = moved / close
        if matched > 0:
            agreement = (close - moved) / matched
    slots = np.full(_BEARING_BINS, -1, dtype=np.int64)
    for i in range(m):
        slots[_bin(pts[i, 0], pts[i, 1], ox, oy, oyaw)] = i
    # the information of the points thinned as KISS-ICP thins its source (voxel_thin)
    info = np.zeros((3, 3))
    if m >= 3:
        keys = np.empty(m, dtype=np.int64)
        for i in range(m):
            keys[i] = (np.int64(math.floor(pts[i, 0] / cell)) * 1_000_003
                       + np.int64(math.floor(pts[i, 1] / cell)))
        order = np.argsort(keys, kind="mergesort")  # stable: the first of each cell leads
        keep = np.zeros(m, dtype=np.bool_)
        for r in range(m):
            if r == 0 or keys[order[r]] != keys[order[r - 1]]:
                keep[order[r]] = True
        for i in range(m):
            if keep[i]:
                nx, ny = nrm[i, 0], nrm[i, 1]
                jac = (nx, ny, pts[i, 0] * ny - pts[i, 1] * nx)
                for a in range(3):
                    for b in range(3):
                        info[a, b] += jac[a] * jac[b]
    return pts, nrm, slots, rms, moved_share, agreement, info


@njit(cache=True)
def _inverse3(a: np.ndarray) -> np.ndarray:
    """The inverse of a symmetric positive definite 3×3 matrix (the adjugate over the
    determinant; pinv's answer for info + 1e-9·I, whose condition stays far below 1e15)."""
    out = np.empty((3, 3))
    out[0, 0] = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    out[0, 1] = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    out[0, 2] = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    out[1, 0] = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    out[1, 1] = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    out[1, 2] = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    out[2, 0] = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    out[2, 1] = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    out[2, 2] = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * out[0, 0] + a[0, 1] * out[1, 0] + a[0, 2] * out[2, 0]
    return out / det


def _eigh2(a: float, b: float, d: float) -> tuple[float, float, tuple[float, float]]:
    """Eigenvalues (ascending) of [[a, b], [b, d]] and the unit eigenvector of the smaller."""
    mean, half = 0.5 * (a + d), 0.5 * (a - d)
    radius = math.hypot(half, b)
    low, high = mean - radius, mean + radius
    if radius == 0.0:
        return low, high, (1.0, 0.0)
    # (b, low − a) and (low − d, b) both solve it; take the longer for accuracy
    v1, v2 = (b, low - a), (low - d, b)
    vx, vy = v1 if math.hypot(*v1) >= math.hypot(*v2) else v2
    norm = math.hypot(vx, vy)
    return low, high, (vx / norm, vy / norm)


def _rigid_inverse(m: np.ndarray) -> np.ndarray:
    """The inverse of a 4×4 rigid transform (Rᵀ, −Rᵀt)."""
    out = np.eye(4)
    r = m[:3, :3].T
    out[:3, :3] = r
    out[:3, 3] = -r @ m[:3, 3]
    return out


def _se2(m: np.ndarray) -> Pose2D:
    return Pose2D(float(m[0, 3]), float(m[1, 3]), math.atan2(float(m[1, 0]), float(m[0, 0])))


def _matrix(p: Pose2D, z: float = 0.0) -> np.ndarray:
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    m = np.eye(4)
    m[:2, :2] = ((c, -s), (s, c))
    m[:3, 3] = (p.x, p.y, z)
    return m


def compound_covariance(pose: Pose2D, step: Pose2D, pose_cov: np.ndarray,
                        step_cov: np.ndarray) -> np.ndarray:
    """Covariance of pose ⊕ step (x, y, yaw), first order."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    a = np.array([[1.0, 0.0, -s * step.x - c * step.y],
                  [0.0, 1.0, c * step.x - s * step.y],
                  [0.0, 0.0, 1.0]])
    b = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return a @ pose_cov @ a.T + b @ step_cov @ b.T


class PlanarIcpOdometry:
    """KISS-ICP on planar scans, with a covariance per scan (no clock, no topics)."""

    def __init__(self, params: LaserScanMatcherParameters, max_range: float,
                 min_range: float = 0.0, compiled: bool = True) -> None:
        """``compiled`` False: the numpy statement of the analysis (the reference)."""
        self.params = params
        self.compiled = compiled
        self.max_range = max_range
        self.icp = KissICP(self._kiss_config(params, max_range, min_range))
        self.pose = Pose2D()  # the base in odom
        self.pose_covariance = np.zeros((3, 3))
        self.laser_offset = Pose2D()  # base ← laser
        self._offset_matrices: tuple | None = None  # see _offset_held
        self._previous: _BearingIndex | None = None  # the previous scan, by bearing
        self.frames = 0

    @staticmethod
    def _kiss_config(p: LaserScanMatcherParameters, max_range: float, min_range: float) -> KISSConfig:
        return KISSConfig(
            data=DataConfig(max_range=max_range, min_range=min_range, deskew=p.deskew),
            mapping=MappingConfig(voxel_size=p.voxel_size, max_points_per_voxel=p.max_points_per_voxel),
            registration=RegistrationConfig(max_num_iterations=p.max_num_iterations,
                                            convergence_criterion=p.convergence_criterion,
                                            max_num_threads=p.max_num_threads),
            adaptive_threshold=AdaptiveThresholdConfig(
                fixed_threshold=p.fixed_threshold or None, initial_threshold=p.initial_threshold,
                min_motion_th=p.min_motion_th))

    def register(self, points: np.ndarray, timestamps: np.ndarray | None = None) -> tuple[Pose2D, MatchQuality]:
        """Register one scan ((N, 2) laser-frame points); returns the base-frame step since the
        previous scan and its quality (covariance of the step in ``quality.covariance``).

        The steps of ``KissICP.register_frame`` (deskew, voxelize, align to the local map from
        the constant-velocity guess, then update the threshold, the map and the motion), with
        one check between the alignment and the updates, which KISS-ICP does not make: a
        registration that the previous scan does not confirm (fewer than ``min_agreement`` of
        the scan's matched points on the previous scan's lines at the registered step) is
        refused. The robot was picked up and put down elsewhere (``Session.teleport_robot``),
        or the scan is blocked: ICP then fits the new scan to whatever lies near in the old
        local map and reports a motion that never happened (measured on the lab: 0.03-0.3 m
        on the first scan after a kidnap, and the bogus step then lives on in KISS-ICP's
        constant-velocity guess, its adaptive threshold and its map, so later scans jump by
        metres). A refused scan keeps the motion prediction as its step, with the
        ``rejected_*_sigma`` covariance, feeds nothing to the adaptive threshold, and re-seeds
        the local map with itself at the predicted pose: odometry does not notice the
        kidnap, as wheel odometry does not, and the scans after it register in the new place.
        On the lab the agreement is >= 0.7 while driving (people walking included) and <= 0.1
        after a kidnap (tests/test_laser_scan_matcher.py)."""
        start = _time.process_time()
        p, icp = self.params, self.icp
        cloud = np.zeros((len(points), 3))
        cloud[:, :2] = points
        stamps = np.array([]) if timestamps is None or not p.deskew else timestamps
        frame = icp.preprocessor.preprocess(cloud, stamps, icp.last_delta)
        source, frame_downsample = icp.voxelize(frame)
        sigma = icp.adaptive_threshold.get_threshold()
        guess = icp.last_pose @ icp.last_delta
        new_pose = icp.registration.align_points_to_map(
            points=source, voxel_map=icp.local_map, initial_guess=guess,
            max_correspondance_distance=3 * sigma, kernel=sigma)
        lo, lo_inverse = self._laser_matrices()
        head = lo @ _rigid_inverse(icp.last_pose)  # the step's left factors, shared by both tries
        step = _se2(head @ new_pose @ lo_inverse)
        analyse = self._quality if self.compiled else self._quality_reference
        quality = analyse(self._to_base(points), np.asarray(source)[:, :2], step)
        if self.frames > 0 and quality.agreement < p.min_agreement:
            new_pose = guess
            step = _se2(head @ new_pose @ lo_inverse)
            quality = self._rejected(quality)
            icp.local_map.clear()
        else:
            icp.adaptive_threshold.update_model_deviation(np.linalg.inv(guess) @ new_pose)
        icp.local_map.update(frame_downsample, new_pose)
        icp.last_delta = np.linalg.inv(icp.last_pose) @ new_pose
        icp.last_pose = new_pose
        self.frames += 1
        if self.frames > 1:
            self.pose_covariance = compound_covariance(self.pose, step, self.pose_covariance,
                                                       quality.covariance)
        moved = self.pose.compose(step)
        self.pose = Pose2D(moved.x, moved.y, normalize_angle(moved.yaw))
        quality.seconds = _time.process_time() - start
        return step, quality

    def _laser_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """base ← laser as a 4×4 matrix and its inverse, remade only when the offset changes
        (it comes from a static transform: once per run)."""
        held = self._offset_held()
        return held[1], held[2]

    def _offset_held(self) -> tuple:
        """For the current laser offset: its key, the 4×4 matrix and inverse, the 2×2 rotation
        transposed and the translation that :meth:`_to_base` applies, and (x, y, yaw) as an
        array; remade only when the offset changes."""
        o = self.laser_offset
        key = (o.x, o.y, o.yaw)
        held = self._offset_matrices
        if held is None or held[0] != key:
            c, s = math.cos(o.yaw), math.sin(o.yaw)
            held = self._offset_matrices = (
                key, _matrix(o), _rigid_inverse(_matrix(o)), np.array([[c, -s], [s, c]]).T,
                np.array([o.x, o.y]), np.array([o.x, o.y, o.yaw]))
        return held

    def _rejected(self, q: MatchQuality) -> MatchQuality:
        """A refused registration's quality: the prediction's covariance, flag ``rejected``."""
        p = self.params
        q.rejected = True
        q.covariance = np.diag([p.rejected_translation_sigma ** 2, p.rejected_translation_sigma ** 2,
                                p.rejected_rotation_sigma ** 2])
        q.flags = q.flags + ("rejected",)
        return q

    def _to_base(self, points: np.ndarray) -> np.ndarray:
        held = self._offset_held()
        return points @ held[3] + held[4]

    def _quality(self, points: np.ndarray, source: np.ndarray, step: Pose2D) -> MatchQuality:
        """:meth:`_quality_reference` in one compiled pass (:func:`_analyse`)."""
        p = self.params
        previous, o = self._previous, self.laser_offset
        if previous is None:
            empty = np.zeros((0, 2))
            prev = (empty, empty, np.full(_BEARING_BINS, -1, dtype=np.int64), np.zeros(3))
        else:
            pl = previous.laser
            prev = (previous.points, previous.normals, previous.slots, np.array([pl.x, pl.y, pl.yaw]))
        pts, nrm, slots, residual, dynamic, agreement, info = _analyse(
            np.ascontiguousarray(points, dtype=np.float64), self._offset_held()[5],
            np.array([step.x, step.y, step.yaw]), *prev, previous is not None,
            1.5 * p.voxel_size, p.dynamic_distance, 3, 0.15)
        self._previous = _BearingIndex(pts, nrm, o, slots)
        q = MatchQuality(residual_rms=residual, dynamic_ratio=dynamic, agreement=agreement)
        if not (len(pts) >= 3 and len(source)):
            info = np.zeros((3, 3))
        else:
            q.points = len(source)
        sigma2 = max(p.range_sigma, residual) ** 2
        cov = sigma2 * _inverse3(info + _EYE_EPSILON)
        return self._flagged(q, self._inflate(cov, info, step, q, compiled=True))

    def _flagged(self, q: MatchQuality, covariance: np.ndarray) -> MatchQuality:
        p = self.params
        q.covariance, flags = covariance, []
        if q.weak_direction is not None:
            flags.append("degenerate")
        if q.spinning:
            flags.append("rotation")
        if q.dynamic_ratio > p.dynamic_ratio:
            flags.append("dynamic")
        q.flags = tuple(flags)
        return q

    def _quality_reference(self, points: np.ndarray, source: np.ndarray, step: Pose2D) -> MatchQuality:
        """``points``: the whole scan in the base frame, beam order; ``source``: the points
        KISS-ICP registered (its voxel-downsampled scan, laser frame)."""
        p = self.params
        normals, valid = scan_normals(points)
        pts, nrm = points[valid], normals[valid]
        residual, dynamic, agreement = self._against_previous(pts, nrm, step)
        self._previous = _BearingIndex(pts, nrm, self.laser_offset)
        q = MatchQuality(residual_rms=residual, dynamic_ratio=dynamic, agreement=agreement)
        info = np.zeros((3, 3))
        if len(pts) >= 3 and len(source):
            # What ICP used: KISS-ICP's source is the scan thinned to one point per
            # 1.5 × voxel cell; thinning the points with normals the same way gives their
            # surfaces the weight ICP gave them, without a nearest-neighbour search.
            keep = voxel_thin(pts, 1.5 * p.voxel_size)
            info = information_matrix(pts[keep], nrm[keep])
            q.points = len(source)
        sigma2 = max(p.range_sigma, residual) ** 2
        cov = sigma2 * np.linalg.pinv(info + np.eye(3) * 1e-9)
        return self._flagged(q, self._inflate(cov, info, step, q))

    def _against_previous(self, pts: np.ndarray, nrm: np.ndarray,
                          step: Pose2D) -> tuple[float, float, float]:
        """RMS point-to-line residual to the previous scan, the share of moved points (of
        those close to a previous point) and the share of agreeing points (close and not
        moved, of those the previous scan has a point on the bearing of; 1.0 with nothing to
        compare).

        Projective association, as PL-ICP's: each point goes into the previous laser frame and
        meets the previous scan's point on the same bearing."""
        previous = self._previous
        if previous is None or len(pts) == 0 or len(previous.points) == 0:
            return 0.0, 0.0, 1.0
        c, s = math.cos(step.yaw), math.sin(step.yaw)
        current = pts @ np.array([[c, -s], [s, c]]).T + (step.x, step.y)  # previous base frame
        index = previous.lookup(current)
        matched = index >= 0
        if not matched.any():
            return 0.0, 0.0, 1.0
        current, index = current[matched], index[matched]
        offset = current - previous.points[index]
        close = np.einsum("ij,ij->i", offset, offset) < _ASSOCIATION_DISTANCE ** 2
        if not close.any():
            return 0.0, 0.0, 0.0
        along = np.abs(np.einsum("ij,ij->i", offset[close], previous.normals[index[close]]))
        moved = along > self.params.dynamic_distance
        still = along[~moved]
        rms = float(np.sqrt(np.mean(still * still))) if still.size else 0.0
        return rms, float(moved.mean()), still.size / len(index)

    def _inflate(self, cov: np.ndarray, info: np.ndarray, step: Pose2D, q: MatchQuality,
                 compiled: bool = False) -> np.ndarray:
        p = self.params
        distance, turn = math.hypot(step.x, step.y), abs(step.yaw)
        cov = cov.copy()
        if compiled:
            low, high, weak = _eigh2(float(info[0, 0]), float(info[0, 1]), float(info[1, 1]))
        else:
            w, v = np.linalg.eigh(info[:2, :2])
            low, high, weak = float(w[0]), float(w[1]), (float(v[0, 0]), float(v[1, 0]))
        q.translation_ratio = low / high if high > 0 else 0.0
        if q.translation_ratio < p.degenerate_ratio:
            q.weak_direction = weak
            cov[:2, :2] += p.degenerate_variance * np.outer(weak, weak)
        q.spinning = turn > p.spin_min_rotation and distance < p.spin_max_translation
        k_rot = p.spin_rotation_noise if q.spinning else p.rotation_noise
        k_shift = p.spin_translation_noise if q.spinning else 0.0
        translation = p.translation_jitter ** 2 + (p.translation_noise * distance) ** 2 \
            + (k_shift * turn) ** 2
        cov += np.diag([translation, translation, p.rotation_jitter ** 2 + (k_rot * turn) ** 2])
        cov *= 1.0 + (q.dynamic_ratio / p.dynamic_ratio) ** 2
        return cov


class LaserScanMatcher:
    """The ``laser_scan_matcher`` node: ``/scan`` in, Odometry (``publish_odom``) and TF out.

    Event-driven: it matches each scan as it arrives (10 Hz for the lab's RPLIDAR), so it has
    no rate of its own. Raises core.parameters.ParameterError for a bad parameter before
    subscribing anything."""

    name = "laser_scan_matcher"

    def __init__(self, topics: TopicBus, tf: Buffer, parameters: Mapping[str, Any] | None = None,
                 *, scan_topic: str = "/scan", name: str = "laser_scan_matcher",
                 where: Callable[[str], str] | None = None) -> None:
        self.name = name
        self.topics, self.tf = topics, tf
        block = parameters if parameters is not None else {}
        where = where or getattr(block, "where", None)
        self.parameters = NodeParameters(name)
        self.params: LaserScanMatcherParameters = declare_dataclass(
            self.parameters, LaserScanMatcherParameters, block, where=where)
        self._check(self.params, where)
        self.warnings = (undeclared_in(self.parameters, block) if hasattr(block, "names") else [])
        self.odometry: PlanarIcpOdometry | None = None
        self.quality = MatchQuality()
        self._last_stamp_ns: int | None = None
        self.scans = 0
        self.seconds = 0.0  # CPU time spent matching (time.process_time)
        self.flag_counts: dict[str, int] = {}  # scans flagged degenerate / rotation / dynamic
        self.parameters.add_on_set_parameters_callback(self._on_set)
        self.parameters.add_post_set_parameters_callback(self._post_set)
        topics.subscribe(scan_topic, self._on_scan)

    def _check(self, p: LaserScanMatcherParameters, where) -> None:
        frames = ("base_frame", "odom_frame", "laser_frame")
        for name in frames:
            value = getattr(p, name)
            if not value or value.startswith("/"):
                raise self._fail(name, "a tf frame name without a leading '/'", value, where)
        if len({p.base_frame, p.odom_frame, p.laser_frame}) != 3:
            raise self._fail("odom_frame", "base_frame, odom_frame and laser_frame to differ",
                             [getattr(p, n) for n in frames], where)
        if p.publish_odom and (not p.publish_odom.startswith("/") or " " in p.publish_odom):
            raise self._fail("publish_odom", "'' or an absolute topic name such as /laser_odom",
                             p.publish_odom, where)
        if 0 < p.max_range <= p.min_range:
            raise self._fail("max_range", f"more than min_range ({p.min_range})", p.max_range, where)

    def _fail(self, name: str, expected: str, got: Any, where) -> ParameterError:
        place = where(name) if callable(where) else ""
        prefix = f"{place}: " if place else ""
        return ParameterError(f"{prefix}node '{self.parameters.node_name}': parameter '{name}': "
                              f"expected {expected}, got {got!r}")

    def _on_set(self, changes: dict[str, Any]) -> SetParametersResult:
        candidate = LaserScanMatcherParameters(**{**vars(self.params), **changes})
        try:
            self._check(candidate, None)
        except ParameterError as exc:
            return SetParametersResult(False, str(exc))
        return SetParametersResult(True)

    def _post_set(self, changes: dict[str, Any]) -> None:
        self.params = LaserScanMatcherParameters(**{**vars(self.params), **changes})
        if self.odometry is not None:
            self.odometry.params = self.params

    # --- scans --------------------------------------------------------------------------------

    def _laser_offset(self, frame: str) -> Pose2D | None:
        try:
            ts = self.tf.lookup_transform(self.params.base_frame, frame, Time())
        except TransformException:
            return None
        return Pose2D.from_transform(ts.transform)

    def _on_scan(self, scan: LaserScan) -> None:
        p = self.params
        stamp_ns = scan.header.stamp.nanoseconds()
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            return  # out of order or repeated
        frame = scan.header.frame_id or p.laser_frame
        offset = self._laser_offset(frame)
        if offset is None:
            return  # no base ← laser yet: nothing to report in the base frame
        if self.odometry is None:
            self.odometry = PlanarIcpOdometry(p, p.max_range or scan.range_max,
                                              p.min_range or scan.range_min)
        self.odometry.laser_offset = offset
        points = scan_points(scan, p.min_range, p.max_range)
        if len(points) < 10:
            return  # nothing to match against
        step, self.quality = self.odometry.register(points, self._beam_times(scan, points))
        self.scans += 1
        self.seconds += self.quality.seconds
        for flag in self.quality.flags:
            self.flag_counts[flag] = self.flag_counts.get(flag, 0) + 1
        dt = (stamp_ns - self._last_stamp_ns) * 1e-9 if self._last_stamp_ns is not None else 0.0
        self._last_stamp_ns = stamp_ns
        self._publish(scan.header.stamp, step, dt)

    def _beam_times(self, scan: LaserScan, points: np.ndarray) -> np.ndarray | None:
        if not self.params.deskew or scan.scan_time <= 0:
            return None
        return np.linspace(0.0, 1.0, len(points))

    def odometry_message(self, stamp: Time, step: Pose2D, dt: float) -> Odometry:
        """The current estimate as nav_msgs/Odometry (REP 105: odom_frame → base_frame)."""
        p, odo = self.params, self.odometry
        msg = Odometry(header=Header(stamp=stamp, frame_id=p.odom_frame), child_frame_id=p.base_frame)
        msg.pose.pose = odo.pose.to_pose()
        msg.pose.covariance = _six(odo.pose_covariance)
        if dt > 0:
            msg.twist.twist = Twist(linear=Vector3(step.x / dt, step.y / dt, 0.0),
                                    angular=Vector3(0.0, 0.0, step.yaw / dt))
            msg.twist.covariance = _six(self.quality.covariance / (dt * dt))
        else:
            msg.twist.covariance = _six(np.eye(3))
        return msg

    def _publish(self, stamp: Time, step: Pose2D, dt: float) -> None:
        p = self.params
        if p.publish_odom:
            self.topics.publish(p.publish_odom, self.odometry_message(stamp, step, dt), self.name)
        if p.publish_tf:
            ts = self.odometry.pose.to_transform_stamped(p.odom_frame, p.base_frame, stamp)
            self.topics.publish("/tf", TFMessage(transforms=[ts]), self.name)


_SIX_TEMPLATE = np.diag([0.0, 0.0, _PLANAR_VARIANCE, _PLANAR_VARIANCE, _PLANAR_VARIANCE, 0.0]).ravel()
_SIX_SLOTS = np.array([6 * r + c for r in (0, 1, 5) for c in (0, 1, 5)])  # x, y, yaw in the 6×6


def _six(cov3: np.ndarray) -> list[float]:
    """A ROS 6×6 covariance (x, y, z, roll, pitch, yaw) from an (x, y, yaw) one."""
    out = _SIX_TEMPLATE.copy()
    out[_SIX_SLOTS] = np.asarray(cov3, dtype=float).ravel()
    return out.tolist()  # Python floats
