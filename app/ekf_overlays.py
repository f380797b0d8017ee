"""The EKF tab's drawings in the 3D scene: each odometry estimate as a coloured trail on the
floor, and the fused estimate's covariance ellipse (x/y, 3σ) under it.

Every estimate is anchored at the robot's true start pose, as the EKF tab's error plots are
(an odometry's pose is relative to where the robot started: drawn from the true start, its
trail lies where the robot really drove when the odometry is right and drifts away from the
truth's trail where it is not). The trails are the wheel odometry (/RosAria/pose), the lidar
odometry (/laser_odom), the fused estimate (/odometry/filtered), the A/B filter
(/odometry/filtered_b, while it runs) and the truth.

The page is slow under load, so this draws little and rarely (the nav_overlays pattern): one
line-segment node per trail, at most ``TRAIL_POINTS`` samples each (one per
``TRAIL_PERIOD_S`` of simulated time: the last two minutes), re-sent every ``TRAIL_EVERY``
refreshes (~1 Hz) and only when it grew; the ellipse is re-sent every ``ELLIPSE_EVERY``
refreshes (~5 Hz). The maths (:func:`anchored`, :func:`trail_segments`,
:func:`ellipse_segments`) is plain numpy, tested without a browser.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
import viser

from core.geometry import Pose2D

TRAIL_TOPICS = {"wheel": "/RosAria/pose", "lidar": "/laser_odom", "fused": "/odometry/filtered",
                "B": "/odometry/filtered_b"}
TRAIL_COLOURS = {"wheel": (217, 72, 15), "lidar": (47, 158, 68), "fused": (24, 100, 171),
                 "B": (174, 62, 201), "truth": (60, 60, 60)}
TRAIL_POINTS = 600
TRAIL_PERIOD_S = 0.2
TRAIL_EVERY = 20   # refreshes (~20 Hz) between trail pushes
ELLIPSE_EVERY = 4
ELLIPSE_SIGMAS = 3.0  # 3σ: 98.9 % of a 2D Gaussian lies inside
ELLIPSE_POINTS = 48
MIN_STEP_M = 0.005  # a sample this close to the last one is not kept (a standing robot)
Z_TRAIL = 0.012
Z_ELLIPSE = 0.014


def anchored(start: Pose2D, odom: Any) -> Pose2D:
    """An odom-frame nav_msgs/Odometry's pose, drawn from the true start pose ``start``."""
    return start.compose(Pose2D.from_pose(odom.pose.pose))


def trail_segments(points: np.ndarray, z: float = Z_TRAIL) -> np.ndarray:
    """(N, 2) floor points → (N−1, 2, 3) line segments joining them (at least one segment:
    a single point gives a zero-length one)."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 2)
    if len(pts) < 2:
        pts = np.vstack([pts, pts]) if len(pts) else np.zeros((2, 2), np.float32)
    xyz = np.column_stack([pts, np.full(len(pts), z, np.float32)])
    return np.stack([xyz[:-1], xyz[1:]], axis=1)


def ellipse_segments(x: float, y: float, cov: np.ndarray, yaw: float = 0.0,
                     sigmas: float = ELLIPSE_SIGMAS, z: float = Z_ELLIPSE) -> np.ndarray:
    """The ``sigmas``-σ ellipse of a 2×2 position covariance given in a frame turned by
    ``yaw``, as (ELLIPSE_POINTS, 2, 3) segments round (x, y)."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    cov = rot @ np.asarray(cov, dtype=float) @ rot.T
    values, vectors = np.linalg.eigh((cov + cov.T) / 2)
    radii = sigmas * np.sqrt(np.maximum(values, 0.0))
    t = np.linspace(0.0, 2 * math.pi, ELLIPSE_POINTS + 1)
    ring = (vectors @ (radii[:, None] * np.stack([np.cos(t), np.sin(t)]))).T + (x, y)
    pts = np.column_stack([ring, np.full(len(ring), z)]).astype(np.float32)
    return np.stack([pts[:-1], pts[1:]], axis=1)


def legend_html() -> str:
    """The trails' colours as a small legend."""
    items = "".join(
        f'<span style="display:inline-block;margin-right:10px"><span style="display:inline-block;'
        f'width:14px;height:4px;vertical-align:middle;background:rgb{TRAIL_COLOURS[k]}"></span> '
        f'{label}</span>'
        for k, label in (("truth", "truth"), ("wheel", "wheel"), ("lidar", "lidar"),
                         ("fused", "fused"), ("B", "B (A/B)")))
    return (f'<div style="font-size:0.8em">{items}<br>ellipse: fused x/y covariance, '
            f'{ELLIPSE_SIGMAS:g}σ</div>')


class EkfOverlays:
    """Trails and the ellipse in ``scene``; ``refresh`` runs in the sim-loop thread."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self.visible = True
        self.trails: dict[str, deque[tuple[float, float]]] = {
            k: deque(maxlen=TRAIL_POINTS) for k in TRAIL_COLOURS}
        self._nodes = {k: scene.add_line_segments(f"/ekf/trail/{k}", trail_segments(np.zeros((1, 2))),
                                                  colors=TRAIL_COLOURS[k], thickness=0.025,
                                                  visible=False)
                       for k in TRAIL_COLOURS}
        self.ellipse = scene.add_line_segments("/ekf/covariance", ellipse_segments(0, 0, np.eye(2) * 1e-4),
                                               colors=TRAIL_COLOURS["fused"], thickness=0.02,
                                               visible=False)
        self._count = 0
        self._last_sample = -math.inf
        self._dirty: set[str] = set()
        self.ellipse_radii: tuple[float, float] = (0.0, 0.0)  # semi-axes drawn last (m)

    def set_visible(self, on: bool) -> None:
        self.visible = on
        for k, node in self._nodes.items():
            node.visible = on and len(self.trails[k]) > 1
        self.ellipse.visible = on and self.ellipse_radii != (0.0, 0.0)

    def clear(self) -> None:
        for trail in self.trails.values():
            trail.clear()
        self._last_sample = -math.inf
        self._dirty = set(self.trails)

    def refresh(self, session: Any, start: Pose2D) -> None:
        if session.time < self._last_sample:  # a reset: time went back
            self.clear()
        if session.time - self._last_sample >= TRAIL_PERIOD_S:
            self._last_sample = session.time
            self._sample(session, start)
        if self.visible and self._count % TRAIL_EVERY == 0:
            for k in self._dirty:
                node, trail = self._nodes[k], self.trails[k]
                if len(trail) > 1:
                    node.points = trail_segments(np.array(trail))
                node.visible = len(trail) > 1
            self._dirty.clear()
        if self.visible and self._count % ELLIPSE_EVERY == 0:
            self._draw_ellipse(session, start)
        self._count += 1

    def _sample(self, session: Any, start: Pose2D) -> None:
        truth = session.ground_truth_pose()
        self._add("truth", truth.x, truth.y)
        for k, topic in TRAIL_TOPICS.items():
            msg = session.topics.latest(topic)
            if msg is None or (k == "B" and not session.odometry.ab_enabled):
                continue
            p = anchored(start, msg)
            self._add(k, p.x, p.y)

    def _add(self, k: str, x: float, y: float) -> None:
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        trail = self.trails[k]
        if trail and math.hypot(x - trail[-1][0], y - trail[-1][1]) < MIN_STEP_M:
            return
        trail.append((x, y))
        self._dirty.add(k)

    def _draw_ellipse(self, session: Any, start: Pose2D) -> None:
        node = session.odometry.filter
        msg = session.topics.latest(TRAIL_TOPICS["fused"])
        if node is None or msg is None:
            self.ellipse.visible = False
            return
        p = anchored(start, msg)
        cov = np.array(msg.pose.covariance, dtype=float).reshape(6, 6)[:2, :2]
        if not np.all(np.isfinite(cov)):
            self.ellipse.visible = False
            return
        self.ellipse.points = ellipse_segments(p.x, p.y, cov, start.yaw)
        values = np.linalg.eigvalsh((cov + cov.T) / 2)
        self.ellipse_radii = tuple(float(ELLIPSE_SIGMAS * math.sqrt(max(v, 0.0))) for v in values)
        self.ellipse.visible = True
