"""What Nav2's behavior-tree nodes reach in ROS through the blackboard's ``node`` (the rclcpp
node Nav2 seeds there): TF, topics, the action servers and the costmap services, as one object.

bt_navigator puts a :class:`NavContext` on the root blackboard under ``node`` (Nav2 puts its
rclcpp node there) together with Nav2's other seeded keys (``server_timeout``,
``bt_loop_duration``, ``wait_for_service_timeout``). A node finds it with
``nav_context(self)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from core.geometry import Pose2D
from core.messages import Header, Path, PoseStamped, Time
from core.nav.costmap_2d import LETHAL_OBSTACLE, NO_INFORMATION
from core.nav.costmap_2d_ros import Costmap2DROS
from core.tf import Buffer, TransformException
from core.tf.transforms import do_transform_pose_stamped
from core.topics import TopicBus

if TYPE_CHECKING:
    from core.bt.node import TreeNode
    from core.nav.actions import ActionServer
    from core.nav.stack import Nav2Stack


@dataclass
class NavContext:
    """The navigation system as the BT nodes see it."""

    topics: TopicBus
    tf: Buffer
    clock: Callable[[], int]  # simulated nanoseconds
    stack: "Nav2Stack"
    global_frame: str = "map"
    robot_base_frame: str = "base_footprint"
    odom_topic: str = "/RosAria/pose"
    transform_tolerance: float = 0.1
    goal_reached_tol: float = 0.25  # GoalReached's tolerance (bt_navigator parameter)
    number_of_recoveries: int = 0
    extra_servers: dict[str, "ActionServer"] = field(default_factory=dict)
    snapshot_as_repr = True  # tree snapshots show the repr below, not every field

    def __repr__(self) -> str:
        return (f"NavContext({self.global_frame} ← {self.robot_base_frame}, "
                f"odometry {self.odom_topic})")

    # --- time and pose ---------------------------------------------------------------------

    def now(self) -> Time:
        return Time.from_nanoseconds(self.clock())

    def robot_pose(self, frame: str | None = None) -> PoseStamped:
        """The robot pose in ``frame`` (default ``global_frame``) at the latest TF; raises
        TransformException (Nav2's getCurrentPose)."""
        frame = frame or self.global_frame
        t = self.tf.lookup_transform(frame, self.robot_base_frame, Time())
        return PoseStamped(header=Header(stamp=t.header.stamp, frame_id=frame),
                           pose=Pose2D.from_transform(t.transform).to_pose())

    def try_robot_pose(self, frame: str | None = None) -> PoseStamped | None:
        try:
            return self.robot_pose(frame)
        except TransformException:
            return None

    def transform_pose(self, pose: PoseStamped, frame: str) -> PoseStamped:
        """``pose`` re-expressed in ``frame`` (latest TF); raises TransformException."""
        if pose.header.frame_id in ("", frame):
            return pose
        return do_transform_pose_stamped(pose, self.tf.lookup_transform(frame, pose.header.frame_id, Time()))

    def robot_speed(self) -> tuple[float, float]:
        """(linear, angular) speed from the odometry topic (Nav2's OdomSmoother)."""
        odom = self.topics.latest(self.odom_topic)
        if odom is None:
            return 0.0, 0.0
        t = odom.twist.twist
        return math.hypot(t.linear.x, t.linear.y), t.angular.z

    # --- servers ---------------------------------------------------------------------------

    def action_server(self, server_name: str) -> "ActionServer":
        """The action server called ``server_name`` (Nav2's names: compute_path_to_pose,
        compute_path_through_poses, smooth_path, follow_path, spin, backup, drive_on_heading,
        wait);
        a leading '/' is ignored. Raises KeyError with the known names."""
        name = server_name.lstrip("/")
        servers = self.servers()
        if name not in servers:
            raise KeyError(f"no action server '{server_name}' (navlab has {sorted(servers)})")
        return servers[name]

    def servers(self) -> dict[str, "ActionServer"]:
        s = self.stack
        out: dict[str, Any] = {"compute_path_to_pose": s.planner_server.to_pose,
                               "compute_path_through_poses": s.planner_server.through_poses,
                               "follow_path": s.controller_server}
        if getattr(s, "smoother_server", None) is not None:
            out["smooth_path"] = s.smoother_server
        out.update(s.behavior_server.behaviors)
        out.update(self.extra_servers)
        return out

    def costmap_for_service(self, service_name: str) -> Costmap2DROS:
        """The costmap a clear service belongs to: 'local_costmap/clear_entirely_local_costmap'
        → the local costmap (the first path element names the costmap node)."""
        head = service_name.strip("/").split("/")[0]
        for costmap in (self.stack.global_costmap, self.stack.local_costmap):
            if head == costmap.name:
                return costmap
        raise KeyError(f"service '{service_name}': no costmap node '{head}' "
                       f"(navlab has global_costmap, local_costmap)")

    def is_path_valid(self, path: Path, max_cost: int = LETHAL_OBSTACLE,
                      consider_unknown_as_obstacle: bool = False) -> bool:
        """planner_server's IsPathValid service: no pose of ``path`` (from the one nearest the
        robot on) lies on a cell of cost ≥ ``max_cost`` in the global costmap."""
        costmap = self.stack.global_costmap.costmap
        if not path.poses:
            return False
        start = 0
        pose = self.try_robot_pose(path.header.frame_id or self.global_frame)
        if pose is not None:
            px, py = pose.pose.position.x, pose.pose.position.y
            start = min(range(len(path.poses)), key=lambda i: (path.poses[i].pose.position.x - px) ** 2
                        + (path.poses[i].pose.position.y - py) ** 2)
        for ps in path.poses[start:]:
            cost = costmap.cost_at_world(ps.pose.position.x, ps.pose.position.y)
            if cost == NO_INFORMATION and not consider_unknown_as_obstacle:
                continue
            if cost >= max_cost:
                return False
        return True


def nav_context(node: "TreeNode") -> NavContext:
    """The NavContext seeded on the tree's blackboard under ``node``."""
    ctx = node.config.blackboard.get("node", None)
    if not isinstance(ctx, NavContext):
        raise RuntimeError(f"{node.full_path}: this Nav2 node needs navigation: run it from the "
                           "bt_navigator (the blackboard has no 'node' key with a NavContext)")
    return ctx
