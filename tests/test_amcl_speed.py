"""AMCL's compiled resample loops (core/estimation/amcl/pf_kernels.py) against the numpy code
they replaced, kept here as the reference: the same integers and the same floats, bit for bit,
so the filter keeps the same particles for the same random draws."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from core.estimation.amcl.motion_model import DifferentialMotionModel, MotionNoise, angle_diff
from core.estimation.amcl.particle_filter import (ParticleFilter, bin_keys, cluster_labels,
                                                  cluster_statistics)
from core.estimation.amcl.pf_kernels import kld_stop, resample_limit_scalar

_NEIGHBOURS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
                        if (a, b, c) != (0, 0, 0)])


def _codes(keys, lo, span):
    k = keys - lo
    return (k[..., 0] * span[1] + k[..., 1]) * span[2] + k[..., 2]


def reference_labels(keys: np.ndarray, dense_limit: int = 2_000_000) -> np.ndarray:
    """The numpy/scipy labelling the kernel replaced (dense ndimage.label or a sparse graph)."""
    lo = keys.min(axis=0)
    span = keys.max(axis=0) - lo + 1
    if int(np.prod(span)) <= dense_limit:
        volume = np.zeros(tuple(span), dtype=bool)
        k = keys - lo
        volume[k[:, 0], k[:, 1], k[:, 2]] = True
        grid, _ = ndimage.label(volume, structure=np.ones((3, 3, 3), dtype=bool))
        comp = grid[k[:, 0], k[:, 1], k[:, 2]]
    else:
        lo1 = keys.min(axis=0) - 1
        span1 = keys.max(axis=0) - lo1 + 2
        codes = _codes(keys, lo1, span1)
        uniq, first, inverse = np.unique(codes, return_index=True, return_inverse=True)
        cells = keys[first]
        rows, cols = [], []
        for offset in _NEIGHBOURS:
            neighbour = _codes(cells + offset, lo1, span1)
            pos = np.minimum(np.searchsorted(uniq, neighbour), len(uniq) - 1)
            hit = uniq[pos] == neighbour
            rows.append(np.nonzero(hit)[0])
            cols.append(pos[hit])
        r, c = np.concatenate(rows), np.concatenate(cols)
        graph = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(len(uniq), len(uniq)))
        _, comp = connected_components(graph, directed=False)
        comp = comp[inverse.reshape(-1)]
    first = np.unique(comp, return_index=True)[1]
    renumber = np.empty(int(comp.max()) + 1, dtype=np.int64)
    renumber[comp[np.sort(first)]] = np.arange(len(first))
    return renumber[comp]


def reference_statistics(poses, weights, labels):
    n = int(labels.max()) + 1
    sums = lambda v: np.bincount(labels, weights=v, minlength=n)
    w = sums(weights)
    x, y, c, s = poses[:, 0], poses[:, 1], np.cos(poses[:, 2]), np.sin(poses[:, 2])
    mx, my, mc, ms = sums(weights * x), sums(weights * y), sums(weights * c), sums(weights * s)
    safe = np.where(w > 0, w, 1.0)
    means = np.stack([mx / safe, my / safe, np.arctan2(ms, mc)], axis=1)
    covs = np.zeros((n, 3, 3))
    covs[:, 0, 0] = sums(weights * x * x) / safe - means[:, 0] ** 2
    covs[:, 0, 1] = covs[:, 1, 0] = sums(weights * x * y) / safe - means[:, 0] * means[:, 1]
    covs[:, 1, 1] = sums(weights * y * y) / safe - means[:, 1] ** 2
    covs[:, 2, 2] = -2.0 * np.log(np.maximum(np.hypot(mc, ms) / safe, 1e-300))
    return np.bincount(labels, minlength=n), w, means, covs


def resample_limit(k, min_samples, max_samples, pop_err, pop_z) -> np.ndarray:
    """The numpy pf_resample_limit (for each k of an array) the compiled one replaced."""
    k = np.asarray(k, dtype=np.int64)
    km1 = np.maximum(k - 1, 1).astype(float)
    b = 2.0 / (9.0 * km1)
    x = 1.0 - b + np.sqrt(b) * pop_z
    n = np.ceil(km1 / (2.0 * pop_err) * x * x * x)
    n = np.clip(n, min_samples, max_samples).astype(np.int64)
    return np.where((k <= 1) | (k > max_samples), max_samples, n)


def reference_kld_stop(codes, mn, mx, err, z) -> int:
    first = np.zeros(len(codes), dtype=bool)
    first[np.unique(codes, return_index=True)[1]] = True
    k = np.cumsum(first)
    n = np.arange(1, len(codes) + 1)
    stop = np.nonzero(n > resample_limit(k, mn, mx, err, z))[0]
    return int(stop[0]) + 1 if stop.size else -1


def _pose_sets(rng):
    """Converged, multi-modal, spread over the lab and over a huge area (the sparse path)."""
    yield rng.normal([3.0, 2.0, 0.5], [0.1, 0.1, 0.05], (501, 3))
    yield np.concatenate([rng.normal([1.0, 1.0, 3.1], [0.3, 0.3, 0.1], (700, 3)),
                          rng.normal([7.0, 3.0, -3.1], [0.3, 0.3, 0.1], (700, 3))])
    yield np.column_stack([rng.uniform(0, 9, 3000), rng.uniform(0, 4.5, 3000),
                           rng.uniform(-np.pi, np.pi, 3000)])
    yield np.column_stack([rng.uniform(-5e3, 5e3, 2000), rng.uniform(-5e3, 5e3, 2000),
                           rng.uniform(-np.pi, np.pi, 2000)])
    yield np.array([[0.2, 0.3, 0.1]])
    yield rng.normal([0.0, 0.0, 0.0], [2.0, 0.2, 2.0], (1500, 3))  # θ beyond ±π: bins not wrapped


def test_cluster_labels_and_statistics_match_the_numpy_code_bit_for_bit():
    rng = np.random.default_rng(7)
    for poses in _pose_sets(rng):
        keys = bin_keys(poses)
        labels = cluster_labels(keys)
        np.testing.assert_array_equal(labels, reference_labels(keys))
        np.testing.assert_array_equal(labels, reference_labels(keys, dense_limit=0))  # sparse
        weights = rng.random(len(poses))
        weights /= weights.sum()
        for got, ref in zip(cluster_statistics(poses, weights, labels),
                            reference_statistics(poses, weights, labels)):
            assert got.dtype == ref.dtype
            assert got.tobytes() == ref.tobytes()


def test_cluster_labels_join_diagonal_bins_only_as_neighbours():
    keys = np.array([[0, 0, 0], [1, 1, 1], [3, 3, 3], [2, 2, 2], [9, 0, 0], [5, 5, 5]])
    # 0-1 touch diagonally, 3 links 1 and 2: one cluster; 9,0,0 and 5,5,5 stand alone
    assert cluster_labels(keys).tolist() == [0, 0, 0, 0, 1, 2]


@pytest.mark.parametrize("mn,mx,err,z", [(500, 2000, 0.05, 0.99), (100, 5000, 0.01, 2.3),
                                        (10, 300, 0.2, 0.5), (800, 600, 0.05, 0.99)])
def test_kld_stop_and_limit_match_the_numpy_code(mn, mx, err, z):
    ks = np.arange(0, mx + 20)
    assert [resample_limit_scalar(int(k), mn, mx, err, z) for k in ks] == \
        resample_limit(ks, mn, mx, err, z).tolist()
    rng = np.random.default_rng(3)
    for _ in range(300):
        spread = float(rng.choice([0.3, 3.0, 3000.0]))  # a few bins, many, a sparse spread
        n = int(rng.integers(1, 3000))
        keys = bin_keys(rng.normal([1.0, -2.0, 0.5], [spread, spread, 0.3 * spread], (n, 3)))
        lo = keys.min(axis=0)
        codes = _codes(keys, lo, keys.max(axis=0) - lo + 1)
        assert kld_stop(keys, mn, mx, err, z) == reference_kld_stop(codes, mn, mx, err, z)


def test_resample_keeps_pf_c_count_for_a_converged_set():
    rng = np.random.default_rng(11)
    pf = ParticleFilter(500, 2000, 0.001, 0.1, lambda n: np.zeros((n, 3)), rng)
    pf.init_gaussian(np.array([2.0, 1.0, 0.3]), np.diag([0.01, 0.01, 0.001]))
    pf.resample()
    assert pf.sample_count == 501  # the count exceeds the limit: min + 1, as pf.c


def reference_odometry_update(model, poses, pose, delta, rng):
    """The numpy DifferentialMotionModel.odometry_update the compiled steps replaced."""
    rot1, trans, rot2, _, _ = model.decompose(pose, delta)
    s_rot1, s_trans, s_rot2 = model.sigmas(pose, delta)
    e = rng.standard_normal((3, len(poses)))
    rot1_hat = angle_diff(rot1, s_rot1 * e[0])
    trans_hat = trans - s_trans * e[1]
    rot2_hat = angle_diff(rot2, s_rot2 * e[2])
    heading = poses[:, 2] + rot1_hat
    poses[:, 0] += trans_hat * np.cos(heading)
    poses[:, 1] += trans_hat * np.sin(heading)
    poses[:, 2] += rot1_hat + rot2_hat


@pytest.mark.parametrize("contiguous", [True, False])
def test_differential_odometry_update_matches_the_numpy_code_bit_for_bit(contiguous):
    model = DifferentialMotionModel(MotionNoise(0.2, 0.2, 0.2, 0.2, 0.2))
    steps = np.random.default_rng(2)
    for _ in range(200):
        n = int(steps.integers(1, 3000))
        start = steps.normal([3.0, 2.0, 0.0], [1.0, 1.0, 4.0], (n, 3))  # yaw not wrapped
        pose = steps.normal([2.0, 1.0, 0.0], [3.0, 3.0, 3.0])
        delta = steps.normal(0.0, float(steps.choice([0.001, 0.1, 2.0])), 3)  # tiny to large steps
        if steps.random() < 0.2:
            delta[:2] *= -1.0  # backwards
        ours = start.copy() if contiguous else np.asfortranarray(start)
        theirs = start.copy()
        seed = int(steps.integers(1 << 30))
        model.odometry_update(ours, pose, delta, np.random.default_rng(seed))
        reference_odometry_update(model, theirs, pose, delta, np.random.default_rng(seed))
        assert np.ascontiguousarray(ours).tobytes() == theirs.tobytes()
