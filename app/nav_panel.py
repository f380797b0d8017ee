"""The Nav tab: floor tools (goal, waypoints, obstacles), cancel, the overlays' switches, and
the running task's goal, feedback and result.

Floor gestures. While a tool other than Orbit is picked, an invisible surface covers the
floor and takes the left button (viser 1.1.1 per-node drag: ``start`` / ``update`` / ``end``
with world points). A press marks the position, dragging points the heading, the release
sends it, as RViz's 2D Goal Pose. The drag reports the pointer on a plane facing the camera,
so the panel casts it back onto the floor from the camera position. A plain click (no drag)
arrives through ``scene.on_click`` as a ray, intersected with z = 0.

Every point from the page is checked before it reaches the session: a ray, camera position
or floor point that is not finite, or a point off the tool surface, is refused with a
message (in the Nav tab and as a notification) and the session is not touched.

Every session command goes through ``session.post`` and so runs in the sim-loop thread
between two steps; ``refresh`` runs in that thread too. Gesture callbacks are ``async`` with no
``await`` so viser runs them in order on its event loop (viser.md §1.1).
"""

from __future__ import annotations

import enum
import html
import logging
import math
import threading
from typing import Any, Callable

import numpy as np
import viser

from core.geometry import Pose2D
from core.messages import PoseStamped
from core.nav import actions
from core.nav import waypoint_follower as wf
from core.nav.actions import GoalHandle, GoalStatus, TaskResult
from core.nav.bt_navigator import NavigateFeedback
from core.session import Session

from app import nav_overlays as ov
from app.floor_tool import MIN_DRAG, SURFACE_MARGIN, FloorDragTool, finite_vector  # noqa: F401 (re-exported)
from app.sim_loop import SimLoop, post_reporting

TOOLS = ("Orbit", "Goal", "Waypoint", "Obstacle")
TOOL_SURFACE = "/nav/tool_surface"
TOOL_SURFACE_Z = -0.002   # under the opaque floor grid: catches the pointer, never drawn
DEFAULT_BOX = (0.6, 0.6)  # m, the obstacle tool's box

TASK_NAMES = {"navigate_to_pose": "NavigateToPose", "navigate_through_poses": "NavigateThroughPoses",
              "follow_waypoints": "FollowWaypoints", "spin": "Spin", "backup": "BackUp",
              "drive_on_heading": "DriveOnHeading", "wait": "Wait"}
RESULT_COLOURS = {TaskResult.SUCCEEDED: "#2e7d32", TaskResult.FAILED: "#c0392b",
                  TaskResult.CANCELED: "#6b6b6b", TaskResult.UNKNOWN: "#1e60a0"}

HELP = """\
**Goal** — as RViz's *2D Goal Pose*: press the left button on the floor where the robot should
go, drag toward the heading it should face, release to send `NavigateToPose`. A plain click
sends a goal that faces away from the robot. The tool then goes back to *Orbit*.

**Waypoint** — each press-drag (or click) adds a waypoint. *Follow waypoints* runs the
waypoint_follower (one `NavigateToPose` after another); *Go through poses* runs
`NavigateThroughPoses` (one plan through all of them).

**Obstacle** — a click drops a box of the size below; a press-drag draws a wall from the press
to the release (as wide as the box's *y*). Boxes block the lidar and the robot, not the map:
watch the costmaps fill and the recovery branch of the tree run.

While a tool is active the left button on the floor belongs to it (right-drag still pans, the
wheel zooms); pick *Orbit* to turn the view again. *Cancel* cancels the running task.
"""

log = logging.getLogger(__name__)


def _error_code_names() -> dict[int, str]:
    """Nav2 error code → "Action.NAME" (the codes of the nav2_msgs actions do not overlap)."""
    names: dict[int, str] = {}
    for obj in vars(actions).values():
        if isinstance(obj, type) and issubclass(obj, enum.IntEnum) and obj.__name__.endswith("Error"):
            for member in obj:
                if member.value:
                    names[int(member.value)] = f"{obj.__name__[:-len('Error')]}.{member.name}"
    for attr, value in vars(wf).items():
        if attr.startswith("FOLLOW_WAYPOINTS_") and isinstance(value, int):
            names[value] = f"FollowWaypoints.{attr[len('FOLLOW_WAYPOINTS_'):]}"
    return names


ERROR_CODE_NAMES = _error_code_names()


def pose_of(stamped: PoseStamped) -> tuple[float, float, float]:
    """(x, y, yaw) of a PoseStamped."""
    p = Pose2D.from_pose(stamped.pose)
    return p.x, p.y, p.yaw


def task_poses(task: GoalHandle | None) -> list[tuple[float, float, float]]:
    """The goal poses of a navigation task (one for NavigateToPose), [] for other tasks."""
    if task is None:
        return []
    goal = task.goal
    if isinstance(goal, list):  # FollowWaypoints
        return [pose_of(p) for p in goal if isinstance(p, PoseStamped)]
    if hasattr(goal, "poses"):
        return [pose_of(p) for p in goal.poses]
    if hasattr(goal, "pose") and isinstance(goal.pose, PoseStamped):
        return [pose_of(goal.pose)]
    return []


def result_text(task: GoalHandle | None) -> str:
    """SUCCEEDED / FAILED (with the error code, its name and message) / CANCELED / running."""
    result = TaskResult.of(task)
    if task is None:
        return "—"
    if result is TaskResult.UNKNOWN:
        return "running" if task.status != GoalStatus.STATUS_CANCELING else "canceling"
    text = f"<span style=\"color:{RESULT_COLOURS[result]}\">**{result.name}**</span>"
    if result is TaskResult.FAILED and task.result is not None:
        code = task.result.error_code
        name = ERROR_CODE_NAMES.get(code, "")
        text += f" — error {code}" + (f" ({name})" if name else "")
        if task.result.error_msg:
            text += f": {html.escape(task.result.error_msg)}"
    return text


GOAL_COSTMAP_TOPIC = ov.GLOBAL_COSTMAP_TOPIC
LETHAL, INSCRIBED, UNKNOWN = 100, 99, -1   # OccupancyGrid values Nav2's costmap publisher sends


def goal_warning(session: Session, x: float, y: float, what: str = "the goal") -> str | None:
    """Why Nav2 will not reach (x, y) in map, read from /global_costmap/costmap: outside the
    map, in lethal or inscribed cost, or in unknown space; None when the cell is free or
    inflated, or when there is no costmap yet. A warning only: the goal is still sent, and
    Nav2's planner and recoveries behave as they would."""
    grid = session.latest(GOAL_COSTMAP_TOPIC)
    if grid is None:
        return None
    info = grid.info
    try:
        frame = ov.frame_pose(session, grid.header.frame_id)
    except Exception:  # noqa: BLE001 - no TF: no warning
        frame = None
    if frame is None:
        return None
    origin = frame.compose(Pose2D.from_pose(info.origin))
    dx, dy = x - origin.x, y - origin.y
    c, s = math.cos(origin.yaw), math.sin(origin.yaw)
    mx = math.floor((c * dx + s * dy) / info.resolution)
    my = math.floor((-s * dx + c * dy) / info.resolution)
    at = f"{what} ({x:.2f}, {y:.2f})"
    if not (0 <= mx < info.width and 0 <= my < info.height):
        x1 = origin.x + info.width * info.resolution
        y1 = origin.y + info.height * info.resolution
        return (f"{at} lies outside the map (x {origin.x:.2f} to {x1:.2f}, y {origin.y:.2f} to "
                f"{y1:.2f} m): the planner will fail, the recoveries run, then the task fails")
    value = int(np.asarray(grid.data)[my * info.width + mx])
    if value == LETHAL:
        return (f"{at} lies in lethal cost (an obstacle) on {GOAL_COSTMAP_TOPIC}: the planner "
                f"will fail (goal occupied), the recoveries run, then the task fails")
    if value == INSCRIBED:
        return (f"{at} lies in inscribed cost on {GOAL_COSTMAP_TOPIC} (the robot would touch "
                f"an obstacle there): the planner will fail unless the costmap clears")
    if value == UNKNOWN:
        return f"{at} lies in unknown space on {GOAL_COSTMAP_TOPIC}: the planner may refuse it"
    return None


def tool_style(group_uuid: str, index: int) -> str:
    """CSS that fills the ``index``-th button (0-based) of viser's button group ``group_uuid``
    (found by its label's ``for``): the selected tool shows on its button."""
    return (f'<style>.mantine-Flex-root:has(> div label[for="{group_uuid}"]) '
            f'button:nth-child({index + 1}) {{background: var(--mantine-color-blue-filled) '
            f'!important; color: white !important;}}</style>')


def _pose_text(pose: tuple[float, float, float]) -> str:
    x, y, yaw = pose
    return f"({x:.2f}, {y:.2f}, {int(round(math.degrees(yaw)))}°)"


def _seconds(duration: Any) -> float:
    return duration.seconds() if duration is not None else 0.0


class NavPanel(FloorDragTool):
    """The Nav tab's widgets and the floor tools. Build it inside a tab holding the loop lock."""

    surface_name = TOOL_SURFACE
    surface_z = TOOL_SURFACE_Z

    def __init__(self, gui: viser.GuiApi, server: viser.ViserServer, loop: SimLoop,
                 overlays: ov.NavOverlays) -> None:
        self.server, self.loop, self.overlays = server, loop, overlays
        self._lock = threading.Lock()
        self.tool = "Orbit"
        self.waypoints: list[tuple[float, float, float]] = []
        self.last_error = ""
        self._surface: viser.MeshHandle | None = None
        self._drag_start: tuple[float, float] | None = None
        self._last_feedback: NavigateFeedback | None = None
        self._task_id: int | None = None
        self.warnings: list[str] = []   # the current task's goals Nav2 will not reach
        self._shown_waypoints: list[tuple[float, float, float]] | None = None
        self._bounds = loop.session.world.bounds
        self._build(gui)
        server.scene.on_click()(self._on_click)

    # --- widgets ------------------------------------------------------------------------------

    def _build(self, gui: viser.GuiApi) -> None:
        self.tools = gui.add_button_group("Tool", TOOLS, hint="what a press on the floor does")
        self.tools.on_click(lambda _: self.set_tool(self.tools.value))
        self.tool_css = gui.add_html(tool_style(self.tools._impl.uuid, TOOLS.index(self.tool)))
        self.tool_line = gui.add_markdown(self._tool_text())
        # the Localization tab's 2D Pose Estimate tool (it sets pose_estimate when it is built)
        self.pose_estimate: Callable[[], None] | None = None
        self.pose_estimate_button = gui.add_button(
            "2D Pose Estimate", icon=viser.Icon.CURRENT_LOCATION,
            hint="AMCL's initial pose, as RViz: press where the robot is, drag its heading")
        self.pose_estimate_button.on_click(
            lambda _: self.pose_estimate() if self.pose_estimate is not None else None)
        self.cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, color="red",
                                     hint="cancel the running navigation task")
        self.cancel.on_click(lambda _: self._post(lambda s: s.cancel_task()))
        self.status = gui.add_markdown("no task")
        with gui.add_folder("Waypoints"):
            self.waypoint_list = gui.add_markdown("no waypoints — pick the Waypoint tool")
            self.follow = gui.add_button("Follow waypoints", icon=viser.Icon.ROUTE,
                                         hint="waypoint_follower: NavigateToPose to each in turn")
            self.follow.on_click(lambda _: self.start_waypoints("follow_waypoints"))
            self.through = gui.add_button("Go through poses", icon=viser.Icon.ROUTE_2,
                                          hint="NavigateThroughPoses: one plan through them all")
            self.through.on_click(lambda _: self.start_waypoints("go_through_poses"))
            self.clear_waypoints_button = gui.add_button("Clear waypoints", color="gray",
                                                         icon=viser.Icon.TRASH)
            self.clear_waypoints_button.on_click(lambda _: self.clear_waypoints())
        with gui.add_folder("Obstacles"):
            self.box_size = gui.add_vector2("Box size (m)", DEFAULT_BOX, min=(0.05, 0.05),
                                            max=(5.0, 5.0), step=0.05)
            self.obstacle_count = gui.add_markdown("0 obstacles")
            self.clear_obstacles_button = gui.add_button("Clear obstacles", color="gray",
                                                         icon=viser.Icon.TRASH)
            self.clear_obstacles_button.on_click(
                lambda _: self._post(lambda s: s.clear_obstacles()))
        with gui.add_folder("Display"):
            self.checkboxes: dict[str, viser.GuiCheckboxHandle] = {}
            displays = {"plan": ("Global plan", ov.PLAN_TOPIC),
                        "trajectory": ("Local plan + carrot",
                                       f"{ov.LOCAL_PLAN_TOPIC}, {ov.LOOKAHEAD_TOPIC}"),
                        "footprint": ("Robot footprint", ov.FOOTPRINT_TOPIC),
                        "local_costmap": ("Local costmap", ov.LOCAL_COSTMAP_TOPIC),
                        "global_costmap": ("Global costmap", ov.GLOBAL_COSTMAP_TOPIC)}
            for name, (label, topics) in displays.items():
                box = gui.add_checkbox(label, initial_value=getattr(self.overlays.show, name),
                                       hint=f"draw {topics}")
                box.on_update(lambda _, name=name, box=box: self._post(
                    lambda s: self.overlays.set_visibility(**{name: box.value})))
                self.checkboxes[name] = box
            self._shown = {name: getattr(self.overlays.show, name) for name in displays}
            self.legends = [
                gui.add_html(ov.costmap_legend_html("Global costmap", ov.GLOBAL_COSTMAP_TOPIC,
                                                    ov.COSTMAP_PALETTE)),
                gui.add_html(ov.costmap_legend_html("Local costmap", ov.LOCAL_COSTMAP_TOPIC,
                                                    ov.LOCAL_COSTMAP_PALETTE))]
        with gui.add_folder("Help", expand_by_default=False):
            gui.add_markdown(HELP)

    def _tool_text(self) -> str:
        hints = {"Orbit": "left-drag turns the view", "Goal": "press, drag the heading, release",
                 "Waypoint": "press-drag (or click) adds a waypoint",
                 "Obstacle": "click drops a box, press-drag draws a wall"}
        return f"Active tool: **{self.tool}** — {hints[self.tool]}"

    # --- tools (any thread) ---------------------------------------------------------------------

    def set_tool(self, tool: str) -> None:
        """Pick a floor tool ("Orbit", "Goal", "Waypoint" or "Obstacle")."""
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r}; expected one of {TOOLS}")
        with self._lock:
            self.tool = tool
            self._drag_start = None
            self._show_surface(tool != "Orbit")
        self.overlays.hide_preview()
        self.tool_css.content = tool_style(self.tools._impl.uuid, TOOLS.index(tool))
        self.tool_line.content = self._tool_text()

    async def _on_click(self, event: viser.SceneClickEvent) -> None:
        if self.tool == "Orbit":
            return
        try:
            origin = finite_vector(event.ray_origin, "the click's ray origin")
            direction = finite_vector(event.ray_direction, "the click's ray direction")
            point = ov.ray_floor_intersection(origin, direction)
            if point is not None:
                self.apply_tool(point, None)
        except ValueError as exc:
            self.refuse(str(exc), event.client)

    def refuse(self, reason: str, client: viser.ClientHandle | None = None) -> None:
        """Show why a gesture was refused (in the Nav tab, and to ``client``)."""
        self.last_error = f"refused: {reason}"
        log.warning("navigation tool %s", self.last_error)
        if client is not None:
            client.add_notification("navlab refused a gesture", self.last_error, color="red",
                                    auto_close_seconds=10.0)

    def apply_tool(self, start: tuple[float, float], end: tuple[float, float] | None) -> None:
        """What the active tool does with a press at ``start`` released at ``end`` (None for a
        click). The browser gestures call this; tests and scripts may too. Raises ValueError
        (and changes nothing) for a point that is not finite or off the floor."""
        start = self.check_point(start, "the press point")
        end = self.check_point(end, "the release point") if end is not None else None
        tool = self.tool
        yaw = ov.heading(start, end, 0.0) if end is not None else None
        if tool == "Goal":
            self._post(lambda s: self._send_goal(s, start, yaw))
            self.set_tool("Orbit")  # one goal per pick, as RViz's tool
        elif tool == "Waypoint":
            self._post(lambda s: self._add_waypoint(s, start, yaw))
        elif tool == "Obstacle":
            sx, sy = (float(v) for v in self.box_size.value)
            if end is None:
                pose, size = (start[0], start[1], 0.0), (sx, sy)
            else:  # a wall from start to end
                length = max(math.hypot(end[0] - start[0], end[1] - start[1]), sy)
                pose = ((start[0] + end[0]) / 2, (start[1] + end[1]) / 2, yaw or 0.0)
                size = (length, sy)
            self._post(lambda s: s.add_obstacle(pose[0], pose[1], size[0], size[1], pose[2]))

    # --- commands (posted; they run in the loop thread) ---------------------------------------

    def _post(self, command: Callable[[Session], Any]) -> None:
        """Run ``command(session)`` between two steps; an error shows in the panel instead of
        stopping the loop."""
        post_reporting(self.loop.session, command, self._report, "navigation")

    def _report(self, error: str) -> None:
        self.last_error = error

    def _robot(self, session: Session) -> Pose2D | None:
        return self.overlays.frame_pose(session, "base_footprint")

    def _facing_away(self, session: Session, point: tuple[float, float],
                     previous: tuple[float, float] | None = None) -> float:
        """The heading from ``previous`` (default: the robot) toward ``point``."""
        if previous is None:
            robot = self._robot(session)
            previous = (robot.x, robot.y) if robot is not None else None
        if previous is None:
            return 0.0
        yaw = ov.heading(previous, point, 1e-6)
        return yaw if yaw is not None else 0.0

    def _send_goal(self, session: Session, point: tuple[float, float], yaw: float | None) -> None:
        if yaw is None:
            yaw = self._facing_away(session, point)
        session.go_to_pose(point[0], point[1], yaw)

    def _add_waypoint(self, session: Session, point: tuple[float, float], yaw: float | None) -> None:
        with self._lock:
            previous = self.waypoints[-1][:2] if self.waypoints else None
        if yaw is None:
            yaw = self._facing_away(session, point, previous)
        with self._lock:
            self.waypoints.append((point[0], point[1], yaw))

    def start_waypoints(self, method: str) -> None:
        """Send the collected waypoints with ``session.follow_waypoints`` or
        ``session.go_through_poses``, then forget them."""
        if method not in ("follow_waypoints", "go_through_poses"):
            raise ValueError(f"unknown method {method!r}")

        def apply(session: Session) -> None:
            with self._lock:
                poses, self.waypoints = list(self.waypoints), []
            if not poses:
                raise ValueError("no waypoints: pick the Waypoint tool and press on the floor")
            getattr(session, method)(poses)
        self._post(apply)
        self.set_tool("Orbit")

    def clear_waypoints(self) -> None:
        with self._lock:
            self.waypoints = []

    # --- per refresh (loop thread) --------------------------------------------------------------

    def refresh(self, session: Session) -> None:
        for name, box in self.checkboxes.items():  # a script may have toggled an overlay
            shown = getattr(self.overlays.show, name)
            if shown != self._shown[name]:  # changed since the last refresh, by anyone
                self._shown[name] = shown
                if box.value != shown:
                    box.value = shown
        task = session.current_task
        poses = task_poses(task)
        if id(task) != self._task_id:  # a new task, from the page or a script: check its goals
            self._task_id = id(task)
            self._last_feedback = None
            self.warnings = [w for i, (x, y, _) in enumerate(poses) if (w := goal_warning(
                session, x, y, "the goal" if len(poses) == 1 else f"pose {i + 1}")) is not None]
        self.overlays.show_goal(poses[-1] if poses else None)
        with self._lock:
            pending = list(self.waypoints)
        shown = pending or (poses if task is not None and task.is_active and len(poses) > 1 else [])
        if shown != self._shown_waypoints:
            self._shown_waypoints = shown
            self.overlays.show_waypoints(shown)
            self.waypoint_list.content = self._waypoint_text(pending)
        status = self.status_text(session, task, poses)
        if status != self.status.content:
            self.status.content = status
        count = f"{len(session.obstacles())} obstacles"
        if count != self.obstacle_count.content:
            self.obstacle_count.content = count

    @staticmethod
    def _waypoint_text(pending: list[tuple[float, float, float]]) -> str:
        if not pending:
            return "no waypoints — pick the Waypoint tool"
        return "  \n".join(f"{i + 1}. {_pose_text(p)}" for i, p in enumerate(pending))

    def _feedback(self, session: Session) -> NavigateFeedback | None:
        """The navigation feedback, kept while a FollowWaypoints task is between legs."""
        fb = session.get_navigation_feedback()
        if fb is not None:
            self._last_feedback = fb
        return self._last_feedback

    def status_text(self, session: Session, task: GoalHandle | None,
                    poses: list[tuple[float, float, float]]) -> str:
        """The task, goal, feedback table and result as markdown."""
        lines = []
        if task is None:
            lines.append("**Task** none — pick the Goal tool and press on the floor")
        else:
            name = TASK_NAMES.get(task.action, task.action)
            lines.append(f"**Task** {name} · **status** {task.status.name.removeprefix('STATUS_')}")
            if poses:
                goal = _pose_text(poses[-1])
                lines.append(f"**Goal** {goal}" + (f" ({len(poses)} poses)" if len(poses) > 1 else ""))
            lines.append(f"**Result** {result_text(task)}")
            lines.extend(f'<span class="nav-warning" style="color:#b26a00">⚠ {html.escape(w)}'
                         "</span>" for w in self.warnings)
            fb = self._feedback(session)
            if fb is not None and not task.is_active:  # done: no distance or ETA left to show
                lines.append("\n| final | |\n|---|---|\n"
                             f"| navigation time | {_seconds(fb.navigation_time):.1f} s |\n"
                             f"| recoveries | {fb.number_of_recoveries} |")
            elif fb is not None:
                rows = [("distance remaining", f"{fb.distance_remaining:.2f} m"),
                        ("navigation time", f"{_seconds(fb.navigation_time):.1f} s"),
                        ("ETA", f"{_seconds(fb.estimated_time_remaining):.1f} s"),
                        ("recoveries", str(fb.number_of_recoveries))]
                if task.action == "navigate_through_poses":
                    rows.append(("poses remaining", str(fb.number_of_poses_remaining)))
                if task.action == "follow_waypoints" and task.feedback is not None:
                    rows.append(("waypoint", f"{task.feedback.current_waypoint + 1} / {len(poses)}"))
                    if task.feedback.missed_waypoints:
                        rows.append(("missed", str(task.feedback.missed_waypoints)))
                lines.append("\n| feedback | |\n|---|---|\n" +
                             "\n".join(f"| {k} | {v} |" for k, v in rows))
        if self.last_error:
            lines.append(f"<span style=\"color:#c0392b\">{html.escape(self.last_error)}</span>")
        return "  \n".join(lines)
