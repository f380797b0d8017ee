"""Karto's correlative scan matcher (slam_toolbox's ``ScanMatcher``), vectorised with numpy.

A scan is matched against a *correlation grid* built from other scans' points (the running
buffer, or a loop-closure candidate chain): every cell holds exp(-d²/2σ²), d the distance to the
nearest cell holding a reference point and σ the ``*_smear_deviation`` (Karto smears each point with that
Gaussian kernel and keeps the maximum, which is the same field). The response of a candidate
pose is the mean field value under the scan's points, multiplied by Karto's penalties on the
distance and the turn from the search centre::

    distance_penalty = max(1 - 0.2·|Δxy|² / distance_variance_penalty, minimum_distance_penalty)
    angle_penalty    = max(1 - 0.2·Δθ²   / angle_variance_penalty,   minimum_angle_penalty)

The search is coarse (± dimension/2 at 2·resolution, ± coarse_search_angle_offset at
coarse_angle_resolution), then fine around the coarse best (± resolution at resolution,
± coarse_angle_resolution/2 at fine_search_angle_offset). With response expansion, a coarse
search that finds nothing (response 0) is repeated with the angle range widened by
coarse_search_angle_offset, up to three times. The covariance comes from the spread of the
candidates whose response is within 0.1 of the best: positional from the coarse search, angular
from the fine one (Karto's ComputePositionalCovariance / ComputeAngularCovariance).

The field is Karto's ``CorrelationGrid::SmearPoint``: each reference point marks the cell it
falls in and a kernel exp(-d²/2σ²), d between cell centres, cut at 3σ, is stamped around that
cell, the maximum kept (compiled: ``matcher_kernels.smear_points``; the numpy oracle takes
scipy's exact Euclidean distance transform of the marked cells, the same bits). The cells are
``max(resolution, min(2·resolution, σ/4))``: for the sequential matcher (1 cm, σ 10 cm) 2 cm,
a deviation from Karto's 1 cm grid of at most 1.4 cm in the distance, small against σ
(measured on bench/slam.py's tour, seeds 0-2: Karto's 1 cm grid gave vertex ATE 8 / 9 / 7 mm
at two thirds of the speed; 2 cm 6 / 9 / 6 mm). Until 2026-12-24 the distance was measured to
one point per cell of a transform on cells twice as large again (the last point written
there, at its exact position), so the field changed with the order of the points. Tour seeds
0-5, vertex yaw error rms then 0.17 / 0.12 / 0.09 / 0.09 / 0.11 / 0.13° and ATE 10 / 11 / 7 /
7 / 10 / 10 mm; now 0.07 / 0.09 / 0.08 / 0.08 / 0.09 / 0.29° and 6 / 9 / 6 / 6 / 6 / 14 mm,
at the same speed. Seed 5's vertices carry a yaw of +0.2-0.37° from the first metres on (the
size of the fine search's 0.2° step; nothing closes it, the loop closures see the same
rotated start), its map turned 1-2 cm at the far walls. The distance to the nearest point
itself, unsnapped, was tried too: 0.07 / 0.09 / 0.08 / 0.12 / 0.21 / 0.28°, not adopted.

The inner loops (the response of every candidate pose, the field's smear) run compiled
(core.estimation.slam.matcher_kernels); ``use_kernels=False`` keeps the numpy code, which
tests/test_slam_matcher_kernels.py checks them against bit for bit. The coarse search sums
the float32 field in float64, where these sums are exact (the order of the additions changes
no bit, on any BLAS); before, a float32 BLAS product summed them, with last-bit differences
of ~1e-8 in a response.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from core.estimation.slam import matcher_kernels

DISTANCE_PENALTY_GAIN = 0.2  # Karto's constants (ScanMatcher::CorrelateScan)
ANGLE_PENALTY_GAIN = 0.2
MAX_MATCH_POINTS = 400  # points of a scan used for matching (evenly picked)
MAX_LOOP_POINTS = 80  # for the loop matcher's wide coarse search (8 m square, 6561 shifts)


@dataclass
class MatcherSettings:
    """One matcher's search space and penalties (sequential or loop)."""

    search_dimension: float
    resolution: float
    smear_deviation: float
    coarse_angle_offset: float
    coarse_angle_resolution: float
    fine_angle_offset: float
    distance_variance_penalty: float
    angle_variance_penalty: float
    minimum_distance_penalty: float
    minimum_angle_penalty: float
    use_response_expansion: bool
    max_points: int = MAX_MATCH_POINTS


@dataclass
class MatchResult:
    """The best pose (x, y, yaw) of the base in map, its 3x3 covariance and response (0..1)."""

    pose: np.ndarray
    covariance: np.ndarray
    response: float


class CorrelationGrid:
    """The smeared field of reference points (world coordinates), padded for the search."""

    def __init__(self, points: np.ndarray, resolution: float, smear: float, margin: float,
                 use_kernels: bool = True) -> None:
        self.cell = max(resolution, min(2.0 * resolution, smear / 4.0)) if smear > 0 else resolution
        pad = margin + 3.0 * smear + 2 * self.cell
        lo = points.min(axis=0) - pad
        hi = points.max(axis=0) + pad
        self.origin = lo
        shape = np.ceil((hi - lo) / self.cell).astype(int) + 1  # (nx, ny)
        self.nx, self.ny = int(shape[0]), int(shape[1])
        ix = ((points[:, 0] - lo[0]) / self.cell).astype(np.int64)
        iy = ((points[:, 1] - lo[1]) / self.cell).astype(np.int64)
        if smear > 0:
            # Karto's CorrelationGrid::SmearPoint: each reference point marks its cell and
            # smears exp(-d²/2σ²) around it, d between cell centres, the maximum kept: the field
            # of the distance from each cell centre to the nearest cell holding a point (scipy's
            # exact Euclidean distance transform), cut at 3σ
            if use_kernels:  # the kernel stamped around each cell holding a point
                r = int(math.floor(3.0 * smear / self.cell + 1e-9))
                k = np.arange(-r, r + 1, dtype=np.float64)
                d = np.sqrt(k[None, :] ** 2 + k[:, None] ** 2) * self.cell
                kernel = np.exp(-0.5 * (d / smear) ** 2)
                kernel[d > 3.0 * smear] = 0.0
                field = matcher_kernels.smear_points(ix, iy, self.nx, self.ny,
                                                     kernel.astype(np.float32))
            else:
                hollow = np.ones((self.ny, self.nx), dtype=bool)
                hollow[iy, ix] = False
                d = ndimage.distance_transform_edt(hollow) * self.cell
                field = np.exp(-0.5 * (d / smear) ** 2)
                field[d > 3.0 * smear] = 0.0
        else:
            field = np.zeros((self.ny, self.nx))
            field[iy, ix] = 1.0
        self.field = field.astype(np.float32).ravel()
        self.margin_cells = int(math.ceil(margin / self.cell)) + 1

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Field values at world points (any shape), bilinear between cell centres; 0 off
        the grid."""
        u = (x - self.origin[0]) / self.cell - 0.5
        v = (y - self.origin[1]) / self.cell - 0.5
        i0, j0 = np.floor(u), np.floor(v)
        fu, fv = u - i0, v - j0
        i0, j0 = i0.astype(np.int64), j0.astype(np.int64)
        inside = (i0 >= 0) & (i0 < self.nx - 1) & (j0 >= 0) & (j0 < self.ny - 1)
        flat = np.clip(j0, 0, self.ny - 2) * self.nx + np.clip(i0, 0, self.nx - 2)
        f = self.field
        value = ((1 - fu) * (1 - fv) * f[flat] + fu * (1 - fv) * f[flat + 1]
                 + (1 - fu) * fv * f[flat + self.nx] + fu * fv * f[flat + self.nx + 1])
        return np.where(inside, value, 0.0)


def subsample(points: np.ndarray, n: int = MAX_MATCH_POINTS) -> np.ndarray:
    """At most ``n`` of ``points``, evenly spread over the scan's order."""
    if len(points) <= n:
        return points
    return points[np.linspace(0, len(points) - 1, n).astype(np.int64)]


class ScanMatcher:
    """Correlative matching of base-frame points against a CorrelationGrid."""

    def __init__(self, settings: MatcherSettings, use_kernels: bool = True) -> None:
        self.s = settings
        self.use_kernels = use_kernels  # False: the numpy code, the kernels' test oracle

    def grid_for(self, reference_points: np.ndarray) -> CorrelationGrid:
        s = self.s
        return CorrelationGrid(reference_points, s.resolution, s.smear_deviation,
                               s.search_dimension / 2.0, self.use_kernels)

    def match(self, grid: CorrelationGrid, points_base: np.ndarray, center: np.ndarray,
              refine: bool = True, penalize: bool = True) -> MatchResult:
        """MatchScan: coarse search around ``center`` (the predicted pose), then fine."""
        s = self.s
        pts = subsample(points_base, s.max_points)
        if len(pts) == 0:
            return MatchResult(center.copy(), np.diag([1.0, 1.0, 1.0]), 0.0)
        coarse_step = 2.0 * s.resolution
        half = s.search_dimension / 2.0
        offsets = coarse_step * np.arange(-math.floor(half / coarse_step + 1e-9),
                                          math.floor(half / coarse_step + 1e-9) + 1)
        angle_offset = s.coarse_angle_offset
        best = self._correlate(grid, pts, center, center, offsets, angle_offset,
                               s.coarse_angle_resolution, penalize)
        if s.use_response_expansion and best.response <= 1e-9:
            for _ in range(3):
                angle_offset += s.coarse_angle_offset
                best = self._correlate(grid, pts, center, center, offsets, angle_offset,
                                       s.coarse_angle_resolution, penalize)
                if best.response > 1e-9:
                    break
        if refine and best.response > 0.0:
            n_fine = math.floor(0.5 * coarse_step / s.resolution + 1e-9)
            fine = s.resolution * np.arange(-n_fine, n_fine + 1)
            step = s.fine_angle_offset if s.fine_angle_offset > 0 else s.coarse_angle_resolution / 4
            coarse_cov = best.covariance
            for _ in range(4):  # climb while the best fine pose lies on the searched border
                fine_result = self._correlate(grid, pts, best.pose, center, fine,
                                              0.5 * s.coarse_angle_resolution, step, penalize)
                moved = np.abs(fine_result.pose[:2] - best.pose[:2]).max()
                best = fine_result
                if moved < 0.5 * s.resolution * n_fine + 1e-9:
                    break
            # Karto: the positional covariance of the coarse search, the angular one of the fine
            angular = max(best.covariance[2, 2], step ** 2)
            best.covariance = coarse_cov
            best.covariance[2, 2] = angular
        return best

    def _correlate(self, grid: CorrelationGrid, pts: np.ndarray, search_center: np.ndarray,
                   penalty_center: np.ndarray, offsets: np.ndarray, angle_offset: float,
                   angle_resolution: float, penalize: bool) -> MatchResult:
        """CorrelateScan over the (angle, dx, dy) lattice; returns the best and its covariance."""
        s = self.s
        n_ang = int(round(angle_offset / angle_resolution))
        angles = search_center[2] + angle_resolution * np.arange(-n_ang, n_ang + 1)
        c, sn = np.cos(angles)[:, None], np.sin(angles)[:, None]
        wx = c * pts[None, :, 0] - sn * pts[None, :, 1] + search_center[0]  # (K, N)
        wy = sn * pts[None, :, 0] + c * pts[None, :, 1] + search_center[1]
        cell = grid.cell
        steps = offsets / cell
        integer = np.allclose(steps, np.round(steps), atol=1e-6)
        k, n, m = len(angles), pts.shape[0], len(offsets)
        if integer:
            sh = np.round(steps).astype(np.int64)
            ix = np.floor((wx - grid.origin[0]) / cell).astype(np.int64)
            iy = np.floor((wy - grid.origin[1]) / cell).astype(np.int64)
            lim = grid.margin_cells
            out = (ix < lim) | (ix >= grid.nx - lim) | (iy < lim) | (iy >= grid.ny - lim)
            # points too near the border read an empty cell: park them at the border's middle row
            ix = np.where(out, lim, ix)
            iy = np.where(out, lim, iy)
            base = iy * grid.nx + ix  # (K, N)
            shift = (sh[:, None] * grid.nx + sh[None, :]).ravel()  # (dy, dx) → (M*M,)
            if self.use_kernels:
                resp = matcher_kernels.integer_responses(grid.field, base, ~out, shift)
            else:
                # one angle at a time: (M*M, N) gathers, masked sum by BLAS; in float64,
                # where these sums are exact (see matcher_kernels), so the kernel's equal
                valid = (~out).astype(np.float64)
                resp = np.empty((k, m * m))
                for a in range(k):
                    resp[a] = grid.field[base[a][None, :] + shift[:, None]].astype(np.float64) @ valid[a]
            resp /= n
        else:
            dy, dx = np.meshgrid(offsets, offsets, indexing="ij")
            if self.use_kernels:
                resp = matcher_kernels.bilinear_responses(
                    grid.field, grid.nx, grid.ny, float(grid.origin[0]), float(grid.origin[1]),
                    cell, wx, wy, dx.ravel(), dy.ravel()) / n
            else:
                xs = wx[:, None, :] + dx.ravel()[None, :, None]
                ys = wy[:, None, :] + dy.ravel()[None, :, None]
                resp = grid.lookup(xs, ys).sum(axis=2) / n
        dy, dx = np.meshgrid(offsets, offsets, indexing="ij")
        cx = search_center[0] + dx.ravel()
        cy = search_center[1] + dy.ravel()
        if penalize:
            d2 = (cx - penalty_center[0]) ** 2 + (cy - penalty_center[1]) ** 2
            dpen = np.maximum(1.0 - DISTANCE_PENALTY_GAIN * d2 / s.distance_variance_penalty,
                              s.minimum_distance_penalty)
            da = angles - penalty_center[2]
            apen = np.maximum(1.0 - ANGLE_PENALTY_GAIN * da ** 2 / s.angle_variance_penalty,
                              s.minimum_angle_penalty)
            resp = resp * apen[:, None] * dpen[None, :]
        best = float(resp.max())
        ties = np.argwhere(resp >= best - 1e-9)
        ka, kp = ties[:, 0], ties[:, 1]
        pose = np.array([cx[kp].mean(), cy[kp].mean(), math.atan2(np.sin(angles[ka]).mean(),
                                                                   np.cos(angles[ka]).mean())])
        cov = self._covariance(resp, best, cx, cy, angles, pose, offsets, angle_resolution)
        return MatchResult(pose, cov, best)

    def _covariance(self, resp: np.ndarray, best: float, cx: np.ndarray, cy: np.ndarray,
                    angles: np.ndarray, pose: np.ndarray, offsets: np.ndarray,
                    angle_resolution: float) -> np.ndarray:
        """Karto's positional covariance (candidates within 0.1 of the best, weighted by their
        response, divided by the best response) and angular covariance at the best position."""
        step = offsets[1] - offsets[0] if len(offsets) > 1 else self.s.resolution
        cov = np.zeros((3, 3))
        if best <= 1e-9:
            half = self.s.search_dimension / 2.0
            cov[0, 0] = cov[1, 1] = half ** 2
            cov[2, 2] = max(self.s.coarse_angle_offset, angle_resolution) ** 2
            return cov
        per_pos = resp.max(axis=0)
        sel = per_pos >= best - 0.1
        w = per_pos[sel]
        dx, dy = cx[sel] - pose[0], cy[sel] - pose[1]
        norm = w.sum()
        cov[0, 0] = max((w * dx * dx).sum() / norm / best, step ** 2 / 4)
        cov[1, 1] = max((w * dy * dy).sum() / norm / best, step ** 2 / 4)
        cov[0, 1] = cov[1, 0] = (w * dx * dy).sum() / norm / best
        kp = int(np.argmax(per_pos))
        wa = resp[:, kp]
        da = np.arctan2(np.sin(angles - pose[2]), np.cos(angles - pose[2]))
        sela = wa >= best - 0.1
        cov[2, 2] = max((wa[sela] * da[sela] ** 2).sum() / max(wa[sela].sum(), 1e-12) / best,
                        angle_resolution ** 2)
        return cov
