"""Compiled (numba) loops of the particle filter: the resample's KLD stop, the clusters'
labels and sums, and the differential motion model's per-particle arithmetic, each giving the
same bits as the numpy code it replaced (tests/test_amcl_speed.py keeps that code).

:func:`kld_stop` walks the candidates in draw order as pf_update_resample does, counting the
distinct kd-tree bins and stopping at the first n > pf_resample_limit(k); the numpy version
it replaces built the running count with ``np.unique`` and evaluated the limit for every
candidate. Only integer counting and the limit's scalar arithmetic (:func:`resample_limit_scalar`,
the one pf_resample_limit of the filter, also ``particle_filter.resample_limit``) happen here,
so the kept count is the same integer.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def resample_limit_scalar(k: int, min_samples: int, max_samples: int, pop_err: float,
                          pop_z: float) -> int:
    """pf_resample_limit(k): how many samples KLD sampling keeps for k occupied bins."""
    if k <= 1 or k > max_samples:
        return max_samples
    km1 = float(k - 1)
    b = 2.0 / (9.0 * km1)
    x = 1.0 - b + math.sqrt(b) * pop_z
    n = np.ceil(km1 / (2.0 * pop_err) * x * x * x)
    n = max(n, float(min_samples))  # np.clip's order: the minimum first, then the maximum
    n = min(n, float(max_samples))
    return int(n)


@njit(cache=True)
def _bounds(keys: np.ndarray) -> tuple:
    """The smallest and largest bin key on each axis of (n >= 1, 3) keys."""
    lo0, lo1, lo2 = keys[0, 0], keys[0, 1], keys[0, 2]
    hi0, hi1, hi2 = lo0, lo1, lo2
    for i in range(keys.shape[0]):
        lo0, hi0 = min(lo0, keys[i, 0]), max(hi0, keys[i, 0])
        lo1, hi1 = min(lo1, keys[i, 1]), max(hi1, keys[i, 1])
        lo2, hi2 = min(lo2, keys[i, 2]), max(hi2, keys[i, 2])
    return lo0, lo1, lo2, hi0, hi1, hi2


@njit(cache=True)
def kld_stop(keys: np.ndarray, min_samples: int, max_samples: int, pop_err: float,
             pop_z: float) -> int:
    """How many candidates (their bin keys (n, 3), in draw order) pf.c keeps: the first n
    with n > limit(distinct bins among the first n); -1 when none of them stops it."""
    n = keys.shape[0]
    if n == 0:
        return -1
    lo0, lo1, lo2, hi0, hi1, hi2 = _bounds(keys)
    s1, s2 = hi1 - lo1 + 1, hi2 - lo2 + 1
    size = (hi0 - lo0 + 1) * s1 * s2
    codes = np.empty(n, dtype=np.int64)
    for i in range(n):
        codes[i] = ((keys[i, 0] - lo0) * s1 + (keys[i, 1] - lo1)) * s2 + (keys[i, 2] - lo2)
    dense = size <= 8 * n + 4096  # bins marked in an array, else kept in a set
    marked = np.zeros(size if dense else 1, dtype=np.bool_)
    seen = {np.int64(0)}  # typed set of int64 (emptied below)
    seen.clear()
    k = 0
    limit = max_samples
    for i in range(n):
        c = codes[i]
        if dense:
            new = not marked[c]
            marked[c] = True
        else:
            new = c not in seen
            if new:
                seen.add(c)
        if new:
            k += 1
            limit = resample_limit_scalar(k, min_samples, max_samples, pop_err, pop_z)
        if i + 1 > limit:
            return i + 1
    return -1


@njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        parent[i], i = root, parent[i]
    return root


@njit(cache=True)
def cluster_labels_kernel(keys: np.ndarray) -> np.ndarray:
    """pf_kdtree_cluster on the samples' bin keys (n, 3): the connected components of the
    occupied bins (26-neighbourhood, θ not wrapped), numbered by the first sample of each."""
    n = keys.shape[0]
    labels = np.empty(n, dtype=np.int64)
    if n == 0:
        return labels
    lo0, lo1, lo2, hi0, hi1, hi2 = _bounds(keys)
    # codes with a margin of one bin on every side: a neighbour's code never wraps
    s1, s2 = hi1 - lo1 + 3, hi2 - lo2 + 3
    size = (hi0 - lo0 + 3) * s1 * s2
    codes = np.empty(n, dtype=np.int64)
    for i in range(n):
        codes[i] = ((keys[i, 0] - lo0 + 1) * s1 + (keys[i, 1] - lo1 + 1)) * s2 + (keys[i, 2] - lo2 + 1)
    uniq = np.unique(codes)  # the occupied bins, sorted
    cells = uniq.shape[0]
    cell = np.searchsorted(uniq, codes)
    dense = size <= 8 * n + 4096  # a compact set: bins found through a grid, else by bisection
    grid = np.full(size if dense else 1, -1, dtype=np.int64)
    if dense:
        for c in range(cells):
            grid[uniq[c]] = c
    parent = np.arange(cells)
    for c in range(cells):
        for a in range(-1, 2):
            for b in range(-1, 2):
                for d in range(-1, 2):
                    if a == 0 and b == 0 and d == 0:
                        continue
                    code = uniq[c] + (a * s1 + b) * s2 + d
                    if dense:
                        other = grid[code]
                    else:
                        other = np.searchsorted(uniq, code)
                        if other >= cells or uniq[other] != code:
                            other = -1
                    if other >= 0:
                        ra, rb = _find(parent, c), _find(parent, other)
                        if ra != rb:
                            parent[max(ra, rb)] = min(ra, rb)
    number = np.full(cells, -1, dtype=np.int64)
    count = 0
    for i in range(n):
        root = _find(parent, cell[i])
        if number[root] < 0:
            number[root] = count
            count += 1
        labels[i] = number[root]
    return labels


@njit(cache=True)
def cluster_sums(labels: np.ndarray, clusters: int, weights: np.ndarray, x: np.ndarray,
                 y: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Per cluster, in sample order (as np.bincount adds): count, Σw, Σwx, Σwy, Σw cos θ,
    Σw sin θ, Σwxx, Σwxy, Σwyy — rows of a (9, clusters) array."""
    out = np.zeros((9, clusters))
    for i in range(labels.shape[0]):
        k = labels[i]
        w = weights[i]
        wx, wy = w * x[i], w * y[i]
        out[0, k] += 1.0
        out[1, k] += w
        out[2, k] += wx
        out[3, k] += wy
        out[4, k] += w * c[i]
        out[5, k] += w * s[i]
        out[6, k] += wx * x[i]
        out[7, k] += wx * y[i]
        out[8, k] += wy * y[i]
    return out


@njit(cache=True)
def _angle_diff_wrapped(a: float, b: float) -> float:
    """angle_diff's arithmetic after both angles are normalised (atan2(sin, cos) outside)."""
    d1 = a - b
    d2 = 2 * math.pi - abs(d1)
    if d1 > 0:
        d2 = -d2
    return d1 if abs(d1) < abs(d2) else d2


@njit(cache=True)
def differential_steps(rot1: float, rot2: float, noise1: np.ndarray, noise2: np.ndarray,
                       trans: float, s_trans: float, e_trans: np.ndarray, yaw: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled steps of DifferentialMotionModel for every particle: (heading, trans_hat,
    rot1_hat + rot2_hat), from the normalised rot1, rot2 and noise samples. The arithmetic of
    motion_model.angle_diff on arrays, element by element (no transcendental function here:
    those stay numpy's, so the particles keep their bits)."""
    n = yaw.shape[0]
    heading = np.empty(n)
    trans_hat = np.empty(n)
    turn = np.empty(n)
    for i in range(n):
        r1 = _angle_diff_wrapped(rot1, noise1[i])
        r2 = _angle_diff_wrapped(rot2, noise2[i])
        heading[i] = yaw[i] + r1
        trans_hat[i] = trans - s_trans * e_trans[i]
        turn[i] = r1 + r2
    return heading, trans_hat, turn


@njit(cache=True)
def apply_steps(poses: np.ndarray, trans_hat: np.ndarray, cos_heading: np.ndarray,
                sin_heading: np.ndarray, turn: np.ndarray) -> None:
    """poses (n, 3) += (trans_hat·cos, trans_hat·sin, turn), in place."""
    for i in range(poses.shape[0]):
        poses[i, 0] += trans_hat[i] * cos_heading[i]
        poses[i, 1] += trans_hat[i] * sin_heading[i]
        poses[i, 2] += turn[i]
