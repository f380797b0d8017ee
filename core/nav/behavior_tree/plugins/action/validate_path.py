"""ValidatePath (Nav2 main nav2_behavior_tree/plugins/action/validate_path_action.cpp)."""

from __future__ import annotations

from core.bt.node import ActionNodeBase
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.messages import Path, PoseStamped
from core.nav.behavior_tree.bt_utils import first_after_integrated_distance
from core.nav.behavior_tree.conversions import PoseList
from core.nav.behavior_tree.nav_context import nav_context
from core.nav.costmap_2d import INSCRIBED_INFLATED_OBSTACLE
from core.nav.geometry_utils import euclidean_distance


class ValidatePath(ActionNodeBase):
    """Nav2 main's IsPathValid service call: SUCCESS when no pose of ``path`` from the one
    nearest the robot (up to ``max_lookahead_distance`` along the path, if > 0) lies on a cell
    of cost ≥ ``max_cost`` of the global costmap; the invalid poses go to
    ``collision_poses``. navlab checks the cell under each pose, which Nav2 does for robots
    with a radius, and there an inscribed cell (253) is invalid whatever ``max_cost`` says."""

    @staticmethod
    def provided_ports():
        return [input_port("path", None, "path to check", type=Path),
                input_port("max_cost", 254, "cost at or above which a pose is invalid"),
                input_port("consider_unknown_as_obstacle", False, "unknown cells block"),
                input_port("layer_name", "", "costmap layer to check (unsupported)", type=str),
                input_port("footprint", "", "footprint to check (unsupported)", type=str),
                input_port("stop_at_first_collision", True, "stop at the first invalid pose"),
                input_port("max_lookahead_distance", -1.0, "how far along the path (m)"),
                input_port("service_name", None, "service name", type=str),
                input_port("server_timeout", None, "service timeout (ms)", type=int),
                output_port("collision_poses", None, "invalid poses", type=PoseList)]

    def tick(self) -> NodeStatus:
        for port in ("layer_name", "footprint"):
            if self.get_input(port, ""):
                raise ValueError(f"ValidatePath: '{port}' is not supported by navlab's "
                                 "is_path_valid (it checks the full global costmap under "
                                 "each pose)")
        path = self.get_input("path", None)
        if path is None or not path.poses:
            return FAILURE
        ctx = nav_context(self)
        max_cost = min(int(self.get_input("max_cost")), INSCRIBED_INFLATED_OBSTACLE)
        unknown = self.get_input("consider_unknown_as_obstacle")
        poses = self._checked_poses(ctx, path)
        if poses is None:  # the service fails without a robot pose
            return FAILURE
        checked = Path(path.header, poses)
        if ctx.is_path_valid(checked, max_cost, unknown):
            self.set_output("collision_poses", [])
            return SUCCESS
        bad = [p for p in poses if not ctx.is_path_valid(Path(path.header, [p]), max_cost,
                                                         unknown)]
        if self.get_input("stop_at_first_collision"):
            bad = bad[:1]
        self.set_output("collision_poses", bad)
        return FAILURE

    def _checked_poses(self, ctx, path: Path) -> list[PoseStamped] | None:
        """The poses the service checks: from the one nearest the robot (the first of equal
        minima) to ``max_lookahead_distance`` along the path; None without a robot pose."""
        poses = path.poses
        robot = ctx.try_robot_pose(path.header.frame_id or ctx.global_frame)
        if robot is None:
            return None
        start = min(range(len(poses)), key=lambda i: euclidean_distance(robot, poses[i]))
        end = len(poses)
        lookahead = self.get_input("max_lookahead_distance")
        if lookahead > 0.0:
            end = first_after_integrated_distance(poses, start, end, lookahead)
        return list(poses[start:end])
