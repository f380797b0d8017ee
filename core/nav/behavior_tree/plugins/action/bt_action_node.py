"""BtActionNode (nav2_behavior_tree/bt_action_node.hpp): the base of the Nav2 nodes that call
an action server.

A :class:`BtActionNode` sends its goal to the server named by ``server_name`` on the first tick
and returns RUNNING until the server ends the goal: SUCCEEDED → SUCCESS, ABORTED → FAILURE
(``error_code_id`` / ``error_msg`` set from the result), CANCELED → SUCCESS, as Nav2's
BtActionNode. Halting the node cancels its goal. While waiting, ``on_wait_for_result`` may
update the goal (FollowPath resends when the blackboard path changed), which preempts the
server's running goal. Ports, defaults and outputs follow Nav2 main (a3a9704)."""

from __future__ import annotations

from typing import Any

from core.bt.node import ActionNodeBase, NodeConfig
from core.bt.ports import PortInfo, input_port, output_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus
from core.messages import Duration
from core.nav.actions import GoalHandle, GoalStatus
from core.nav.behavior_tree.nav_context import NavContext, nav_context
from core.validate import MAX_DURATION_S, number


def seconds_input(node: ActionNodeBase, port: str) -> float:
    """A duration port in seconds. Negative values pass, as in Nav2 (a time_allowance <= 0 is
    no limit); NaN, inf or beyond ±MAX_DURATION_S raise a CommandError naming the node and
    port, so the tick fails with it and the loop runs on."""
    return number(f"{type(node).__name__} '{node.name}'", port, node.get_input(port),
                  -MAX_DURATION_S, MAX_DURATION_S, "s")


def seconds_port(node: ActionNodeBase, port: str) -> Duration:
    """:func:`seconds_input` as builtin_interfaces/Duration."""
    return Duration.from_seconds(seconds_input(node, port))


def basic_ports(server_name: str) -> list[PortInfo]:
    """Nav2's providedBasicPorts: server_name, server_timeout, error_code_id, error_msg."""
    return [input_port("server_name", server_name, "Action server name", str),
            input_port("server_timeout", None, "Action server timeout (ms)", float),
            output_port("error_code_id", None, "The action's error code"),
            output_port("error_msg", None, "The action's error message")]


class BtActionNode(ActionNodeBase):
    """Base of the Nav2 action nodes: subclasses build the goal in ``on_tick``.

    As in Nav2, an optional id port (planner_id, controller_id, ...) whose blackboard entry is
    still empty reads as "" (Nav2 ignores getInput's failure and keeps the goal's default)."""

    default_server = ""
    ports: list[PortInfo] = []

    def __init__(self, name: str, config: NodeConfig) -> None:
        super().__init__(name, config)
        self.goal: Any = None
        self.handle: GoalHandle | None = None
        self.goal_updated = False

    @classmethod
    def provided_ports(cls) -> list[PortInfo]:
        return basic_ports(cls.default_server) + list(cls.ports)

    # --- hooks -------------------------------------------------------------------------------
    def on_tick(self, ctx: NavContext) -> Any:  # pragma: no cover - interface
        """Return the goal to send."""
        raise NotImplementedError

    def on_wait_for_result(self, ctx: NavContext) -> None:
        """Called each tick while the goal runs; set ``goal_updated`` to resend ``self.goal``."""

    def on_success(self) -> NodeStatus:
        self._set_error(0, "")
        return SUCCESS

    def on_aborted(self) -> NodeStatus:
        result = self.handle.result
        self._set_error(result.error_code, result.error_msg)
        return FAILURE

    def on_cancelled(self) -> NodeStatus:
        self._set_error(0, "")
        return SUCCESS

    # --- the BtActionNode protocol -------------------------------------------------------------
    def tick(self) -> NodeStatus:
        ctx = nav_context(self)
        if self.handle is None:
            self.goal = self.on_tick(ctx)
            self._send(ctx)
            return RUNNING
        if self.handle.is_active:
            self.on_wait_for_result(ctx)
            if self.goal_updated:
                self.goal_updated = False
                self._send(ctx)
            return RUNNING
        status = self.handle.status
        if status == GoalStatus.STATUS_SUCCEEDED:
            result = self.on_success()
        elif status == GoalStatus.STATUS_CANCELED:
            result = self.on_cancelled()
        else:
            result = self.on_aborted()
        self.handle = None
        return result

    def halt(self) -> None:
        if self.handle is not None and self.handle.is_active:
            self.handle.cancel()
        self.handle = None

    def _send(self, ctx: NavContext) -> None:
        server = ctx.action_server(self.get_input("server_name"))
        self.handle = server.send_goal(self.goal)

    def _set_error(self, code: int, msg: str) -> None:
        self.set_output("error_code_id", int(code))
        self.set_output("error_msg", msg)

    def increment_recovery_count(self) -> None:
        """Nav2's number_recoveries on the blackboard (read by bt_navigator's feedback)."""
        bb = self.config.blackboard
        bb.set("number_recoveries", int(bb.get("number_recoveries", 0) or 0) + 1)
