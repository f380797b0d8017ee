"""String → message conversion for Nav2 BT ports (nav2_behavior_tree ``bt_utils.hpp``'s
``BT::convertFromString``), and the few Nav2/std_msgs messages the BT nodes pass around that
core.messages lacks.

Text formats follow Nav2 main a3a9704 (``BT::convertFromString`` specialisations), fields
separated by ``;``:

* Point ``x;y;z``; Quaternion ``x;y;z;w``;
* PoseStamped ``stamp_ns;frame_id;x;y;z;qx;qy;qz;qw`` (9 fields, the stamp in integer ns);
* list[PoseStamped] 9·n fields; Goals and Path ``stamp_ns;frame_id`` + 9·n fields;
* list[WaypointStatus] 13·n fields ``status;index;<9 pose fields>;error_code;error_msg``;
* list[int] / list[str] ``a;b;c``.

Any of them may instead be ``json:{...}`` with the ROS field names (Nav2's json_utils), e.g.
``json:{"header": {"frame_id": "map"}, "pose": {"position": {"x": 1.0}}}``.

Differences from Nav2, on purpose: Nav2's Path parser writes each pose's stamp into the path
header and leaves the pose stamps at zero (a bug); here each pose keeps its own stamp. Goals
also accept the header-less 9·n form (Jazzy's ``vector<PoseStamped>`` goals).
"""

from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from typing import Any

from core.bt.ports import parse_float, parse_int, parse_list_of_str, register_converter
from core.messages import (Goals, Header, Path, Point, Pose, PoseStamped, Quaternion, Time)


# --- messages core.messages does not have ---------------------------------------------------


@dataclass
class String:
    """std_msgs/String (the selector topics carry one)."""

    data: str = ""


@dataclass
class WaypointStatus:
    """nav2_msgs/WaypointStatus (Nav2 main)."""

    PENDING = 0
    COMPLETED = 1
    SKIPPED = 2
    FAILED = 3

    waypoint_status: int = 0
    waypoint_index: int = 0
    waypoint_pose: PoseStamped = field(default_factory=PoseStamped)
    error_code: int = 0
    error_msg: str = ""


@dataclass
class TrackingFeedback:
    """nav2_msgs/TrackingFeedback (Nav2 main), FollowPath's ``tracking_feedback`` output.

    ``position_tracking_error`` > 0: the robot is left of the path; ``heading_tracking_error``
    > 0: the robot's heading is rotated right of the path direction."""

    header: Header = field(default_factory=Header)
    position_tracking_error: float = 0.0
    heading_tracking_error: float = 0.0
    current_path_index: int = 0
    robot_pose: PoseStamped = field(default_factory=PoseStamped)
    distance_to_goal: float = 0.0
    speed: float = 0.0
    remaining_path_length: float = 0.0


# --- JSON ------------------------------------------------------------------------------------


def _from_json(typ: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(typ)
    if origin is list:
        (item,) = typing.get_args(typ)
        if not isinstance(value, list):
            raise ValueError(f"{where}: expected a JSON array")
        return [_from_json(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if dataclasses.is_dataclass(typ):
        if not isinstance(value, dict):
            raise ValueError(f"{where}: expected a JSON object for {typ.__name__}")
        hints = typing.get_type_hints(typ)
        names = {f.name for f in dataclasses.fields(typ)}
        unknown = [k for k in value if k not in names and k != "__type"]
        if unknown:
            raise ValueError(f"{where}: {typ.__name__} has no field {unknown[0]!r} "
                             f"(fields: {', '.join(sorted(names))})")
        return typ(**{k: _from_json(hints[k], v, f"{where}.{k}")
                      for k, v in value.items() if k != "__type"})
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true/false, got {value!r}")
        return value
    return value


def parse_json(text: str, typ: Any) -> Any:
    """``json:{...}`` text (after the prefix) → an instance of ``typ``."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"invalid JSON ({exc})") from None
    name = getattr(typ, "__name__", str(typ))
    return _from_json(typ, obj, name)


# --- semicolon formats -----------------------------------------------------------------------


def _parts(text: str) -> list[str]:
    return [p.strip() for p in text.split(";")] if text.strip() else []


def _stamp(text: str) -> Time:
    return Time.from_nanoseconds(parse_int(text))


def _pose_stamped(p: list[str]) -> PoseStamped:
    x, y, z, qx, qy, qz, qw = (parse_float(v) for v in p[2:9])
    return PoseStamped(Header(_stamp(p[0]), p[1]),
                       Pose(Point(x, y, z), Quaternion(qx, qy, qz, qw)))


def _json_or(text: str, typ: Any):
    t = text.strip()
    return parse_json(t[5:], typ) if t.startswith("json:") else None


def point_from_string(text: str) -> Point:
    """``x;y;z`` → Point."""
    j = _json_or(text, Point)
    if j is not None:
        return j
    p = _parts(text)
    if len(p) != 3:
        raise ValueError(f"'{text}' is not a Point: expected 3 numbers 'x;y;z', "
                         f"got {len(p)} fields")
    return Point(*(parse_float(v) for v in p))


def quaternion_from_string(text: str) -> Quaternion:
    """``x;y;z;w`` → Quaternion."""
    j = _json_or(text, Quaternion)
    if j is not None:
        return j
    p = _parts(text)
    if len(p) != 4:
        raise ValueError(f"'{text}' is not a Quaternion: expected 4 numbers 'x;y;z;w', "
                         f"got {len(p)} fields")
    return Quaternion(*(parse_float(v) for v in p))


_POSE_FORMAT = "'stamp_ns;frame_id;x;y;z;qx;qy;qz;qw'"


def pose_stamped_from_string(text: str) -> PoseStamped:
    """``stamp_ns;frame_id;x;y;z;qx;qy;qz;qw`` → PoseStamped."""
    j = _json_or(text, PoseStamped)
    if j is not None:
        return j
    p = _parts(text)
    if len(p) != 9:
        raise ValueError(f"'{text}' is not a PoseStamped: expected 9 fields {_POSE_FORMAT}, "
                         f"got {len(p)}")
    return _pose_stamped(p)


def _poses(p: list[str], what: str, text: str) -> list[PoseStamped]:
    if len(p) % 9:
        raise ValueError(f"'{text}' is not a {what}: expected 9 fields {_POSE_FORMAT} per pose, "
                         f"got {len(p)} fields")
    return [_pose_stamped(p[i:i + 9]) for i in range(0, len(p), 9)]


def pose_list_from_string(text: str) -> list[PoseStamped]:
    """9·n fields → list of PoseStamped (Nav2 ``std::vector<PoseStamped>``)."""
    j = _json_or(text, list[PoseStamped])
    if j is not None:
        return j
    return _poses(_parts(text), "list of PoseStamped", text)


def goals_from_string(text: str) -> Goals:
    """``stamp_ns;frame_id`` + 9·n fields → Goals (also 9·n fields, with an empty header)."""
    j = _json_or(text, Goals)
    if j is not None:
        return j
    p = _parts(text)
    if len(p) % 9 == 0:
        return Goals(Header(), _poses(p, "Goals", text))
    if len(p) < 2 or (len(p) - 2) % 9:
        raise ValueError(f"'{text}' is not a Goals: expected 'stamp_ns;frame_id' and 9 fields "
                         f"per goal, got {len(p)} fields")
    return Goals(Header(_stamp(p[0]), p[1]), _poses(p[2:], "Goals", text))


def path_from_string(text: str) -> Path:
    """``stamp_ns;frame_id`` + 9·n fields → Path."""
    j = _json_or(text, Path)
    if j is not None:
        return j
    p = _parts(text)
    if len(p) < 2 or (len(p) - 2) % 9:
        raise ValueError(f"'{text}' is not a Path: expected 'stamp_ns;frame_id' and 9 fields "
                         f"per pose, got {len(p)} fields")
    return Path(Header(_stamp(p[0]), p[1]), _poses(p[2:], "Path", text))


def waypoint_statuses_from_string(text: str) -> list[WaypointStatus]:
    """13·n fields ``status;index;<pose>;error_code;error_msg`` → list of WaypointStatus."""
    j = _json_or(text, list[WaypointStatus])
    if j is not None:
        return j
    p = _parts(text)
    if len(p) % 13:
        raise ValueError(f"'{text}' is not a list of WaypointStatus: expected 13 fields per "
                         f"waypoint, got {len(p)}")
    return [WaypointStatus(parse_int(p[i]), parse_int(p[i + 1]), _pose_stamped(p[i + 2:i + 11]),
                           parse_int(p[i + 11]), p[i + 12]) for i in range(0, len(p), 13)]


def int_list_from_string(text: str) -> list[int]:
    """``101;107`` → [101, 107] (BT.CPP ``std::vector<int>``)."""
    return [parse_int(v) for v in parse_list_of_str(text)]


PoseList = list[PoseStamped]
IntList = list[int]
StrList = list[str]
WaypointStatusList = list[WaypointStatus]

_registered = False


def register_nav2_converters() -> None:
    """Register the converters above with core.bt.ports (idempotent)."""
    global _registered
    if _registered:
        return
    for typ, fn in [(Point, point_from_string), (Quaternion, quaternion_from_string),
                    (PoseStamped, pose_stamped_from_string), (PoseList, pose_list_from_string),
                    (Goals, goals_from_string), (Path, path_from_string),
                    (WaypointStatusList, waypoint_statuses_from_string),
                    (IntList, int_list_from_string), (StrList, parse_list_of_str)]:
        register_converter(typ, fn)
    _registered = True


# --- goal containers ---------------------------------------------------------------------------


def goal_list(value: Any) -> list[PoseStamped]:
    """The poses of a Goals message (Nav2 main) or of a plain list (Jazzy); [] for None."""
    if value is None:
        return []
    if isinstance(value, Goals):
        return list(value.goals)
    if isinstance(value, (list, tuple)):
        return list(value)
    raise TypeError(f"expected nav_msgs/Goals or a list of PoseStamped, got {type(value).__name__}")


def same_container(template: Any, poses: list[PoseStamped]) -> Any:
    """``poses`` in the container kind of ``template``: Goals (same header) or a list."""
    if isinstance(template, Goals):
        return Goals(template.header, poses)
    if template is None:
        return Goals(Header(), poses)
    return poses
