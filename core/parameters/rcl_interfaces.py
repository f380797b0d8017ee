"""The parameter messages of rcl_interfaces, as dataclasses with their ROS field names.

``ParameterDescriptor`` says what a parameter is (type, description, range, read-only);
``SetParametersResult`` is the answer to a set, with ``successful`` and ``reason``. The type
names are rclcpp's (``rclcpp::to_string(ParameterType)``), so refusals read as in ROS 2.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

ParameterValue = bool | int | float | str | list


class ParameterType(enum.IntEnum):
    """rcl_interfaces/msg/ParameterType."""

    PARAMETER_NOT_SET = 0
    PARAMETER_BOOL = 1
    PARAMETER_INTEGER = 2
    PARAMETER_DOUBLE = 3
    PARAMETER_STRING = 4
    PARAMETER_BYTE_ARRAY = 5
    PARAMETER_BOOL_ARRAY = 6
    PARAMETER_INTEGER_ARRAY = 7
    PARAMETER_DOUBLE_ARRAY = 8
    PARAMETER_STRING_ARRAY = 9

    @property
    def type_name(self) -> str:
        """rclcpp's name for the type: ``double``, ``string_array``, ``not set``."""
        return "not set" if self is ParameterType.PARAMETER_NOT_SET else self.name[10:].lower()

    @property
    def is_array(self) -> bool:
        return self.value >= ParameterType.PARAMETER_BYTE_ARRAY

    @property
    def element(self) -> "ParameterType":
        """The item type of an array type (``double_array`` → ``double``)."""
        return _ELEMENT.get(self, self)


_ELEMENT = {ParameterType.PARAMETER_BOOL_ARRAY: ParameterType.PARAMETER_BOOL,
            ParameterType.PARAMETER_INTEGER_ARRAY: ParameterType.PARAMETER_INTEGER,
            ParameterType.PARAMETER_DOUBLE_ARRAY: ParameterType.PARAMETER_DOUBLE,
            ParameterType.PARAMETER_STRING_ARRAY: ParameterType.PARAMETER_STRING}
_ARRAY_OF = {v: k for k, v in _ELEMENT.items()}


def scalar_type_of(value: Any) -> ParameterType:
    """The ROS 2 parameter type of one Python scalar (``PARAMETER_NOT_SET`` if none fits)."""
    if isinstance(value, bool):
        return ParameterType.PARAMETER_BOOL
    if isinstance(value, int):
        return ParameterType.PARAMETER_INTEGER
    if isinstance(value, float):
        return ParameterType.PARAMETER_DOUBLE
    if isinstance(value, str):
        return ParameterType.PARAMETER_STRING
    return ParameterType.PARAMETER_NOT_SET


def type_of(value: Any) -> ParameterType:
    """The ROS 2 parameter type of a Python value; arrays must hold one scalar type.

    An empty list has no type of its own (``PARAMETER_NOT_SET``): it fits any array parameter."""
    if isinstance(value, (list, tuple)):
        kinds = {scalar_type_of(v) for v in value}
        if len(kinds) != 1:
            return ParameterType.PARAMETER_NOT_SET
        return _ARRAY_OF.get(kinds.pop(), ParameterType.PARAMETER_NOT_SET)
    return scalar_type_of(value)


def array_of(element: ParameterType) -> ParameterType:
    """The array type whose items are ``element``."""
    return _ARRAY_OF[element]


@dataclass
class FloatingPointRange:
    """rcl_interfaces/msg/FloatingPointRange: ``from_value`` ≤ v ≤ ``to_value``; ``step`` 0 = any."""

    from_value: float = 0.0
    to_value: float = 0.0
    step: float = 0.0

    def contains(self, v: float) -> bool:
        """rclcpp's check: the ends are matched within 100 ulp, a step from ``from_value``."""
        if _close(v, self.from_value) or _close(v, self.to_value):
            return True
        if not self.from_value <= v <= self.to_value:  # also refuses NaN (rclcpp lets it pass)
            return False
        if self.step == 0.0:
            return True
        steps = round((v - self.from_value) / self.step)
        return _close(v, self.from_value + steps * self.step)


@dataclass
class IntegerRange:
    """rcl_interfaces/msg/IntegerRange: ``from_value`` ≤ v ≤ ``to_value``; ``step`` 0 = any."""

    from_value: int = 0
    to_value: int = 0
    step: int = 0

    def contains(self, v: int) -> bool:
        if v in (self.from_value, self.to_value):
            return True
        if not self.from_value <= v <= self.to_value:
            return False
        return self.step == 0 or (v - self.from_value) % self.step == 0


def _close(x: float, y: float, ulp: float = 100.0) -> bool:
    if not (math.isfinite(x) and math.isfinite(y)):
        return x == y
    return abs(x - y) <= 2.220446049250313e-16 * abs(x + y) * ulp


@dataclass
class ParameterDescriptor:
    """rcl_interfaces/msg/ParameterDescriptor (a range list holds at most one range, as in ROS)."""

    name: str = ""
    type: ParameterType = ParameterType.PARAMETER_NOT_SET
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: list[FloatingPointRange] = field(default_factory=list)
    integer_range: list[IntegerRange] = field(default_factory=list)

    def range_text(self) -> str:
        """The range in words (``0.0 to 2.0, step 0.1``), or "" when there is none."""
        for r in (*self.floating_point_range, *self.integer_range):
            step = f", step {r.step}" if r.step else ""
            return f"{r.from_value} to {r.to_value}{step}"
        return ""


@dataclass
class SetParametersResult:
    """rcl_interfaces/msg/SetParametersResult."""

    successful: bool = True
    reason: str = ""


def is_finite_number(value: Any) -> bool:
    return not isinstance(value, float) or math.isfinite(value)
