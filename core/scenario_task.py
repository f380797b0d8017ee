"""What a scenario asks a headless run to do: the task, how long, and what happens on the way.

These are the layouts of a scenario file's ``task`` and ``events`` fields (core.scenario holds
them; core.run_scenario carries them out)::

    task:                         # one of:
      kind: goal                  #   goal: NavigateToPose to ``pose``
      pose: [4.6, 3.9, 0]         #     x, y (m), yaw (degrees), in map
      tree: ../trees/x.xml        #     optional: the navigator's tree for this task
    # kind: goals,  poses: [[x, y, yaw], ...]   one NavigateToPose after another (stops at a failure)
    # kind: waypoints, poses: [...]             nav2's waypoint_follower (FollowWaypoints)
    # kind: through_poses, poses: [...]         NavigateThroughPoses
    # kind: explore                             frontier exploration (Session.explore, with SLAM)
    # kind: tree, tree: ../trees/t.xml          a behavior tree run freely, no goal
    duration: 60                  # simulated seconds at most (default 120)
    end: task                     # task: stop when the task ends (default) | duration: run it all
    events:                       # things that happen at given simulated times
      - {at: 5.0, kind: obstacle, center: [3.0, 2.1], size: [0.6, 0.6], yaw: 0}
      - {at: 8.0, kind: kidnap, pose: [6.0, 5.5, 180]}   # the robot picked up and put down

Every field is checked as the rest of a scenario: ``file:line: field 'task.pose': expected ...``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

from pydantic import ValidationInfo

from core.io.file_models import FileModel, check, expected, tagged_union
from core.validate import MAX_DURATION_S, MAX_OBSTACLE_SIZE_M, MAX_POSES, MIN_OBSTACLE_SIZE_M

END_CONDITIONS = ("task", "duration")
DEFAULT_DURATION_S = 120.0
MAX_EVENTS = 1000
MAX_COORDINATE = 1e5  # m, as a scenario's start pose
NAV_TASKS = ("goal", "goals", "waypoints", "through_poses")


def _number(value: Any, lo: float = -MAX_COORDINATE, hi: float = MAX_COORDINATE) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise expected("a finite number", value)
    if not lo <= value <= hi:
        raise expected(f"a number in [{lo:g}, {hi:g}]", value)
    return float(value)


def _pose(value: Any) -> tuple[float, float, float]:
    """``[x, y, yaw_degrees]`` → ``(x, y, yaw radians)``."""
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise expected("[x, y, yaw_degrees] (three numbers)", value)
    for i, v in enumerate(value):
        if not math.isfinite(v) or (i < 2 and abs(v) > MAX_COORDINATE):
            raise expected(f"a finite number{' within ±1e+05 m' if i < 2 else ''}", v, at=(i,))
    return float(value[0]), float(value[1]), math.radians(float(value[2]))


def _poses(value: Any) -> list[tuple[float, float, float]]:
    if not isinstance(value, (list, tuple)) or not value or len(value) > MAX_POSES:
        raise expected(f"a list of 1 to {MAX_POSES} poses [x, y, yaw_degrees]", value)
    out = []
    for i, item in enumerate(value):
        try:
            out.append(_pose(item))
        except Exception as exc:
            ctx = getattr(exc, "context", None) or {}
            raise expected(ctx.get("expected", "[x, y, yaw_degrees]"), ctx.get("got", item),
                           at=(i,) + tuple(ctx.get("at", ()))) from None
    return out


def _point(value: Any) -> tuple[float, float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in value)):
        raise expected("[x, y] (two finite numbers, m)", value)
    return float(value[0]), float(value[1])


def _size(value: Any) -> tuple[float, float]:
    lo, hi = MIN_OBSTACLE_SIZE_M, MAX_OBSTACLE_SIZE_M
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and lo <= v <= hi for v in value)):
        raise expected(f"[size_x, size_y] (two numbers in [{lo:g}, {hi:g}] m)", value)
    return float(value[0]), float(value[1])


def _time(value: Any) -> float:
    return _number(value, 0.0, MAX_DURATION_S)


def _yaw(value: Any) -> float:
    return math.radians(_number(value, -1e6, 1e6))


def _tree_file(value: Any, info: ValidationInfo) -> Path:
    if not isinstance(value, str) or not value:
        raise expected("a behavior tree XML file path", value)
    try:
        return ((info.context or {}).get("base", Path(".")) / value).resolve()
    except (OSError, ValueError):
        raise expected("a behavior tree XML file path", value) from None




Pose = Annotated[tuple[float, float, float], check(_pose)]
Poses = Annotated[list[tuple[float, float, float]], check(_poses)]
TreeFile = Annotated[Path, check(_tree_file)]


class GoalTask(FileModel):
    """NavigateToPose to ``pose``."""

    kind: str
    pose: Pose
    tree: TreeFile | None = None


class PosesTask(FileModel):
    """``goals`` (NavigateToPose to each in turn), ``waypoints`` (FollowWaypoints) or
    ``through_poses`` (NavigateThroughPoses) over ``poses``."""

    kind: str
    poses: Poses
    tree: TreeFile | None = None


class ExploreTask(FileModel):
    """Frontier exploration of an unmapped world (Session.explore, with SLAM)."""

    kind: str


class TreeTask(FileModel):
    """A behavior tree run freely (no navigation goal) until its root returns."""

    kind: str
    tree: TreeFile


TASK_KINDS: dict[str, type[FileModel]] = {"goal": GoalTask, "goals": PosesTask,
                                          "waypoints": PosesTask, "through_poses": PosesTask,
                                          "explore": ExploreTask, "tree": TreeTask}
Task = tagged_union("kind", TASK_KINDS, "a task with kind: " + " | ".join(TASK_KINDS))


class ObstacleEvent(FileModel):
    """At ``at`` seconds a box the map does not know appears (Session.add_obstacle)."""

    at: Annotated[float, check(_time)]
    kind: str
    center: Annotated[tuple[float, float], check(_point)]
    size: Annotated[tuple[float, float], check(_size)] = (0.6, 0.6)
    yaw: Annotated[float, check(_yaw)] = 0.0


class KidnapEvent(FileModel):
    """At ``at`` seconds the robot is put down at ``pose`` without odometry or AMCL knowing
    (Session.teleport_robot)."""

    at: Annotated[float, check(_time)]
    kind: str
    pose: Pose


EVENT_KINDS: dict[str, type[FileModel]] = {"obstacle": ObstacleEvent, "kidnap": KidnapEvent}
Event = tagged_union("kind", EVENT_KINDS, "an event with kind: " + " | ".join(EVENT_KINDS))


def check_duration(value: Any) -> float:
    """A scenario's ``duration``: simulated seconds, > 0."""
    value = _number(value, 0.0, MAX_DURATION_S)
    if value <= 0.0:
        raise expected(f"a number of seconds in (0, {MAX_DURATION_S:g}]", value)
    return value


def check_end(value: Any) -> str:
    if value not in END_CONDITIONS:
        raise expected("one of " + ", ".join(END_CONDITIONS), value)
    return value


def check_events(value: Any) -> Any:
    if not isinstance(value, list) or len(value) > MAX_EVENTS:
        raise expected(f"a list of at most {MAX_EVENTS} events", value)
    return value
