"""Explore: frontier exploration within a tree (navlab's node; explore_lite has no BT node).

A BtActionNode on the ``explore`` action server (core.nav.explore.ExploreServer, the
session's ``explorer``): the first tick starts exploring, the node returns RUNNING while the
server sends NavigateToPose goals to frontiers, SUCCESS when no frontier is left (after the
way back to the start when ``return_to_init`` is set), FAILURE with ``error_code_id`` /
``error_msg`` when it aborts (no map or no robot pose for ``progress_timeout``, the way back
failed). Halting the node cancels the exploration and its current NavigateToPose goal. The
exploring itself is tuned on node ``/explore`` (explore_lite's parameters)."""

from __future__ import annotations

from core.nav.behavior_tree.nav_context import NavContext
from core.nav.behavior_tree.plugins.action.bt_action_node import BtActionNode
from core.nav.explore import ExploreGoal


class Explore(BtActionNode):
    default_server = "explore"
    ports = []

    def on_tick(self, ctx: NavContext) -> ExploreGoal:
        return ExploreGoal()
