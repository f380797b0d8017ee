"""core.bt — a behavior-tree engine with BehaviorTree.CPP semantics (v4, and v3 where Nav2
Humble differs), Nav2's control nodes, monitoring and JSON snapshots.

Quick start::

    from core.bt import BehaviorTreeFactory, NodeStatus
    factory = BehaviorTreeFactory()             # clock: factory.clock (a ManualClock)
    factory.register_simple_action("Say", lambda node: NodeStatus.SUCCESS)
    tree = factory.create_tree_from_text(xml)
    status = tree.tick_once()
"""

from core.bt.blackboard import Blackboard, BlackboardEnv
from core.bt.errors import (BTError, BTRuntimeError, Diagnostic, LogicError, NodeExecutionError,
                            PortError, TickBudgetError, TreeValidationError)
from core.bt.factory import BehaviorTreeFactory, NodeManifest
from core.bt.node import (ActionNodeBase, ConditionNode, ControlNode, DecoratorNode, NodeConfig,
                          StatefulActionNode, SyncActionNode, TreeNode)
from core.bt.ports import (PortDirection, PortInfo, bidirectional_port, input_port, output_port,
                           register_converter)
from core.bt.status import NodeStatus, NodeType
from core.bt.tree import ManualClock, SubtreeInfo, Tree

__all__ = [
    "ActionNodeBase", "BTError", "BTRuntimeError", "BehaviorTreeFactory", "Blackboard",
    "BlackboardEnv", "ConditionNode", "ControlNode", "DecoratorNode", "Diagnostic", "LogicError",
    "ManualClock", "NodeConfig", "NodeExecutionError", "NodeManifest", "NodeStatus", "NodeType",
    "PortDirection", "PortError", "PortInfo", "StatefulActionNode", "SubtreeInfo",
    "SyncActionNode", "TickBudgetError", "Tree", "TreeNode", "TreeValidationError",
    "bidirectional_port", "input_port", "output_port", "register_converter",
]
