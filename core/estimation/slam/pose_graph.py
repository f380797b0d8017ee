"""slam_toolbox's pose graph: one vertex per processed scan, edges from scan matching
(sequential links) and loop closures, optimised with GTSAM (slam_toolbox uses Ceres through its
solver plugin; GTSAM's Levenberg-Marquardt on Pose2 between-factors solves the same
least-squares problem).

An edge holds the measured pose of its target vertex in its source vertex's frame and the
3x3 covariance of that measurement in the source frame. The first vertex is held by a tight
prior (Karto fixes the first node)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gtsam
import numpy as np

SEQUENTIAL, LOOP_CLOSURE, NEAR_CHAIN = 0, 1, 2  # NEAR_CHAIN: Karto's LinkNearChains


def weighted_mean(means: list[np.ndarray], covariances: list[np.ndarray]) -> np.ndarray:
    """Karto's ComputeWeightedMean: positions weighted by (Σ C⁻¹)⁻¹ · Cᵢ⁻¹ (the heading
    term of the product included, as Karto multiplies the whole pose), the heading the
    circular mean of the headings."""
    inverses = [np.linalg.inv(np.asarray(c, dtype=float) + np.eye(3) * 1e-12) for c in covariances]
    of_sum = np.linalg.inv(sum(inverses))
    acc = np.zeros(3)
    for m, inv in zip(means, inverses):
        acc += of_sum @ inv @ np.asarray(m, dtype=float)
    yaw = math.atan2(float(np.mean([math.sin(m[2]) for m in means])),
                     float(np.mean([math.cos(m[2]) for m in means])))
    return np.array([acc[0], acc[1], yaw])
PRIOR_SIGMAS = np.array([1e-4, 1e-4, 1e-5])


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose ``b`` in the frame of pose ``a`` (both x, y, yaw)."""
    c, s = np.cos(a[2]), np.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, _wrap(b[2] - a[2])])


def compose(a: np.ndarray, d: np.ndarray) -> np.ndarray:
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([a[0] + c * d[0] - s * d[1], a[1] + s * d[0] + c * d[1], _wrap(a[2] + d[2])])


def rotate_covariance(cov: np.ndarray, yaw: float) -> np.ndarray:
    """A world-frame covariance expressed in a frame turned by ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return r @ cov @ r.T


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


@dataclass
class Edge:
    source: int
    target: int
    kind: int  # SEQUENTIAL, LOOP_CLOSURE or NEAR_CHAIN
    measurement: np.ndarray  # target in source's frame
    covariance: np.ndarray  # in source's frame


@dataclass
class PoseGraph:
    """Vertices (corrected poses, (N, 3)) and edges."""

    poses: list[np.ndarray] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)

    def add_vertex(self, pose: np.ndarray) -> int:
        self.poses.append(np.asarray(pose, dtype=float).copy())
        return len(self.poses) - 1

    def add_edge(self, source: int, target: int, kind: int, measurement: np.ndarray,
                 covariance: np.ndarray) -> Edge:
        cov = np.asarray(covariance, dtype=float).copy()
        cov = 0.5 * (cov + cov.T) + np.eye(3) * 1e-9
        edge = Edge(source, target, kind, np.asarray(measurement, dtype=float).copy(), cov)
        self.edges.append(edge)
        return edge

    def neighbours(self, index: int) -> list[int]:
        return ([e.target for e in self.edges if e.source == index]
                + [e.source for e in self.edges if e.target == index])

    def optimize(self, max_iterations: int = 100) -> float:
        """Levenberg-Marquardt over every vertex; returns the final error. The poses change
        in place."""
        if len(self.poses) < 2:
            return 0.0
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*self.poses[0]),
                                         gtsam.noiseModel.Diagonal.Sigmas(PRIOR_SIGMAS)))
        for e in self.edges:
            noise = gtsam.noiseModel.Gaussian.Covariance(e.covariance)
            graph.add(gtsam.BetweenFactorPose2(e.source, e.target, gtsam.Pose2(*e.measurement),
                                               noise))
        for i, p in enumerate(self.poses):
            values.insert(i, gtsam.Pose2(*p))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        result = gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()
        for i in range(len(self.poses)):
            p = result.atPose2(i)
            self.poses[i] = np.array([p.x(), p.y(), p.theta()])
        return float(graph.error(result))
