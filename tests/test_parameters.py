"""The parameter layer (core/parameters): descriptors, checks with rclcpp's wording, atomic sets,
dataclass declarations, dump and load."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
import yaml

from core.io.params import load_params
from core.parameters import (NodeParameters, ParameterDescriptor, ParameterError,
                             ParameterNotDeclaredError, ParameterRegistry, ParameterType,
                             SetParametersResult, dataclass_from, declare_dataclass, param)
from core.parameters.rcl_interfaces import FloatingPointRange, IntegerRange


@dataclass
class DemoParams:
    max_vel: float = param(0.5, "Top speed (m/s)", range=(0.0, 1.2))
    min_vel: float = param(0.1, "Lowest speed (m/s)", range=(0.0, 1.2))
    window: int = param(5, "Samples", range=(1, 10, 1))
    plugins: list[str] = param(["a", "b"], "Plugin ids")
    frame: str = param("odom", "Frame", read_only=True)
    enabled: bool = param(True, "On or off")


def demo_node(overrides=None, where=None) -> tuple[NodeParameters, DemoParams]:
    node = NodeParameters("demo")
    values = declare_dataclass(node, DemoParams, overrides, prefix="", where=where)
    return node, values


def test_declared_descriptors_carry_type_range_and_description():
    node, values = demo_node()
    assert node.list_parameters() == ["enabled", "frame", "max_vel", "min_vel", "plugins", "window"]
    d = node.describe_parameter("max_vel")
    assert d.type is ParameterType.PARAMETER_DOUBLE and d.description == "Top speed (m/s)"
    assert d.floating_point_range == [FloatingPointRange(0.0, 1.2, 0.0)]
    assert node.describe_parameter("window").integer_range == [IntegerRange(1, 10, 1)]
    assert node.describe_parameter("plugins").type is ParameterType.PARAMETER_STRING_ARRAY
    assert node.describe_parameter("frame").read_only
    assert values == DemoParams()


def test_overrides_from_a_file_are_checked_with_file_and_line(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("demo:\n  ros__parameters:\n    max_vel: 0.8\n    window: 99\n")
    block = load_params(f)["/demo"]
    with pytest.raises(ParameterError) as err:
        demo_node(block, block.where)
    text = str(err.value)
    assert f"{f}:4" in text and "'window'" in text and "doesn't comply with integer range" in text
    assert "expected 1 to 10, step 1, got 99" in text


def test_type_refusal_uses_rclcpp_wording():
    node, _ = demo_node()
    result = node.set_parameters_atomically({"max_vel": "fast"})
    assert not result.successful
    assert result.reason == ("Wrong parameter type, parameter {max_vel} is of type {double}, "
                             "setting it to {string} is not allowed.")
    assert node.get_parameter("max_vel") == 0.5


def test_integer_is_accepted_for_a_double_and_stored_as_double():
    node, _ = demo_node()
    assert node.set_parameters_atomically({"max_vel": 1}).successful
    value = node.get_parameter("max_vel")
    assert value == 1.0 and type(value) is float


@pytest.mark.parametrize("value", [math.nan, math.inf, -0.5, 1.3])
def test_out_of_range_or_nan_is_refused_and_nothing_changes(value):
    node, _ = demo_node()
    result = node.set_parameters_atomically({"min_vel": 0.2, "max_vel": value})
    assert not result.successful and "max_vel" in result.reason
    assert node.get_parameter("min_vel") == 0.1 and node.get_parameter("max_vel") == 0.5


def test_range_ends_and_steps_follow_rclcpp():
    r = FloatingPointRange(0.0, 1.0, 0.25)
    assert r.contains(0.0) and r.contains(1.0) and r.contains(0.5) and not r.contains(0.3)
    assert r.contains(1.0 + 1e-16)  # the ends match within 100 ulp
    assert IntegerRange(0, 10, 3).contains(9) and not IntegerRange(0, 10, 3).contains(8)
    assert IntegerRange(0, 10, 3).contains(10)  # an end always fits, as in rclcpp


def test_read_only_refuses_with_ros_wording():
    node, _ = demo_node()
    result = node.set_parameters_atomically({"frame": "map"})
    assert result == SetParametersResult(False, "parameter 'frame' cannot be set because it is read-only")


def test_undeclared_set_names_the_closest_parameter():
    node, _ = demo_node()
    result = node.set_parameters_atomically({"max_vell": 0.3})
    assert not result.successful
    assert "'max_vell' cannot be set because it was not declared (did you mean 'max_vel'?)" in result.reason
    with pytest.raises(ParameterNotDeclaredError, match="did you mean 'window'"):
        node.get_parameter("windw")


def test_on_set_callback_can_refuse_a_combination_and_post_set_applies():
    node, _ = demo_node()
    applied = []

    def validate(changes):
        p = dataclass_from(node, DemoParams, changes)
        if p.min_vel > p.max_vel:
            return SetParametersResult(False, f"min_vel ({p.min_vel}) must not exceed max_vel ({p.max_vel})")
        return SetParametersResult(True)

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(applied.append)
    refused = node.set_parameters_atomically({"min_vel": 0.9})
    assert refused.reason == "min_vel (0.9) must not exceed max_vel (0.5)" and applied == []
    assert node.set_parameters_atomically({"max_vel": 1.0, "min_vel": 0.9}).successful
    assert applied == [{"max_vel": 1.0, "min_vel": 0.9}]
    # set_parameters: one transaction per name, in order
    results = node.set_parameters({"window": 3, "enabled": "yes"})
    assert [r.successful for r in results] == [True, False]
    assert node.get_parameter("window") == 3


def test_arrays_are_typed_and_bounded():
    node, _ = demo_node()
    assert node.set_parameters_atomically({"plugins": []}).successful
    assert not node.set_parameters_atomically({"plugins": ["a", 1]}).successful
    assert not node.set_parameters_atomically({"plugins": "a"}).successful
    big = node.set_parameters_atomically({"plugins": ["x"] * 20_000})
    assert not big.successful and "at most 10000 items" in big.reason


def test_dump_loads_back_into_the_ros2_layout(tmp_path):
    registry = ParameterRegistry()
    node = registry.add(NodeParameters("local_costmap/local_costmap"))
    node.declare_parameter("inflation_layer.inflation_radius", 0.55,
                           ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE))
    node.declare_parameter("width", 3, ParameterDescriptor(type=ParameterType.PARAMETER_INTEGER))
    text = registry.dump_yaml("/local_costmap/local_costmap")
    assert yaml.safe_load(text) == {"local_costmap": {"local_costmap": {"ros__parameters": {
        "inflation_layer": {"inflation_radius": 0.55}, "width": 3}}}}
    f = tmp_path / "dump.yaml"
    f.write_text(text.replace("0.55", "0.7") + "      widht: 4\n")
    [loaded] = registry.load_file(f)
    assert loaded.result.successful
    assert node.get_parameter("inflation_layer.inflation_radius") == 0.7
    assert loaded.undeclared == [f"{f}:7: node '/local_costmap/local_costmap' has no parameter "
                                 f"'widht' (did you mean 'width'?)"]


def test_registry_names_unknown_nodes():
    registry = ParameterRegistry()
    registry.add(NodeParameters("controller_server"))
    assert registry.list_nodes() == ["/controller_server"]
    assert registry.node("controller_server") is registry.node("/controller_server")
    with pytest.raises(ParameterNotDeclaredError, match="did you mean '/controller_server'"):
        registry.node("controler_server")
