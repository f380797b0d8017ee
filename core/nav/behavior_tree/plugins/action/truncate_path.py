"""TruncatePath (nav2_behavior_tree/plugins/action/truncate_path_action.cpp)."""

from __future__ import annotations

import copy
import math

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import SUCCESS, NodeStatus
from core.messages import Path, Quaternion
from core.nav.geometry_utils import euclidean_distance


class TruncatePath(ActionNodeBase):
    """Drops the final poses lying within ``distance`` (straight line) of the path's end
    (keeping at least 2) and points the new last pose at the old end."""

    @staticmethod
    def provided_ports():
        return [input_port("input_path", None, "path", type=Path),
                input_port("distance", 1.0, "distance to the goal to cut at (m)"),
                output_port("output_path", None, "truncated path", type=Path)]

    def tick(self) -> NodeStatus:
        path = self.get_input("input_path", None) or Path()
        if not path.poses:
            self.set_output("output_path", path)
            return SUCCESS
        final = path.poses[-1]
        distance = self.get_input("distance")
        n = len(path.poses)
        while n > 2 and euclidean_distance(path.poses[n - 1], final) < distance:
            n -= 1
        poses = list(path.poses[:n])
        last = copy.deepcopy(poses[-1])
        dx = final.pose.position.x - last.pose.position.x
        dy = final.pose.position.y - last.pose.position.y
        last.pose.orientation = Quaternion.from_yaw(math.atan2(dy, dx))
        poses[-1] = last
        self.set_output("output_path", Path(path.header, poses))
        return SUCCESS
