"""nav2_util's node utilities for navlab's Nav2 nodes.

Every Nav2 server and costmap declares its parameters the same way:

* :class:`NodeParameterGroups` declares dataclasses of ``param(...)`` fields on the node (its
  own, and each plugin's under ``<plugin id>.``), checks the values from the file with the
  same rules a live set meets, and registers one on-set callback (build the candidate of every
  group a set touches, refuse with a reason) and one post-set callback (hand each touched
  group its old and new values, so the node applies only what changed);
* :func:`load_plugin` is nav2_util's ``get_plugin_type_param`` over a
  :class:`core.plugins.ClassLoader`: ``<id>.plugin`` is declared (read-only) and the type is
  loaded under the one plugin policy;
* :func:`parameter_set` turns a plain dict (tests, nodes built in code) into the file block a
  node reads.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping

from core.io.params import ParameterSet
from core.parameters import (NodeParameters, ParameterDescriptor, ParameterError, ParameterType,
                             SetParametersResult, dataclass_from, declare_dataclass, param,
                             undeclared_in)
from core.plugins import ClassLoader, LoadedPlugin, PluginError

# (candidate values) -> (field name, what is wrong) or None when the values are fine.
Check = Callable[[Any], "tuple[str, str] | None"]
# (old values, new values): apply an accepted change.
Apply = Callable[[Any, Any], None]


@dataclass
class CommonParams:
    """What rclcpp declares on every node."""

    use_sim_time: bool = param(True, "rclcpp: take time from /clock. navlab always runs on the "
                                     "simulated clock; the value is kept for files that set it",
                               read_only=True)


def parameter_set(values: Mapping[str, Any] | ParameterSet | None, node: str,
                  source: str = "") -> ParameterSet:
    """The file block of ``node`` from ``values``: a ParameterSet as is, or a dict of flat
    dotted (``"FollowPath.max_vel_x"``) or nested names (errors then name ``source``)."""
    if isinstance(values, ParameterSet):
        return values
    flat: dict[str, Any] = {}

    def walk(mapping: Mapping[str, Any], head: str) -> None:
        for key, value in mapping.items():
            if isinstance(value, Mapping):
                walk(value, f"{head}{key}.")
            else:
                flat[f"{head}{key}"] = list(value) if isinstance(value, tuple) else value

    walk(values or {}, "")
    return ParameterSet("/" + node.strip("/"), flat, {}, source or node.strip("/"))


def field_names(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


@dataclass
class ParameterGroup:
    """One dataclass of parameters declared under ``prefix`` on a node."""

    prefix: str
    cls: type
    current: Any
    check: Check | None = None
    apply: Apply | None = None
    names: frozenset[str] = field(default=frozenset())

    def touched(self, changes: Mapping[str, Any]) -> bool:
        return any(name in self.names for name in changes)


class NodeParameterGroups:
    """The parameter groups of one node and the two callbacks that keep them live."""

    def __init__(self, node: NodeParameters) -> None:
        self.node = node
        self.groups: list[ParameterGroup] = []
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def declare(self, cls: type, block: ParameterSet, prefix: str = "", check: Check | None = None,
                apply: Apply | None = None) -> Any:
        """Declare ``cls``'s fields as ``prefix + field`` with values from ``block``; check them
        (a refusal raises :class:`ParameterError` with file:line, node, parameter, expected)
        and keep the group live. Returns the values."""
        values = declare_dataclass(self.node, cls, block, prefix=prefix, where=block.where)
        problem = check(values) if check is not None else None
        if problem is not None:
            name = prefix + problem[0]
            raise ParameterError(f"{block.where(name)}: node '{self.node.node_name}': parameter "
                                 f"'{name}': {problem[1]}")
        names = frozenset(prefix + n for n in field_names(cls))
        self.groups.append(ParameterGroup(prefix, cls, values, check, apply, names))
        return values

    def group(self, cls: type, prefix: str = "") -> ParameterGroup:
        """The group of ``cls`` declared under ``prefix``."""
        return next(g for g in self.groups if g.cls is cls and g.prefix == prefix)

    def _on_set(self, changes: dict[str, Any]) -> SetParametersResult:
        for group in self.groups:
            if group.check is None or not group.touched(changes):
                continue
            candidate = dataclass_from(self.node, group.cls, changes, group.prefix)
            problem = group.check(candidate)
            if problem is not None:
                return SetParametersResult(False, f"parameter '{group.prefix}{problem[0]}': {problem[1]}")
        return SetParametersResult(True)

    def _post_set(self, changes: dict[str, Any]) -> None:
        for group in self.groups:
            if not group.touched(changes):
                continue
            old, group.current = group.current, dataclass_from(self.node, group.cls, None, group.prefix)
            if group.apply is not None:
                group.apply(old, group.current)


def declare_common(groups: NodeParameterGroups, block: ParameterSet) -> CommonParams:
    """rclcpp's own parameters (``use_sim_time``)."""
    return groups.declare(CommonParams, block)


def load_plugin(node: NodeParameters, loader: ClassLoader, block: ParameterSet, plugin_id: str,
                default_type: str, list_name: str, warnings: list[str]) -> LoadedPlugin:
    """nav2_util ``get_plugin_type_param`` + pluginlib: declare ``<id>.plugin`` (read-only,
    ``default_type`` when the file has none) and load that type under the loader's policy.

    An empty id, an id given twice, an unset type or an unknown type raise
    (:class:`ParameterError`, :class:`core.plugins.PluginError`) naming file:line; a stand-in
    or a left-out plugin appends the loader's warning to ``warnings``."""
    where_list = f"{block.where(list_name)}: node '{node.node_name}': parameter '{list_name}'"
    if not plugin_id or "." in plugin_id:
        raise ParameterError(f"{where_list}: expected plugin ids without dots, got {plugin_id!r}")
    name = f"{plugin_id}.plugin"
    if node.has_parameter(name):
        raise ParameterError(f"{where_list}: plugin id '{plugin_id}' is given twice")
    descriptor = ParameterDescriptor(type=ParameterType.PARAMETER_STRING, read_only=True,
                                     description=f"The {loader.kind} type of '{plugin_id}' "
                                                 f"(pluginlib name, package::Class)")
    type_name = node.declare_parameter(name, default_type, descriptor,
                                       block[name] if name in block else None, block.where(name))
    where = f"{block.where(name) if name in block else block.where(list_name)}: " \
            f"{node.node_name.strip('/')}.{name}"
    if not type_name:
        raise PluginError(f"{where}: parameter '{name}' is not set; expected a {loader.kind} "
                          f"type, one of {', '.join(loader.declared_classes())}")
    loaded = loader.load(type_name, where)
    if loaded.warning:
        warnings.append(loaded.warning)
    return loaded


def declare_plugin(groups: NodeParameterGroups, loaded: LoadedPlugin, block: ParameterSet,
                   plugin_id: str, params_cls: type, warnings: list[str],
                   check: Check | None = None, apply: Apply | None = None) -> Any:
    """Declare a loaded plugin's parameters under ``<id>.``. A stand-in takes from the file
    the parameters both types declare (the rest of the block is the original type's, and is
    not reported as undeclared); the warning says which were taken."""
    prefix = f"{plugin_id}."
    values = groups.declare(params_cls, block, prefix, check, apply)
    shared = [n for n in field_names(params_cls) if prefix + n in block] if loaded.stand_in else []
    if shared and loaded.warning in warnings:
        i = warnings.index(loaded.warning)
        warnings[i] += f"; the parameters both declare are taken from the file: {', '.join(shared)}"
    return values


def load_configured_plugins(groups: NodeParameterGroups, loader: ClassLoader, block: ParameterSet,
                            plugin_ids: Iterable[str], default_type: str, list_name: str,
                            warnings: list[str]) -> dict[str, Any]:
    """The plugins of a server whose plugins take a ``Params`` dataclass through
    ``set_params`` (planners, smoothers): load each id, declare its parameters under ``<id>.``
    (a live set re-applies them), then report what the block holds that nothing declared."""
    plugins: dict[str, Any] = {}
    loaded = []
    for pid in plugin_ids:
        plugin = load_plugin(groups.node, loader, block, pid, default_type, list_name, warnings)
        loaded.append((pid, plugin))
        instance = plugin.factory()
        instance.set_params(declare_plugin(groups, plugin, block, pid, instance.Params, warnings,
                                           apply=lambda old, new, instance=instance: instance.set_params(new)))
        plugins[pid] = instance
    finish(groups.node, block, stand_in_prefixes(loaded), warnings)
    return plugins


def stand_in_prefixes(loaded: Iterable[tuple[str, LoadedPlugin]]) -> list[str]:
    """The ``<id>.`` prefixes whose file parameters belong to a type navlab stood in for or
    left out: :func:`core.parameters.undeclared_in` skips them."""
    return [f"{pid}." for pid, plugin in loaded if plugin.stand_in]


def finish(node: NodeParameters, block: ParameterSet, skip_prefixes: Iterable[str],
           warnings: list[str]) -> None:
    """Report what the node's block holds that the node did not declare."""
    warnings.extend(undeclared_in(node, block, skip_prefixes))


def at_most(name_lo: str, lo: float, name_hi: str, hi: float) -> tuple[str, str] | None:
    """``(name_lo, reason)`` when ``lo > hi`` (a minimum above its maximum)."""
    if lo > hi:
        return name_lo, f"{lo} exceeds '{name_hi}' ({hi}); expected {name_lo} <= {name_hi}"
    return None


def first_problem(*problems: tuple[str, str] | None) -> tuple[str, str] | None:
    return next((p for p in problems if p is not None), None)


def parameters_from(cls: type, values: Mapping[str, Any] | None = None, check: Check | None = None,
                    where: str = "", node: str = "/navlab") -> Any:
    """``cls``'s values from a plain dict, declared and checked as a node declares them (type,
    range, ``check``); for plugins built in code and tests. Raises :class:`ParameterError`."""
    parameters = NodeParameters(node)
    block = parameter_set(values, parameters.node_name, where or cls.__name__)
    return NodeParameterGroups(parameters).declare(cls, block, check=check)
