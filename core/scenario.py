"""Scenario files: which world, map, robot, sensors, noise, start pose and seed a session uses.

A scenario is YAML (scenarios/*.yaml); every field is optional and defaults to the lab.
Example::

    name: lab
    world: ../maps/lab_world.yaml     # paths are relative to the scenario file
    map: ../maps/lab.yaml
    robot: ../urdf/p3dx.urdf
    lidar: rplidar_a2                 # rplidar_a2 | sick_lms200 | hokuyo_utm30lx
    encoder_noise: low                # ideal | low | medium | high
    people: true
    seed: 0
    start: [1.45, 1.0, 90]            # x, y (m), yaw (degrees); default: the world's start
    localization: ground_truth        # where map → odom comes from
    navigation: true                  # run the Nav2 servers and the bt_navigator
    nav2_params: params/nav2_params.yaml  # a Nav2 parameter file (ROS 2 YAML), loaded unmodified
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from core import paths
from core.io.yaml_files import YamlFileError, YamlList, YamlMap, load_yaml_with_lines
from core.sim.encoders import ENCODER_NOISE_PRESETS
from core.sim.lidar import LIDAR_PRESETS

if TYPE_CHECKING:
    from core.messages import OccupancyGrid
    from core.sim.world import World

LOCALIZATION_MODES = ("ground_truth",)
MAX_COORDINATE = 1e5  # m: a start pose further out than 100 km is a typo, and breaks the physics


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
    people: bool = True
    seed: int = 0
    start: tuple[float, float, float] | None = None  # x, y, yaw (radians)
    localization: str = "ground_truth"
    navigation: bool = True
    nav2_params: Path = paths.SCENARIOS / "params" / "nav2_params.yaml"
    source: Path | None = None
    lines: dict[str, int] = field(default_factory=dict)  # field name -> line in ``source``
    warnings: list[str] = field(default_factory=list)  # what loads but looks wrong (file:line)


_NOT_FIELDS = {"source", "lines", "warnings"}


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
    scenario = _build(path, data, {str(k): v for k, v in data.key_lines.items()})
    scenario.warnings = warnings
    return scenario


def _build(path: Path, data: YamlMap, lines: dict[str, int]) -> Scenario:
    known = {f.name for f in fields(Scenario)} - _NOT_FIELDS

    def fail(key: str, expected: str) -> ScenarioError:
        return ScenarioError(f"{path}:{lines.get(key, 1)}: field '{key}': expected {expected}, "
                             f"got {_short(data.get(key))}")

    for key in data:
        if key not in known:
            raise ScenarioError(f"{path}:{lines.get(str(key), 1)}: unknown field {_short(key)} "
                                f"(known: {', '.join(sorted(known))})")
    scenario = Scenario(source=path, lines=dict(lines))
    base = path.parent
    if "name" in data:
        scenario.name = str(data["name"])
    for key in ("world", "robot", "nav2_params"):
        if key in data:
            setattr(scenario, key, _file(base, data[key], fail(key, "a file path")))
    if "map" in data:
        expected = fail("map", "a map_server YAML path or null (no map: SLAM)")
        scenario.map = None if data["map"] is None else _file(base, data["map"], expected)
    _choice(data, "lidar", sorted(LIDAR_PRESETS), scenario, fail)
    _choice(data, "encoder_noise", sorted(ENCODER_NOISE_PRESETS), scenario, fail)
    _choice(data, "localization", list(LOCALIZATION_MODES), scenario, fail)
    for key in ("people", "navigation"):
        if key in data:
            if not isinstance(data[key], bool):
                raise fail(key, "true or false")
            setattr(scenario, key, data[key])
    if "seed" in data:
        if not isinstance(data["seed"], int) or isinstance(data["seed"], bool) or data["seed"] < 0:
            raise fail("seed", "a non-negative integer")
        scenario.seed = data["seed"]
    if "start" in data:
        scenario.start = _start(path, data["start"], lines.get("start", 1), fail)
    return scenario


def _short(value: Any, limit: int = 80) -> str:
    """``repr`` of a value, cut short for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _file(base: Path, value: Any, error: ScenarioError) -> Path:
    if not isinstance(value, str) or not value:
        raise error
    try:
        return (base / value).resolve()
    except (OSError, ValueError):  # an embedded NUL byte, a name too long for the OS
        raise error from None


def _start(path: Path, start: Any, line: int, fail: Callable[[str, str], ScenarioError]
           ) -> tuple[float, float, float]:
    if (not isinstance(start, list) or len(start) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in start)):
        raise fail("start", "[x, y, yaw_degrees] (three numbers)")
    for i, (name, limit) in enumerate((("x", MAX_COORDINATE), ("y", MAX_COORDINATE),
                                       ("yaw_degrees", math.inf))):
        value = start[i]
        item_line = start.line_of(i) if isinstance(start, YamlList) else line
        bound = f" within ±{limit:g} m" if math.isfinite(limit) else ""
        if not math.isfinite(value) or abs(value) > limit:
            raise ScenarioError(f"{path}:{item_line}: field 'start[{i}]' ({name}): expected a "
                                f"finite number{bound}, got {value!r}")
    return float(start[0]), float(start[1]), math.radians(float(start[2]))


def _choice(data: dict, key: str, options: list[str], scenario: Scenario, fail) -> None:
    if key in data:
        if data[key] not in options:
            raise fail(key, "one of " + ", ".join(options))
        setattr(scenario, key, data[key])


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
