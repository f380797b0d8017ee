"""AreErrorCodesPresent and the WouldA…RecoveryHelp conditions built on it
(nav2_behavior_tree/plugins/condition/are_error_codes_present_condition.hpp,
would_a_{controller,planner,smoother,route}_recovery_help_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode, NodeConfig
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.actions import ComputePathThroughPosesError, ComputePathToPoseError, FollowPathError
from core.nav.behavior_tree.conversions import IntList


class AreErrorCodesPresent(ConditionNode):
    """SUCCESS when ``error_code`` is one of ``error_codes_to_check`` (read at construction,
    as Nav2)."""

    error_codes: frozenset[int] | None = None  # fixed sets in the WouldA… subclasses

    @staticmethod
    def provided_ports():
        return [input_port("error_code", None, "the active error code", type=int),
                input_port("error_codes_to_check", None, "codes to compare against",
                           type=IntList)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        if self.error_codes is not None:
            self._codes = self.error_codes
        else:
            self._codes = frozenset(self.get_input("error_codes_to_check", None) or ())

    def tick(self) -> NodeStatus:
        code = self.get_input("error_code", None)
        return SUCCESS if code is not None and int(code) in self._codes else FAILURE


class WouldAControllerRecoveryHelp(AreErrorCodesPresent):
    """FollowPath UNKNOWN, PATIENCE_EXCEEDED, FAILED_TO_MAKE_PROGRESS, NO_VALID_CONTROL."""

    error_codes = frozenset({FollowPathError.UNKNOWN, FollowPathError.PATIENCE_EXCEEDED,
                             FollowPathError.FAILED_TO_MAKE_PROGRESS,
                             FollowPathError.NO_VALID_CONTROL})


class WouldAPlannerRecoveryHelp(AreErrorCodesPresent):
    """ComputePathToPose / ComputePathThroughPoses UNKNOWN, NO_VALID_PATH, TIMEOUT."""

    error_codes = frozenset({ComputePathToPoseError.UNKNOWN, ComputePathToPoseError.NO_VALID_PATH,
                             ComputePathToPoseError.TIMEOUT, ComputePathThroughPosesError.UNKNOWN,
                             ComputePathThroughPosesError.TIMEOUT,
                             ComputePathThroughPosesError.NO_VALID_PATH})


# nav2_msgs/action/SmoothPath.action and ComputeRoute / ComputeAndTrackRoute.action (main)
SMOOTH_PATH_UNKNOWN, SMOOTH_PATH_TIMEOUT = 500, 502
SMOOTHED_PATH_IN_COLLISION, FAILED_TO_SMOOTH_PATH = 503, 504
ROUTE_UNKNOWN, ROUTE_TIMEOUT, NO_VALID_ROUTE = 400, 404, 405


class WouldASmootherRecoveryHelp(AreErrorCodesPresent):
    """SmoothPath UNKNOWN, TIMEOUT, FAILED_TO_SMOOTH_PATH, SMOOTHED_PATH_IN_COLLISION."""

    error_codes = frozenset({SMOOTH_PATH_UNKNOWN, SMOOTH_PATH_TIMEOUT, FAILED_TO_SMOOTH_PATH,
                             SMOOTHED_PATH_IN_COLLISION})


class WouldARouteRecoveryHelp(AreErrorCodesPresent):
    """ComputeRoute / ComputeAndTrackRoute UNKNOWN, NO_VALID_ROUTE, TIMEOUT (same codes)."""

    error_codes = frozenset({ROUTE_UNKNOWN, NO_VALID_ROUTE, ROUTE_TIMEOUT})
