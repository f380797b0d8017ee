"""GetPoseFromPath (nav2_behavior_tree/plugins/action/get_pose_from_path_action.cpp)."""

from __future__ import annotations

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Header, Path, PoseStamped


class GetPoseFromPath(ActionNodeBase):
    """``pose`` = ``path.poses[index]`` (negative counts from the end), with the path's
    frame when the pose has none; FAILURE when out of range."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "path", type=Path),
                input_port("index", 0, "index; -1 is the last pose"),
                output_port("pose", None, "the pose", type=PoseStamped)]

    def tick(self) -> NodeStatus:
        path = self.get_input("path", None) or Path()
        index = self.get_input("index")
        if not path.poses:
            return FAILURE
        if index < 0:
            index += len(path.poses)
        if not 0 <= index < len(path.poses):
            return FAILURE
        pose = path.poses[index]
        if not pose.header.frame_id:
            pose = PoseStamped(Header(pose.header.stamp, path.header.frame_id), pose.pose)
        self.set_output("pose", pose)
        return SUCCESS
