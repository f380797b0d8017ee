"""The EKF tab: robot_localization's filter (``ekf_filter_node`` / ``ukf_filter_node``) edited
live, with its estimate plotted against the simulator's truth, an A/B twin, and drawings in the
scene.

Each input of the filter (``odom0``, ``odom1`` …) shows its 15 ``*_config`` booleans by name
(x … az), ``differential`` / ``relative`` and its rejection thresholds; above them
``two_d_mode`` and the (read-only) ``frequency``. **Apply** posts one
``set_parameters_atomically`` of what differs from the running values to the loop; the node
refuses all or nothing, the reason shows beside the input it names, and the filter runs on
with its previous configuration. **Revert** shows the running values again; **Reset filter**
calls the node's ``reset`` service. An odometry input whose covariance is all zeros (RosAria's
default) is explained beside it: robot_localization raises each zero variance to 1e-9, so the
filter takes that input as perfect and the others stop counting.

**Raw YAML** shows a filter's parameters as ``ros2 param dump`` writes them and applies an
edited text as ``ros2 param load`` does (Session.load_parameters: one atomic set per node the
text names); a refusal reads ``line N: field 'name': reason`` and the filter runs on.

**A/B** runs a second filter on the same inputs (Session.set_ab_filter: ``<node>_b``,
``/odometry/filtered_b``, no TF) with its own editor, its line in the error plots and its trail.
The **encoder noise** picker switches the wheels' error model live (Session.set_encoder_noise).

The plots (uPlot) show, over the last minute of simulated time, the position and yaw error
against ground truth of the wheel odometry (/RosAria/pose), the lidar odometry (/laser_odom),
the fused estimate (/odometry/filtered) and B, each anchored at the true start pose, and the
filter's σx, σy, σyaw (square roots of its covariance's diagonal). In the scene
(app.ekf_overlays): each estimate's trail and the fused covariance's 3σ ellipse."""

from __future__ import annotations

import html
import logging
import math
import re
import tempfile
import threading
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import viser
from viser import uplot

from app.bt_panel import editor_style
from app.ekf_overlays import EkfOverlays, legend_html
from app.sim_loop import SimLoop
from core.geometry import Pose2D, normalize_angle
from core.io.params import load_params, parameters_for
from core.session import Session
from core.sim.encoders import ENCODER_NOISE_PRESETS

log = logging.getLogger(__name__)

AXES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "vroll", "vpitch", "vyaw",
        "ax", "ay", "az")
SOURCES = {"wheel": "/RosAria/pose", "lidar": "/laser_odom", "fused": "/odometry/filtered"}
B_TOPIC = "/odometry/filtered_b"
COLOURS = {"wheel": "#d9480f", "lidar": "#2f9e44", "fused": "#1864ab", "B": "#ae3ec9"}
SAMPLE_PERIOD_S = 0.2   # simulated seconds between plot samples
PLOT_SAMPLES = 300      # one minute at 5 samples a second
PLOT_EVERY = 10         # refreshes between plot pushes (~2 Hz)
ZEROS_EVERY = 20        # refreshes between checks of the inputs' covariances (~1 Hz)
THRESHOLDS = ("pose_rejection_threshold", "twist_rejection_threshold")
YAML_LABEL = "the YAML editor"
ZEROS_NOTE = (
    "⚠ **{name}'s {what} covariance is all zeros** (RosAria's default: it sends none). "
    "robot_localization raises each zero variance to 1e-9, so the filter takes {name} as "
    "perfect: its Kalman gain is ≈ 1 on the {fields} it fuses, every other input's is ≈ 0 "
    "there, and a slipping wheel goes straight into the estimate. Give it a real covariance "
    "(`wheel_odometry`'s `pose_covariance_diagonal` / `twist_covariance_diagonal` in the Params "
    "tab or scenarios/params/ekf.yaml).")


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


def zero_covariance_note(name: str, config: list[bool], msg: Any) -> str:
    """Why fusion breaks, when odometry input ``name`` fuses pose or twist fields whose
    covariance diagonal in ``msg`` (nav_msgs/Odometry) is all zeros; "" otherwise."""
    if msg is None:
        return ""
    parts = []
    for what, cov, mask in (("pose", msg.pose.covariance, config[0:6]),
                            ("twist", msg.twist.covariance, config[6:12])):
        if any(mask) and all(float(cov[i * 7]) == 0.0 for i in range(6)):
            parts.append((what, ", ".join(a for a, on in zip(AXES[:6] if what == "pose" else AXES[6:12],
                                                             mask) if on)))
    if not parts:
        return ""
    return ZEROS_NOTE.format(name=name, what=" and ".join(p[0] for p in parts),
                             fields=", ".join(p[1] for p in parts))


def yaml_problem(text: str, path: str) -> str:
    """A parameter-file message without the (temporary) file: ``path:12: …`` → ``line 12: …``."""
    return re.sub(re.escape(path) + r":(\d+)", r"line \1", text).replace(path, YAML_LABEL)


def named_parameter(reason: str, names: list[str]) -> str | None:
    """The parameter a refusal names (``Parameter {odom0_config}`` / ``parameter 'x'``)."""
    found = re.search(r"[{'](\w[\w.]*)[}']", reason)
    if found and found.group(1) in names:
        return found.group(1)
    for name in sorted(names, key=len, reverse=True):
        if name in reason:
            return name
    return None


class _Input:
    """The widgets of one input (``odom0``)."""

    def __init__(self, gui: viser.GuiApi, name: str, topic: str, params: dict[str, Any],
                 prefix: str = "") -> None:
        self.name, self.topic = name, topic
        with gui.add_folder(f"{prefix}{name}: {topic}"):
            self.note = gui.add_markdown("")
            self.zeros = gui.add_markdown("")
            config = params[f"{name}_config"]
            self.boxes = [gui.add_checkbox(f"{prefix}{name} {axis}", initial_value=bool(v))
                          for axis, v in zip(AXES, config)]
            self.flags = {flag: gui.add_checkbox(f"{prefix}{name} {flag}",
                                                 initial_value=bool(params[f"{name}_{flag}"]))
                          for flag in ("differential", "relative") if f"{name}_{flag}" in params}
            self.thresholds = {t: gui.add_text(f"{prefix}{name} {t.replace('_', ' ')}",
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


class _Editor:
    """One filter's configuration widgets: two_d_mode, frequency, process noise, the inputs."""

    def __init__(self, gui: viser.GuiApi, params: dict[str, Any], inputs: list[Any],
                 prefix: str = "") -> None:
        self.two_d_mode = gui.add_checkbox(f"{prefix}two_d_mode",
                                           initial_value=bool(params["two_d_mode"]))
        self.frequency = gui.add_number(f"{prefix}frequency (Hz)",
                                        initial_value=float(params["frequency"]), disabled=True,
                                        hint="read-only: the timer's rate")
        self.process_noise = gui.add_text(f"{prefix}process noise (diagonal)",
                                          initial_value=diagonal_text(params["process_noise_covariance"]),
                                          hint="process_noise_covariance: 15 variances, x … az")
        self.note = gui.add_markdown("")
        self.inputs = {c.name: _Input(gui, c.name, c.topic, params, prefix) for c in inputs}

    def shown(self) -> dict[str, Any]:
        out = {"two_d_mode": bool(self.two_d_mode.value),
               "process_noise_covariance": self.process_noise.value}
        for i in self.inputs.values():
            out.update(i.shown())
        return out

    def changes(self, shown: dict[str, Any], running: dict[str, Any]
                ) -> tuple[dict[str, Any], dict[str, str]]:
        """(values that differ from ``running``, problems by parameter name)."""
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
        return values, problems

    def note_for(self, name: str):
        for input_name, widgets in self.inputs.items():
            if name.startswith(input_name + "_"):
                return widgets.note
        return self.note

    def clear_notes(self) -> None:
        self.note.content = ""
        for widgets in self.inputs.values():
            widgets.note.content = ""

    def show(self, params: dict[str, Any]) -> None:
        self.two_d_mode.value = bool(params["two_d_mode"])
        self.process_noise.value = diagonal_text(params["process_noise_covariance"])
        for widgets in self.inputs.values():
            widgets.show(params)


class EkfPanel:
    """The EKF tab's widgets. ``refresh`` runs in the sim-loop thread. ``scene``: where the
    trails and the covariance ellipse are drawn (None: not drawn)."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop, scene: viser.SceneApi | None = None) -> None:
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
        self.overlays: EkfOverlays | None = None
        if node is None:
            gui.add_markdown(f"odometry **{session.scenario.odometry}** runs no filter: the "
                             f"scenario field `odometry: ekf` (or `ukf`) starts one.")
            return
        params = self._running(session)
        gui.add_markdown(f"**{self.node_name}** → `/odometry/filtered` and odom → "
                         f"{node.config.base_link_frame_output}")
        self._build_sensors(gui, session)
        self.editor = _Editor(gui, params, node.config.inputs)
        self.two_d_mode, self.frequency = self.editor.two_d_mode, self.editor.frequency
        self.process_noise, self.note = self.editor.process_noise, self.editor.note
        self.inputs = self.editor.inputs
        apply = gui.add_button("Apply", color="blue")
        revert = gui.add_button("Revert")
        reset = gui.add_button("Reset filter")
        self.result = gui.add_markdown("")
        apply.on_click(lambda _: self.request_apply())
        revert.on_click(lambda _: self.session.post(self._guarded, self._revert))
        reset.on_click(lambda _: self.session.post(self._guarded, self._reset))
        self._build_yaml(gui, session)
        self._build_ab(gui, params, node)
        self._build_plots(gui)
        if scene is not None:
            self.overlays = EkfOverlays(scene)
            self.show_overlays = gui.add_checkbox("Trails and covariance ellipse in the scene",
                                                  initial_value=True)
            self.show_overlays.on_update(lambda _: self.overlays.set_visible(bool(self.show_overlays.value)))
            self.legend = gui.add_html(legend_html())

    @property
    def session(self) -> Session:
        return self.loop.session

    @property
    def b_name(self) -> str:
        """The A/B filter's node: the one built, or the one the kind picker would build."""
        b = self.session.odometry.filter_b
        if b is not None:
            return b.parameters.node_name
        return f"/{self.b_kind.value}_filter_node_b"

    def _running(self, session: Session, node_name: str | None = None) -> dict[str, Any]:
        node_name = node_name or self.node_name
        node = session.parameters.node(node_name)
        names = [n for n in self._names_of(session) if node.has_parameter(n)]
        return dict(zip(names, session.get_parameters(node_name, names)))

    def _names_of(self, session: Session) -> list[str]:
        names = ["two_d_mode", "frequency", "process_noise_covariance"]
        for c in session.odometry.filter.config.inputs:
            names += [f"{c.name}_{s}" for s in ("config", "differential", "relative", *THRESHOLDS)]
        return names

    def _guarded(self, command, *args) -> None:
        self._guarded_to(self.result, command, *args)

    @staticmethod
    def _guarded_to(result, command, *args) -> None:
        try:
            command(*args)
        except Exception as exc:  # a failed command must not stop the simulation
            log.exception("EKF panel command failed")
            result.content = f"**{type(exc).__name__}**: {exc}"

    def _post(self, result, command, *args) -> None:
        """Run ``command(*args)`` between two steps; an error shows in ``result``."""
        self.session.post(self._guarded_to, result, command, *args)

    # --- sensors: encoder noise, IMU ---------------------------------------------------------

    def _build_sensors(self, gui: viser.GuiApi, session: Session) -> None:
        self.encoder_noise = gui.add_dropdown(
            "encoder noise", tuple(ENCODER_NOISE_PRESETS), initial_value=session.encoder_noise,
            hint="the wheels' error model (core/sim/encoders.py), switched live")
        self.encoder_note = gui.add_markdown("")
        self.encoder_noise.on_update(lambda _: self.session.post(
            self._guarded, self._set_encoder_noise, str(self.encoder_noise.value)))
        imu = session.imu
        gui.add_markdown("IMU (`/imu/data`): " + (
            f"**{imu.noise.name}** ({imu.noise.part}); fuse it as an `imuN` input" if imu is not None
            else "off (scenario field `imu: low`, `medium`, … starts one)"))

    def _set_encoder_noise(self, preset: str) -> None:
        if preset == self.session.encoder_noise:
            return
        self.session.set_encoder_noise(preset)
        self.encoder_note.content = (f"encoders: **{preset}** from t = {self.session.time:.1f} s "
                                     f"(the odometry keeps its pose)")

    # --- applying (the loop thread) -----------------------------------------------------------

    def request_apply(self) -> None:
        """Post one atomic set of what the widgets show (any thread)."""
        self.session.post(self._guarded, self._apply, self.editor.shown())

    def _apply(self, shown: dict[str, Any]) -> None:
        with self._lock:
            self.editor.clear_notes()
            values, problems = self.editor.changes(shown, self._running(self.session))
            if self._refuse_problems(self.editor, problems, self.result):
                return
            if not values:
                self.result.content = "nothing to apply: the panel shows the running values"
                return
            result = self.session.set_parameters_atomically(self.node_name, values)
            if result.successful:
                self.result.content = (f"applied {', '.join(sorted(values))} to {self.node_name}")
            else:
                self._show_refusal(self.editor, values, result.reason, self.result)

    @staticmethod
    def _refuse_problems(editor: _Editor, problems: dict[str, str], result) -> bool:
        if not problems:
            return False
        for name, problem in problems.items():
            editor.note_for(name).content = f"not applied: `{name}`: {problem}"
        result.content = "not applied: " + "; ".join(problems.values())
        return True

    @staticmethod
    def _show_refusal(editor: _Editor, values: dict[str, Any], reason: str, result) -> None:
        named = [n for n in values if n in reason] or list(values)
        for name in named:
            editor.note_for(name).content = f"refused: {reason}"
        result.content = f"refused, nothing changed (the filter runs on): {reason}"

    def _revert(self) -> None:
        with self._lock:
            self.editor.clear_notes()
            self.editor.show(self._running(self.session))
            self.result.content = ""

    def _reset(self) -> None:
        self.session.reset_filter()
        self.result.content = f"{self.node_name} reset: it starts again from the next measurement"

    # --- raw YAML ------------------------------------------------------------------------------

    def _build_yaml(self, gui: viser.GuiApi, session: Session) -> None:
        with gui.add_folder("Raw YAML (ros2 param dump / load)", expand_by_default=False):
            self.yaml_node = gui.add_dropdown("node", (self.node_name,), initial_value=self.node_name)
            self.yaml = gui.add_text("YAML", initial_value=session.dump_parameters(self.node_name),
                                     multiline=True)
            gui.add_html(editor_style(self.yaml._impl.uuid, rows=18))
            apply = gui.add_button("Apply YAML", color="blue")
            reload = gui.add_button("Show running YAML")
            self.yaml_result = gui.add_markdown("")
        apply.on_click(lambda _: self._post(self.yaml_result, self.apply_yaml, str(self.yaml.value)))
        reload.on_click(lambda _: self._post(self.yaml_result, self._show_yaml))
        self.yaml_node.on_update(lambda _: self._post(self.yaml_result, self._show_yaml))

    def _show_yaml(self) -> None:
        node = str(self.yaml_node.value)
        if node in self.session.list_nodes():
            self.yaml.value = self.session.dump_parameters(node)
            self.yaml_result.content = ""

    def apply_yaml(self, text: str) -> bool:
        """Apply ``text`` as ``ros2 param load`` (loop thread): a parameter file's problems and
        the nodes' refusals as ``line N: field 'name': reason``; True when all was applied."""
        with tempfile.TemporaryDirectory(prefix="navlab-ekf-") as folder:
            path = Path(folder) / "ekf.yaml"
            path.write_text(text, encoding="utf-8")
            try:
                sets = load_params(path)
                results = self.session.load_parameters(path)
            except ValueError as exc:  # ParamsError: file:line and what was expected
                self.yaml_result.content = f"refused, nothing changed: {yaml_problem(str(exc), str(path))}"
                return False
            lines, ok = [], True
            for r in results:
                if not r.result.successful:
                    ok = False
                    block = parameters_for(sets, r.node)
                    name = named_parameter(r.result.reason, block.names())
                    where = (yaml_problem(block.where(name), str(path)) + ": field "
                             f"'{name}'" if name else f"node '{r.node}'")
                    lines.append(f"refused, {r.node} unchanged (the filter runs on): {where}: "
                                 f"{r.result.reason}")
                else:
                    lines.append(f"applied to {r.node}")
                lines += [yaml_problem(w, str(path)) for w in r.undeclared]
        if not results:
            lines.append("the text names no node of this session")
            ok = False
        self.yaml_result.content = "\n\n".join(html.escape(line, quote=False) for line in lines)
        if ok:
            with self._lock:
                self.editor.show(self._running(self.session))
                if self.session.odometry.filter_b is not None:
                    self.b_editor.show(self._running(self.session, self.b_name))
        return ok

    # --- A/B ----------------------------------------------------------------------------------

    def _build_ab(self, gui: viser.GuiApi, params: dict[str, Any], node) -> None:
        with gui.add_folder("A/B: a second filter on the same inputs", expand_by_default=False):
            gui.add_markdown(f"**B** → `{B_TOPIC}`, no TF; starts from A's running values with "
                             f"what you change here")
            kind = "ukf" if node.name.startswith("ukf") else "ekf"
            self.b_kind = gui.add_dropdown("B filter", ("ekf", "ukf"), initial_value=kind,
                                           hint="an EKF or a UKF (ukf_node); fixed once B has run")
            self.ab_enabled = gui.add_checkbox("Run B", initial_value=False)
            self.b_editor = _Editor(gui, params, node.config.inputs, prefix="B ")
            apply = gui.add_button("Apply to B", color="violet")
            self.b_result = gui.add_markdown("")
        self.ab_enabled.on_update(lambda _: self._post(
            self.b_result, self._toggle_ab, bool(self.ab_enabled.value), self.b_editor.shown()))
        apply.on_click(lambda _: self._post(self.b_result, self._apply_b, self.b_editor.shown()))

    def _toggle_ab(self, on: bool, shown: dict[str, Any]) -> None:
        if on == self.session.odometry.ab_enabled:
            return
        if not on:
            self.session.set_ab_filter(False)
            self.b_result.content = f"{self.b_name} stopped"
            return
        self._apply_b(shown)

    def _apply_b(self, shown: dict[str, Any]) -> None:
        """B's editor: while B runs, one atomic set on B; otherwise start B with what differs
        from A."""
        with self._lock:
            session, ed = self.session, self.b_editor
            ed.clear_notes()
            running = session.odometry.ab_enabled
            base = self._running(session, self.b_name if running else self.node_name)
            values, problems = ed.changes(shown, base)
            if self._refuse_problems(ed, problems, self.b_result):
                self.ab_enabled.value = running
                return
            if running:
                if not values:
                    self.b_result.content = "nothing to apply: B runs with what the editor shows"
                    return
                result = session.set_parameters_atomically(self.b_name, values)
                if not result.successful:
                    self._show_refusal(ed, values, result.reason, self.b_result)
                    return
                self.b_result.content = f"applied {', '.join(sorted(values))} to {self.b_name}"
                return
            try:
                session.set_ab_filter(True, values, kind=str(self.b_kind.value))
            except ValueError as exc:  # CommandError: the parameter's reason
                self._show_refusal(ed, values, str(exc), self.b_result)
                self.ab_enabled.value = False
                return
            self.ab_enabled.value = True
            self.b_kind.disabled = True
            if self.b_name not in self.yaml_node.options:
                self.yaml_node.options = (self.node_name, self.b_name)
            changed = ", ".join(sorted(values)) or "A's values"
            self.b_result.content = f"{self.b_name} runs with {changed}"

    # --- plots ----------------------------------------------------------------------------------

    def _build_plots(self, gui: viser.GuiApi) -> None:
        empty = tuple(np.zeros(0) for _ in range(5))
        x_axis = uplot.Series(label="t (s)")
        lines = tuple(uplot.Series(label=k, stroke=COLOURS[k], width=1.5) for k in (*SOURCES, "B"))
        scales = {"x": uplot.Scale(time=False, auto=True)}
        self.position_plot = gui.add_uplot(empty, (x_axis, *lines), title="position error (m)",
                                           scales=scales, aspect=2.0)
        self.yaw_plot = gui.add_uplot(empty, (x_axis, *lines), title="yaw error (°)",
                                      scales=scales, aspect=2.0)
        sigmas = tuple(uplot.Series(label=k, stroke=c, width=1.5)
                       for k, c in (("σx (m)", "#1864ab"), ("σy (m)", "#5f3dc4"),
                                    ("σyaw (rad)", "#e8590c")))
        self.sigma_plot = gui.add_uplot(tuple(np.zeros(0) for _ in range(4)), (x_axis, *sigmas),
                                        title="filter σ", scales=scales, aspect=2.0)

    def _sample(self, session: Session) -> None:
        node = session.odometry.filter
        truth = session.ground_truth_pose()
        start = self._start(session)
        row: list[float] = [session.time]
        yaws: list[float] = []
        topics = list(SOURCES.values()) + [B_TOPIC]
        for topic in topics:
            msg = session.topics.latest(topic)
            if msg is None or (topic == B_TOPIC and not session.odometry.ab_enabled):
                row.append(math.nan)
                yaws.append(math.nan)
                continue
            position, yaw = pose_error(start, truth, msg)
            row.append(position)
            yaws.append(math.degrees(yaw))
        p = node.filter.covariance
        sigma = [math.sqrt(max(0.0, float(p[i, i]))) for i in (0, 1, 5)]
        # (t, 3 positions, 3 yaws, 3 σ) as before, then B's position and yaw
        self._samples.append((*row[:4], *yaws[:3], *sigma, row[4], yaws[3]))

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
        self.position_plot.data = (t, data[:, 1], data[:, 2], data[:, 3], data[:, 10])
        self.yaw_plot.data = (t, data[:, 4], data[:, 5], data[:, 6], data[:, 11])
        self.sigma_plot.data = (t, data[:, 7], data[:, 8], data[:, 9])

    @property
    def samples(self) -> list[tuple[float, ...]]:
        """(t, position errors wheel/lidar/fused, yaw errors (°), σx, σy, σyaw, B's position
        and yaw error), oldest first."""
        return list(self._samples)

    # --- refresh (loop thread) ------------------------------------------------------------------

    def _check_zeros(self, session: Session) -> None:
        node = session.odometry.filter
        for c in node.config.inputs:
            widgets = self.inputs.get(c.name)
            if widgets is None:
                continue
            text = ""
            if c.kind == "odom":
                text = zero_covariance_note(c.name, list(c.update_vector),
                                            session.topics.latest(node.topic(c.topic)))
            if widgets.zeros.content != text:
                widgets.zeros.content = text

    def refresh(self, session: Session) -> None:
        node = session.odometry.filter
        if self.node_name is None or node is None:
            return
        if node is not self._filter:  # the session was reset: a new node, its own values
            self._filter = node
            self._samples.clear()
            self._last_sample = -math.inf
            with self._lock:
                self.editor.show(self._running(session))
                self.b_editor.show(self._running(session))
            self.ab_enabled.value = False
            self.b_kind.disabled = False
            self.yaml_node.options = (self.node_name,)
            if self.overlays is not None:
                self.overlays.clear()
        if session.time < self._last_sample:
            self._samples.clear()
        if session.time - self._last_sample >= SAMPLE_PERIOD_S:
            self._last_sample = session.time
            self._sample(session)
        if self._count % PLOT_EVERY == 0:
            self._push_plots()
        if self._count % ZEROS_EVERY == 0:
            self._check_zeros(session)
        if self.overlays is not None:
            self.overlays.refresh(session, self._start(session))
        self._count += 1


def _number_text(value: Any) -> str:
    value = float(value)
    return "inf" if math.isinf(value) else f"{value:g}"
