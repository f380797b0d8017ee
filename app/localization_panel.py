"""The Localization tab: nav2_amcl made visible (scenario ``localization: amcl``).

* **2D Pose Estimate** — as RViz's tool (here and on the Nav tab's button of the same name):
  press on the floor where the robot is, drag toward its heading, release; the session publishes ``/initialpose`` with RViz's covariance
  (``Session.set_initial_pose``). The tool then goes back to *Orbit*.
* **Kidnap robot** — press-drag the same way to put the real robot somewhere else without
  telling AMCL (``Session.teleport_robot``): the filter must notice and recover.
* **Global localization** / **No-motion update** — nav2_amcl's two services.
* The particle cloud from ``/particle_cloud`` as short oriented ticks (RViz's arrows, from
  each particle's position along its yaw) coloured by weight (blue light, red heavy): one
  line-segments object, at most :data:`MAX_DRAWN` ticks, redrawn at most every
  :data:`CLOUD_EVERY` refreshes; the AMCL pose from ``/amcl_pose`` as an orange arrow with its
  2σ position ellipse, the true pose as a green arrow beside it.
* A toggle overlay of AMCL's likelihood field on the floor: exp(−d²/2σ_hit²) of each cell's
  distance d to the nearest occupied cell (AMCL's own field, cell corners as AMCL places
  them), what the likelihood_field model scores every beam end point against.
* Plots over the last minute: particle count (KLD at work) and effective sample size;
  position and yaw error of the published estimate against truth.
* A status table: particle count (KLD at work), effective sample size, clusters, converged,
  filter updates, and the estimate's error against the simulator's truth.

The floor gestures are the Nav tab's (app.floor_tool.FloorDragTool;
app.nav_overlays.floor_point_through / heading, its preview arrow): a press-drag on this
tab's own invisible surface, every point checked (finite, on the floor) before anything is
posted to the session; a refused gesture is shown and changes nothing. Everything the page
sends passes app.message_gate (the button group offers only :data:`TOOLS`).
"""

from __future__ import annotations

import html
import logging
import math
import threading
from collections import deque
from typing import Any, Callable

import numpy as np
import viser
from viser import uplot

from core.geometry import Pose2D, normalize_angle
from core.session import Session

from app import nav_overlays as ov
from app.floor_composite import floor_for
from app.floor_tool import FloorDragTool
from app.sim_loop import SimLoop, post_reporting

TOOLS = ("Orbit", "2D Pose Estimate", "Kidnap robot")
TOOL_SURFACE = "/localization/tool_surface"
TOOL_SURFACE_Z = -0.003
MAX_DRAWN = 2000          # ticks drawn (a stride through the set beyond that): cheap in software WebGL
Z_PARTICLES = 0.03
TICK_LENGTH = 0.12        # m, a particle's oriented tick
TICK_THICKNESS = 0.012    # m (world units)
CLOUD_EVERY = 4           # refreshes between cloud redraws (~5 Hz at the loop's 20 Hz)
AMCL_COLOR, TRUTH_COLOR = (240, 130, 20), (40, 160, 60)
ELLIPSE_POINTS = 48
FIELD_LAYER = "likelihood_field"  # its layer in the floor composite (over the maps)
FIELD_COLOR = (200, 30, 160)
PLOT_SAMPLES = 300        # one minute at 5 samples a second
SAMPLE_PERIOD_S = 0.2     # simulated seconds between samples
PLOT_EVERY = 10           # refreshes between plot pushes

log = logging.getLogger(__name__)


def weight_colors(weights: np.ndarray) -> np.ndarray:
    """(n, 3) uint8: blue for the lightest particle, red for the heaviest (equal: blue)."""
    w = np.asarray(weights, dtype=float)
    span = float(w.max() - w.min()) if len(w) else 0.0
    t = (w - w.min()) / span if span > 0 else np.zeros(len(w))
    return np.stack([40 + 215 * t, 60 + 20 * (1 - t), 230 - 200 * t], axis=1).astype(np.uint8)


def particle_ticks(poses: np.ndarray, length: float = TICK_LENGTH,
                   z: float = Z_PARTICLES) -> np.ndarray:
    """(n, 2, 3) float32 line segments: from each particle's (x, y) ``length`` along its yaw."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    ticks = np.empty((len(poses), 2, 3), dtype=np.float32)
    ticks[:, 0, 0], ticks[:, 0, 1] = poses[:, 0], poses[:, 1]
    ticks[:, 1, 0] = poses[:, 0] + length * np.cos(poses[:, 2])
    ticks[:, 1, 1] = poses[:, 1] + length * np.sin(poses[:, 2])
    ticks[:, :, 2] = z
    return ticks


def likelihood_rgba(occ_dist: np.ndarray, sigma: float) -> np.ndarray:
    """An RGBA image (row 0 = largest y) of exp(−d²/2σ²) over a distance field [j, i]: opaque
    magenta where a beam end point scores best, transparent where it scores nothing."""
    field = np.exp(-np.square(occ_dist) / (2.0 * sigma * sigma))[::-1]
    rgba = np.empty(field.shape + (4,), dtype=np.uint8)
    rgba[..., :3] = FIELD_COLOR
    rgba[..., 3] = np.rint(230 * field).astype(np.uint8)
    return rgba


def ellipse_segments(x: float, y: float, cov: np.ndarray, sigmas: float = 2.0,
                     z: float = Z_PARTICLES) -> np.ndarray:
    """The ``sigmas``-σ ellipse of a 2×2 position covariance as (ELLIPSE_POINTS, 2, 3) line
    segments round (x, y)."""
    values, vectors = np.linalg.eigh(np.asarray(cov, dtype=float))
    radii = sigmas * np.sqrt(np.maximum(values, 0.0))
    t = np.linspace(0.0, 2 * math.pi, ELLIPSE_POINTS + 1)
    ring = (vectors @ (radii[:, None] * np.stack([np.cos(t), np.sin(t)]))).T + (x, y)
    pts = np.column_stack([ring, np.full(len(ring), z)])
    return np.stack([pts[:-1], pts[1:]], axis=1)


class LocalizationPanel(FloorDragTool):
    """The Localization tab's widgets, tools and drawings. Build it inside a tab holding the
    loop lock; it refreshes itself from the loop thread."""

    surface_name = TOOL_SURFACE
    surface_z = TOOL_SURFACE_Z

    def __init__(self, gui: viser.GuiApi, server: viser.ViserServer, loop: SimLoop,
                 overlays: ov.NavOverlays, nav_panel: Any = None) -> None:
        self.server, self.loop, self.overlays, self.nav_panel = server, loop, overlays, nav_panel
        self._lock = threading.Lock()
        self.tool = "Orbit"
        self.last_error = ""
        self._surface: viser.MeshHandle | None = None
        self._drag_start: tuple[float, float] | None = None
        self._cloud_msg: Any = None
        self._pose_msg: Any = None
        self._field_key: Any = None
        self._field: np.ndarray | None = None  # the picture painted into the floor composite
        self._samples: deque[tuple[float, float, float, float, float]] = deque(maxlen=PLOT_SAMPLES)
        self._last_sample = -math.inf
        self._refreshes = 0
        self._bounds = loop.session.world.bounds
        self._build(gui)
        self._build_scene()
        loop.refreshers.append(self._refresh)
        if nav_panel is not None:  # the Nav tab's 2D Pose Estimate button picks this tool
            nav_panel.pose_estimate = lambda: self.set_tool("2D Pose Estimate")

    # --- widgets ------------------------------------------------------------------------------

    def _build(self, gui: viser.GuiApi) -> None:
        self.tools = gui.add_button_group("Tool", TOOLS, hint="what a press-drag on the floor does")
        self.tools.on_click(lambda _: self.set_tool(self.tools.value))
        self.tool_line = gui.add_markdown(self._tool_text())
        self.global_button = gui.add_button(
            "Global localization", icon=viser.Icon.WORLD,
            hint="reinitialize_global_localization: particles all over the free space")
        self.global_button.on_click(lambda _: self._post(
            lambda s: s.reinitialize_global_localization()))
        self.nomotion_button = gui.add_button(
            "No-motion update", icon=viser.Icon.REFRESH,
            hint="request_nomotion_update: the next scan updates the filter without motion")
        self.nomotion_button.on_click(lambda _: self._post(lambda s: s.request_nomotion_update()))
        self.show_cloud = gui.add_checkbox("Particle cloud", initial_value=True,
                                           hint="draw /particle_cloud, coloured by weight")
        self.show_cloud.on_update(lambda _: self._post(lambda s: self._force_redraw()))
        self.show_field = gui.add_checkbox("Likelihood field", initial_value=False,
                                           hint="AMCL's likelihood field on the floor")
        self.status = gui.add_markdown(self._mode_text(self.loop.session))
        empty = tuple(np.zeros(0) for _ in range(3))
        x_axis = uplot.Series(label="t (s)")
        scales = {"x": uplot.Scale(time=False, auto=True)}
        # uPlot's default y axis is 50 px wide: "60,000" particles lost its first digit
        axes = (uplot.Axis(), uplot.Axis(size=62))
        self.count_plot = gui.add_uplot(
            empty, (x_axis, uplot.Series(label="particles", stroke="#1e60a0", width=1.5),
                    uplot.Series(label="effective sample size", stroke="#e8590c", width=1.5)),
            title="particles (KLD)", scales=scales, axes=axes, aspect=2.0)
        self.error_plot = gui.add_uplot(
            empty, (x_axis, uplot.Series(label="position (m)", stroke="#2f9e44", width=1.5),
                    uplot.Series(label="yaw (°/10)", stroke="#c2255c", width=1.5)),
            title="error against truth", scales=scales, axes=axes, aspect=2.0)

    def _tool_text(self) -> str:
        hints = {"Orbit": "left-drag turns the view",
                 "2D Pose Estimate": "press where the robot is, drag its heading, release",
                 "Kidnap robot": "press where to put the robot, drag its heading, release"}
        return f"Active tool: **{self.tool}** — {hints[self.tool]}"

    @staticmethod
    def _mode_text(session: Session) -> str:
        if session.amcl is None:
            return (f"localization: **{session.scenario.localization}** — map → odom is the "
                    "simulator's truth; start `scenarios/lab_amcl.yaml` for AMCL")
        return "localization: **amcl**"

    def _build_scene(self) -> None:
        scene = self.server.scene
        self.cloud = scene.add_line_segments("/localization/particles",
                                             particle_ticks(np.zeros((1, 3))), colors=(40, 60, 230),
                                             thickness=TICK_THICKNESS, visible=False)
        self.amcl_arrow = scene.add_arrows("/localization/amcl_pose", ov.pose_arrows([(0, 0, 0)], 0.08),
                                           colors=AMCL_COLOR, shaft_radius=0.03, head_radius=0.08,
                                           head_length=0.15, visible=False)
        self.truth_arrow = scene.add_arrows("/localization/true_pose", ov.pose_arrows([(0, 0, 0)], 0.07),
                                            colors=TRUTH_COLOR, shaft_radius=0.02, head_radius=0.06,
                                            head_length=0.12, visible=False)
        self.ellipse = scene.add_line_segments("/localization/covariance",
                                               ellipse_segments(0, 0, np.eye(2) * 0.01),
                                               colors=AMCL_COLOR, thickness=0.02, visible=False)

    # --- tools (any thread) ---------------------------------------------------------------------

    def set_tool(self, tool: str) -> None:
        """Pick a floor tool (one of :data:`TOOLS`); the Nav tab's tool goes back to Orbit."""
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r}; expected one of {TOOLS}")
        if tool != "Orbit" and self.nav_panel is not None and self.nav_panel.tool != "Orbit":
            self.nav_panel.set_tool("Orbit")  # one tool surface takes the floor at a time
        with self._lock:
            self.tool = tool
            self._drag_start = None
            self._show_surface(tool != "Orbit")
        self.overlays.hide_preview()
        self.tool_line.content = self._tool_text()

    def refuse(self, reason: str, client: viser.ClientHandle | None = None) -> None:
        """Show why a gesture was refused (in the tab, and to ``client``)."""
        self.last_error = f"refused: {reason}"
        log.warning("localization tool %s", self.last_error)
        if client is not None:
            client.add_notification("navlab refused a gesture", self.last_error, color="red",
                                    auto_close_seconds=10.0)

    def apply_tool(self, start: tuple[float, float], end: tuple[float, float] | None) -> None:
        """What the active tool does with a press at ``start`` released at ``end`` (None: no
        heading dragged, the estimate faces +x / the kidnapped robot keeps its heading).
        Raises ValueError (and changes nothing) for a point not finite or off the floor."""
        start = self.check_point(start, "the press point")
        end = self.check_point(end, "the release point") if end is not None else None
        yaw = ov.heading(start, end, 0.0) if end is not None else None
        if self.tool == "2D Pose Estimate":
            self._post(lambda s: s.set_initial_pose(start[0], start[1], yaw or 0.0))
        elif self.tool == "Kidnap robot":
            self._post(lambda s: s.teleport_robot(
                start[0], start[1], yaw if yaw is not None else s.ground_truth_pose().yaw))
        else:
            return
        self.set_tool("Orbit")  # one gesture per pick, as RViz's tools

    def _post(self, command: Callable[[Session], Any]) -> None:
        """Run ``command(session)`` between two steps; an error shows in the tab."""
        post_reporting(self.loop.session, command, self._report, "localization")

    def _report(self, error: str) -> None:
        self.last_error = error

    def _force_redraw(self) -> None:
        self._cloud_msg = self._pose_msg = None

    # --- per refresh (loop thread) --------------------------------------------------------------

    def _refresh(self, session: Session) -> None:
        with self.server.atomic():
            self.refresh(session)

    def refresh(self, session: Session) -> None:
        """Redraw what changed: the cloud and pose when AMCL published new ones, the true
        pose, the status table."""
        amcl = session.amcl
        truth = session.ground_truth_pose()
        cloud = session.latest("/particle_cloud") if amcl is not None else None
        pose = session.latest("/amcl_pose") if amcl is not None else None
        if cloud is not self._cloud_msg and (self._cloud_msg is None
                                             or self._refreshes % CLOUD_EVERY == 0):
            self._cloud_msg = cloud
            self._draw_cloud(cloud)
        if pose is not self._pose_msg:
            self._pose_msg = pose
            self._draw_pose(pose)
        self.truth_arrow.visible = amcl is not None
        self._draw_field(session)
        if amcl is not None:
            self.truth_arrow.points = ov.pose_arrows([(truth.x, truth.y, truth.yaw)], 0.07)
        self.status.content = self.status_text(session, truth)
        self._sample(session, truth)

    def _sample(self, session: Session, truth: Pose2D) -> None:
        """A plot sample every SAMPLE_PERIOD_S of simulated time; the plots every PLOT_EVERY
        refreshes (cleared when time goes back: a reset)."""
        if session.time < self._last_sample:
            self._samples.clear()
            self._last_sample = -math.inf
        status = session.localization_status()
        if status is not None and session.time - self._last_sample >= SAMPLE_PERIOD_S:
            self._last_sample = session.time
            estimate = session.amcl.estimate()
            pos = yaw = math.nan
            if estimate is not None:
                pos = math.hypot(estimate.x - truth.x, estimate.y - truth.y)
                yaw = math.degrees(abs(normalize_angle(estimate.yaw - truth.yaw))) / 10.0
            self._samples.append((session.time, float(status.particle_count),
                                  float(status.effective_sample_size), pos, yaw))
        self._refreshes += 1
        if self._refreshes % PLOT_EVERY == 0 and self._samples:
            data = np.array(self._samples, dtype=float)
            self.count_plot.data = (data[:, 0], data[:, 1], data[:, 2])
            self.error_plot.data = (data[:, 0], data[:, 3], data[:, 4])

    def _draw_cloud(self, cloud: Any) -> None:
        if cloud is None or not self.show_cloud.value or not len(cloud.particles):
            self.cloud.visible = False
            return
        poses, weights = cloud.poses_array(), cloud.weights_array()
        if len(poses) > MAX_DRAWN:
            keep = np.linspace(0, len(poses) - 1, MAX_DRAWN).astype(np.int64)
            poses, weights = poses[keep], weights[keep]
        self.cloud.points = particle_ticks(poses)
        self.cloud.colors = np.repeat(weight_colors(weights)[:, None, :], 2, axis=1)
        self.cloud.visible = True

    def _draw_field(self, session: Session) -> None:
        """The likelihood field image, rebuilt only for a new map or sigma_hit."""
        amcl = session.amcl
        floor = floor_for(self.server)
        if floor is None:
            return
        field = amcl.likelihood_field() if amcl is not None and self.show_field.value else None
        if field is None:
            floor.set_visible(FIELD_LAYER, False)
            return
        occ_dist, ox, oy, res = field
        key = (id(amcl.map), amcl.params.sigma_hit, id(floor))
        if key != self._field_key or FIELD_LAYER not in floor.layers:
            self._field_key = key
            h, w = occ_dist.shape
            centre = (ox + (w - 1) * res / 2, oy + (h - 1) * res / 2)  # cells centred on corners
            self._field = likelihood_rgba(occ_dist, amcl.params.sigma_hit)
            # painted into the page's one floor plane (app.floor_composite), not a plane of
            # its own: a full-floor transparent plane is a full-screen pass in software WebGL
            floor.set_layer(FIELD_LAYER, self._field, centre, 0.0, w * res, h * res)
        floor.set_visible(FIELD_LAYER, True)

    @property
    def field_shown(self) -> bool:
        """Whether the likelihood field is on the floor now (for tests)."""
        floor = floor_for(self.server)
        return floor is not None and floor.shows(FIELD_LAYER)

    def _draw_pose(self, pose: Any) -> None:
        if pose is None:
            self.amcl_arrow.visible = self.ellipse.visible = False
            return
        p = Pose2D.from_pose(pose.pose.pose)
        c = pose.pose.covariance
        self.amcl_arrow.points = ov.pose_arrows([(p.x, p.y, p.yaw)], 0.08)
        self.ellipse.points = ellipse_segments(p.x, p.y, np.array([[c[0], c[1]], [c[6], c[7]]]))
        self.amcl_arrow.visible = self.ellipse.visible = True

    def status_text(self, session: Session, truth: Pose2D) -> str:
        """The filter's state as a markdown table (and the last refusal)."""
        lines = [self._mode_text(session)]
        status = session.localization_status()
        if status is not None:
            rows = [("particles", str(status.particle_count)),
                    ("effective sample size", f"{status.effective_sample_size:.0f}"),
                    ("clusters", str(status.cluster_count)),
                    ("converged", "yes" if status.converged else "no"),
                    ("initial pose known", "yes" if status.initial_pose_known else "no"),
                    ("filter updates / resamples", f"{status.filter_updates} / {status.resamples}"),
                    ("random injection", f"{status.injection_probability:.2f}")]
            estimate = session.amcl.estimate()
            if estimate is not None:
                error = math.hypot(estimate.x - truth.x, estimate.y - truth.y)
                yaw = math.degrees(abs(normalize_angle(estimate.yaw - truth.yaw)))
                rows.append(("error against truth", f"{error:.2f} m, {yaw:.1f}°"))
            lines.append("\n| AMCL | |\n|---|---|\n" + "\n".join(f"| {k} | {v} |" for k, v in rows))
        if self.last_error:
            lines.append(f"<span style=\"color:#c0392b\">{html.escape(self.last_error)}</span>")
        return "  \n".join(lines)
