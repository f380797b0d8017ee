"""core.bt — a behavior-tree engine with BehaviorTree.CPP semantics (v4, and v3 where it
differs), monitoring and JSON snapshots. It is BehaviorTree.CPP and nothing else: it imports
nothing of navigation, simulation or the session. Nav2's node library lives in
core.nav.behavior_tree, as nav2_behavior_tree does beside BehaviorTree.CPP.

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
