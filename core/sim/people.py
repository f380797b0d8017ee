"""People walking set paths: dynamic obstacles the lidar sees and the robot can bump into."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from core.sim.p3dx import CAT_PERSON, CAT_ROBOT, COLLISION_PERSON

PERSON_RADIUS = 0.25  # m: a person's legs and hips at lidar height, as one disc


@dataclass
class WalkerState:
    x: float
    y: float
    yaw: float


class Walker:
    """A person walking a closed polyline at constant speed (a kinematic pymunk body)."""

    def __init__(self, space: pymunk.Space, name: str, waypoints: np.ndarray, speed: float,
                 radius: float = PERSON_RADIUS) -> None:
        if len(waypoints) < 2:
            raise ValueError(f"person {name!r}: a path needs at least 2 waypoints")
        if speed <= 0:
            raise ValueError(f"person {name!r}: speed must be > 0 m/s, got {speed}")
        self.name = name
        self.waypoints = np.asarray(waypoints, dtype=float)
        closed = np.vstack([self.waypoints, self.waypoints[:1]])
        self._lengths = np.hypot(*np.diff(closed, axis=0).T)
        self._cumulative = np.concatenate([[0.0], np.cumsum(self._lengths)])
        self.loop_length = float(self._cumulative[-1])
        self.speed = speed
        self.radius = radius
        self.distance = 0.0
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.shape = pymunk.Circle(self.body, radius)
        self.shape.collision_type = COLLISION_PERSON
        self.shape.filter = pymunk.ShapeFilter(categories=CAT_PERSON, mask=CAT_ROBOT)
        space.add(self.body, self.shape)
        self.body.position = tuple(self._point_at(0.0)[:2])

    def _point_at(self, distance: float) -> tuple[float, float, float]:
        d = distance % self.loop_length
        i = int(np.searchsorted(self._cumulative, d, side="right") - 1)
        i = min(i, len(self._lengths) - 1)
        a = self.waypoints[i]
        b = self.waypoints[(i + 1) % len(self.waypoints)]
        f = (d - self._cumulative[i]) / self._lengths[i] if self._lengths[i] > 0 else 0.0
        return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0])

    def before_step(self, dt: float) -> None:
        """Set the kinematic velocity that carries the person to its next point on the path."""
        self.distance += self.speed * dt
        x, y, _ = self._point_at(self.distance)
        px, py = self.body.position
        self.body.velocity = ((x - px) / dt, (y - py) / dt)

    def state(self) -> WalkerState:
        x, y = self.body.position
        _, _, yaw = self._point_at(self.distance)
        return WalkerState(float(x), float(y), yaw)
