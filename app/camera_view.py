"""Where the 3D view looks from: the start view (the robot in sight, over the south wall), a
top view, and following the robot (a chase camera behind it, or from above).

The buttons set every connected page's camera (``client.camera``); while following, the loop's
refresh moves the cameras with the robot (only when the robot moved, at most 10 times a second).
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np
import viser

from core.geometry import Pose2D
from core.session import Session

Vec3 = tuple[float, float, float]
UP: Vec3 = (0.0, 0.0, 1.0)
START_AHEAD = (0.8, 1.0)    # m: the start view looks at this point past the robot (x, y)
START_OFFSET = (0.0, -2.6, 5.2)  # m: the camera from that point: steep over the south wall
CHASE_BACK, CHASE_UP, CHASE_AHEAD = 2.6, 1.9, 0.9   # m
FOLLOW_TOP_HEIGHT = 6.0     # m
TOP_MARGIN = 1.15           # the top view's height: this × the world's larger side
FOLLOW_EVERY = 2            # refreshes between camera moves while following (~10 Hz)
VIEWS = ("Reset view", "Top view", "Follow: chase", "Follow: top")


def start_view(robot: Pose2D) -> tuple[Vec3, Vec3]:
    """(position, look_at) of the start view for a robot at ``robot``."""
    look = (robot.x + START_AHEAD[0], robot.y + START_AHEAD[1], 0.0)
    return (tuple(a + b for a, b in zip(look, START_OFFSET)), look)


def top_view(bounds: tuple[float, float, float, float]) -> tuple[Vec3, Vec3]:
    """Straight down on the middle of the world, all of it in sight (north up)."""
    x0, y0, x1, y1 = bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    height = TOP_MARGIN * max(x1 - x0, y1 - y0)
    return (cx, cy - 0.01 * height, height), (cx, cy, 0.0)  # a hair south: "up" stays +y


def follow_view(robot: Pose2D, mode: str) -> tuple[Vec3, Vec3]:
    """``mode`` "chase": behind the robot, looking where it heads; "top": above it."""
    if mode == "top":
        return (robot.x, robot.y - 0.01, FOLLOW_TOP_HEIGHT), (robot.x, robot.y, 0.0)
    c, s = math.cos(robot.yaw), math.sin(robot.yaw)
    return ((robot.x - CHASE_BACK * c, robot.y - CHASE_BACK * s, CHASE_UP),
            (robot.x + CHASE_AHEAD * c, robot.y + CHASE_AHEAD * s, 0.2))


class CameraControls:
    """The view buttons above the tabs; ``refresh`` (loop thread) moves followed cameras."""

    def __init__(self, gui: viser.GuiApi, server: viser.ViserServer, session: Session) -> None:
        self.server = server
        self.follow: str | None = None   # None, "chase" or "top"
        self._robot = session.ground_truth_pose()
        self._bounds = session.world.bounds
        self._last: tuple | None = None
        self._count = 0
        position, look = start_view(self._robot)
        server.initial_camera.position, server.initial_camera.look_at = position, look
        server.initial_camera.up = UP
        self.buttons = gui.add_button_group("View", VIEWS)
        self.buttons.on_click(lambda _: self.choose(self.buttons.value))
        self.note = gui.add_markdown("")

    def choose(self, view: str) -> None:
        """What a click on one of :data:`VIEWS` does."""
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; one of {VIEWS}")
        if view.startswith("Follow"):
            self.follow = view.split(": ")[1]
            self._last = None
            self.note.content = (f"<small>Following the robot ({self.follow}); "
                                 "Reset view or Top view stops.</small>")
            self._apply(*follow_view(self._robot, self.follow))
            return
        self.follow = None
        self.note.content = ""
        self._apply(*(start_view(self._robot) if view == "Reset view" else top_view(self._bounds)))

    def _apply(self, position: Vec3, look_at: Vec3,
               clients: Iterable[viser.ClientHandle] | None = None) -> None:
        for client in (clients if clients is not None else self.server.get_clients().values()):
            with client.atomic():
                client.camera.up_direction = UP
                client.camera.position = position  # viser moves look_at with the position:
                client.camera.look_at = look_at    # so look_at goes last

    def refresh(self, robot: Pose2D) -> None:
        """The robot is at ``robot`` (map frame, as drawn): move followed cameras."""
        self._robot = robot
        self._count += 1
        if self.follow is None or self._count % FOLLOW_EVERY:
            return
        key = (round(robot.x, 2), round(robot.y, 2), round(robot.yaw, 2), self.follow,
               len(self.server.get_clients()))
        if key == self._last:
            return
        self._last = key
        self._apply(*follow_view(robot, self.follow))

    @staticmethod
    def camera_of(client: viser.ClientHandle) -> tuple[np.ndarray, np.ndarray]:
        """(position, look_at) of a page's camera as the page last reported it."""
        return np.asarray(client.camera.position), np.asarray(client.camera.look_at)
