"""Scenario files: which world, map, robot, sensors, noise, start pose and seed a session uses.

A scenario is YAML (scenarios/*.yaml); every field is optional and defaults to the lab.
Example::

    name: lab
    world: ../maps/lab_world.yaml     # paths are relative to the scenario file
    map: ../maps/lab.yaml
    robot: ../urdf/p3dx.urdf
    lidar: rplidar_a2                 # rplidar_a2 | sick_lms200 | hokuyo_utm30lx
    encoder_noise: low                # ideal | low | medium | high
    imu: off                          # /imu/data: off | ideal | low | medium | high (core/sim/imu.py)
    people: true
    seed: 0
    start: [1.45, 1.0, 90]            # x, y (m), yaw (degrees); default: the world's start
    localization: ground_truth        # where map → odom comes from: ground_truth | amcl | slam
    odometry: ekf                     # where odom → base comes from: ekf | ukf | wheel | lidar | ground_truth
    ekf: params/ekf.yaml              # the odometry stack's ROS 2 parameter file (robot_localization's shape)
    navigation: true                  # run the Nav2 servers and the bt_navigator
    nav2_params: params/nav2_params.yaml  # a Nav2 parameter file (ROS 2 YAML), loaded unmodified
    parameter_files: [params/slow.yaml]   # more ROS 2 parameter files, read after nav2_params
    parameters:                       # the last word: per node, as a launch file's overrides
      controller_server: {FollowPath.desired_linear_vel: 0.3}
      robot_state_publisher:
        publish_frequency: 50.0
    task: {kind: goal, pose: [4.6, 3.9, 0]}   # what a headless run does (core.scenario_task)
    duration: 60                      # simulated seconds at most; end: task | duration
    events: [{at: 5, kind: obstacle, center: [3.0, 2.1]}]   # timed obstacles, kidnaps

Every node takes its parameters from its block of the parameter files (nav2_params first, then
``parameter_files`` in order; wildcards as in ROS 2), then from ``parameters``. A value that
does not fit the node's parameter is refused naming this file, the line and the parameter.

The file's layout is :class:`ScenarioFile`, a typed description (core.io.file_models): a wrong
field is refused as ``file:line: field 'lidar': expected one of ..., got 'velodyne'``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import ValidationInfo

from core import paths
from core.io.file_models import (NO_VALUE, DocumentError, FieldProblem, FileModel, check,
                                 expected, validate_document)
from core.io.params import ParameterSet
from core.io.yaml_files import YamlFileError, YamlList, YamlMap, load_yaml_with_lines
from core.parameters.rcl_interfaces import ParameterType, type_of
from core.scenario_task import (DEFAULT_DURATION_S, Event, Task, check_duration, check_end,
                                check_events)
from core.sim.encoders import ENCODER_NOISE_PRESETS
from core.sim.imu import IMU_MODES
from core.sim.lidar import LIDAR_PRESETS

if TYPE_CHECKING:
    from core.messages import OccupancyGrid
    from core.sim.world import World

# Where map → odom comes from: the simulator's truth, or nav2_amcl on the scenario's map
# (its parameters: the amcl block of the parameter files and overrides).
LOCALIZATION_MODES = ("ground_truth", "amcl", "slam")  # slam: slam_toolbox, map: null
# Where odom → base_footprint comes from: the fused estimate of ekf_filter_node (the seed's
# setup) or ukf_filter_node, the wheel odometry alone, the laser scan matcher alone, or truth.
ODOMETRY_MODES = ("ekf", "ukf", "wheel", "lidar", "ground_truth")
MAX_COORDINATE = 1e5  # m: a start pose further out than 100 km is a typo, and breaks the physics
MAX_PARAMETER_FILES = 16
MAX_OVERRIDES = 10_000  # parameters in a scenario's ``parameters`` (Nav2's file has ~300)
START_ITEMS = ("x", "y", "yaw_degrees")


class ScenarioError(ValueError):
    """A scenario file is wrong: the message names the file, line, field and what was expected."""


@dataclass
class Scenario:
    name: str = "lab"
    world: Path = paths.MAPS / "lab_world.yaml"
    map: Path | None = paths.MAPS / "lab.yaml"
    robot: Path = paths.URDF / "p3dx.urdf"
    lidar: str = "rplidar_a2"
    encoder_noise: str = "low"
    imu: str = "off"  # a simulated IMU on /imu/data: off or a core.sim.imu preset
    people: bool = True
    seed: int = 0
    start: tuple[float, float, float] | None = None  # x, y, yaw (radians)
    localization: str = "ground_truth"
    odometry: str = "ekf"
    ekf: Path = paths.SCENARIOS / "params" / "ekf.yaml"  # the odometry nodes' parameter file
    navigation: bool = True
    nav2_params: Path = paths.SCENARIOS / "params" / "nav2_params.yaml"
    parameter_files: list[Path] = field(default_factory=list)  # read after nav2_params, in order
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)  # node -> name -> value
    source: Path | None = None
    lines: dict[str, int] = field(default_factory=dict)  # field path -> line in ``source``
    warnings: list[str] = field(default_factory=list)  # what loads but looks wrong (file:line)
    # a headless run (core.run_scenario; layouts in core.scenario_task)
    task: Any = None  # GoalTask | PosesTask | ExploreTask | TreeTask, or None: no task
    duration: float = DEFAULT_DURATION_S  # simulated seconds at most
    end: str = "task"  # task: the run ends with the task; duration: it runs the whole duration
    events: list[Any] = field(default_factory=list)  # ObstacleEvent | KidnapEvent

    def where(self, field_path: str) -> str:
        """``file:line: field '<field_path>'`` (``scenario: field ...`` when built in code)."""
        if self.source is None:
            return f"scenario: field '{field_path}'"
        return f"{self.source}:{self.lines.get(field_path, 1)}: field '{field_path}'"


# --- the file's layout ------------------------------------------------------------------------


def _base(info: ValidationInfo) -> Path:
    return (info.context or {}).get("base", Path("."))


def _path(value: Any, base: Path, what: str) -> Path:
    if not isinstance(value, str) or not value:
        raise expected(what, value)
    try:
        return (base / value).resolve()
    except (OSError, ValueError):  # an embedded NUL byte, a name too long for the OS
        raise expected(what, value) from None


def _file(value: Any, info: ValidationInfo) -> Path:
    return _path(value, _base(info), "a file path")


def _map_file(value: Any, info: ValidationInfo) -> Path | None:
    if value is None:
        return None
    return _path(value, _base(info), "a map_server YAML path or null (no map: SLAM)")


def _files(value: Any, info: ValidationInfo) -> list[Path]:
    if not isinstance(value, list) or len(value) > MAX_PARAMETER_FILES:
        raise expected(f"a list of at most {MAX_PARAMETER_FILES} ROS 2 parameter files", value)
    out = []
    for i, item in enumerate(value):
        try:
            out.append(_path(item, _base(info), "a file path"))
        except Exception:
            raise expected("a file path", item, at=(i,)) from None
    return out


def _name(value: Any) -> str:
    if isinstance(value, (dict, list)) or value is None:
        raise expected("a name (text)", value)
    return str(value)


def _flag(value: Any) -> bool:
    if not isinstance(value, bool):
        raise expected("true or false", value)
    return value


def _choice(options: list[str]):
    def parse(value: Any) -> str:
        if value not in options:
            raise expected("one of " + ", ".join(options), value)
        return value
    return parse


def _imu(value: Any) -> str:
    """An IMU preset or off; YAML 1.1 reads a bare ``off`` as false, which means off too."""
    if value is False:
        return "off"
    return _choice(list(IMU_MODES))(value)


def _seed(value: Any) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise expected("a non-negative integer", value)
    return value


def _start(value: Any) -> tuple[float, float, float]:
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise expected("[x, y, yaw_degrees] (three numbers)", value)
    for i, limit in enumerate((MAX_COORDINATE, MAX_COORDINATE, math.inf)):
        if not math.isfinite(value[i]) or abs(value[i]) > limit:
            bound = f" within ±{limit:g} m" if math.isfinite(limit) else ""
            raise expected(f"a finite number{bound}", value[i], at=(i,))
    return float(value[0]), float(value[1]), math.radians(float(value[2]))


def _parameters(value: Any) -> dict[str, dict[str, Any]]:
    """``{node: {name: value}}`` with nested names flattened to dotted ones (as in a ROS 2
    parameter file's ros__parameters); each value a ROS 2 parameter value."""
    if not isinstance(value, dict):
        raise expected("a mapping of node names to their parameters (node: {name: value})", value)
    out: dict[str, dict[str, Any]] = {}
    count = 0
    for node, block in value.items():
        if not isinstance(node, str) or not node.strip("/"):
            raise expected("a node name", node, at=(node,))
        if not isinstance(block, dict) or not block:
            raise expected("a mapping of parameter names to values", block, at=(node,))
        flat: dict[str, Any] = {}
        _flatten(block, (node,), "", flat)
        count += len(flat)
        if count > MAX_OVERRIDES:
            raise expected(f"at most {MAX_OVERRIDES} parameters", f"{count} parameters", at=(node,))
        out[node] = flat
    return out


def _flatten(block: dict, at: tuple, prefix: str, out: dict[str, Any]) -> None:
    for key, value in block.items():
        if not isinstance(key, str) or not key:
            raise expected("a parameter name", key, at=at + (key,))
        if isinstance(value, dict):
            if not value:
                raise expected(f"values under the namespace '{prefix}{key}'", value, at=at + (key,))
            _flatten(value, at + (key,), f"{prefix}{key}.", out)
        elif type_of(value) is ParameterType.PARAMETER_NOT_SET:
            raise expected("a parameter value: bool, integer, double, string, or a non-empty "
                           "list of one of those", value, at=at + (key,))
        else:
            out[prefix + key] = list(value) if isinstance(value, list) else value


class ScenarioFile(FileModel):
    """The fields of a scenario file (all optional: what is absent keeps the lab's value)."""

    name: Annotated[str, check(_name)] | None = None
    world: Annotated[Path, check(_file)] | None = None
    map: Annotated[Path | None, check(_map_file)] = None
    robot: Annotated[Path, check(_file)] | None = None
    lidar: Annotated[str, check(_choice(sorted(LIDAR_PRESETS)))] | None = None
    encoder_noise: Annotated[str, check(_choice(sorted(ENCODER_NOISE_PRESETS)))] | None = None
    imu: Annotated[str, check(_imu)] | None = None
    people: Annotated[bool, check(_flag)] | None = None
    seed: Annotated[int, check(_seed)] | None = None
    start: Annotated[tuple[float, float, float], check(_start)] | None = None
    localization: Annotated[str, check(_choice(list(LOCALIZATION_MODES)))] | None = None
    odometry: Annotated[str, check(_choice(list(ODOMETRY_MODES)))] | None = None
    ekf: Annotated[Path, check(_file)] | None = None
    navigation: Annotated[bool, check(_flag)] | None = None
    nav2_params: Annotated[Path, check(_file)] | None = None
    parameter_files: Annotated[list[Path], check(_files)] | None = None
    parameters: Annotated[dict[str, dict[str, Any]], check(_parameters)] | None = None
    # (the tagged unions cannot sit in an Optional; absent is None, never validated)
    task: Task = None  # type: ignore[assignment]
    duration: Annotated[float, check(check_duration)] | None = None
    end: Annotated[str, check(check_end)] | None = None
    events: Annotated[list[Event], check(check_events)] = None  # type: ignore[assignment]


# --- loading ----------------------------------------------------------------------------------


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. Raises :class:`ScenarioError` naming the file, line
    and field; what loads but looks wrong (a duplicate key) goes to ``Scenario.warnings``."""
    path = Path(path)
    warnings: list[str] = []
    try:
        data = load_yaml_with_lines(path, warnings, "scenario file")
    except YamlFileError as exc:
        raise ScenarioError(str(exc)) from None
    if data is None:
        data = YamlMap(line=1)
    if not isinstance(data, YamlMap):
        raise ScenarioError(f"{path}:{getattr(data, 'line', 1) or 1}: a scenario is a mapping of "
                            f"fields, got {type(data).__name__}")
    try:
        model = validate_document(ScenarioFile, data, context={"base": path.parent})
    except DocumentError as exc:
        raise ScenarioError(_message(path, exc.problem)) from None
    scenario = Scenario(source=path, lines=_lines(data), warnings=warnings)
    for name in model.model_fields_set:
        setattr(scenario, name, getattr(model, name))
    return scenario


def scenario_from_dict(data: dict, base: str | Path = ".") -> Scenario:
    """A scenario from a mapping laid out as a scenario file (paths relative to ``base``);
    errors read ``scenario: field 'lidar': expected ...``."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: a scenario is a mapping of fields, got {type(data).__name__}")
    try:
        model = validate_document(ScenarioFile, data, context={"base": Path(base)})
    except DocumentError as exc:
        raise ScenarioError(_message(Path("scenario"), exc.problem, "scenario")) from None
    scenario = Scenario()
    for name in model.model_fields_set:
        setattr(scenario, name, getattr(model, name))
    return scenario


def _message(path: Path, problem: FieldProblem, where: str | None = None) -> str:
    where = where or f"{path}:{problem.line}"
    if problem.kind == "unknown":
        known = ", ".join(sorted(problem.known or ScenarioFile.model_fields))
        name = _short(problem.loc[-1]) if len(problem.loc) == 1 else repr(problem.field)
        return f"{where}: unknown field {name} (known: {known})"
    label = problem.field
    if problem.loc[0] == "start" and len(problem.loc) == 2:
        label = f"{label}' ({START_ITEMS[problem.loc[1]]})"
        return f"{where}: field '{label}: expected {problem.expected}, got {problem.got!r}"
    got = "" if problem.got is NO_VALUE else f", got {_short(problem.got)}"
    return f"{where}: field '{label}': expected {problem.expected}{got}"


def _lines(data: YamlMap) -> dict[str, int]:
    """Field path → line: the top-level fields, the start pose's and parameter files' items,
    and each node and parameter under ``parameters``."""
    lines = {str(k): v for k, v in data.key_lines.items()}
    for key in ("start", "parameter_files", "events"):
        if isinstance(data.get(key), YamlList):
            lines.update({f"{key}[{i}]": data[key].line_of(i) for i in range(len(data[key]))})
    if isinstance(data.get("parameters"), YamlMap):
        for node, block in data["parameters"].items():
            lines[f"parameters.{node}"] = data["parameters"].line_of(node)
            _block_lines(block, f"parameters.{node}.", "", lines)
    return lines


def _block_lines(block: Any, head: str, prefix: str, lines: dict[str, int]) -> None:
    if not isinstance(block, YamlMap):
        return
    for key, value in block.items():
        if isinstance(value, YamlMap):
            _block_lines(value, head, f"{prefix}{key}.", lines)
        else:
            lines[f"{head}{prefix}{key}"] = block.line_of(key)


def _short(value: Any, limit: int = 80) -> str:
    """``repr`` of a value, cut short for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


# --- the parameter overrides ------------------------------------------------------------------


def override_sets(scenario: Scenario) -> dict[str, ParameterSet]:
    """The scenario's ``parameters`` as one ParameterSet per node (fully qualified name), each
    value's ``where`` naming the scenario file and line. Raises :class:`ScenarioError` for a
    scenario built in code whose ``parameters`` are not ``{node: {name: value}}``."""
    try:
        flat = _parameters(scenario.parameters)
    except Exception as exc:
        ctx = getattr(exc, "context", None) or {}
        at = ".".join(map(str, ctx.get("at", ())))
        raise ScenarioError(f"{scenario.where('parameters' + ('.' + at if at else ''))}: "
                            f"expected {ctx.get('expected', exc)}, got "
                            f"{_short(ctx.get('got'))}") from None
    out: dict[str, ParameterSet] = {}
    for node, values in flat.items():
        fqn = "/" + node.strip().strip("/")
        block = ParameterSet(fqn, dict(values), source=str(scenario.source or "scenario"))
        if scenario.source is not None:
            block.lines = {name: scenario.lines.get(f"parameters.{node}.{name}", 0)
                           for name in values}
        out[fqn] = out[fqn].merged(block) if fqn in out else block
    return out


# --- the start pose against the world and the map -------------------------------------------


def start_pose_warnings(scenario: Scenario, world: "World", grid: "OccupancyGrid | None") -> list[str]:
    """Warnings (``file:line: ...``) for a start pose inside an obstacle of ``world`` or outside
    ``grid`` (or on a cell the map marks occupied). The session still starts there: a teacher
    may mean it, and the robot's collision is then visible."""
    if scenario.start is not None:
        x, y = scenario.start[0], scenario.start[1]
        where = (f"{scenario.source}:{scenario.lines.get('start', 1)}: field 'start'"
                 if scenario.source is not None else "scenario: field 'start'")
    else:
        x, y = world.start_pose.x, world.start_pose.y
        line = f":{world.start_line}" if world.start_line else ""
        where = f"{world.source}{line}: start_pose"
    out = []
    obstacle = world.obstacle_at(x, y)
    if obstacle is not None:
        out.append(f"{where}: the robot starts at ({x:g}, {y:g}), inside {obstacle} of the world "
                   f"{world.source}; it starts in collision")
    if grid is not None:
        cell = _map_cell(grid, x, y)
        if cell is None:
            info = grid.info
            out.append(f"{where}: the robot starts at ({x:g}, {y:g}), outside the map "
                       f"({info.width} x {info.height} cells of {info.resolution:g} m from "
                       f"({info.origin.position.x:g}, {info.origin.position.y:g}))")
        elif obstacle is None and int(grid.data[cell]) == 100:
            out.append(f"{where}: the robot starts at ({x:g}, {y:g}), on a cell the map marks "
                       f"occupied")
    return out


def _map_cell(grid: "OccupancyGrid", x: float, y: float) -> int | None:
    """Index into ``grid.data`` of the cell under (x, y), or None off the map."""
    info = grid.info
    o = info.origin
    yaw = float(o.orientation.yaw())
    dx, dy = x - o.position.x, y - o.position.y
    c, s = math.cos(yaw), math.sin(yaw)
    mx = math.floor((c * dx + s * dy) / info.resolution)
    my = math.floor((-s * dx + c * dy) / info.resolution)
    if 0 <= mx < info.width and 0 <= my < info.height:
        return my * info.width + mx
    return None
