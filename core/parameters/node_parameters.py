"""The parameters of one node, as rclcpp's NodeParameters keeps them.

A node declares each parameter with a descriptor and a default; the value it starts with is the
override from the parameter file when there is one. ``set_parameters_atomically`` is the
transaction of the issue: type and range are checked against the descriptors, then the node's
own on-set callbacks may refuse the combination (rclcpp's ``add_on_set_parameters_callback``),
then the values are stored and the post-set callbacks apply them. A refusal changes nothing.

Where we differ from rclcpp, on purpose:
* an integer is accepted for a double parameter (and stored as a double): a hand-written ``1``
  in a YAML file is common and harmless; rclcpp refuses it with "Wrong parameter type";
* NaN is refused for every double (rclcpp's range check lets NaN through), and strings and
  arrays are bounded in size, since values come from browsers and files.
"""

from __future__ import annotations

import copy
import math
from typing import Any, Callable, Iterable, Mapping

from core.parameters.rcl_interfaces import (ParameterDescriptor, ParameterType, ParameterValue,
                                            SetParametersResult, type_of)

MAX_STRING_CHARS = 65_536
MAX_ARRAY_ITEMS = 10_000

OnSetCallback = Callable[[dict[str, ParameterValue]], SetParametersResult]
PostSetCallback = Callable[[dict[str, ParameterValue]], None]


class ParameterError(ValueError):
    """A parameter that cannot be declared, read or set; the message says which and why."""


class ParameterNotDeclaredError(ParameterError, KeyError):
    """rclcpp::exceptions::ParameterNotDeclaredException."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def check_value(descriptor: ParameterDescriptor, value: Any) -> tuple[ParameterValue, str]:
    """``(value as stored, "")`` when ``value`` fits ``descriptor``, else ``(value, reason)``.

    Reasons use rclcpp's wording for type and range refusals."""
    name, want = descriptor.name, descriptor.type
    value = _coerce(value, want)
    got = type_of(value)
    if isinstance(value, (list, tuple)) and not value and want.is_array:
        got = want  # an empty array fits any array type
    if got is ParameterType.PARAMETER_NOT_SET:
        return value, (f"parameter {{{name}}}: expected {want.type_name}, got {_describe(value)}")
    if not descriptor.dynamic_typing and got is not want:
        return value, (f"Wrong parameter type, parameter {{{name}}} is of type "
                       f"{{{want.type_name}}}, setting it to {{{got.type_name}}} is not allowed.")
    reason = _check_size_and_finite(name, value)
    if reason:
        return value, reason
    return value, _check_range(descriptor, value)


def _coerce(value: Any, want: ParameterType) -> Any:
    if want is ParameterType.PARAMETER_DOUBLE and type(value) is int:
        return float(value)
    if want is ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, (list, tuple)):
        if all(type(v) in (int, float) for v in value):
            return [float(v) for v in value]
    if isinstance(value, tuple):
        return list(value)
    return value


def _describe(value: Any) -> str:
    text = repr(value)
    text = text if len(text) <= 80 else text[:77] + "..."
    if isinstance(value, (list, tuple)):
        return f"a list of mixed or unsupported items {text}"
    return f"{type(value).__name__} {text}"


def _check_size_and_finite(name: str, value: Any) -> str:
    items = value if isinstance(value, list) else [value]
    if len(items) > MAX_ARRAY_ITEMS:
        return f"parameter {{{name}}}: an array may hold at most {MAX_ARRAY_ITEMS} items, got {len(items)}"
    for v in items:
        if isinstance(v, str) and len(v) > MAX_STRING_CHARS:
            return f"parameter {{{name}}}: a string may hold at most {MAX_STRING_CHARS} characters, got {len(v)}"
        if isinstance(v, float) and math.isnan(v):
            return f"parameter {{{name}}}: expected a number, got nan"
    return ""


def _check_range(descriptor: ParameterDescriptor, value: Any) -> str:
    items = value if isinstance(value, list) else [value]
    for r, kind in ((descriptor.floating_point_range, "floating point"),
                    (descriptor.integer_range, "integer")):
        if r and any(not r[0].contains(v) for v in items):
            return (f"Parameter {{{descriptor.name}}} doesn't comply with {kind} range. "
                    f"(expected {descriptor.range_text()}, got {value!r})")
    return ""


class NodeParameters:
    """The declared parameters of node ``node_name`` (``/controller_server``)."""

    def __init__(self, node_name: str) -> None:
        self.node_name = "/" + node_name.strip("/")
        self._descriptors: dict[str, ParameterDescriptor] = {}
        self._values: dict[str, ParameterValue] = {}
        self._on_set: list[OnSetCallback] = []
        self._post_set: list[PostSetCallback] = []

    # --- declaring -----------------------------------------------------------------------------

    def declare_parameter(self, name: str, default: ParameterValue, descriptor: ParameterDescriptor,
                          override: ParameterValue | None = None, where: str = "") -> ParameterValue:
        """Declare ``name`` and give it ``override`` (from a file) or ``default``.

        Raises :class:`ParameterError` when the parameter exists, or the value does not fit the
        descriptor; the message names ``where`` (``file:line``) and the parameter."""
        if not name:
            raise ParameterError("parameter name must not be empty")
        if name in self._descriptors:
            raise ParameterError(f"parameter '{name}' has already been declared")
        descriptor = copy.deepcopy(descriptor)
        descriptor.name = name
        if descriptor.type is ParameterType.PARAMETER_NOT_SET:
            descriptor.type = type_of(default)
        stored, reason = check_value(descriptor, default)
        if reason:  # a bad default is our bug, not the user's
            raise ParameterError(f"{self.node_name}: default of '{name}': {reason}")
        if override is not None:
            stored, reason = check_value(descriptor, override)
            if reason:
                prefix = f"{where}: " if where else ""
                raise ParameterError(f"{prefix}node '{self.node_name}': parameter '{name}' could "
                                     f"not be set: {reason}")
        self._descriptors[name] = descriptor
        self._values[name] = stored
        return stored

    def add_on_set_parameters_callback(self, callback: OnSetCallback) -> None:
        """``callback(changes)`` may refuse a set; it must not change anything itself."""
        self._on_set.append(callback)

    def add_post_set_parameters_callback(self, callback: PostSetCallback) -> None:
        """``callback(changes)`` applies accepted values (re-plan, re-inflate, ...)."""
        self._post_set.append(callback)

    # --- reading -------------------------------------------------------------------------------

    def has_parameter(self, name: str) -> bool:
        return name in self._descriptors

    def list_parameters(self, prefixes: Iterable[str] = ()) -> list[str]:
        """Declared names, sorted; with ``prefixes`` only those under one of them."""
        heads = [p.rstrip(".") + "." for p in prefixes]
        names = sorted(self._descriptors)
        if not heads:
            return names
        return [n for n in names if any(n.startswith(h) or n == h[:-1] for h in heads)]

    def get_parameter(self, name: str) -> ParameterValue:
        self._require(name)
        return copy.copy(self._values[name])

    def get_parameters(self, names: Iterable[str]) -> list[ParameterValue]:
        return [self.get_parameter(n) for n in names]

    def describe_parameter(self, name: str) -> ParameterDescriptor:
        self._require(name)
        return copy.deepcopy(self._descriptors[name])

    def describe_parameters(self, names: Iterable[str]) -> list[ParameterDescriptor]:
        return [self.describe_parameter(n) for n in names]

    def values(self) -> dict[str, ParameterValue]:
        """All current values by name (a copy)."""
        return copy.deepcopy(self._values)

    def _require(self, name: str) -> None:
        if name not in self._descriptors:
            raise ParameterNotDeclaredError(
                f"node '{self.node_name}' has no parameter '{name}'{_did_you_mean(name, self._descriptors)}")

    # --- setting -------------------------------------------------------------------------------

    def set_parameters(self, values: Mapping[str, Any]) -> list[SetParametersResult]:
        """Set each parameter on its own (rclcpp's ``set_parameters``): one result per name."""
        return [self.set_parameters_atomically({name: value}) for name, value in values.items()]

    def set_parameters_atomically(self, values: Mapping[str, Any]) -> SetParametersResult:
        """All of ``values`` or none: checked, offered to the node, then stored and applied."""
        if not values:
            return SetParametersResult(False, "parameter list cannot be empty")
        changes: dict[str, ParameterValue] = {}
        for name, value in values.items():
            if name not in self._descriptors:
                return SetParametersResult(False, f"parameter '{name}' cannot be set because it was "
                                                  f"not declared{_did_you_mean(name, self._descriptors)}")
            descriptor = self._descriptors[name]
            if descriptor.read_only:
                return SetParametersResult(False, f"parameter '{name}' cannot be set because it is read-only")
            stored, reason = check_value(descriptor, value)
            if reason:
                return SetParametersResult(False, reason)
            changes[name] = stored
        for callback in self._on_set:
            result = callback(dict(changes))
            if not result.successful:
                return result
        self._values.update(changes)
        for callback in self._post_set:
            callback(dict(changes))
        return SetParametersResult(True)


def _did_you_mean(name: str, known: Iterable[str]) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
