"""nav2_amcl's particle filter (``pf.c``, ``pf_kdtree.c``), vectorised over the sample set.

* ``init_gaussian`` / ``init_model``: max_samples particles from a Gaussian (pf_init) or from
  the uniform free-space generator (pf_init_model); weights 1/n; w_slow = w_fast = 0.
* ``update_sensor``: weights *= the laser model's factor; w_avg = mean of the unnormalised
  weights; w_slow += α_slow(w_avg − w_slow), w_fast += α_fast(w_avg − w_fast), each set to
  w_avg when it is 0; then normalise (a zero total gives uniform weights).
* ``resample``: a naive inverse-CDF multinomial draw (not low-variance); with probability
  max(0, 1 − w_fast/w_slow) a sample is a random free-space pose instead, and if that
  probability was > 0 both averages are reset to 0. KLD-adaptive: samples go into a histogram
  of 0.5 m × 0.5 m × 10° bins, and drawing stops once the count **exceeds** n(k) for k non-empty
  bins, n = ceil((k−1)/(2ε)·(1 − 2/(9(k−1)) + √(2/(9(k−1)))·z)³) clamped to [min, max], k ≤ 1
  → max, with **pf_z used directly as z** (not the normal quantile). So a converged set
  usually holds min + 1 particles (501, not 500).
* clusters are the connected components of the occupied bins (26-neighbourhood, θ bins not
  wrapped, as the kd-tree); each has weight, mean (yaw = atan2(Σw sin, Σw cos)) and
  covariance (xy block, and −2 ln R̄ for yaw); the set has the same statistics overall.
* converged: every particle within 0.5 m (per axis) of the unweighted mean.

The sequential loops of pf.c become array operations where numpy can do them (the draws, the
sensor weights, the set's statistics) and compiled loops (:mod:`.pf_kernels`) where they are
sequential: the KLD stop over the candidates in draw order, the bins' connected components
(union-find) and the per-cluster sums in sample order (what np.bincount adds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from core.estimation.amcl.pf_kernels import cluster_labels_kernel, cluster_sums, kld_stop
from core.estimation.amcl.pf_kernels import resample_limit_scalar as resample_limit

KD_BIN_SIZE = (0.5, 0.5, math.radians(10.0))
DIST_THRESHOLD = 0.5  # pf->dist_threshold (convergence)

RandomPoseFn = Callable[[int], np.ndarray]  # n → (n, 3) poses

@dataclass
class Cluster:
    """pf_cluster_t's statistics: a hypothesis."""

    count: int
    weight: float
    mean: np.ndarray  # x, y, yaw
    cov: np.ndarray  # 3 × 3


@dataclass
class SetStats:
    mean: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cov: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

_FIRST_BATCH = 1024  # candidates drawn at once by resample() before it draws more

def bin_keys(poses: np.ndarray) -> np.ndarray:
    """The kd-tree key (floor of x/0.5, y/0.5, θ/10°) of each pose, (n, 3) int64."""
    return np.floor(poses / np.asarray(KD_BIN_SIZE)).astype(np.int64)


def cluster_labels(keys: np.ndarray) -> np.ndarray:
    """The cluster of each sample: connected components of its occupied bins (26-neighbourhood),
    numbered by the first sample of each (pf_kdtree_cluster); a compiled union-find over the
    occupied bins (:func:`.pf_kernels.cluster_labels_kernel`)."""
    return cluster_labels_kernel(np.ascontiguousarray(keys, dtype=np.int64))


def weighted_stats(poses: np.ndarray, weights: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(Σw, mean, cov) as pf_cluster_stats computes them.

    Elementwise products and sums, not BLAS dot / matmul: OpenBLAS runs those on its thread
    pool for large sets, and its threads spin on a loaded machine (a 20000-particle set took
    20 ms instead of 1 ms of CPU); the core runs no threads."""
    x, y = poses[:, 0], poses[:, 1]
    w = weights.sum()
    wx, wy = weights * x, weights * y
    m = np.array([wx.sum(), wy.sum(), (weights * np.cos(poses[:, 2])).sum(),
                  (weights * np.sin(poses[:, 2])).sum()])
    mean = np.array([m[0] / w, m[1] / w, math.atan2(m[3], m[2])])
    cov = np.zeros((3, 3))
    cov[0, 0] = (wx * x).sum() / w - mean[0] * mean[0]
    cov[0, 1] = cov[1, 0] = (wx * y).sum() / w - mean[0] * mean[1]
    cov[1, 1] = (wy * y).sum() / w - mean[1] * mean[1]
    cov[2, 2] = -2.0 * math.log(max(math.hypot(m[2], m[3]) / w, 1e-300))
    return float(w), mean, cov


def cluster_statistics(poses: np.ndarray, weights: np.ndarray, labels: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per cluster: counts, weights, means (c, 3) and covariances (c, 3, 3), as
    pf_cluster_stats (weighted, yaw by circular mean and −2 ln R̄)."""
    n = int(labels.max()) + 1
    x, y = np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1])
    sums = cluster_sums(np.ascontiguousarray(labels, dtype=np.int64), n,
                        np.ascontiguousarray(weights, dtype=float), x, y,
                        np.cos(poses[:, 2]), np.sin(poses[:, 2]))  # in sample order, as bincount
    count, w, mx, my, mc, ms, mxx, mxy, myy = sums
    safe = np.where(w > 0, w, 1.0)
    means = np.stack([mx / safe, my / safe, np.arctan2(ms, mc)], axis=1)
    covs = np.zeros((n, 3, 3))
    covs[:, 0, 0] = mxx / safe - means[:, 0] ** 2
    covs[:, 0, 1] = covs[:, 1, 0] = mxy / safe - means[:, 0] * means[:, 1]
    covs[:, 1, 1] = myy / safe - means[:, 1] ** 2
    covs[:, 2, 2] = -2.0 * np.log(np.maximum(np.hypot(mc, ms) / safe, 1e-300))
    return count.astype(np.int64), w, means, covs


class ParticleFilter:
    """pf_t: one current sample set (poses (n, 3), weights (n,)) and its statistics."""

    def __init__(self, min_samples: int, max_samples: int, alpha_slow: float, alpha_fast: float,
                 random_pose_fn: RandomPoseFn, rng: np.random.Generator, pop_err: float = 0.05,
                 pop_z: float = 0.99) -> None:
        self.min_samples, self.max_samples = int(min_samples), int(max_samples)
        self.alpha_slow, self.alpha_fast = float(alpha_slow), float(alpha_fast)
        self.pop_err, self.pop_z = float(pop_err), float(pop_z)
        self.random_pose_fn = random_pose_fn
        self.rng = rng
        self.w_slow = self.w_fast = 0.0
        self.poses = np.zeros((self.max_samples, 3))
        self.weights = np.full(self.max_samples, 1.0 / self.max_samples)
        self.stats = SetStats()
        self.converged = False
        self.last_injected = 0  # random samples in the last resample
        self._set_statistics()

    # --- initialisation --------------------------------------------------------------------

    def init_gaussian(self, mean: np.ndarray, cov: np.ndarray) -> None:
        """pf_init: max_samples from N(mean, cov) (eigen-decomposed as pf_pdf_gaussian)."""
        cov = np.asarray(cov, dtype=float)
        values, vectors = np.linalg.eigh((cov + cov.T) / 2.0)
        std = np.sqrt(np.maximum(values, 0.0))
        e = self.rng.standard_normal((self.max_samples, 3)) * std
        # e @ vectorsᵀ column by column (elementwise: no BLAS thread pool, see weighted_stats)
        offsets = (e[:, :, None] * vectors.T[None, :, :]).sum(axis=1)
        self.poses = np.asarray(mean, dtype=float)[None, :] + offsets
        self._reset_set()

    def init_model(self) -> None:
        """pf_init_model: max_samples from the random pose generator (global localization)."""
        self.poses = np.array(self.random_pose_fn(self.max_samples), dtype=float)
        self._reset_set()

    def _reset_set(self) -> None:
        n = len(self.poses)
        self.weights = np.full(n, 1.0 / n)
        self.w_slow = self.w_fast = 0.0
        self._set_statistics()
        self.converged = False

    # --- updates ---------------------------------------------------------------------------

    def update_sensor(self, factors: np.ndarray) -> float:
        """pf_update_sensor: multiply the weights by ``factors``; returns the total weight."""
        self.weights = self.weights * factors
        total = float(self.weights.sum())
        if total > 0.0 and math.isfinite(total):
            w_avg = total / len(self.weights)
            self.w_slow = w_avg if self.w_slow == 0.0 else self.w_slow + self.alpha_slow * (w_avg - self.w_slow)
            self.w_fast = w_avg if self.w_fast == 0.0 else self.w_fast + self.alpha_fast * (w_avg - self.w_fast)
            self.weights /= total
        else:
            self.weights = np.full(len(self.weights), 1.0 / len(self.weights))
        return total

    def injection_probability(self) -> float:
        """max(0, 1 − w_fast / w_slow): the chance that a resampled particle is random."""
        if self.w_slow <= 0.0:
            return 0.0  # 1 − 0/0 is NaN in pf.c, and NaN never beats drand48()
        return max(0.0, 1.0 - self.w_fast / self.w_slow)

    def resample(self) -> None:
        """pf_update_resample: multinomial draws with random injection, KLD-limited.

        pf.c draws one candidate at a time until n > limit(bins so far) or max_samples. The
        same sequence is drawn here in growing batches (the first about twice the current set,
        then doubling): the stop depends only on the draws before it, so extending the batch
        until it holds the stop gives pf.c's result, without drawing max_samples candidates
        when the converged filter keeps a few hundred."""
        w_diff = self.injection_probability()
        m = self.max_samples
        cdf = np.concatenate([[0.0], np.cumsum(self.weights)])
        batch = min(m, max(2 * len(self.poses), 2 * self.min_samples, _FIRST_BATCH))
        candidates, inject = self._draw(batch, cdf, w_diff)
        while True:
            count = self._kld_stop(bin_keys(candidates))
            if count is not None or len(candidates) >= m:
                break
            more, more_inject = self._draw(min(m - len(candidates), len(candidates)), cdf, w_diff)
            candidates = np.concatenate([candidates, more])
            inject = np.concatenate([inject, more_inject])
        count = len(candidates) if count is None else count
        self.poses = candidates[:count].copy()
        self.last_injected = int(inject[:count].sum())
        self.weights = np.full(count, 1.0 / count)
        if w_diff > 0.0:
            self.w_slow = self.w_fast = 0.0
        self._set_statistics()

    def _draw(self, n: int, cdf: np.ndarray, w_diff: float) -> tuple[np.ndarray, np.ndarray]:
        """n candidates: a particle drawn by weight, or (with probability w_diff) a random pose;
        and which were random."""
        picks = np.searchsorted(cdf, self.rng.random(n), side="right") - 1
        candidates = self.poses[np.clip(picks, 0, len(self.poses) - 1)]
        inject = self.rng.random(n) < w_diff
        if inject.any():
            candidates[inject] = self.random_pose_fn(int(inject.sum()))
        return candidates, inject

    def _kld_stop(self, keys: np.ndarray) -> int | None:
        """How many of the candidates pf.c keeps: the first n with n > limit(bins so far);
        None when no n among these candidates stops it."""
        stop = kld_stop(np.ascontiguousarray(keys, dtype=np.int64), self.min_samples,
                        self.max_samples, self.pop_err, self.pop_z)
        return int(stop) if stop > 0 else None

    def limit(self, k: int) -> int:
        """pf_resample_limit(k)."""
        return resample_limit(int(k), self.min_samples, self.max_samples, self.pop_err,
                              self.pop_z)

    # --- statistics ------------------------------------------------------------------------

    def _set_statistics(self) -> None:
        """pf_cluster_stats + pf_update_converged."""
        labels = cluster_labels(bin_keys(self.poses))
        self._cluster_arrays = cluster_statistics(self.poses, self.weights, labels)
        self._clusters: list[Cluster] | None = None
        _, mean, cov = weighted_stats(self.poses, self.weights)
        self.stats = SetStats(mean, cov)
        centre = self.poses[:, :2].mean(axis=0)
        self.converged = bool((np.abs(self.poses[:, :2] - centre) <= DIST_THRESHOLD).all())

    @property
    def clusters(self) -> list[Cluster]:
        """The hypotheses, numbered as pf_kdtree_cluster numbers them."""
        if self._clusters is None:
            counts, weights, means, covs = self._cluster_arrays
            self._clusters = [Cluster(int(counts[c]), float(weights[c]), means[c], covs[c])
                              for c in range(len(counts))]
        return self._clusters

    @property
    def cluster_count(self) -> int:
        return len(self._cluster_arrays[0])

    def best_cluster(self) -> Cluster | None:
        """getMaxWeightHyp: the first cluster with the highest weight (None if all are 0)."""
        counts, weights, means, covs = self._cluster_arrays
        if not len(weights) or weights.max() <= 0.0:
            return None
        c = int(np.argmax(weights))  # the first maximum, as the `>` loop of nav2
        return Cluster(int(counts[c]), float(weights[c]), means[c], covs[c])

    def effective_sample_size(self) -> float:
        """1 / Σw² of the normalised weights (not in nav2; for the plots)."""
        return float(1.0 / np.sum(self.weights ** 2))

    @property
    def sample_count(self) -> int:
        return len(self.poses)
