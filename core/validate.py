"""Checks for the values that cross navlab's command API (the Session's public methods).

Every number a script, the GUI or a grader hands to a command is checked here before anything
changes: a refused command raises :class:`CommandError` naming the command, the argument, what
was expected and what was got, and the running session is left exactly as it was.

    >>> coordinate("go_to_pose", "x", float("nan"))
    Traceback (most recent call last):
    core.validate.CommandError: go_to_pose: x must be a finite number within ±1e6 m, got nan

The bounds are documented limits, not physics: they keep every later computation (grid cells,
nanosecond durations, quaternions) finite.
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

MAX_POSITION_M = 1e6  # |x|, |y| of any pose, goal, waypoint or obstacle
MAX_ANGLE_RAD = 1e6  # |yaw| of a pose, |angle| of a spin
MAX_DURATION_S = 86_400.0  # one day of simulated time: time_allowance, step, run, timeout
MAX_SPEED = 1e3  # |m/s| or |rad/s| of a velocity command (the robot clamps to its own limits)
MAX_POSES = 10_000  # poses in one go_through_poses / follow_waypoints
MIN_OBSTACLE_SIZE_M = 0.01
MAX_OBSTACLE_SIZE_M = 100.0
MAX_OBSTACLES = 10_000  # boxes dropped with add_obstacle
MAX_SHOWN_CHARS = 40  # how much of a refused value a message quotes


class CommandError(ValueError):
    """A command refused at the API boundary; the session did not change."""


def shown(value: Any) -> str:
    """``value`` as a message quotes it: short, whatever its size."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** MAX_SHOWN_CHARS:
        return f"a {len(str(abs(value)))}-digit integer"
    text = repr(value)
    return text if len(text) <= MAX_SHOWN_CHARS else text[:MAX_SHOWN_CHARS] + "..."


def _bound(value: float) -> str:
    """1e6 for 1e+06, 86400 for 86400.0."""
    return f"{value:g}".replace("e+0", "e").replace("e+", "e")


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def number(command: str, name: str, value: Any, lo: float, hi: float, unit: str = "",
           note: str = "") -> float:
    """``value`` as a float if it is a real number with lo <= value <= hi, else CommandError.

    A symmetric range reads "within ±hi", another "in [lo, hi]"; ``note`` is appended to the
    expectation (e.g. "(0: no limit)")."""
    unit_text = f" {unit}" if unit else ""
    expected = (f"within ±{_bound(hi)}{unit_text}" if lo == -hi
                else f"in [{_bound(lo)}, {_bound(hi)}]{unit_text}")
    if note:
        expected += f" {note}"
    if _is_number(value):
        try:
            result = float(value)
        except (OverflowError, ValueError):
            result = math.nan
        if lo <= result <= hi:  # False for NaN
            return result
    raise CommandError(f"{command}: {name} must be a finite number {expected}, got {shown(value)}")


def coordinate(command: str, name: str, value: Any) -> float:
    """A position in metres, within ±MAX_POSITION_M."""
    return number(command, name, value, -MAX_POSITION_M, MAX_POSITION_M, "m")


def angle(command: str, name: str, value: Any) -> float:
    """An angle in radians, within ±MAX_ANGLE_RAD."""
    return number(command, name, value, -MAX_ANGLE_RAD, MAX_ANGLE_RAD, "rad")


def duration(command: str, name: str, value: Any, note: str = "") -> float:
    """A duration in seconds, in [0, MAX_DURATION_S]."""
    return number(command, name, value, 0.0, MAX_DURATION_S, "s", note)


def speed(command: str, name: str, value: Any, unit: str = "m/s") -> float:
    """A velocity, within ±MAX_SPEED."""
    return number(command, name, value, -MAX_SPEED, MAX_SPEED, unit)


def pose(command: str, x: Any, y: Any, yaw: Any, prefix: str = "") -> tuple[float, float, float]:
    """(x, y, yaw) checked; ``prefix`` names the pose in a list ("poses[2].")."""
    return (coordinate(command, f"{prefix}x", x), coordinate(command, f"{prefix}y", y),
            angle(command, f"{prefix}yaw", yaw))


def _triple(command: str, name: str, value: Any) -> tuple[Any, Any, Any]:
    if hasattr(value, "x") and hasattr(value, "y") and hasattr(value, "yaw"):  # a Pose2D
        return value.x, value.y, value.yaw
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 3:
        return value[0], value[1], value[2]
    raise CommandError(f"{command}: {name} must be a pose (x, y, yaw), got {shown(value)}")


def pose_list(command: str, name: str, value: Any) -> list[tuple[float, float, float]]:
    """A list of at most MAX_POSES poses (x, y, yaw), each checked."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise CommandError(f"{command}: {name} must be a list of poses (x, y, yaw), "
                           f"got {shown(value)}")
    items = list(itertools.islice(value, MAX_POSES + 1))  # bounded even for an endless iterator
    if len(items) > MAX_POSES:
        raise CommandError(f"{command}: {name} must hold at most {MAX_POSES} poses, got more")
    return [pose(command, *_triple(command, f"{name}[{i}]", p), prefix=f"{name}[{i}].")
            for i, p in enumerate(items)]


def text(command: str, name: str, value: Any, optional: bool = False) -> str:
    """A str (or None, read as "", where ``optional``)."""
    if value is None and optional:
        return ""
    if isinstance(value, str):
        return value
    expected = "a string or None" if optional else "a string"
    raise CommandError(f"{command}: {name} must be {expected}, got {shown(value)}")
