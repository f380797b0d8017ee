"""People walking set paths: dynamic obstacles the lidar sees and the robot can bump into."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from core.sim.p3dx import CAT_PERSON, CAT_ROBOT, COLLISION_PERSON

PERSON_RADIUS = 0.25  # m: a person's legs and hips at lidar height, as one disc
# A person stops while the robot's centre is ahead of them and within this distance of their
# edge (the P3DX's far corner is 0.36 m from its centre, plus a step of personal space).
YIELD_DISTANCE = 0.9


@dataclass
class WalkerState:
    x: float
    y: float
    yaw: float


class Walker:
    """A person walking a closed polyline at constant speed (a kinematic pymunk body).

    Along each leg the velocity is constant, so it is set only when a leg begins; pymunk
    integrates the rest exactly.
    """

    def __init__(self, space: pymunk.Space, name: str, waypoints: np.ndarray, speed: float,
                 radius: float = PERSON_RADIUS) -> None:
        if len(waypoints) < 2:
            raise ValueError(f"person {name!r}: a path needs at least 2 waypoints")
        if speed <= 0:
            raise ValueError(f"person {name!r}: speed must be > 0 m/s, got {speed}")
        self.name = name
        self.waypoints = [(float(x), float(y)) for x, y in waypoints]
        self.speed = speed
        self.radius = radius
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.shape = pymunk.Circle(self.body, radius)
        self.shape.collision_type = COLLISION_PERSON
        self.shape.filter = pymunk.ShapeFilter(categories=CAT_PERSON, mask=CAT_ROBOT)
        space.add(self.body, self.shape)
        self._leg = -1
        self._leg_left = 0.0  # seconds until the current leg ends
        self._yaw = 0.0
        self._leg_velocity = (0.0, 0.0)
        self.waiting = False
        self.body.position = self.waypoints[0]

    def _start_leg(self, leg: int) -> None:
        n = len(self.waypoints)
        self._leg = leg % n
        (ax, ay), (bx, by) = self.waypoints[self._leg], self.waypoints[(self._leg + 1) % n]
        length = math.hypot(bx - ax, by - ay)
        self.body.position = (ax, ay)  # snap: no drift accumulates over laps
        self._yaw = math.atan2(by - ay, bx - ax)
        self._leg_left += length / self.speed
        scale = self.speed / length if length > 0 else 0.0
        self._leg_velocity = ((bx - ax) * scale, (by - ay) * scale)
        self.body.velocity = self._leg_velocity

    def before_step(self, dt: float, robot_xy: tuple[float, float] | None = None) -> None:
        """Walk on, starting the next leg when the current one ends within this step; stand
        still while the robot is close ahead (people yield rather than walk into a robot)."""
        if robot_xy is not None and self._robot_ahead(robot_xy):
            if not self.waiting:
                self.waiting = True
                self.body.velocity = (0.0, 0.0)
            return
        if self.waiting:
            self.waiting = False
            self.body.velocity = self._leg_velocity
        while self._leg_left < dt * 0.5:
            self._start_leg(self._leg + 1)
        self._leg_left -= dt

    def _robot_ahead(self, robot_xy: tuple[float, float]) -> bool:
        px, py = self.body.position
        dx, dy = robot_xy[0] - px, robot_xy[1] - py
        dist = math.hypot(dx, dy)
        if dist > self.radius + YIELD_DISTANCE:
            return False
        return dx * math.cos(self._yaw) + dy * math.sin(self._yaw) > 0.0

    def state(self) -> WalkerState:
        x, y = self.body.position
        return WalkerState(float(x), float(y), self._yaw)
