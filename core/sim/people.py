"""People walking set paths: dynamic obstacles the lidar sees and the robot can bump into."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from core.sim.p3dx import CAT_PERSON, CAT_ROBOT, COLLISION_PERSON

PERSON_RADIUS = 0.25  # m: a person's legs and hips at lidar height, as one disc
PERSON_HEIGHT = 1.7   # m: how tall a person is drawn (the /people_markers cylinders)
# A person stops while the robot's centre is ahead of them and within this distance of their
# edge (the P3DX's far corner is 0.36 m from its centre, plus a step of personal space).
YIELD_DISTANCE = 0.9
PATIENCE = 3.0  # s a person waits for the robot before turning round


@dataclass
class WalkerState:
    x: float
    y: float
    yaw: float


class Walker:
    """A person walking a closed polyline at constant speed (a kinematic pymunk body).

    Along each leg the velocity is constant, so it is set only when a leg begins; pymunk
    integrates the rest exactly. A person stops while the robot is close ahead; after
    ``PATIENCE`` seconds of waiting they turn round and walk their loop the other way, as
    people do when a robot blocks a narrow passage (this also breaks robot–person deadlocks).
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
        self.body.position = self.waypoints[0]
        self.direction = 1  # +1: waypoints in order, -1: the loop walked backwards
        self.waiting = False
        self.waited = 0.0
        self._stood = self.waypoints[0]
        self._target = 0
        self._leg_left = 0.0  # seconds until the current target is reached
        self._velocity = (0.0, 0.0)
        self._yaw = 0.0
        self._head_for(1)

    def _head_for(self, target: int) -> None:
        """Walk from where the person stands to waypoint ``target``."""
        self._target = target % len(self.waypoints)
        px, py = self.body.position
        bx, by = self.waypoints[self._target]
        length = math.hypot(bx - px, by - py)
        self._leg_left = length / self.speed
        if length > 1e-9:
            self._yaw = math.atan2(by - py, bx - px)
            scale = self.speed / length
            self._velocity = ((bx - px) * scale, (by - py) * scale)
        else:
            self._velocity = (0.0, 0.0)
        self.body.velocity = self._velocity

    def before_step(self, dt: float, robot_xy: tuple[float, float] | None = None,
                    since_look: float | None = None) -> None:
        """Walk on, turning at each waypoint; wait while the robot is close ahead.

        ``robot_xy`` is given when the person looks up (every ``since_look`` seconds, about a
        human reaction time); between looks they keep doing what they decided."""
        if robot_xy is None:
            if self.waiting:
                return
        elif self._robot_ahead(robot_xy):
            if not self.waiting:
                self._stood = self._position()
                self.waiting, self.waited = True, 0.0
                self.body.velocity = (0.0, 0.0)
            self.waited += dt if since_look is None else since_look
            if self.waited < PATIENCE:
                return
            self.direction = -self.direction  # give up and go the other way round
            self.waiting = False
            self._head_for(self._target + self.direction)
            self.waited = 0.0
            if self._robot_ahead(robot_xy):
                self._stood = self._position()
                self.waiting = True
                self.body.velocity = (0.0, 0.0)
                return
        if self.waiting:
            self.waiting = False
            self.body.velocity = self._velocity
        while self._leg_left < dt * 0.5:
            self.body.position = self.waypoints[self._target]  # snap: no drift over laps
            self._head_for(self._target + self.direction)
        self._leg_left -= dt

    def _position(self) -> tuple[float, float]:
        """Where the person is, from the leg being walked (no pymunk call: hot path)."""
        if self.waiting:
            return self._stood
        tx, ty = self.waypoints[self._target]
        vx, vy = self._velocity
        return tx - vx * self._leg_left, ty - vy * self._leg_left

    def _robot_ahead(self, robot_xy: tuple[float, float]) -> bool:
        px, py = self._position()
        dx, dy = robot_xy[0] - px, robot_xy[1] - py
        reach = self.radius + YIELD_DISTANCE
        if dx * dx + dy * dy > reach * reach:
            return False
        return dx * math.cos(self._yaw) + dy * math.sin(self._yaw) > 0.0

    def state(self) -> WalkerState:
        x, y = self.body.position
        return WalkerState(float(x), float(y), self._yaw)
