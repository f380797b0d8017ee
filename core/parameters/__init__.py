"""ROS 2 parameters for every navlab node: descriptors (rcl_interfaces), one node's declared
parameters with atomic, validated sets (rclcpp NodeParameters), dataclass declarations, and the
session-wide registry behind ``ros2 param list/get/set/describe/dump/load``."""

from core.parameters.declare import dataclass_from, declare_dataclass, param
from core.parameters.node_parameters import (NodeParameters, ParameterError,
                                             ParameterNotDeclaredError, check_value)
from core.parameters.rcl_interfaces import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                            ParameterType, SetParametersResult)
from core.parameters.registry import LoadResult, ParameterRegistry, undeclared_in

__all__ = ["FloatingPointRange", "IntegerRange", "LoadResult", "NodeParameters", "ParameterDescriptor",
           "ParameterError", "ParameterNotDeclaredError", "ParameterRegistry", "ParameterType",
           "SetParametersResult", "check_value", "dataclass_from", "declare_dataclass", "param",
           "undeclared_in"]
