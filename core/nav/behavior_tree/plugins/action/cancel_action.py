"""The Cancel* nodes (nav2_behavior_tree/bt_cancel_action_node.hpp and
plugins/action/*_cancel_node.cpp)."""

from __future__ import annotations

from core.bt.node import NodeConfig, SyncActionNode
from core.bt.ports import input_port
from core.bt.status import SUCCESS, NodeStatus
from core.nav.behavior_tree.nav_context import nav_context


class CancelAction(SyncActionNode):
    """Nav2 BtCancelActionNode: cancel the goal of the action server ``server_name``
    (default given at registration) and return SUCCESS. An unknown server raises."""

    def __init__(self, name: str, config: NodeConfig, action_name: str):
        super().__init__(name, config)
        self.action_name = action_name

    @staticmethod
    def provided_ports():
        return [input_port("server_name", None, "action server name", type=str),
                input_port("server_timeout", None, "server timeout (ms)", type=int)]

    def tick(self) -> NodeStatus:
        server = nav_context(self).action_server(self.get_input("server_name", None)
                                                 or self.action_name)
        handle = server.current
        if handle is not None and handle.is_active:
            handle.cancel()
        return SUCCESS


CANCEL_NODES = {"CancelControl": "follow_path", "CancelBackUp": "backup", "CancelSpin": "spin",
                "CancelWait": "wait", "CancelDriveOnHeading": "drive_on_heading",
                "CancelAssistedTeleop": "assisted_teleop", "CancelFollowObject": "follow_object"}
