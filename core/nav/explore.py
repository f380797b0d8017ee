"""explore: frontier exploration as explore_lite (m-explore-ros2) does it, as an action.

Two parts, as the rest of core/nav splits an algorithm from its ROS wrapper:

* :class:`FrontierSearch` (no clock, no topics): explore_lite's ``FrontierSearch::searchFrom``
  on a nav_msgs/OccupancyGrid. From the robot's cell (or the nearest free cell, explore_lite's
  ``nearestCell``) a breadth-first search runs over free cells (4-connected); every unknown
  cell it meets that has a free 4-neighbour starts a frontier, which grows over such cells
  8-connected (``buildNewFrontier``). Each frontier has its size (cells), its centroid, the
  cell nearest the robot (``middle``) and its Euclidean ``min_distance`` from the robot.
  Frontiers smaller than ``min_frontier_size`` (size × resolution, metres) are dropped; the
  rest are sorted by ``cost = potential_scale · min_distance · resolution − gain_scale ·
  size · resolution``. explore_lite multiplies the distance, already in metres, by the
  resolution once more; navlab keeps that quirk so its parameter files behave the same
  (tests/test_explore.py names it). The search runs compiled (core.nav.frontier_kernels: a
  flood fill from the robot's cell, then the frontier groups); the scipy.ndimage version
  (labels of the free region and of the frontier groups, the same cells as the BFS) is kept
  as its test oracle (``use_kernels=False``).

* :class:`ExploreServer`: the explore node's ``makePlan`` loop as an action server
  (``explore``), so a script (``Session.explore()``) and a BT node (``Explore``) can start,
  watch and cancel it like any Nav2 task. Every ``1 / planner_frequency`` s, and at once
  when the current NavigateToPose goal ends, it searches ``/map``, drops blacklisted goals
  (within 5 cells in x and y of a blacklisted one, explore_lite's ``goalOnBlacklist``), and
  sends NavigateToPose to the best frontier. A goal the navigator aborts is blacklisted; so is
  one on which the robot makes no progress (the frontier's ``min_distance`` does not shrink)
  for ``progress_timeout`` s. With no frontier left it ends SUCCEEDED, after driving back to
  where it started when ``return_to_init`` is set.

  Where navlab differs from explore_lite, on purpose: (1) the goal is the frontier's
  centroid, as explore_lite's, unless that cell is lethal or inscribed on
  ``/global_costmap/costmap`` (a centroid inside a wall, common for L-shaped frontiers): then
  the frontier cell nearest the centroid that is not, else ``middle``; (2) a goal the robot
  reached while its frontier is still there is blacklisted at once (explore_lite sits idle
  until ``progress_timeout``); (3) it ends (SUCCEEDED) instead of idling, since it is an
  action; explore_lite's ``resume`` topic is the action's send/cancel here.

Parameters: node ``/explore`` with explore_lite's names and explore.cpp's code defaults
(its shipped params.yaml sets planner_frequency 0.15, potential_scale 3.0,
min_frontier_size 0.75, return_to_init true).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
from scipy import ndimage

from core.geometry import Pose2D
from core.io.params import ParameterSet
from core.messages import (ColorRGBA, Header, Marker, MarkerArray, OccupancyGrid, Point, Pose,
                           PoseStamped, Time, Vector3)
from core.nav.actions import ActionServer, GoalHandle, GoalStatus, Result
from core.nav.frontier_kernels import frontier_cells
from core.nav.node_utils import NodeParameterGroups, declare_common, finish, parameter_set
from core.parameters import NodeParameters, param
from core.tf import Buffer, TransformException
from core.topics import TopicBus

NANOS = 1_000_000_000
FREE_MAX = 25            # OccupancyGrid values 0..25 are free (map_saver's free_thresh 0.25)
COSTMAP_INSCRIBED = 99   # Costmap2DPublisher's value for INSCRIBED_INFLATED_OBSTACLE (lethal 100)
BLACKLIST_TOLERANCE_CELLS = 5  # explore_lite's goalOnBlacklist
SAME_GOAL_M = 0.1        # explore_lite's same_point: squared distance below 0.01 m²
MAX_REPLANS = 50         # progress-timeout blacklisting re-plans at most this often per cycle
FRONTIERS_TOPIC = "/explore/frontiers"
GLOBAL_COSTMAP_TOPIC = "/global_costmap/costmap"

EXPLORE_UNKNOWN = 1000
EXPLORE_NO_MAP = 1001
EXPLORE_RETURN_FAILED = 1002

_CROSS = ndimage.generate_binary_structure(2, 1)   # 4-connected
_SQUARE = ndimage.generate_binary_structure(2, 2)  # 8-connected


@dataclass
class ExploreParams:
    """explore_lite's parameters (explore.cpp's declare_parameter calls and defaults)."""

    planner_frequency: float = param(1.0, "Rate at which a new frontier is chosen (Hz)",
                                     range=(0.01, 100.0))
    progress_timeout: float = param(30.0, "Time without progress towards a goal after which "
                                    "it is blacklisted (s)", range=(0.1, 3600.0))
    potential_scale: float = param(1e-3, "Weight of the frontier's distance in its cost",
                                   range=(0.0, 1e6))
    orientation_scale: float = param(0.0, "Weight of the frontier's orientation (unused, as in "
                                     "explore_lite)", range=(0.0, 1e6))
    gain_scale: float = param(1.0, "Weight of the frontier's size in its cost", range=(0.0, 1e6))
    min_frontier_size: float = param(0.5, "Smallest frontier pursued (size × resolution, m)",
                                     range=(0.0, 100.0))
    return_to_init: bool = param(False, "Drive back to the start pose when no frontier is left")
    visualize: bool = param(False, "Publish the frontiers on /explore/frontiers (MarkerArray)")
    robot_base_frame: str = param("base_footprint", "The robot's base frame", read_only=True)
    costmap_topic: str = param("/map", "The OccupancyGrid searched for frontiers", read_only=True)
    transform_tolerance: float = param(0.3, "Tolerance of the robot-pose lookup (s)",
                                       range=(0.0, 10.0))


# --- the search -------------------------------------------------------------------------------


@dataclass
class Frontier:
    """explore_lite's Frontier: ``size`` in cells, positions in the grid's frame (metres)."""

    size: int
    min_distance: float
    cost: float
    centroid: tuple[float, float]
    middle: tuple[float, float]
    points: np.ndarray = field(repr=False)  # (N, 2): the frontier cells' centres


def grid_cells(grid: OccupancyGrid) -> np.ndarray:
    """The grid's values as an (height, width) int16 array (row 0 at the origin)."""
    info = grid.info
    data = np.asarray(grid.data, dtype=np.int16)
    if info.width <= 0 or info.height <= 0 or data.size != info.width * info.height:
        raise ValueError(f"OccupancyGrid: {data.size} values for {info.width} × {info.height} cells")
    if not info.resolution > 0:
        raise ValueError(f"OccupancyGrid: resolution must be > 0, got {info.resolution}")
    return data.reshape(info.height, info.width)


def cell_centres(grid: OccupancyGrid, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """World (grid frame) centres of cells (rows, cols) as an (N, 2) array."""
    info = grid.info
    origin = Pose2D.from_pose(info.origin)
    u = (cols + 0.5) * info.resolution
    v = (rows + 0.5) * info.resolution
    c, s = math.cos(origin.yaw), math.sin(origin.yaw)
    return np.stack([origin.x + c * u - s * v, origin.y + s * u + c * v], axis=1)


def world_to_cell(grid: OccupancyGrid, x: float, y: float) -> tuple[int, int]:
    """(row, col) of the cell holding (x, y); may lie outside the grid."""
    info = grid.info
    local = Pose2D.from_pose(info.origin).inverse().compose(Pose2D(x, y))
    return int(math.floor(local.y / info.resolution)), int(math.floor(local.x / info.resolution))


class FrontierSearch:
    """explore_lite's FrontierSearch over an OccupancyGrid (see the module docstring)."""

    def __init__(self, potential_scale: float = 1e-3, gain_scale: float = 1.0,
                 min_frontier_size: float = 0.5, use_kernels: bool = True) -> None:
        self.potential_scale = potential_scale
        self.gain_scale = gain_scale
        self.min_frontier_size = min_frontier_size
        self.use_kernels = use_kernels  # False: the scipy.ndimage code, the kernel's oracle
        self.started = False  # whether the last search found a free cell to start from

    def search_from(self, grid: OccupancyGrid, x: float, y: float) -> list[Frontier]:
        """The frontiers reachable from (x, y) over free cells, cheapest first."""
        cells = grid_cells(grid)
        free = (cells >= 0) & (cells <= FREE_MAX)
        unknown = cells < 0
        start = self._start_cell(free, *world_to_cell(grid, x, y))
        self.started = start is not None
        if start is None:
            return []
        if self.use_kernels:  # the same cells, order and numbering (core.nav.frontier_kernels)
            rows, cols, ids = frontier_cells(cells, FREE_MAX, start[0], start[1])
            if rows.size == 0:
                return []
        else:
            labels, _ = ndimage.label(free, structure=_CROSS)
            reached = labels == labels[start]
            # isNewFrontierCell: unknown with a free 4-neighbour; the BFS meets those next to
            # the reached free region, and buildNewFrontier grows each over candidates
            # 8-connected.
            candidates = unknown & ndimage.binary_dilation(free, structure=_CROSS)
            met = unknown & ndimage.binary_dilation(reached, structure=_CROSS)
            groups, count = ndimage.label(candidates, structure=_SQUARE)
            if count == 0:
                return []
            keep = np.zeros(count + 1, dtype=bool)
            keep[np.unique(groups[met])] = True
            keep[0] = False
            rows, cols = np.nonzero(keep[groups])
            if rows.size == 0:
                return []
            ids = groups[rows, cols]
        points = cell_centres(grid, rows, cols)
        dist = np.hypot(points[:, 0] - x, points[:, 1] - y)
        order = np.lexsort((dist, ids))  # by frontier, then nearest first
        ids, points, dist = ids[order], points[order], dist[order]
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        ends = np.r_[starts[1:], ids.size]
        res = grid.info.resolution
        out = []
        for a, b in zip(starts, ends):
            size = int(b - a)
            if size * res < self.min_frontier_size:
                continue
            pts = points[a:b]
            centroid = pts.mean(axis=0)
            min_distance = float(dist[a])
            cost = (self.potential_scale * min_distance * res
                    - self.gain_scale * size * res)  # explore_lite's frontierCost
            out.append(Frontier(size, min_distance, float(cost),
                                (float(centroid[0]), float(centroid[1])),
                                (float(pts[0, 0]), float(pts[0, 1])), pts))
        out.sort(key=lambda f: f.cost)
        return out

    @staticmethod
    def _start_cell(free: np.ndarray, row: int, col: int) -> tuple[int, int] | None:
        """The robot's cell if free, else the nearest free cell (explore_lite's nearestCell
        searches outward by BFS; the nearest by Euclidean distance here); None if none."""
        h, w = free.shape
        if 0 <= row < h and 0 <= col < w and free[row, col]:
            return row, col
        rr, cc = np.nonzero(free)
        if rr.size == 0:
            return None
        i = int(np.argmin((rr - row) ** 2 + (cc - col) ** 2))
        return int(rr[i]), int(cc[i])


def costmap_blocked(costmap: OccupancyGrid | None, x: float, y: float) -> bool:
    """True where ``costmap`` (a Costmap2DPublisher OccupancyGrid) is lethal or inscribed at
    (x, y); False outside it or without one."""
    if costmap is None:
        return False
    try:
        cells = grid_cells(costmap)
    except ValueError:
        return False
    row, col = world_to_cell(costmap, x, y)
    h, w = cells.shape
    return 0 <= row < h and 0 <= col < w and int(cells[row, col]) >= COSTMAP_INSCRIBED


def frontier_goal(frontier: Frontier, costmap: OccupancyGrid | None) -> tuple[float, float]:
    """The point sent for ``frontier``: its centroid, or when that is lethal / inscribed on
    ``costmap`` the frontier cell nearest the centroid that is not, else ``middle``."""
    cx, cy = frontier.centroid
    if not costmap_blocked(costmap, cx, cy):
        return frontier.centroid
    pts = frontier.points
    order = np.argsort(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy), kind="stable")
    for i in order:
        px, py = float(pts[i, 0]), float(pts[i, 1])
        if not costmap_blocked(costmap, px, py):
            return px, py
    return frontier.middle


def explored_fraction(known: OccupancyGrid, truth: OccupancyGrid, x: float, y: float) -> float:
    """The share of the floor reachable from (x, y) on ``truth`` (its free cells connected to
    the robot's) that ``known`` has observed (not -1) at the same places: the coverage of an
    exploration run. Cells of ``truth`` outside ``known`` count as unobserved."""
    t = grid_cells(truth)
    free = (t >= 0) & (t <= FREE_MAX)
    start = FrontierSearch._start_cell(free, *world_to_cell(truth, x, y))
    if start is None:
        return 0.0
    labels, _ = ndimage.label(free, structure=_CROSS)
    rows, cols = np.nonzero(labels == labels[start])
    pts = cell_centres(truth, rows, cols)
    k = grid_cells(known)
    info = known.info
    inv = Pose2D.from_pose(info.origin).inverse()
    c, s = math.cos(inv.yaw), math.sin(inv.yaw)
    lx = inv.x + c * pts[:, 0] - s * pts[:, 1]
    ly = inv.y + s * pts[:, 0] + c * pts[:, 1]
    kc = np.floor(lx / info.resolution).astype(int)
    kr = np.floor(ly / info.resolution).astype(int)
    inside = (kr >= 0) & (kr < k.shape[0]) & (kc >= 0) & (kc < k.shape[1])
    seen = np.zeros(len(pts), dtype=bool)
    seen[inside] = k[kr[inside], kc[inside]] >= 0
    return float(seen.mean())


# --- the action ---------------------------------------------------------------------------------


@dataclass
class ExploreGoal:
    """Start exploring (explore_lite's ``resume`` true); no fields."""


@dataclass
class ExploreFeedback:
    frontiers: int = 0                       # frontiers found by the last search
    target: tuple[float, float] | None = None  # the goal being pursued (map, m)
    goals_sent: int = 0
    goals_reached: int = 0
    blacklist: list[tuple[float, float]] = field(default_factory=list)
    returning: bool = False                  # driving back to the start (return_to_init)


class ExploreServer(ActionServer[ExploreGoal]):
    """The explore node as the ``explore`` action (see the module docstring).

    ``navigate_to_pose`` is the bt_navigator's NavigateToPose server; ``clock`` gives the
    simulated nanoseconds; ``params`` is the node's parameter-file block."""

    action_name = "explore"
    name = "explore"
    rate_hz = 10.0  # checks the leg and a cancel at 10 Hz; plans at planner_frequency

    def __init__(self, topics: TopicBus, tf: Buffer, clock: Callable[[], int],
                 navigate_to_pose: ActionServer,
                 params: Mapping[str, Any] | ParameterSet | None = None,
                 where: str = "explore") -> None:
        super().__init__()
        self.topics, self.tf, self.clock = topics, tf, clock
        self.navigate_to_pose = navigate_to_pose
        self.parameters = NodeParameters("/explore")
        self.warnings: list[str] = []
        block = parameter_set(params, self.parameters.node_name, where)
        groups = NodeParameterGroups(self.parameters)
        declare_common(groups, block)
        self.params: ExploreParams = groups.declare(ExploreParams, block, apply=self._apply)
        finish(self.parameters, block, (), self.warnings)
        self.search = FrontierSearch()
        self._apply(None, self.params)
        self.frontiers: list[Frontier] = []
        self._reset()

    @property
    def unknown_error_code(self) -> int:
        return EXPLORE_UNKNOWN

    def _apply(self, old: ExploreParams | None, new: ExploreParams) -> None:
        self.params = new
        self.search.potential_scale = new.potential_scale
        self.search.gain_scale = new.gain_scale
        self.search.min_frontier_size = new.min_frontier_size

    def _reset(self) -> None:
        self._leg: GoalHandle | None = None
        self._leg_target: tuple[float, float] | None = None
        self._prev_goal: tuple[float, float] | None = None
        self._prev_distance = math.inf
        self._last_progress_ns = 0
        self._next_plan_ns = 0
        self._init_pose: Pose2D | None = None
        self._returning = False
        self._waiting_since_ns: int | None = None

    # --- the action ------------------------------------------------------------------------
    def start(self, handle: GoalHandle, now_ns: int) -> Result | None:
        if self._leg is not None and self._leg.is_active:
            self._leg.cancel()  # a preempted exploration's goal; the new one plans afresh
        self._reset()
        handle.feedback = ExploreFeedback()
        return self._plan(handle, now_ns)

    def cycle(self, handle: GoalHandle, now_ns: int) -> Result | None:
        fb: ExploreFeedback = handle.feedback
        leg = self._leg
        ended = leg is not None and not leg.is_active
        if self._returning:
            if not ended:
                return None
            if leg.status == GoalStatus.STATUS_SUCCEEDED:
                return Result(0, "exploration done; back at the start", value=fb)
            return Result(EXPLORE_RETURN_FAILED, "exploration done, but the way back to the start "
                          f"failed: {leg.result.error_msg if leg.result else leg.status}", value=fb)
        if ended:
            self._leg = None
            if leg.status == GoalStatus.STATUS_SUCCEEDED:
                fb.goals_reached += 1
            elif leg.status == GoalStatus.STATUS_ABORTED and self._leg_target is not None:
                self._blacklist(fb, self._leg_target)  # explore_lite's reachedGoal on ABORTED
        if not ended and now_ns < self._next_plan_ns:
            return None
        return self._plan(handle, now_ns)

    def on_cancel(self, handle: GoalHandle) -> None:
        if self._leg is not None and self._leg.is_active:
            self._leg.cancel()

    def on_end(self, handle: GoalHandle) -> None:
        self._leg = None

    # --- makePlan ----------------------------------------------------------------------------
    def _plan(self, handle: GoalHandle, now_ns: int) -> Result | None:
        p = self.params
        self._next_plan_ns = now_ns + int(NANOS / p.planner_frequency)
        fb: ExploreFeedback = handle.feedback
        pose = self._robot_pose()
        grid = self.topics.latest(p.costmap_topic)
        if pose is not None and grid is not None:
            self.frontiers = self.search.search_from(grid, pose.x, pose.y)
            if not self.search.started:
                grid = None  # no free cell yet (a map still empty): wait as for no map
        if pose is None or grid is None:
            if self._waiting_since_ns is None:
                self._waiting_since_ns = now_ns
            if now_ns - self._waiting_since_ns > p.progress_timeout * NANOS:
                what = ("no robot pose (TF map → " + p.robot_base_frame + ")" if pose is None
                        else f"no map with free space on {p.costmap_topic}")
                return Result(EXPLORE_NO_MAP, f"explore: {what} for {p.progress_timeout:g} s",
                              value=fb)
            return None
        self._waiting_since_ns = None
        if self._init_pose is None:
            self._init_pose = pose
        costmap = self.topics.latest(GLOBAL_COSTMAP_TOPIC)
        for _ in range(MAX_REPLANS):
            fb.frontiers = len(self.frontiers)
            if p.visualize:
                self._publish_frontiers(grid)
            choice = None
            for frontier in self.frontiers:
                goal = frontier_goal(frontier, costmap)
                if not self._blacklisted(fb, goal, grid.info.resolution):
                    choice = frontier, goal
                    break
            if choice is None:
                return self._finish_exploring(handle, now_ns)
            frontier, target = choice
            same = (self._prev_goal is not None
                    and math.hypot(target[0] - self._prev_goal[0],
                                   target[1] - self._prev_goal[1]) < SAME_GOAL_M)
            self._prev_goal = target
            if not same or self._prev_distance > frontier.min_distance:
                self._last_progress_ns = now_ns
                self._prev_distance = frontier.min_distance
            if now_ns - self._last_progress_ns > p.progress_timeout * NANOS:
                self._blacklist(fb, target)  # no progress: explore_lite blacklists and re-plans
                continue
            if same and self._leg is None and fb.goals_sent > 0:
                self._blacklist(fb, target)  # reached, yet the frontier stays (see the docstring)
                continue
            if same and self._leg is not None:
                return None  # still pursuing it: nothing to send
            self._send(fb, target, now_ns)
            return None
        return None

    def _finish_exploring(self, handle: GoalHandle, now_ns: int) -> Result | None:
        fb: ExploreFeedback = handle.feedback
        fb.target = None
        if self._leg is not None and self._leg.is_active:
            self._leg.cancel()
        self._leg = None
        if self.params.return_to_init and self._init_pose is not None:
            self._returning = fb.returning = True
            self._leg = self.navigate_to_pose.send_goal(self._nav_goal(
                self._init_pose.x, self._init_pose.y, self._init_pose.yaw, now_ns))
            return None
        return Result(0, "exploration done: no frontiers left", value=fb)

    def _send(self, fb: ExploreFeedback, target: tuple[float, float], now_ns: int) -> None:
        # explore_lite sends the goal with the identity orientation
        self._leg = self.navigate_to_pose.send_goal(self._nav_goal(target[0], target[1], 0.0, now_ns))
        self._leg_target = target
        fb.target = target
        fb.goals_sent += 1

    def _nav_goal(self, x: float, y: float, yaw: float, now_ns: int):
        from core.nav.navigators import NavigateToPoseGoal
        return NavigateToPoseGoal(PoseStamped(header=Header(stamp=Time.from_nanoseconds(now_ns),
                                                            frame_id="map"),
                                              pose=Pose2D(x, y, yaw).to_pose()))

    def _blacklist(self, fb: ExploreFeedback, goal: tuple[float, float]) -> None:
        fb.blacklist.append((float(goal[0]), float(goal[1])))
        if self._leg is not None and self._leg.is_active:
            self._leg.cancel()
        self._leg = None
        self._prev_goal = None
        self._prev_distance = math.inf

    @staticmethod
    def _blacklisted(fb: ExploreFeedback, goal: tuple[float, float], resolution: float) -> bool:
        tol = BLACKLIST_TOLERANCE_CELLS * resolution
        return any(abs(bx - goal[0]) < tol and abs(by - goal[1]) < tol for bx, by in fb.blacklist)

    def _robot_pose(self) -> Pose2D | None:
        try:
            t = self.tf.lookup_transform("map", self.params.robot_base_frame, Time())
        except TransformException:
            return None
        return Pose2D.from_transform(t.transform)

    def _publish_frontiers(self, grid: OccupancyGrid) -> None:
        """explore_lite's visualizeFrontiers: the frontier cells as POINTS, one marker each,
        the chosen one green, the others blue."""
        markers = [Marker(header=Header(stamp=Time.from_nanoseconds(self.clock()), frame_id="map"),
                          action=Marker.DELETEALL)]
        for i, f in enumerate(self.frontiers):
            color = ColorRGBA(0.0, 1.0, 0.0, 1.0) if i == 0 else ColorRGBA(0.0, 0.0, 1.0, 1.0)
            markers.append(Marker(
                header=markers[0].header, ns="frontiers", id=i, type=Marker.POINTS,
                action=Marker.ADD, pose=Pose(), scale=Vector3(0.1, 0.1, 0.1), color=color,
                points=[Point(float(px), float(py), 0.0) for px, py in f.points]))
        self.topics.publish(FRONTIERS_TOPIC, MarkerArray(markers), "explore")


__all__ = ["EXPLORE_NO_MAP", "EXPLORE_RETURN_FAILED", "EXPLORE_UNKNOWN", "ExploreFeedback",
           "ExploreGoal", "ExploreParams", "ExploreServer", "Frontier", "FrontierSearch",
           "explored_fraction", "frontier_goal"]
