"""The Nav2 route-server nodes (ComputeRoute, ComputeAndTrackRoute, CancelComputeAndTrackRoute,
ExtractRouteNodesAsGoals) with Nav2's ports; building a tree that uses one fails with "node X
needs the Nav2 route server, which navlab does not provide"."""

from __future__ import annotations

from core.bt.node import NodeConfig, SyncActionNode
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, NodeStatus
from core.messages import Goals, Path, PoseStamped


class RouteServerNode(SyncActionNode):
    """A Nav2 route-server node: navlab has no route server, so building it fails."""

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        raise RuntimeError(f"node {config.registration_id or name} needs the Nav2 route "
                           "server, which navlab does not provide")

    def tick(self) -> NodeStatus:  # pragma: no cover - never built
        return FAILURE


def route_ports(node_id: str):
    common = [input_port("server_name", None, "action server name", type=str),
              input_port("server_timeout", None, "server timeout (ms)", type=int)]
    goal = [input_port("start", None, "start pose", type=PoseStamped),
            input_port("goal", None, "goal pose", type=PoseStamped),
            input_port("start_id", None, "start node ID", type=int),
            input_port("goal_id", None, "goal node ID", type=int),
            input_port("use_start", False, "use the start pose"),
            input_port("use_poses", False, "use poses rather than node IDs")]
    out = [output_port("route"), output_port("path", type=Path),
           output_port("error_code_id", type=int), output_port("error_msg", type=str)]
    return {
        "ComputeRoute": goal + common + out + [output_port("planning_time")],
        "ComputeAndTrackRoute": goal + common + out + [
            output_port("execution_duration"), output_port("last_node_id", type=int),
            output_port("next_node_id", type=int), output_port("current_edge_id", type=int),
            output_port("rerouted", type=bool)],
        "CancelComputeAndTrackRoute": common,
        "ExtractRouteNodesAsGoals": [input_port("route", None, "route"),
                                     output_port("goals", None, "goals", type=Goals)],
    }[node_id]


ROUTE_NODES = ("ComputeRoute", "ComputeAndTrackRoute", "CancelComputeAndTrackRoute",
               "ExtractRouteNodesAsGoals")
