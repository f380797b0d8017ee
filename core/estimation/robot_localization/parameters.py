"""The parameters of ekf_filter_node / ukf_filter_node, with the code defaults of ros_filter.cpp.

Declared through core.parameters: :class:`FilterNodeParameters` (the node's own), one of
:class:`OdomInputParameters`, :class:`PoseInputParameters`, :class:`TwistInputParameters` or
:class:`ImuInputParameters` per input the file names (prefix ``odom0_`` …), and for the UKF
:class:`UkfParameters`. :func:`build_config` checks what the descriptors cannot (lengths, frames,
matrices) and turns the values into a :class:`FilterConfig`; every refusal names the parameter
and what was expected (and the file and line when the value came from a file).
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Collection, Mapping

import numpy as np

from core.estimation.robot_localization.measurement import InputConfig
from core.estimation.robot_localization.motion_model import ControlModel
from core.estimation.robot_localization.state import (CONTROL_NAMES, CONTROL_SIZE,
                                                      DEFAULT_INITIAL_COVARIANCE_DIAGONAL,
                                                      DEFAULT_PROCESS_NOISE_DIAGONAL,
                                                      STATE_NAMES, STATE_SIZE, matrix_parameter)
from core.parameters import ParameterError, param
from core.topics import absolute_topic

DBL_MAX = sys.float_info.max
INPUT_KINDS = ("odom", "pose", "twist", "imu")
_TOPIC = re.compile(r"^/?[A-Za-z_~{][A-Za-z0-9_/{}~]*$")
_CONFIG_TEXT = "15 booleans in the order " + ", ".join(STATE_NAMES)
_THRESHOLD = (0.0, DBL_MAX)


@dataclass
class FilterNodeParameters:
    """The node's own parameters (sensor_timeout, world_frame and base_link_frame_output have
    defaults that depend on others and are declared by the node)."""

    frequency: float = param(30.0, "Rate of the timer that fuses the queued measurements and "
                             "publishes (Hz)", range=(0.001, 1000.0), read_only=True)
    two_d_mode: bool = param(False, "Fuse 0 for z, roll, pitch and their rates and az on every "
                             "measurement (planar robots)")
    transform_time_offset: float = param(0.0, "Added to the stamp of the published transform (s)",
                                         range=(-3600.0, 3600.0))
    transform_timeout: float = param(0.0, "How long a tf lookup may wait (s); navlab's single "
                                     "loop never waits", range=(0.0, 3600.0))
    print_diagnostics: bool = param(False, "Publish diagnostics")
    use_sim_time: bool = param(True, "rclcpp: take time from /clock. navlab always runs on the "
                               "simulated clock; the value is kept for files that set it",
                               read_only=True)
    debug: bool = param(False, "Write a debug file (navlab writes none)")
    debug_out_file: str = param("robot_localization_debug.txt", "Debug file name (unused)")
    publish_tf: bool = param(True, "Publish world_frame → base_link_frame_output on /tf")
    publish_acceleration: bool = param(False, "Publish /accel/filtered")
    permit_corrected_publication: bool = param(False, "Publish outputs whose stamp is not newer "
                                               "than the last one published")
    map_frame: str = param("map", "The map frame (REP 105)", read_only=True)
    odom_frame: str = param("odom", "The odom frame (REP 105)", read_only=True)
    base_link_frame: str = param("base_link", "The robot's body frame", read_only=True)
    predict_to_current_time: bool = param(False, "After the queue, also predict up to now")
    smooth_lagged_data: bool = param(False, "Rewind and replay out-of-order measurements "
                                     "(not implemented in navlab: they are corrected without "
                                     "a prediction)", read_only=True)
    history_length: float = param(0.0, "How far back smooth_lagged_data may rewind (s)",
                                  range=(0.0, 3600.0), read_only=True)
    reset_on_time_jump: bool = param(False, "Declared but without effect, as in "
                                     "robot_localization")
    use_control: bool = param(False, "Predict with the commands on /cmd_vel")
    control_timeout: float = param(0.0, "A command older than this (s) counts as zero; the code "
                                   "default 0 makes every command time out", range=(0.0, 3600.0))
    control_config: list[bool] = param([], "Which of vx, vy, vz, vroll, vpitch, vyaw the "
                                       "commands drive (6 booleans)")
    acceleration_limits: list[float] = param([1.0] * CONTROL_SIZE, "Acceleration limits per "
                                             "control axis (6 values)")
    acceleration_gains: list[float] = param([1.0] * CONTROL_SIZE, "Acceleration gains per "
                                            "control axis (6 values)")
    deceleration_limits: list[float] = param([], "Deceleration limits (6 values; default: the "
                                             "acceleration limits)")
    deceleration_gains: list[float] = param([], "Deceleration gains (6 values; default: the "
                                            "acceleration gains)")
    dynamic_process_noise_covariance: bool = param(False, "Scale the pose block of Q by the "
                                                   "squared speed")
    initial_state: list[float] = param([], "The state before the first measurement (15 values)")
    disabled_at_startup: bool = param(False, "Start disabled (the enable service starts it)",
                                      read_only=True)
    gravitational_acceleration: float = param(9.80665, "g, for imuN_remove_gravitational_"
                                              "acceleration (m/s²)", range=(0.0, 100.0))
    process_noise_covariance: list[float] = param(list(DEFAULT_PROCESS_NOISE_DIAGONAL),
                                                  "Q: 15 values (diagonal) or 225 (full)")
    initial_estimate_covariance: list[float] = param(list(DEFAULT_INITIAL_COVARIANCE_DIAGONAL),
                                                     "P at start: 15 values (diagonal) or 225")


@dataclass
class UkfParameters:
    """ukf_filter_node only: the spread and weights of the sigma points."""

    alpha: float = param(0.001, "Sigma-point spread", range=(1e-6, 1.0))
    kappa: float = param(0.0, "Secondary scaling (n + kappa must stay > 0)", range=(-14.0, 1000.0))
    beta: float = param(2.0, "Prior knowledge of the distribution (2 is optimal for Gaussians)",
                        range=(0.0, 1000.0))


def _config_param(kind: str) -> Any:
    return param([False] * STATE_SIZE, f"Which of the 15 state variables this {kind} input "
                 "fuses: " + ", ".join(STATE_NAMES))


def _queue_param() -> Any:
    return param(10, "Subscription queue depth (KeepLast)", range=(1, 10000))


@dataclass
class OdomInputParameters:
    config: list[bool] = _config_param("nav_msgs/Odometry")
    queue_size: int = _queue_param()
    differential: bool = param(False, "Fuse the pose as the velocity between messages")
    relative: bool = param(False, "Fuse the pose relative to the first message")
    pose_use_child_frame: bool = param(False, "The pose is of child_frame_id, not base_link")
    pose_rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate for the pose (σ)",
                                            range=_THRESHOLD)
    twist_rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate for the twist (σ)",
                                             range=_THRESHOLD)


@dataclass
class PoseInputParameters:
    config: list[bool] = _config_param("geometry_msgs/PoseWithCovarianceStamped")
    queue_size: int = _queue_param()
    differential: bool = param(False, "Fuse the pose as the velocity between messages")
    relative: bool = param(False, "Fuse the pose relative to the first message")
    rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate (σ)", range=_THRESHOLD)


@dataclass
class TwistInputParameters:
    config: list[bool] = _config_param("geometry_msgs/TwistWithCovarianceStamped")
    queue_size: int = _queue_param()
    rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate (σ)", range=_THRESHOLD)


@dataclass
class ImuInputParameters:
    config: list[bool] = _config_param("sensor_msgs/Imu")
    queue_size: int = _queue_param()
    differential: bool = param(False, "Fuse the orientation as angular velocity")
    relative: bool = param(False, "Fuse the orientation relative to the first message")
    pose_rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate for the orientation (σ)",
                                            range=_THRESHOLD)
    twist_rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate for the angular "
                                             "velocity (σ)", range=_THRESHOLD)
    linear_acceleration_rejection_threshold: float = param(DBL_MAX, "Mahalanobis gate for the "
                                                           "acceleration (σ)", range=_THRESHOLD)
    remove_gravitational_acceleration: bool = param(False, "Subtract g from the acceleration")


INPUT_PARAMETERS = {"odom": OdomInputParameters, "pose": PoseInputParameters,
                    "twist": TwistInputParameters, "imu": ImuInputParameters}


@dataclass
class FilterConfig:
    """Everything the node runs with, checked."""

    frequency: float
    sensor_timeout: float
    two_d_mode: bool
    map_frame: str
    odom_frame: str
    base_link_frame: str
    base_link_frame_output: str
    world_frame: str
    transform_time_offset: float
    publish_tf: bool
    publish_acceleration: bool
    permit_corrected_publication: bool
    predict_to_current_time: bool
    process_noise: np.ndarray
    initial_covariance: np.ndarray
    dynamic_process_noise: bool
    initial_state: np.ndarray | None
    gravity: float
    control: ControlModel | None
    inputs: list[InputConfig] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    ukf_weights: tuple[float, float, float] | None = None


Where = Callable[[str], str]


class _Checker:
    """Builds the refusals: ``file:line: node '/x': parameter 'p': expected …, got …``."""

    def __init__(self, node: str, where: Where | None, given: Collection[str] = ()) -> None:
        self.node, self.where, self.given = node, where, set(given)

    def pick(self, names: list[str]) -> str:
        """Of parameters that clash, the one the file set (else the last)."""
        return next((n for n in names if n in self.given), names[-1])

    def fail(self, name: str, expected: str, got: Any) -> ParameterError:
        place = self.where(name) if self.where else ""
        prefix = f"{place}: " if place else ""
        return ParameterError(f"{prefix}node '{self.node}': parameter '{name}': expected "
                              f"{expected}, got {_short(got)}")


def _short(value: Any) -> str:
    text = repr(value)
    if isinstance(value, list):
        text = f"{len(value)} values {text}"
    return text if len(text) <= 120 else text[:117] + "..."


def input_names(values: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(kind, name) of the inputs given, odom0, odom1, … until the first gap, per kind."""
    out = []
    for kind in INPUT_KINDS:
        i = 0
        while f"{kind}{i}" in values:
            out.append((kind, f"{kind}{i}"))
            i += 1
    return out


def topic_name(value: Any) -> str | None:
    """An absolute topic name for a relative or absolute one; None if it is not one."""
    if not isinstance(value, str) or not _TOPIC.match(value) or "//" in value:
        return None
    return absolute_topic(value)


def build_config(values: Mapping[str, Any], node: str, where: Where | None = None,
                 ukf: bool = False, given: Collection[str] = ()) -> FilterConfig:
    """Check ``values`` (every declared parameter by name) and build the FilterConfig;
    ``given`` are the names the file set (an error names one of those when it can)."""
    check = _Checker(node, where, given)
    frames = _frames(values, check)
    noise = _matrix(values, "process_noise_covariance", check)
    initial = _matrix(values, "initial_estimate_covariance", check)
    state = values["initial_state"]
    if state and (len(state) != STATE_SIZE or not np.all(np.isfinite(state))):
        raise check.fail("initial_state", f"15 finite numbers ({', '.join(STATE_NAMES)}) or "
                         "nothing", state)
    if values["sensor_timeout"] < 0.0 or not np.isfinite(values["sensor_timeout"]):
        raise check.fail("sensor_timeout", "a time >= 0 (s)", values["sensor_timeout"])
    warnings: list[str] = []
    if values["smooth_lagged_data"]:
        warnings.append("smooth_lagged_data is not implemented in navlab: an out-of-sequence "
                        "measurement is corrected without rewinding the filter")
    inputs = [_input(kind, name, values, check, warnings) for kind, name in input_names(values)]
    control = _control(values, inputs, check, warnings)
    weights = _ukf_weights(values, check) if ukf else None
    return FilterConfig(
        frequency=values["frequency"], sensor_timeout=values["sensor_timeout"],
        two_d_mode=values["two_d_mode"], **frames,
        transform_time_offset=values["transform_time_offset"], publish_tf=values["publish_tf"],
        publish_acceleration=values["publish_acceleration"],
        permit_corrected_publication=values["permit_corrected_publication"],
        predict_to_current_time=values["predict_to_current_time"], process_noise=noise,
        initial_covariance=initial,
        dynamic_process_noise=values["dynamic_process_noise_covariance"],
        initial_state=np.asarray(state, dtype=float) if state else None,
        gravity=values["gravitational_acceleration"], control=control, inputs=inputs,
        warnings=warnings, ukf_weights=weights)


def _frames(values: Mapping[str, Any], check: _Checker) -> dict[str, str]:
    names = ("map_frame", "odom_frame", "base_link_frame", "base_link_frame_output", "world_frame")
    for name in names:
        frame = values[name]
        if not frame or frame.startswith("/") or not re.match(r"^[A-Za-z0-9_./-]+$", frame):
            raise check.fail(name, "a tf frame name (letters, digits, _ . / -; no leading '/')",
                             frame)
    trio = ("map_frame", "odom_frame", "base_link_frame")
    core = [values[n] for n in trio]
    if len(set(core)) != 3:
        clash = [n for n in trio if core.count(values[n]) > 1]
        raise check.fail(check.pick(clash), "map_frame, odom_frame and base_link_frame to be "
                         "three different frames", core)
    if values["world_frame"] not in (values["map_frame"], values["odom_frame"]):
        raise check.fail("world_frame", f"map_frame ('{values['map_frame']}') or odom_frame "
                         f"('{values['odom_frame']}')", values["world_frame"])
    return {name: values[name] for name in names}


def _matrix(values: Mapping[str, Any], name: str, check: _Checker) -> np.ndarray:
    try:
        return matrix_parameter(values[name], name)
    except ValueError as exc:
        reason = str(exc).split("expected ", 1)[1]
        expected, _, _ = reason.partition(", got ")
        raise check.fail(name, expected, values[name]) from None


def _bools(values: Mapping[str, Any], name: str, size: int, text: str, check: _Checker) -> tuple[bool, ...]:
    value = values[name]
    if len(value) != size:
        raise check.fail(name, text, value)
    return tuple(bool(v) for v in value)


def _input(kind: str, name: str, values: Mapping[str, Any], check: _Checker,
           warnings: list[str]) -> InputConfig:
    topic = topic_name(values[name])
    if topic is None:
        raise check.fail(name, "a topic name (letters, digits, _ and /)", values[name])
    update = _bools(values, f"{name}_config", STATE_SIZE, _CONFIG_TEXT, check)
    differential = bool(values.get(f"{name}_differential", False))
    relative = bool(values.get(f"{name}_relative", False))
    if differential and relative:
        warnings.append(f"{name}: both {name}_differential and {name}_relative are true; "
                        "differential wins (as in robot_localization)")
        relative = False
    g = lambda suffix: values.get(f"{name}_{suffix}", DBL_MAX)  # noqa: E731
    thresholds = {"odom": (g("pose_rejection_threshold"), g("twist_rejection_threshold"), DBL_MAX),
                  "pose": (g("rejection_threshold"), DBL_MAX, DBL_MAX),
                  "twist": (DBL_MAX, g("rejection_threshold"), DBL_MAX),
                  "imu": (g("pose_rejection_threshold"), g("twist_rejection_threshold"),
                          g("linear_acceleration_rejection_threshold"))}[kind]
    update = _mask_for(kind, update)
    return InputConfig(kind=kind, name=name, topic=topic, update_vector=update,
                       queue_size=values[f"{name}_queue_size"], differential=differential,
                       relative=relative,
                       pose_use_child_frame=bool(values.get(f"{name}_pose_use_child_frame", False)),
                       pose_threshold=thresholds[0], twist_threshold=thresholds[1],
                       acceleration_threshold=thresholds[2],
                       remove_gravitational_acceleration=bool(
                           values.get(f"{name}_remove_gravitational_acceleration", False)))


def _mask_for(kind: str, update: tuple[bool, ...]) -> tuple[bool, ...]:
    """What each message type can carry: pose 0–5, twist 6–11, imu RPY/rates/accel."""
    allowed = {"odom": range(0, 12), "pose": range(0, 6), "twist": range(6, 12),
               "imu": [3, 4, 5, 9, 10, 11, 12, 13, 14]}[kind]
    return tuple(bool(v) and i in allowed for i, v in enumerate(update))


def _control(values: Mapping[str, Any], inputs: list[InputConfig], check: _Checker,
             warnings: list[str]) -> ControlModel | None:
    if not values["use_control"]:
        return None
    six = f"6 values, one per control axis ({', '.join(CONTROL_NAMES)})"
    config = values["control_config"]
    if not config or not any(config):
        warnings.append("use_control is true but control_config is missing or all false; "
                        "control is disabled (as in robot_localization)")
        return None
    update = list(_bools(values, "control_config", CONTROL_SIZE,
                         "6 booleans (" + ", ".join(CONTROL_NAMES) + ")", check))
    for cfg in inputs:  # an IMU fusing linear acceleration on an axis disables control there
        if cfg.kind == "imu":
            for i in range(3):
                update[i] = update[i] and not cfg.update_vector[12 + i]
    lists = {}
    for name in ("acceleration_limits", "acceleration_gains", "deceleration_limits",
                 "deceleration_gains"):
        value = values[name]
        if name.startswith("deceleration") and not value:
            value = lists[name.replace("deceleration", "acceleration")]
        if len(value) != CONTROL_SIZE or not np.all(np.isfinite(value)) or min(value) < 0.0:
            raise check.fail(name, six + " >= 0", value)
        lists[name] = tuple(float(v) for v in value)
    return ControlModel(update_vector=tuple(update), timeout=values["control_timeout"], **lists)


def _ukf_weights(values: Mapping[str, Any], check: _Checker) -> tuple[float, float, float]:
    alpha, kappa, beta = values["alpha"], values["kappa"], values["beta"]
    if alpha * alpha * (STATE_SIZE + kappa) <= 0.0:
        raise check.fail("kappa", "alpha² · (15 + kappa) > 0", kappa)
    return alpha, kappa, beta
