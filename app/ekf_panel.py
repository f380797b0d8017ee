"""The EKF tab: robot_localization's filter (``ekf_filter_node`` / ``ukf_filter_node``) edited
live, with its estimate plotted against the simulator's truth.

Each input of the filter (``odom0``, ``odom1`` …) shows its 15 ``*_config`` booleans by name
(x … az), ``differential`` / ``relative`` and its rejection thresholds; above them
``two_d_mode`` and the (read-only) ``frequency``. **Apply** posts one
``set_parameters_atomically`` of what differs from the running values to the loop; the node
refuses all or nothing, the reason shows beside the input it names, and the filter runs on
with its previous configuration. **Revert** shows the running values again; **Reset filter**
calls the node's ``reset`` service.

The plots (uPlot) show, over the last minute of simulated time, the position and yaw error
against ground truth of the wheel odometry (/RosAria/pose), the lidar odometry (/laser_odom) and
the fused estimate (/odometry/filtered), each anchored at the true start pose, and the filter's
σx, σy, σyaw (square roots of its covariance's diagonal)."""

from __future__ import annotations

import logging
import math
import threading
from collections import deque
from typing import Any

import numpy as np
import viser
from viser import uplot

from app.sim_loop import SimLoop
from core.geometry import Pose2D, normalize_angle
from core.session import Session

log = logging.getLogger(__name__)

AXES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "vroll", "vpitch", "vyaw",
        "ax", "ay", "az")
SOURCES = {"wheel": "/RosAria/pose", "lidar": "/laser_odom", "fused": "/odometry/filtered"}
COLOURS = {"wheel": "#d9480f", "lidar": "#2f9e44", "fused": "#1864ab"}
SAMPLE_PERIOD_S = 0.2   # simulated seconds between plot samples
PLOT_SAMPLES = 300      # one minute at 5 samples a second
PLOT_EVERY = 10         # refreshes between plot pushes (~2 Hz)
THRESHOLDS = ("pose_rejection_threshold", "twist_rejection_threshold")


def parse_threshold(text: str) -> tuple[float | None, str]:
    """A rejection threshold as typed: a number or ``inf`` (r_l's default: no gating)."""
    try:
        value = float(text.strip())
    except ValueError:
        return None, f"expected a number (Mahalanobis distance) or inf, got {text.strip()!r}"
    if math.isnan(value):
        return None, "expected a number or inf, got nan"
    return value, ""


def diagonal_text(values: list[float]) -> str:
    """The diagonal of a 15- or 225-value covariance parameter, as the panel shows it."""
    diagonal = list(values)[::16] if len(values) == 225 else list(values)
    return ", ".join(f"{float(v):g}" for v in diagonal)


def parse_diagonal(text: str) -> tuple[list[float] | None, str]:
    """15 variances typed with commas or spaces (brackets allowed)."""
    items = [t for t in text.replace("[", " ").replace("]", " ").replace(",", " ").split() if t]
    try:
        values = [float(t) for t in items]
    except ValueError:
        return None, f"expected 15 numbers (variances of x … az), got {text.strip()!r}"
    if len(values) != 15:
        return None, f"expected 15 numbers (variances of x … az), got {len(values)}"
    return values, ""


def pose_error(start: Pose2D, truth: Pose2D, odom: Any) -> tuple[float, float]:
    """Position (m) and |yaw| (rad) error of an odom-frame Odometry anchored at ``start``."""
    est = start.compose(Pose2D.from_pose(odom.pose.pose))
    return math.hypot(est.x - truth.x, est.y - truth.y), abs(normalize_angle(est.yaw - truth.yaw))


class _Input:
    """The widgets of one input (``odom0``)."""

    def __init__(self, gui: viser.GuiApi, name: str, topic: str, params: dict[str, Any]) -> None:
        self.name = name
        with gui.add_folder(f"{name}: {topic}"):
            self.note = gui.add_markdown("")
            config = params[f"{name}_config"]
            self.boxes = [gui.add_checkbox(f"{name} {axis}", initial_value=bool(v))
                          for axis, v in zip(AXES, config)]
            self.flags = {flag: gui.add_checkbox(f"{name} {flag}",
                                                 initial_value=bool(params[f"{name}_{flag}"]))
                          for flag in ("differential", "relative") if f"{name}_{flag}" in params}
            self.thresholds = {t: gui.add_text(f"{name} {t.replace('_', ' ')}",
                                               initial_value=_number_text(params[f"{name}_{t}"]))
                               for t in THRESHOLDS if f"{name}_{t}" in params}

    def names(self) -> list[str]:
        return ([f"{self.name}_config"] + [f"{self.name}_{f}" for f in self.flags]
                + [f"{self.name}_{t}" for t in self.thresholds])

    def shown(self) -> dict[str, Any]:
        """The values the widgets show (thresholds as text)."""
        out: dict[str, Any] = {f"{self.name}_config": [bool(b.value) for b in self.boxes]}
        out.update({f"{self.name}_{f}": bool(w.value) for f, w in self.flags.items()})
        out.update({f"{self.name}_{t}": w.value for t, w in self.thresholds.items()})
        return out

    def show(self, params: dict[str, Any]) -> None:
        for box, v in zip(self.boxes, params[f"{self.name}_config"]):
            box.value = bool(v)
        for f, w in self.flags.items():
            w.value = bool(params[f"{self.name}_{f}"])
        for t, w in self.thresholds.items():
            w.value = _number_text(params[f"{self.name}_{t}"])


class EkfPanel:
    """The EKF tab's widgets. ``refresh`` runs in the sim-loop thread."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop) -> None:
        self.loop = loop
        self._lock = threading.Lock()
        session = loop.session
        node = session.odometry.filter
        self.node_name = node.parameters.node_name if node is not None else None
        self.inputs: dict[str, _Input] = {}
        self._filter = node
        self._count = 0
        self._samples: deque[tuple[float, ...]] = deque(maxlen=PLOT_SAMPLES)
        self._last_sample = -math.inf
        if node is None:
            gui.add_markdown(f"odometry **{session.scenario.odometry}** runs no filter: the "
                             f"scenario field `odometry: ekf` (or `ukf`) starts one.")
            return
        params = self._running(session)
        gui.add_markdown(f"**{self.node_name}** → `/odometry/filtered` and odom → "
                         f"{node.config.base_link_frame_output}")
        self.two_d_mode = gui.add_checkbox("two_d_mode", initial_value=bool(params["two_d_mode"]))
        self.frequency = gui.add_number("frequency (Hz)", initial_value=float(params["frequency"]),
                                        disabled=True, hint="read-only: the timer's rate")
        self.process_noise = gui.add_text("process noise (diagonal)",
                                          initial_value=diagonal_text(params["process_noise_covariance"]),
                                          hint="process_noise_covariance: 15 variances, x … az")
        self.note = gui.add_markdown("")
        for c in node.config.inputs:
            self.inputs[c.name] = _Input(gui, c.name, c.topic, params)
        apply = gui.add_button("Apply", color="blue")
        revert = gui.add_button("Revert")
        reset = gui.add_button("Reset filter")
        self.result = gui.add_markdown("")
        apply.on_click(lambda _: self.request_apply())
        revert.on_click(lambda _: self.session.post(self._guarded, self._revert))
        reset.on_click(lambda _: self.session.post(self._guarded, self._reset))
        self._build_plots(gui)

    @property
    def session(self) -> Session:
        return self.loop.session

    def _running(self, session: Session) -> dict[str, Any]:
        node = session.odometry.filter.parameters
        names = [n for n in self._names_of(session) if node.has_parameter(n)]
        return dict(zip(names, session.get_parameters(self.node_name, names)))

    def _names_of(self, session: Session) -> list[str]:
        names = ["two_d_mode", "frequency", "process_noise_covariance"]
        for c in session.odometry.filter.config.inputs:
            names += [f"{c.name}_{s}" for s in ("config", "differential", "relative", *THRESHOLDS)]
        return names

    def _guarded(self, command, *args) -> None:
        try:
            command(*args)
        except Exception as exc:  # a failed command must not stop the simulation
            log.exception("EKF panel command failed")
            self.result.content = f"**{type(exc).__name__}**: {exc}"

    # --- applying (the loop thread) -----------------------------------------------------------

    def request_apply(self) -> None:
        """Post one atomic set of what the widgets show (any thread)."""
        shown = {"two_d_mode": bool(self.two_d_mode.value),
                 "process_noise_covariance": self.process_noise.value}
        for i in self.inputs.values():
            shown.update(i.shown())
        self.session.post(self._guarded, self._apply, shown)

    def _apply(self, shown: dict[str, Any]) -> None:
        with self._lock:
            self._clear_notes()
            running = self._running(self.session)
            values, problems = {}, {}
            for name, value in shown.items():
                if name == "process_noise_covariance":
                    if str(value).strip() == diagonal_text(running[name]):
                        continue
                    value, problem = parse_diagonal(str(value))
                    if problem:
                        problems[name] = problem
                        continue
                elif name.endswith(THRESHOLDS):
                    if str(value).strip() == _number_text(running.get(name, math.nan)):
                        continue  # as shown: unchanged (the text rounds r_l's DBL_MAX default)
                    value, problem = parse_threshold(str(value))
                    if problem:
                        problems[name] = problem
                        continue
                if value != running.get(name):
                    values[name] = value
            if problems:
                for name, problem in problems.items():
                    self._note_for(name).content = f"not applied: `{name}`: {problem}"
                self.result.content = "not applied: " + "; ".join(problems.values())
                return
            if not values:
                self.result.content = "nothing to apply: the panel shows the running values"
                return
            result = self.session.set_parameters_atomically(self.node_name, values)
            if result.successful:
                self.result.content = (f"applied {', '.join(sorted(values))} to {self.node_name}")
            else:
                named = [n for n in values if n in result.reason] or list(values)
                for name in named:
                    self._note_for(name).content = f"refused: {result.reason}"
                self.result.content = f"refused, nothing changed (the filter runs on): {result.reason}"

    def _note_for(self, name: str):
        for input_name, widgets in self.inputs.items():
            if name.startswith(input_name + "_"):
                return widgets.note
        return self.note

    def _clear_notes(self) -> None:
        self.note.content = ""
        for widgets in self.inputs.values():
            widgets.note.content = ""

    def _revert(self) -> None:
        with self._lock:
            self._clear_notes()
            self._show(self._running(self.session))
            self.result.content = ""

    def _reset(self) -> None:
        self.session.reset_filter()
        self.result.content = f"{self.node_name} reset: it starts again from the next measurement"

    def _show(self, params: dict[str, Any]) -> None:
        self.two_d_mode.value = bool(params["two_d_mode"])
        self.process_noise.value = diagonal_text(params["process_noise_covariance"])
        for widgets in self.inputs.values():
            widgets.show(params)

    # --- plots ----------------------------------------------------------------------------------

    def _build_plots(self, gui: viser.GuiApi) -> None:
        empty = tuple(np.zeros(0) for _ in range(4))
        x_axis = uplot.Series(label="t (s)")
        lines = tuple(uplot.Series(label=k, stroke=COLOURS[k], width=1.5) for k in SOURCES)
        scales = {"x": uplot.Scale(time=False, auto=True)}
        self.position_plot = gui.add_uplot(empty, (x_axis, *lines), title="position error (m)",
                                           scales=scales, aspect=2.0)
        self.yaw_plot = gui.add_uplot(empty, (x_axis, *lines), title="yaw error (°)",
                                      scales=scales, aspect=2.0)
        sigmas = tuple(uplot.Series(label=k, stroke=c, width=1.5)
                       for k, c in (("σx (m)", "#1864ab"), ("σy (m)", "#5f3dc4"),
                                    ("σyaw (rad)", "#e8590c")))
        self.sigma_plot = gui.add_uplot(empty, (x_axis, *sigmas), title="filter σ",
                                        scales=scales, aspect=2.0)

    def _sample(self, session: Session) -> None:
        node = session.odometry.filter
        truth = session.ground_truth_pose()
        start = self._start(session)
        row: list[float] = [session.time]
        yaws: list[float] = []
        for topic in SOURCES.values():
            msg = session.topics.latest(topic)
            if msg is None:
                row.append(math.nan)
                yaws.append(math.nan)
                continue
            position, yaw = pose_error(start, truth, msg)
            row.append(position)
            yaws.append(math.degrees(yaw))
        p = node.filter.covariance
        sigma = [math.sqrt(max(0.0, float(p[i, i]))) for i in (0, 1, 5)]
        self._samples.append((*row, *yaws, *sigma))

    @staticmethod
    def _start(session: Session) -> Pose2D:
        if session.scenario.start is not None:
            return Pose2D(*session.scenario.start)
        sp = session.world.start_pose
        return Pose2D(sp.x, sp.y, sp.yaw)

    def _push_plots(self) -> None:
        if not self._samples:
            return
        data = np.array(self._samples, dtype=float)
        data = np.where(np.isfinite(data), data, np.nan)
        t = data[:, 0]
        self.position_plot.data = (t, data[:, 1], data[:, 2], data[:, 3])
        self.yaw_plot.data = (t, data[:, 4], data[:, 5], data[:, 6])
        self.sigma_plot.data = (t, data[:, 7], data[:, 8], data[:, 9])

    @property
    def samples(self) -> list[tuple[float, ...]]:
        """(t, position errors wheel/lidar/fused, yaw errors (°), σx, σy, σyaw), oldest first."""
        return list(self._samples)

    def refresh(self, session: Session) -> None:
        node = session.odometry.filter
        if self.node_name is None or node is None:
            return
        if node is not self._filter:  # the session was reset: a new node, its own values
            self._filter = node
            self._samples.clear()
            self._last_sample = -math.inf
            with self._lock:
                self._show(self._running(session))
        if session.time < self._last_sample:
            self._samples.clear()
        if session.time - self._last_sample >= SAMPLE_PERIOD_S:
            self._last_sample = session.time
            self._sample(session)
        if self._count % PLOT_EVERY == 0:
            self._push_plots()
        self._count += 1


def _number_text(value: Any) -> str:
    value = float(value)
    return "inf" if math.isinf(value) else f"{value:g}"
