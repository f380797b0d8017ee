"""nav2_msgs/ParticleCloud with its particles held in numpy arrays (core.messages has the
plain nav2_msgs/Particle and ParticleCloud; this cloud is one of those).

A cloud of 2000 particles published ten times a second would cost more to build as 2000
``Pose`` dataclasses than the filter update itself, so ``ParticleCloud.particles`` is a
read-only sequence backed by numpy arrays: ``msg.particles[i].pose.position.x`` and
``msg.particles[i].weight`` read as in ROS 2 (each item is built on access), and viewers take the
arrays at once with :meth:`ParticleCloud.poses_array` / :meth:`ParticleCloud.weights_array`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from core import messages
from core.messages import Header, Particle, Point, Pose, Quaternion


class ParticleArray(Sequence):
    """``particles`` of a ParticleCloud: (n, 3) poses (x, y, yaw) and (n,) weights, copied."""

    def __init__(self, poses: np.ndarray | None = None, weights: np.ndarray | None = None) -> None:
        self._poses = np.zeros((0, 3)) if poses is None else np.array(poses, dtype=float)
        self._weights = (np.zeros(len(self._poses)) if weights is None
                         else np.array(weights, dtype=float))
        if self._poses.ndim != 2 or self._poses.shape[1] != 3 or len(self._weights) != len(self._poses):
            raise ValueError(f"particles: expected (n, 3) poses and n weights, got "
                             f"{self._poses.shape} and {self._weights.shape}")

    def __len__(self) -> int:
        return len(self._poses)

    def __getitem__(self, index):  # type: ignore[override]
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        x, y, yaw = self._poses[index]
        return Particle(Pose(Point(float(x), float(y), 0.0), Quaternion.from_yaw(float(yaw))),
                        float(self._weights[index]))

    def __iter__(self) -> Iterator[Particle]:
        return (self[i] for i in range(len(self)))


@dataclass
class ParticleCloud(messages.ParticleCloud):
    """nav2_msgs/ParticleCloud: the particle set in ``header.frame_id`` (the global frame);
    ``particles`` is a :class:`ParticleArray` (a read-only sequence of core.messages.Particle)."""

    header: Header = field(default_factory=Header)
    particles: ParticleArray = field(default_factory=ParticleArray)  # type: ignore[assignment]

    def poses_array(self) -> np.ndarray:
        """(n, 3) x, y, yaw of every particle (a copy)."""
        return self.particles._poses.copy()

    def weights_array(self) -> np.ndarray:
        """(n,) weights (a copy)."""
        return self.particles._weights.copy()
