"""ClearEntireCostmap, ClearCostmapAroundRobot, ClearCostmapExceptRegion
(nav2_behavior_tree/plugins/action/clear_costmap_service.cpp): nav2_msgs/srv/Clear*Costmap*
called on the costmap named by the service. They complete in the tick that calls them, as
Nav2's service nodes do when the server answers within the BT loop."""

from __future__ import annotations

from core.bt.node import SyncActionNode
from core.bt.ports import PortInfo, input_port, output_port
from core.bt.status import SUCCESS, NodeStatus
from core.nav.behavior_tree.nav_context import nav_context


class _ClearCostmapService(SyncActionNode):
    """nav2_msgs/srv/Clear*Costmap* called on the costmap named by the service."""

    default_service = ""
    extra_ports: list[PortInfo] = []

    @classmethod
    def provided_ports(cls) -> list[PortInfo]:
        return [input_port("service_name", cls.default_service, "Service name", str),
                input_port("server_timeout", None, "Service timeout (ms)", float),
                output_port("error_code_id", None, ""), output_port("error_msg", None, "")] \
            + list(cls.extra_ports)

    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        costmap = ctx.costmap_for_service(self.get_input("service_name"))
        self.clear(costmap)
        return SUCCESS

    def clear(self, costmap) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class ClearEntireCostmap(_ClearCostmapService):
    default_service = "local_costmap/clear_entirely_local_costmap"

    def clear(self, costmap) -> None:
        costmap.clear_entirely()


class ClearCostmapAroundRobot(_ClearCostmapService):
    default_service = "local_costmap/clear_around_local_costmap"
    extra_ports = [input_port("reset_distance", 1.0, "Distance from the robot to clear", float)]

    def clear(self, costmap) -> None:
        costmap.clear_around_robot(self.get_input("reset_distance"))


class ClearCostmapExceptRegion(_ClearCostmapService):
    default_service = "local_costmap/clear_except_local_costmap"
    extra_ports = [input_port("reset_distance", 1.0, "Distance from the robot to keep", float)]

    def clear(self, costmap) -> None:
        costmap.clear_except_region(self.get_input("reset_distance"))
