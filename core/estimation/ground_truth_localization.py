"""Perfect localization from the simulator: TF ``map → odom`` such that map → base = truth.

This stands in for AMCL or SLAM (the ``localization: ground_truth`` setting): on each odometry
message it publishes map→odom = T(map, base) · T(odom, base)⁻¹, stamped with the odometry's
stamp, using the latest ``/ground_truth``.
"""

from __future__ import annotations

from core.geometry import Pose2D
from core.messages import Odometry, TFMessage
from core.topics import TopicBus


class GroundTruthLocalization:
    name = "ground_truth_localization"

    def __init__(self, topics: TopicBus, odom_topic: str = "/RosAria/pose",
                 map_frame: str = "map", odom_frame: str = "odom") -> None:
        self._topics = topics
        self._map_frame, self._odom_frame = map_frame, odom_frame
        topics.subscribe(odom_topic, self._on_odom)

    def _on_odom(self, odom: Odometry) -> None:
        truth = self._topics.latest("/ground_truth")
        if truth is None:
            return
        map_to_base = Pose2D.from_pose(truth.pose.pose)
        odom_to_base = Pose2D.from_pose(odom.pose.pose)
        map_to_odom = map_to_base.compose(odom_to_base.inverse())
        ts = map_to_odom.to_transform_stamped(self._map_frame, self._odom_frame, odom.header.stamp)
        self._topics.publish("/tf", TFMessage(transforms=[ts]), self.name)
