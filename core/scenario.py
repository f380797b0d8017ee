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
from dataclasses import dataclass, fields
from pathlib import Path

import yaml

from core import paths
from core.sim.encoders import ENCODER_NOISE_PRESETS
from core.sim.lidar import LIDAR_PRESETS

LOCALIZATION_MODES = ("ground_truth",)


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


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file ({exc.strerror})") from exc
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)  # nodes only: nothing is constructed
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}:1: a scenario is a mapping of fields, got {type(data).__name__}")
    lines = {k.value: k.start_mark.line + 1 for k, _ in node.value} if node is not None else {}
    return _build(path, data, lines)


def _build(path: Path, data: dict, lines: dict[str, int]) -> Scenario:
    known = {f.name for f in fields(Scenario)} - {"source"}

    def fail(key: str, expected: str) -> ScenarioError:
        return ScenarioError(f"{path}:{lines.get(key, 1)}: field '{key}': expected {expected}, "
                             f"got {data.get(key)!r}")

    for key in data:
        if key not in known:
            raise ScenarioError(f"{path}:{lines.get(key, 1)}: unknown field '{key}' "
                                f"(known: {', '.join(sorted(known))})")
    scenario = Scenario(source=path)
    base = path.parent
    if "name" in data:
        scenario.name = str(data["name"])
    for key in ("world", "robot", "nav2_params"):
        if key in data:
            if not isinstance(data[key], str):
                raise fail(key, "a file path")
            setattr(scenario, key, (base / data[key]).resolve())
    if "map" in data:
        if data["map"] is not None and not isinstance(data["map"], str):
            raise fail("map", "a map_server YAML path or null (no map: SLAM)")
        scenario.map = None if data["map"] is None else (base / data["map"]).resolve()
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
        start = data["start"]
        if (not isinstance(start, list) or len(start) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in start)):
            raise fail("start", "[x, y, yaw_degrees] (three numbers)")
        scenario.start = (float(start[0]), float(start[1]), math.radians(float(start[2])))
    return scenario


def _choice(data: dict, key: str, options: list[str], scenario: Scenario, fail) -> None:
    if key in data:
        if data[key] not in options:
            raise fail(key, "one of " + ", ".join(options))
        setattr(scenario, key, data[key])
