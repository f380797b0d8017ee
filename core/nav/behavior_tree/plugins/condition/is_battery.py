"""IsBatteryLow and IsBatteryCharging (nav2_behavior_tree/plugins/condition/
is_battery_low_condition.cpp, is_battery_charging_condition.cpp)."""

from __future__ import annotations

from core.bt.node import ConditionNode
from core.bt.ports import input_port
from core.bt.status import FAILURE, SUCCESS, NodeStatus
from core.nav.behavior_tree.nav_context import nav_context


class IsBatteryLow(ConditionNode):
    """SUCCESS when the last sensor_msgs/BatteryState on ``battery_topic`` has ``percentage``
    (0..1; or ``voltage`` with ``is_voltage``) ≤ ``min_battery``. No message yet → FAILURE.
    Reads the topic's latest message, i.e. as a subscriber that also got the message sent
    before the tree was built."""

    @staticmethod
    def provided_ports():
        return [input_port("min_battery", None, "minimum percentage (0..1) or voltage",
                           type=float),
                input_port("battery_topic", "/battery_status", "battery topic", type=str),
                input_port("is_voltage", False, "compare the voltage instead of the percentage")]

    def tick(self) -> NodeStatus:
        msg = nav_context(self).topics.latest(self.get_input("battery_topic"))
        if msg is None:
            return FAILURE
        min_battery = self.get_input("min_battery", 0.0)
        value = msg.voltage if self.get_input("is_voltage") else msg.percentage
        return SUCCESS if value <= min_battery else FAILURE


POWER_SUPPLY_STATUS_CHARGING = 1  # sensor_msgs/BatteryState


class IsBatteryCharging(ConditionNode):
    """SUCCESS when the last BatteryState says POWER_SUPPLY_STATUS_CHARGING."""

    @staticmethod
    def provided_ports():
        return [input_port("battery_topic", "/battery_status", "battery topic", type=str)]

    def tick(self) -> NodeStatus:
        msg = nav_context(self).topics.latest(self.get_input("battery_topic"))
        ok = msg is not None and msg.power_supply_status == POWER_SUPPLY_STATUS_CHARGING
        return SUCCESS if ok else FAILURE
