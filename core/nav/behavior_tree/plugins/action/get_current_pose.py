"""GetCurrentPose (nav2_behavior_tree/plugins/action/get_current_pose_action.cpp)."""

from __future__ import annotations

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import PoseStamped
from core.nav.behavior_tree.bt_utils import current_pose, frame_port
from core.nav.behavior_tree.nav_context import nav_context


class GetCurrentPose(ActionNodeBase):
    """``current_pose`` = the robot pose in ``global_frame``; FAILURE without TF."""

    @staticmethod
    def provided_ports():
        return [input_port("robot_base_frame", None, "robot base frame", type=str),
                input_port("global_frame", None, "global frame", type=str),
                output_port("current_pose", None, "robot pose", type=PoseStamped)]

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        pose = current_pose(ctx, frame_port(self, ctx, "global_frame"),
                            frame_port(self, ctx, "robot_base_frame"))
        if pose is None:
            return FAILURE
        self.set_output("current_pose", pose)
        return SUCCESS
