"""Helpers the Nav2 BT nodes share: nav2_behavior_tree ``bt_utils.hpp``
(``getInputOrBlackboard``, ``deconflictPortAndParamFrame``), nav2_util's ``getCurrentPose``
and the path searches of nav2_util ``geometry_utils`` (``first_after_integrated_distance``,
``min_by``). Distances and path lengths come from :mod:`core.nav.geometry_utils`."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Sequence

from core.bt.ports import PortInfo, input_port
from core.geometry import Pose2D
from core.messages import Goals, Header, Path, PoseStamped, Time
from core.nav.geometry_utils import euclidean_distance
from core.tf import TransformException

if TYPE_CHECKING:
    from core.bt.node import TreeNode
    from core.nav.behavior_tree.nav_context import NavContext


def input_or_blackboard(node: "TreeNode", key: str) -> Any:
    """``BT::getInputOrBlackboard``: the port if set, else the same-named blackboard key."""
    if node.has_input(key):
        return node.get_input(key, None)
    return node.config.blackboard.get(key, None)


def frame_port(node: "TreeNode", ctx: "NavContext", port: str) -> str:
    """``BT::deconflictPortAndParamFrame``: the port if set and non-empty, else the
    navigator's parameter (``global_frame`` / ``robot_base_frame``)."""
    value = node.get_input(port, None) if node.has_input(port) else None
    if value:
        return value
    return getattr(ctx, port)


def current_pose(ctx: "NavContext", global_frame: str, base_frame: str) -> PoseStamped | None:
    """nav2_util::getCurrentPose: the ``base_frame`` origin in ``global_frame`` from the latest
    TF, or None when the transform is not available."""
    try:
        t = ctx.tf.lookup_transform(global_frame, base_frame, Time())
    except TransformException:
        return None
    return PoseStamped(Header(stamp=t.header.stamp, frame_id=global_frame),
                       Pose2D.from_transform(t.transform).to_pose())


def first_after_integrated_distance(poses: Sequence[PoseStamped], begin: int, end: int,
                                    distance: float, step: int = 1) -> int:
    """Index of the first pose (walking from ``begin`` towards ``end``, ``step`` ±1) whose
    integrated distance from ``begin`` exceeds ``distance``; ``end`` if none does."""
    if begin == end:
        return end
    total = 0.0
    i = begin
    while i + step != end:
        total += euclidean_distance(poses[i], poses[i + step])
        if total > distance:
            return i + step
        i += step
    return end


def closest_index(poses: Sequence[PoseStamped], begin: int, end: int,
                  key: Callable[[PoseStamped], float]) -> int:
    """nav2_util min_by: the index in [begin, end) with the smallest ``key`` (the last of
    equal minima, as Nav2's ``<=``); ``end`` when the range is empty."""
    best, best_i = math.inf, end
    for i in range(begin, end):
        d = key(poses[i])
        if d <= best:
            best, best_i = d, i
    return best_i


def same_path(a: Path | None, b: Path | None) -> bool:
    """The same path object, or equal paths."""
    return a is b or a == b


#: The Nav2 branches whose node semantics navlab reproduces besides ``main``; the branch is a
#: registration argument (``plugin_libraries.load_plugin_libraries(..., distro=)``).
NAV2_DISTROS = ("main", "kilted", "jazzy", "iron", "humble")


def branch_of(node: "TreeNode", distro: str) -> str:
    """The Nav2 branch whose semantics ``node`` follows: trees in the v3 format (Nav2 Humble's)
    always get Humble's, else ``distro``."""
    return "humble" if node.config.version < 4 else distro


def goal_ports() -> list[PortInfo]:
    """The ``goal`` / ``goals`` input ports of the goal-watching nodes."""
    return [input_port("goal", None, "destination", PoseStamped),
            input_port("goals", None, "poses", Goals)]


class GoalMemory:
    """The last ``goal``/``goals`` a node saw (port if set, else the blackboard key)."""

    __slots__ = ("goal", "goals")

    def __init__(self) -> None:
        self.goal = self.goals = None

    def remember(self, node: "TreeNode") -> None:
        self.goal = input_or_blackboard(node, "goal")
        self.goals = input_or_blackboard(node, "goals")

    def update(self, node: "TreeNode") -> bool:
        """Read the goals again; True (and remembered) if they changed."""
        goal, goals = input_or_blackboard(node, "goal"), input_or_blackboard(node, "goals")
        if goal != self.goal or goals != self.goals:
            self.goal, self.goals = goal, goals
            return True
        return False
