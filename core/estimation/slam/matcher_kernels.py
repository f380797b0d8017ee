"""Compiled inner loops of the correlative scan matcher (core.estimation.slam.scan_matcher).

Two kernels, one per lattice of candidate poses in ``ScanMatcher._correlate``, and the
correlation grid's smear (:func:`smear_points`, against scipy's distance transform); each returns
the same numbers as the numpy code next to it in scan_matcher (kept there as the oracle,
``use_kernels=False``; tests/test_slam_matcher_kernels.py compares both bit for bit):

* :func:`integer_responses`: shifts that are whole cells of the correlation grid (the coarse
  search): for every angle and shift the sum of the field under the scan's points that lie
  inside the grid. The field holds float32 values that are 0 or at least exp(-4.5) (the
  smear is cut at 3σ) and a scan has at most a few thousand points, so every partial sum is a
  multiple of 2^-30 below 2^13 and the float64 sum is exact: the order of the additions
  (here point by point, in numpy's BLAS some other) cannot change a bit.
* :func:`bilinear_responses`: shifts that fall between cell centres (the fine search): the
  bilinear field value at each shifted point, summed in numpy's pairwise order
  (core.nav.planner's ``_pairwise_sum``), since these products are not exact.

No threads (``parallel`` off), ``cache=True`` as the other kernels in core/.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from core.nav.planner import _pairwise_sum


@njit(cache=True)
def integer_responses(field: np.ndarray, base: np.ndarray, valid: np.ndarray,
                      shift: np.ndarray) -> np.ndarray:
    """``out[a, p] = Σ_n valid[a, n] · field[base[a, n] + shift[p]]`` in float64.

    ``field`` (float32, flat), ``base`` (K, N) int64 flat cells of the points at each angle,
    ``valid`` (K, N) bool, ``shift`` (P,) int64 flat offsets of the (dy, dx) shifts."""
    k, n = base.shape
    p = shift.shape[0]
    out = np.zeros((k, p))
    for a in range(k):
        row = out[a]
        for i in range(n):
            if not valid[a, i]:
                continue
            b = base[a, i]
            for j in range(p):
                row[j] += np.float64(field[b + shift[j]])
    return out


@njit(cache=True)
def bilinear_responses(field: np.ndarray, nx: int, ny: int, origin_x: float, origin_y: float,
                       cell: float, wx: np.ndarray, wy: np.ndarray, dx: np.ndarray,
                       dy: np.ndarray) -> np.ndarray:
    """``out[a, p] = Σ_n lookup(wx[a, n] + dx[p], wy[a, n] + dy[p])`` with
    CorrelationGrid.lookup's bilinear interpolation (0 off the grid), the sum in numpy's
    pairwise order. ``field`` float32 (ny·nx, flat), ``wx`` / ``wy`` (K, N), ``dx`` / ``dy``
    (P,)."""
    k, n = wx.shape
    p = dx.shape[0]
    out = np.zeros((k, p))
    values = np.empty(n)
    for a in range(k):
        for j in range(p):
            for i in range(n):
                u = (wx[a, i] + dx[j] - origin_x) / cell - 0.5
                v = (wy[a, i] + dy[j] - origin_y) / cell - 0.5
                fi, fj = math.floor(u), math.floor(v)
                fu, fv = u - fi, v - fj
                i0, j0 = int(fi), int(fj)
                if i0 >= 0 and i0 < nx - 1 and j0 >= 0 and j0 < ny - 1:
                    f = i0 + j0 * nx
                    values[i] = ((1 - fu) * (1 - fv) * np.float64(field[f])
                                 + fu * (1 - fv) * np.float64(field[f + 1])
                                 + (1 - fu) * fv * np.float64(field[f + nx])
                                 + fu * fv * np.float64(field[f + nx + 1]))
                else:
                    values[i] = 0.0
            out[a, j] = _pairwise_sum(values, 0, n)
    return out


@njit(cache=True)
def smear_points(ix: np.ndarray, iy: np.ndarray, nx: int, ny: int,
                 kernel: np.ndarray) -> np.ndarray:
    """Karto's ``CorrelationGrid::SmearPoint`` for every point: the (2R+1)² ``kernel``
    (float32, centred) stamped on the point's cell (``ix``, ``iy``), the maximum kept; each cell
    stamped once however many points fall in it. Returns the flat (ny·nx) float32 field: the
    numpy code's exp(-d²/2σ²) of the distance transform, cut where the kernel is 0."""
    field = np.zeros(ny * nx, dtype=np.float32)
    stamped = np.zeros(ny * nx, dtype=np.bool_)
    r = (kernel.shape[0] - 1) // 2
    for p in range(ix.shape[0]):
        cx, cy = ix[p], iy[p]
        c = cy * nx + cx
        if stamped[c]:
            continue
        stamped[c] = True
        for dj in range(-r, r + 1):
            row = cy + dj
            if row < 0 or row >= ny:
                continue
            for di in range(-r, r + 1):
                col = cx + di
                if col < 0 or col >= nx:
                    continue
                v = kernel[dj + r, di + r]
                f = row * nx + col
                if v > field[f]:
                    field[f] = v
    return field
