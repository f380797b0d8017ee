"""PlannerSelector, ControllerSelector, SmootherSelector, GoalCheckerSelector,
ProgressCheckerSelector, PathHandlerSelector (nav2_behavior_tree/plugins/action/
*_selector_node.cpp)."""

from __future__ import annotations

from core.bt.node import SyncActionNode
from core.bt.ports import input_port, output_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.behavior_tree.nav_context import nav_context


def _make_selector(what: str, topic: str):
    """A Nav2 *Selector: ``selected_<what>`` = the last std_msgs/String on ``topic_name``
    (a latched subscription), else ``default_<what>``; FAILURE when neither is set."""
    default_port, out_port = f"default_{what}", f"selected_{what}"

    class Selector(SyncActionNode):
        __doc__ = (f"Writes ``{out_port}`` from the latest message on /``topic_name`` (default "
                   f"'{topic}'), else ``{default_port}``.")

        @staticmethod
        def provided_ports():
            return [input_port("topic_name", topic, "selection topic", type=str),
                    input_port(default_port, None, f"default {what}", type=str),
                    output_port(out_port, None, f"selected {what}", type=str)]

        def tick(self) -> NodeStatus:
            name = self.get_input("topic_name")
            msg = nav_context(self).topics.latest(name if name.startswith("/") else "/" + name)
            value = getattr(msg, "data", "") if msg is not None else ""
            if not value:
                value = self.get_input(default_port, "")
                if not value:
                    return FAILURE
            self.set_output(out_port, value)
            return SUCCESS

    Selector.__name__ = Selector.__qualname__ = "".join(p.title() for p in what.split("_")) \
        + "Selector"
    return Selector


SELECTORS = {
    "PlannerSelector": _make_selector("planner", "planner_selector"),
    "ControllerSelector": _make_selector("controller", "controller_selector"),
    "SmootherSelector": _make_selector("smoother", "smoother_selector"),
    "GoalCheckerSelector": _make_selector("goal_checker", "goal_checker_selector"),
    "ProgressCheckerSelector": _make_selector("progress_checker", "progress_checker_selector"),
    "PathHandlerSelector": _make_selector("path_handler", "path_handler_selector"),
}
