"""The simulated world: pymunk physics for the P3DX, static obstacles and walking people."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pymunk

from core.sim.encoders import EncoderNoise, WheelEncoders
from core.sim.lidar import Lidar, LidarPreset, circle_segments, polygon_edges
from core.sim.p3dx import (CAT_ROBOT, CAT_WORLD, COLLISION_PERSON, COLLISION_ROBOT,
                           COLLISION_WORLD, P3DX, P3DXParams)
from core.sim.people import PERSON_RADIUS, Walker
from core.sim.world import convex_overlap


PEOPLE_LOOK_EVERY = 5  # physics steps between a person's looks at the robot (50 ms)


@dataclass
class PersonSpec:
    """A person walking a closed path (from the world description)."""

    name: str
    waypoints: list[tuple[float, float]]
    speed: float
    radius: float = PERSON_RADIUS


@dataclass
class CollisionCounter:
    """Contacts that began between the robot and the world or a person (the bumper's view)."""

    with_world: int = 0
    with_people: int = 0
    touching: int = 0
    front: bool = False
    rear: bool = False

    @property
    def total(self) -> int:
        return self.with_world + self.with_people


@dataclass
class SimConfig:
    polygons: list[np.ndarray]  # convex obstacles: what the robot hits and the lidar sees
    footprint: list[tuple[float, float]]
    drive: P3DXParams
    lidar: LidarPreset
    encoder_noise: EncoderNoise
    start: tuple[float, float, float]
    people: list[PersonSpec] = field(default_factory=list)


class Simulator:
    """Owns the pymunk space; steps physics and answers sensor queries. No clock of its own."""

    def __init__(self, config: SimConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.collision_slop = 0.002  # metres, not pixels (p3dx.md §4)
        self.space.iterations = 20
        for polygon in config.polygons:
            self._add_static(polygon)
        self.obstacles: list[tuple[pymunk.Poly, np.ndarray]] = []
        self.robot = P3DX(self.space, config.footprint, config.drive, *config.start)
        self.people = [Walker(self.space, p.name, np.array(p.waypoints), p.speed, p.radius)
                       for p in config.people]
        self.encoders = WheelEncoders(config.drive.wheel_radius, config.encoder_noise, rng)
        self.lidar = Lidar(config.lidar, rng)
        self.collisions = CollisionCounter()
        self._applied_wheel_speeds = (0.0, 0.0)
        self._steps = 0
        self._world_edges = polygon_edges(config.polygons)
        self._obstacle_edges: list[np.ndarray] = []
        self._segments: np.ndarray | None = self._world_edges
        self.space.on_collision(COLLISION_ROBOT, COLLISION_WORLD,
                                begin=self._on_begin, separate=self._on_separate, data={"kind": "world"})
        self.space.on_collision(COLLISION_ROBOT, COLLISION_PERSON,
                                begin=self._on_begin, separate=self._on_separate, data={"kind": "person"})

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: dict) -> None:
        if data["kind"] == "world":
            self.collisions.with_world += 1
        else:
            self.collisions.with_people += 1
        self.collisions.touching += 1
        for point in arbiter.contact_point_set.points:
            local = self.robot.body.world_to_local(point.point_a)
            if local.x >= 0:
                self.collisions.front = True
            else:
                self.collisions.rear = True

    def _on_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: dict) -> None:
        self.collisions.touching = max(0, self.collisions.touching - 1)
        if self.collisions.touching == 0:
            self.collisions.front = self.collisions.rear = False

    def _add_static(self, polygon: np.ndarray) -> pymunk.Poly:
        shape = pymunk.Poly(self.space.static_body, [tuple(p) for p in polygon])
        shape.friction = 0.6
        shape.collision_type = COLLISION_WORLD
        shape.filter = pymunk.ShapeFilter(categories=CAT_WORLD, mask=CAT_ROBOT)
        self.space.add(shape)
        return shape

    def add_obstacle(self, polygon: np.ndarray) -> int:
        """Drop a convex obstacle into the world (robot collides, lidar sees it); returns its id.
        Refused (ValueError) where it would land on the robot or a person."""
        polygon = np.asarray(polygon, dtype=float)
        robot = np.array([tuple(self.robot.body.local_to_world(v)) for v in self.robot.shape.get_vertices()])
        if convex_overlap(polygon, robot):
            x, y, _ = self.robot.pose()
            raise ValueError(f"the obstacle would land on the robot at ({x:.2f}, {y:.2f}); "
                             "drop it somewhere free")
        for person in self.people:
            px, py = person.body.position
            person_box = circle_segments(px, py, person.radius, 8)[:, :2]
            if convex_overlap(polygon, person_box):
                raise ValueError(f"the obstacle would land on {person.name} at ({px:.2f}, {py:.2f})")
        shape = self._add_static(polygon)
        self.obstacles.append((shape, polygon))
        # Only this box's edges: the (N, 4) array is joined once, when the lidar next asks, so
        # adding n boxes stays linear in n (rebuilding all edges per box made it quadratic).
        self._obstacle_edges.append(polygon_edges([polygon]))
        self._segments = None
        return len(self.obstacles) - 1

    def clear_obstacles(self) -> None:
        for shape, _ in self.obstacles:
            self.space.remove(shape)
        self.obstacles.clear()
        self._obstacle_edges.clear()
        self._segments = self._world_edges

    @property
    def static_segments(self) -> np.ndarray:
        """(N, 4) counter-clockwise edges of the world's polygons and the dropped obstacles."""
        if self._segments is None:
            self._segments = np.vstack([self._world_edges, *self._obstacle_edges])
        return self._segments

    def robot_blocked_at(self, x: float, y: float, yaw: float) -> str | None:
        """What the robot's footprint would overlap at (x, y, yaw): "a person (NAME)", "a wall
        or an obstacle", or None where the pose is free. Nothing moves: static shapes answer a
        pymunk shape query, people (whose cached boxes lag a step) their current circle."""
        c, s = np.cos(yaw), np.sin(yaw)
        local = np.array([tuple(v) for v in self.robot.shape.get_vertices()])
        footprint = local @ np.array([[c, s], [-s, c]]) + (x, y)
        for person in self.people:
            px, py = person.body.position
            if convex_overlap(footprint, circle_segments(px, py, person.radius, 8)[:, :2]):
                return f"a person ({person.name})"
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (x, y)
        body.angle = yaw
        probe = pymunk.Poly(body, [tuple(v) for v in local])
        probe.filter = pymunk.ShapeFilter(categories=CAT_ROBOT, mask=CAT_WORLD)
        for hit in self.space.shape_query(probe):
            if hit.contact_point_set.points:
                return "a wall or an obstacle"
        return None

    def step(self, now_ns: int, dt: float) -> None:
        """Advance physics by ``dt`` seconds (motors, people, contacts) and count wheel travel."""
        # Chipmunk integrates positions with the velocity the previous step's velocity_func set,
        # so the motion of this step is the previous tick's wheel speeds: count those.
        left, right = self._applied_wheel_speeds
        self.encoders.advance(left * dt, right * dt, dt)
        self.robot.before_step(now_ns, dt)
        self._steps += 1
        if self._steps % PEOPLE_LOOK_EVERY:
            for person in self.people:
                person.before_step(dt)
        else:
            robot_xy = tuple(self.robot.body.position)
            for person in self.people:
                person.before_step(dt, robot_xy, dt * PEOPLE_LOOK_EVERY)
        self.space.step(dt)
        self._applied_wheel_speeds = self.robot.wheel_speeds()

    def lidar_segments(self) -> np.ndarray:
        """Everything the lidar sees now: static edges plus the people, all counter-clockwise."""
        if not self.people:
            return self.static_segments
        people = [circle_segments(*p.body.position, p.radius) for p in self.people]
        return np.vstack([self.static_segments, *people])

    def scan_from(self, x: float, y: float, yaw: float) -> np.ndarray:
        return self.lidar.scan(self.lidar_segments(), x, y, yaw, oriented=True)
