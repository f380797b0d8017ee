"""Node statuses and node kinds, as in BehaviorTree.CPP (``BT::NodeStatus``, ``BT::NodeType``)."""

from __future__ import annotations

from enum import Enum


class NodeStatus(Enum):
    """Result of a tick. SKIPPED exists only in v4 semantics."""

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3
    SKIPPED = 4

    def __str__(self) -> str:
        return self.name

    def is_active(self) -> bool:
        """BT.CPP ``isStatusActive``: neither IDLE nor SKIPPED."""
        return self is not NodeStatus.IDLE and self is not NodeStatus.SKIPPED

    def is_completed(self) -> bool:
        """BT.CPP ``isStatusCompleted``: SUCCESS or FAILURE."""
        return self is NodeStatus.SUCCESS or self is NodeStatus.FAILURE


class NodeType(Enum):
    """Kind of a node, as written in explicit XML (``<Action ID=...>``)."""

    ACTION = "Action"
    CONDITION = "Condition"
    CONTROL = "Control"
    DECORATOR = "Decorator"
    SUBTREE = "SubTree"

    def __str__(self) -> str:
        return self.value


IDLE = NodeStatus.IDLE
RUNNING = NodeStatus.RUNNING
SUCCESS = NodeStatus.SUCCESS
FAILURE = NodeStatus.FAILURE
SKIPPED = NodeStatus.SKIPPED
