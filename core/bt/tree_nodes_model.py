"""A ``<TreeNodesModel>`` read back, and stand-in nodes registered from it.

BehaviorTree.CPP writes a model of its registered nodes (``writeTreeNodesModelXML``; Groot
reads it; Nav2 ships one as nav2_tree_nodes.xml). :func:`read_tree_nodes_model` reads such a
model, and :func:`register_placeholders_from_model` registers a placeholder for every node of it
that is not registered yet, so trees written for another node library can be loaded, validated
and ticked before that library exists (as BT.CPP's substitution rules put a ``TestNode`` in a
node's place). Placeholders: actions and conditions return FAILURE, decorators pass their
child's status through, controls behave as a Sequence without memory.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree

from core.bt.node import ActionNodeBase, ConditionNode, ControlNode, DecoratorNode
from core.bt.ports import PortDirection, PortInfo
from core.bt.status import FAILURE, SKIPPED, SUCCESS, NodeStatus, NodeType
from core.bt.xml_doc import safe_parser

if TYPE_CHECKING:
    from core.bt.factory import BehaviorTreeFactory


class PlaceholderAction(ActionNodeBase):
    """Stand-in for a node that is declared but not implemented yet: returns ``result``."""

    __slots__ = ()
    result = FAILURE

    def tick(self) -> NodeStatus:
        return self.result


class PlaceholderCondition(ConditionNode):
    """Stand-in condition: FAILURE."""

    __slots__ = ()

    def tick(self) -> NodeStatus:
        return FAILURE


class PlaceholderDecorator(DecoratorNode):
    """Stand-in decorator: the child's status."""

    __slots__ = ()

    def tick(self) -> NodeStatus:
        return self.tick_child()


class PlaceholderControl(ControlNode):
    """Behaves as a Sequence without memory."""

    __slots__ = ()

    def tick(self) -> NodeStatus:
        for child in self.children:
            s = child.execute_tick()
            if s is not SUCCESS and s is not SKIPPED:
                if s is FAILURE:
                    self.reset_children()
                return s
        self.reset_children()
        return SUCCESS


_PLACEHOLDER = {NodeType.ACTION: PlaceholderAction, NodeType.CONDITION: PlaceholderCondition,
                NodeType.DECORATOR: PlaceholderDecorator, NodeType.CONTROL: PlaceholderControl}

_DIRECTIONS = {"input_port": PortDirection.INPUT, "output_port": PortDirection.OUTPUT,
               "inout_port": PortDirection.INOUT}


def read_tree_nodes_model(path: str | Path) -> dict[str, tuple[NodeType, list[PortInfo]]]:
    """Node ID → (kind, ports) from the ``<TreeNodesModel>`` of an XML file."""
    doc = etree.parse(str(path), safe_parser())
    out: dict[str, tuple[NodeType, list[PortInfo]]] = {}
    for model in doc.getroot().iter("TreeNodesModel"):
        for el in model:
            if not isinstance(el.tag, str) or el.tag not in NodeType._value2member_map_:
                continue
            kind = NodeType(el.tag)
            ports = [PortInfo(p.get("name"), _DIRECTIONS[p.tag], None, p.get("default"),
                              (p.text or "").strip())
                     for p in el if isinstance(p.tag, str) and p.tag in _DIRECTIONS]
            out[el.get("ID")] = (kind, ports)
    return out


def register_placeholders_from_model(factory: "BehaviorTreeFactory", path: str | Path,
                                     extra_ports: dict[str, list[PortInfo]] | None = None
                                     ) -> list[str]:
    """Register placeholder nodes for every model entry not yet registered; returns the IDs
    registered. ``extra_ports`` adds ports the model file lacks."""
    done = []
    for node_id, (kind, ports) in read_tree_nodes_model(path).items():
        if kind is NodeType.SUBTREE or factory.is_registered(node_id):
            continue
        ports = list(ports) + list((extra_ports or {}).get(node_id, []))
        factory.register_node_type(node_id, _PLACEHOLDER[kind], ports=ports)
        done.append(node_id)
    return done
