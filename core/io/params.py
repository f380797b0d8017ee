"""ROS 2 parameter YAML files, read as rcl_yaml_param_parser reads them.

A parameter file maps node names to ``ros__parameters``::

    controller_server:            # node "/controller_server"
      ros__parameters:
        controller_frequency: 20.0
        FollowPath:               # nested maps become dotted names:
          max_vel_x: 0.5          #   "FollowPath.max_vel_x"
    local_costmap:                # keys above ros__parameters are namespaces:
      local_costmap:              #   node "/local_costmap/local_costmap"
        ros__parameters: {...}
    /**:                          # wildcards: every node
      ros__parameters: {use_sim_time: true}

Values are bool, integer, double, string or a non-empty array of one of those (the ROS 2
parameter types). As in rcl, ``1e-3`` is a double (PyYAML alone would read it as a string).

The file is read by :mod:`core.io.yaml_files` (the reader every navlab YAML file goes through:
line numbers, size, alias and nesting limits). A key written twice is a warning naming both
lines, not an error: the last one wins, as rcl overwrites a parameter given twice (rcl would
also merge two blocks of one node written apart; we keep the last block, and the warning says so).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from core.io.yaml_files import YamlFileError, YamlList, YamlMap, load_yaml_with_lines

__all__ = ["ParameterSet", "ParamsError", "YamlFileError", "YamlList", "YamlMap", "load_params",
           "load_yaml_with_lines", "node_matches", "parameters_for"]

ROS_PARAMETERS = "ros__parameters"


class ParamsError(YamlFileError):
    """A ROS 2 parameter file that does not follow the ros__parameters layout or types."""


# --- ROS 2 parameters -----------------------------------------------------------------------

ParameterValue = bool | int | float | str | list


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if value is None:
        return "null"
    return type(value).__name__


@dataclass
class ParameterSet:
    """The parameters of one node (or wildcard pattern) from a parameter file.

    ``values`` holds flat dotted names (``FollowPath.max_vel_x``) as ROS 2 declares them;
    ``lines`` the source line of each, for error messages."""

    node: str
    values: dict[str, ParameterValue] = field(default_factory=dict)
    lines: dict[str, int] = field(default_factory=dict)
    source: str = ""

    def get(self, name: str, default: Any = None, expected: type | tuple[type, ...] | None = None) -> Any:
        """The value of dotted ``name``, or ``default`` if absent.

        With ``expected`` (e.g. ``float``, ``(list,)``) a present value of another type raises
        :class:`ParamsError` naming file, line and parameter. An integer is accepted where a
        float is expected (rclcpp would refuse ``1`` for a double parameter; we do not)."""
        if name not in self.values:
            return default
        value = self.values[name]
        if expected is not None and not _is_instance(value, expected):
            names = expected if isinstance(expected, tuple) else (expected,)
            want = " or ".join(t.__name__ for t in names)
            raise ParamsError(f"{self.where(name)}: parameter '{name}' of node '{self.node}': "
                              f"expected {want}, got {_type_name(value)} {value!r}")
        return float(value) if expected is float and isinstance(value, int) else value

    def where(self, name: str | None = None) -> str:
        """``file:line`` of parameter ``name`` (or just the file)."""
        line = self.lines.get(name) if name is not None else None
        return f"{self.source}:{line}" if line else self.source

    def __getitem__(self, name: str) -> ParameterValue:
        if name not in self.values:
            raise KeyError(f"{self.source}: node '{self.node}' has no parameter '{name}'")
        return self.values[name]

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def __len__(self) -> int:
        return len(self.values)

    def names(self) -> list[str]:
        return list(self.values)

    def nested(self) -> dict[str, Any]:
        """The parameters as nested dicts again (``{"FollowPath": {"max_vel_x": 0.5}}``)."""
        out: dict[str, Any] = {}
        for name, value in self.values.items():
            parts = name.split(".")
            node = out
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = value
        return out

    def sub(self, prefix: str) -> dict[str, ParameterValue]:
        """Parameters under ``prefix.`` with the prefix removed (a plugin's own parameters)."""
        head = prefix + "."
        return {name[len(head):]: v for name, v in self.values.items() if name.startswith(head)}

    def merged(self, other: "ParameterSet") -> "ParameterSet":
        """A copy with ``other``'s values laid over this set's (later files/entries win)."""
        return ParameterSet(self.node, {**self.values, **other.values}, {**self.lines, **other.lines},
                            other.source or self.source)


def _is_instance(value: Any, expected: type | tuple[type, ...]) -> bool:
    types = expected if isinstance(expected, tuple) else (expected,)
    if isinstance(value, bool):
        return bool in types
    if isinstance(value, int) and float in types:
        return True
    return isinstance(value, types)


def _check_value(value: Any, name: str, where: str) -> ParameterValue:
    scalar = (bool, int, float, str)
    if isinstance(value, scalar):
        return value
    if isinstance(value, list):
        if any(not isinstance(v, scalar) for v in value):
            bad = next(v for v in value if not isinstance(v, scalar))
            raise ParamsError(f"{where}: parameter '{name}': array items must be bool, integer, "
                              f"double or string, got {_type_name(bad)}")
        kinds = {_type_name(v) for v in value}
        if len(kinds) > 1:
            raise ParamsError(f"{where}: parameter '{name}': an array must hold one type "
                              f"(as in rcl), got {', '.join(sorted(kinds))}")
        return list(value)
    raise ParamsError(f"{where}: parameter '{name}': expected bool, integer, double, string or "
                      f"array, got {_type_name(value)}")


def _flatten(params: YamlMap, prefix: str, out: ParameterSet, path: Path) -> None:
    for key, value in params.items():
        line = params.line_of(key)
        if not isinstance(key, str) or not key:
            raise ParamsError(f"{path}:{line}: parameter names must be non-empty strings, got {key!r}")
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            if not value:
                raise ParamsError(f"{path}:{line}: parameter namespace '{name}' is empty")
            _flatten(value, name + ".", out, path)
            continue
        out.values[name] = _check_value(value, name, f"{path}:{line}")
        out.lines[name] = line


def _node_name(parts: list[str]) -> str:
    name = "/".join(p.strip("/") for p in parts)
    return "/" + name


def _walk(mapping: YamlMap, parts: list[str], path: Path, sets: dict[str, ParameterSet]) -> int:
    """Collect the ros__parameters blocks under ``mapping``; returns how many were found."""
    found = 0
    for key, value in mapping.items():
        line = mapping.line_of(key)
        if key == ROS_PARAMETERS:
            if not parts:
                raise ParamsError(f"{path}:{line}: '{ROS_PARAMETERS}' at the top level: expected a "
                                  f"node name above it (e.g. 'amcl:' or '/**:')")
            if not isinstance(value, dict):
                raise ParamsError(f"{path}:{line}: '{ROS_PARAMETERS}' of node '{_node_name(parts)}' "
                                  f"must be a mapping of parameter names to values, got "
                                  f"{_type_name(value)}")
            node = _node_name(parts)
            block = ParameterSet(node, source=str(path))
            _flatten(value, "", block, path)
            sets[node] = sets[node].merged(block) if node in sets else block
            found += 1
            continue
        if not isinstance(key, str) or not key.strip("/"):
            raise ParamsError(f"{path}:{line}: expected a node or namespace name, got {key!r}")
        if not isinstance(value, dict):
            raise ParamsError(f"{path}:{line}: '{key}' is not a node: expected a mapping holding "
                              f"'{ROS_PARAMETERS}', got {_type_name(value)} {value!r}")
        sub = _walk(value, parts + [key], path, sets)
        if sub == 0:
            raise ParamsError(f"{path}:{line}: node '{_node_name(parts + [key])}' has no "
                              f"'{ROS_PARAMETERS}' (expected 'node_name: {ROS_PARAMETERS}: {{...}}')")
        found += sub
    return found


def load_params(path: str | Path, warnings: list[str] | None = None) -> dict[str, ParameterSet]:
    """Read a ROS 2 parameter YAML file.

    Returns one :class:`ParameterSet` per fully qualified node name as written (``/amcl``,
    ``/local_costmap/local_costmap``, ``/**``), in file order. Use :func:`parameters_for` to get
    what a given node receives, wildcards included. Raises :class:`ParamsError` naming the file,
    line and what was expected. Duplicate keys are reported into ``warnings`` (see
    :func:`core.io.yaml_files.load_yaml_with_lines`)."""
    path = Path(path)
    try:
        data = load_yaml_with_lines(path, warnings)
    except ParamsError:
        raise
    except YamlFileError as exc:
        raise ParamsError(str(exc)) from None
    if not isinstance(data, dict) or not data:
        raise ParamsError(f"{path}: expected a mapping of node names, each with "
                          f"'{ROS_PARAMETERS}', got {_type_name(data) if data is not None else 'an empty file'}")
    sets: dict[str, ParameterSet] = {}
    _walk(data, [], path, sets)
    return sets


def _match(pattern: list[str], name: list[str]) -> bool:
    """Whether the name tokens match the pattern tokens; dynamic programming over (pattern
    position, name position), so a key of many ``**`` stays linear in each (a recursive match
    would try every way to split the name among them)."""
    # can[j]: pattern[i:] matches name[j:], computed from the last pattern token back
    can = [False] * len(name) + [True]
    for head in reversed(pattern):
        nxt = [False] * (len(name) + 1)
        for j in range(len(name), -1, -1):
            if head == "**":
                nxt[j] = can[j] or (j < len(name) and nxt[j + 1])
            else:
                nxt[j] = j < len(name) and (head == "*" or head == name[j]) and can[j + 1]
        can = nxt
    return can[0]


def node_matches(pattern: str, node: str) -> bool:
    """Whether parameter-file key ``pattern`` applies to fully qualified ``node``
    (``*`` is one name token, ``**`` zero or more, as in ROS 2 remapping rules)."""
    return _match(pattern.strip("/").split("/"), node.strip("/").split("/"))


def parameters_for(sets: dict[str, ParameterSet], node: str) -> ParameterSet:
    """Everything node ``node`` (``"amcl"`` or ``"/ns/amcl"``) receives from ``sets``: all
    matching entries, wildcards included, merged in file order (later entries win)."""
    fqn = _node_name([node])
    out = ParameterSet(fqn)
    for pattern, block in sets.items():
        if node_matches(pattern, fqn):
            out = out.merged(block)
    out.node = fqn
    return out
