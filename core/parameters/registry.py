"""Every node's parameters in one place: what ``ros2 param`` reaches through the ROS graph.

The session keeps one :class:`ParameterRegistry`; each node registers its
:class:`NodeParameters`. ``dump_yaml`` writes a node's parameters in the ROS 2 parameter-file
layout (which ``load_parameters`` and Nav2 read back), ``apply_file`` loads one.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from core.parameters.node_parameters import NodeParameters, ParameterError, ParameterNotDeclaredError
from core.parameters.rcl_interfaces import SetParametersResult

ROS_PARAMETERS = "ros__parameters"


@dataclass
class LoadResult:
    """One node's answer to a loaded file: the atomic set's result and what was not declared."""

    node: str
    result: SetParametersResult
    undeclared: list[str]


def fully_qualified(name: str) -> str:
    """``controller_server`` → ``/controller_server``."""
    return "/" + name.strip().strip("/")


class ParameterRegistry:
    """The parameter interfaces of a session's nodes, by fully qualified name."""

    def __init__(self) -> None:
        self._nodes: dict[str, NodeParameters] = {}

    def add(self, node: NodeParameters) -> NodeParameters:
        if node.node_name in self._nodes:
            raise ParameterError(f"node '{node.node_name}' is already registered")
        self._nodes[node.node_name] = node
        return node

    def list_nodes(self) -> list[str]:
        """Fully qualified node names, sorted (``ros2 node list``)."""
        return sorted(self._nodes)

    def node(self, name: str) -> NodeParameters:
        """The node ``name`` (with or without the leading ``/``)."""
        fqn = fully_qualified(name)
        if fqn not in self._nodes:
            close = difflib.get_close_matches(fqn, list(self._nodes), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ParameterNotDeclaredError(f"no node '{fqn}'{hint}; nodes: {', '.join(self.list_nodes())}")
        return self._nodes[fqn]

    def dump_yaml(self, name: str) -> str:
        """The node's parameters as a ROS 2 parameter file (``ros2 param dump``), namespaces and
        dotted names written as nested maps, as Nav2's own files are."""
        node = self.node(name)
        block: dict[str, Any] = {}
        for pname, value in node.values().items():
            _nest(block, pname.split("."), value)
        doc: dict[str, Any] = {ROS_PARAMETERS: block}
        for part in reversed(node.node_name.strip("/").split("/")):
            doc = {part: doc}
        return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)

    def apply_sets(self, sets: Mapping[str, Any], nodes: Iterable[str] | None = None) -> list[LoadResult]:
        """Set, node by node and atomically, what each registered node receives from ``sets``
        (``core.io.params.load_params`` output; wildcards apply). Nodes the file does not
        mention are left alone; a refused node changes nothing of its own."""
        from core.io.params import parameters_for

        out = []
        for fqn in (nodes or self.list_nodes()):
            node = self.node(fqn)
            block = parameters_for(sets, fqn)
            if not len(block):
                continue
            declared = {n: block[n] for n in block.names() if node.has_parameter(n)}
            undeclared = [f"{block.where(n)}: node '{fqn}' has no parameter '{n}'"
                          f"{_close(n, node.list_parameters())}"
                          for n in block.names() if not node.has_parameter(n)]
            changed = {n: v for n, v in declared.items() if v != node.get_parameter(n)}
            result = (node.set_parameters_atomically(changed) if changed
                      else SetParametersResult(True))
            out.append(LoadResult(fqn, result, undeclared))
        return out

    def load_file(self, path: str | Path) -> list[LoadResult]:
        """Read a ROS 2 parameter file and apply it (``ros2 param load``)."""
        from core.io.params import load_params

        return self.apply_sets(load_params(path))


def undeclared_in(node: NodeParameters, block: Any, skip_prefixes: Iterable[str] = ()) -> list[str]:
    """Warnings for the names in file block ``block`` that ``node`` did not declare, with
    file:line and the closest declared name (Nav2 ignores them; we say so)."""
    heads = tuple(p.rstrip(".") + "." for p in skip_prefixes)
    known = node.list_parameters()
    return [f"{block.where(n)}: node '{node.node_name}' has no parameter '{n}'{_close(n, known)}; ignored"
            for n in block.names()
            if not node.has_parameter(n) and not (heads and n.startswith(heads))]


def _close(name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.7)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _nest(out: dict, parts: list[str], value: Any) -> None:
    for part in parts[:-1]:
        out = out.setdefault(part, {})
    out[parts[-1]] = value
