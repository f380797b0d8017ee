"""ArePosesNear (nav2_behavior_tree/plugins/condition/are_poses_near_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import PoseStamped
from core.nav.behavior_tree.bt_utils import frame_port
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.geometry_utils import euclidean_distance
from core.tf import TransformException


class ArePosesNear(ConditionNode):
    """SUCCESS when ``ref_pose`` and ``target_pose`` are within ``tolerance`` in XY (both
    re-expressed in ``global_frame`` when their frames differ)."""

    @staticmethod
    def provided_ports():
        return [input_port("ref_pose", None, "first pose", type=PoseStamped),
                input_port("target_pose", None, "second pose", type=PoseStamped),
                input_port("global_frame", None, "common frame", type=str),
                input_port("tolerance", 0.5, "distance (m)")]

    def tick(self) -> NodeStatus:
        a, b = self.get_input("ref_pose", None), self.get_input("target_pose", None)
        if a is None or b is None:
            return FAILURE
        if a.header.frame_id != b.header.frame_id:
            ctx = nav_context(self)
            frame = frame_port(self, ctx, "global_frame")
            try:
                a, b = ctx.transform_pose(a, frame), ctx.transform_pose(b, frame)
            except TransformException:
                return FAILURE
        tol = self.get_input("tolerance")
        return SUCCESS if euclidean_distance(a, b) ** 2 <= tol * tol else FAILURE
