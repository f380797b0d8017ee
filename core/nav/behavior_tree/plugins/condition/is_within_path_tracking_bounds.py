"""IsWithinPathTrackingBounds (nav2_behavior_tree/plugins/condition/
is_within_path_tracking_bounds_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus


class IsWithinPathTrackingBounds(ConditionNode):
    """SUCCESS while FollowPath's ``tracking_feedback`` (nav2_msgs/TrackingFeedback) has its
    cross-track error within ``max_error_left`` (error > 0) / ``max_error_right`` (error < 0)
    and its heading error within ``max_error_heading``. As Nav2, SUCCESS while no feedback is
    on the blackboard yet (FollowPath has not run). Feedback without tracking errors (the
    controller does not compute them) is an error: compute them with
    :func:`tracking_feedback_from_path`."""

    @staticmethod
    def provided_ports():
        return [input_port("max_error_left", 0.5, "max error left of the path (m)"),
                input_port("max_error_right", 0.5, "max error right of the path (m)"),
                input_port("max_error_heading", 3.14, "max heading error (rad)"),
                input_port("tracking_feedback", None, "nav2_msgs/TrackingFeedback")]

    def tick(self) -> NodeStatus:
        fb = self.get_input("tracking_feedback", None)
        if fb is None:
            return SUCCESS
        try:
            pos, head = fb.position_tracking_error, fb.heading_tracking_error
        except AttributeError:
            raise TypeError(f"IsWithinPathTrackingBounds: tracking_feedback is a "
                            f"{type(fb).__name__} without position_tracking_error/"
                            f"heading_tracking_error; FollowPath must write a "
                            f"nav2_msgs/TrackingFeedback (core.nav.behavior_tree."
                            f"conversions.TrackingFeedback, see tracking_feedback_from_path)") from None
        left, right = abs(self.get_input("max_error_left")), abs(self.get_input("max_error_right"))
        heading = abs(self.get_input("max_error_heading"))
        within = pos <= left if pos >= 0.0 else -pos <= right
        return SUCCESS if within and abs(head) <= heading else FAILURE
