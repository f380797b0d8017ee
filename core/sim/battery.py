"""The P3DX's battery: three 12 V sealed lead-acid packs in parallel, draining with time and
with motion, published as sensor_msgs/BatteryState on ``/battery_status`` (what Nav2's
IsBatteryLow / IsBatteryCharging read).

Numbers (documented choices):

* Capacity: 3 × 7.2 Ah, 12 V nominal, wired in parallel (Pioneer 3-DX operations manual:
  "up to three hot-swappable 12 VDC, 7.2 Ah sealed lead-acid batteries"), 21.6 Ah in all.
* Current: ``idle_current`` 1.5 A (controller board, motor drivers, lidar) plus 2.0 A per
  m/s of forward speed and 0.5 A per rad/s of turning. Driving at 0.5 m/s on average that is
  2.5 A, about 8.6 h on a full pack, within the manual's 8–10 h run time "with 3 batteries".
* Voltage: the resting voltage of a 12 V SLA battery against state of charge (the usual
  manufacturer chart: 12.8 V full, 12.5 V at 75 %, 12.2 V at 50 %, 12.0 V at 25 %, 11.8 V
  empty), interpolated linearly, minus the load current times ``internal_resistance``
  (0.02 Ω for the three packs and wiring). ARIA warns at 11.5 V and shuts down at 11.0 V.

The speed comes from ``odom_topic`` (default ``/ground_truth``, nav_msgs/Odometry); the
charge is integrated over the simulated time between updates, using the latest twist.
"""

from __future__ import annotations

import bisect
import math

from core.component import Component
from core.messages import BatteryState, Header, Time
from core.topics import TopicBus

PACKS = 3
PACK_CAPACITY_AH = 7.2
SOC_POINTS = (0.0, 0.25, 0.5, 0.75, 1.0)
OCV_POINTS = (11.8, 12.0, 12.2, 12.5, 12.8)

# sensor_msgs/BatteryState constants
POWER_SUPPLY_STATUS_CHARGING = 1
POWER_SUPPLY_STATUS_DISCHARGING = 2
POWER_SUPPLY_STATUS_FULL = 4
POWER_SUPPLY_HEALTH_GOOD = 1
POWER_SUPPLY_HEALTH_DEAD = 3
POWER_SUPPLY_TECHNOLOGY_VRLA = 8


def open_circuit_voltage(soc: float) -> float:
    """Resting voltage (V) of the 12 V pack at state of charge ``soc`` (0..1)."""
    soc = min(1.0, max(0.0, soc))
    i = min(bisect.bisect_right(SOC_POINTS, soc), len(SOC_POINTS) - 1)
    s0, s1 = SOC_POINTS[i - 1], SOC_POINTS[i]
    v0, v1 = OCV_POINTS[i - 1], OCV_POINTS[i]
    return v0 + (v1 - v0) * (soc - s0) / (s1 - s0)


class Battery(Component):
    """Simulated battery; ``update(now_ns)`` integrates the charge and publishes."""

    name = "battery"
    rate_hz = 1.0

    def __init__(self, topics: TopicBus, initial_percentage: float = 1.0, *,
                 odom_topic: str = "/ground_truth", topic: str = "/battery_status",
                 capacity_ah: float = PACKS * PACK_CAPACITY_AH, idle_current: float = 1.5,
                 current_per_mps: float = 2.0, current_per_radps: float = 0.5,
                 internal_resistance: float = 0.02, rate_hz: float = 1.0) -> None:
        if not 0.0 <= initial_percentage <= 1.0:
            raise ValueError(f"Battery: initial_percentage must be in 0..1 (a fraction, as "
                             f"sensor_msgs/BatteryState.percentage), got {initial_percentage}")
        if capacity_ah <= 0.0:
            raise ValueError(f"Battery: capacity_ah must be positive, got {capacity_ah}")
        self.topics = topics
        self.odom_topic, self.topic = odom_topic, topic
        self.capacity_ah = capacity_ah
        self.charge_ah = initial_percentage * capacity_ah
        self.idle_current = idle_current
        self.current_per_mps, self.current_per_radps = current_per_mps, current_per_radps
        self.internal_resistance = internal_resistance
        self.rate_hz = rate_hz
        self.charging_current = 0.0  # A into the battery, set by a charger (dock) if any
        self.distance_m = 0.0
        self._last_ns: int | None = None

    @property
    def percentage(self) -> float:
        return self.charge_ah / self.capacity_ah

    def load_current(self) -> float:
        """The current (A) drawn now, from the latest odometry twist."""
        odom = self.topics.latest(self.odom_topic)
        v = w = 0.0
        if odom is not None:
            t = odom.twist.twist
            v, w = math.hypot(t.linear.x, t.linear.y), abs(t.angular.z)
        return self.idle_current + self.current_per_mps * v + self.current_per_radps * w

    def update(self, now_ns: int) -> None:
        load = self.load_current() if self.charge_ah > 0.0 else 0.0
        if self._last_ns is not None and now_ns > self._last_ns:
            dt_h = (now_ns - self._last_ns) / 3.6e12
            net = self.charging_current - load
            self.charge_ah = min(self.capacity_ah, max(0.0, self.charge_ah + net * dt_h))
            odom = self.topics.latest(self.odom_topic)
            if odom is not None:
                lin = odom.twist.twist.linear
                self.distance_m += math.hypot(lin.x, lin.y) * dt_h * 3600.0
        self._last_ns = now_ns
        self.topics.publish(self.topic, self.state(now_ns, load), self.name)

    def state(self, now_ns: int, load: float) -> BatteryState:
        current = self.charging_current - load  # ROS: negative while discharging
        soc = self.percentage
        if self.charging_current > 0.0:
            status = POWER_SUPPLY_STATUS_FULL if soc >= 1.0 else POWER_SUPPLY_STATUS_CHARGING
        else:
            status = POWER_SUPPLY_STATUS_DISCHARGING
        voltage = open_circuit_voltage(soc) + current * self.internal_resistance
        return BatteryState(
            header=Header(stamp=Time.from_nanoseconds(now_ns), frame_id="base_link"),
            voltage=voltage, current=current, charge=self.charge_ah, capacity=self.capacity_ah,
            design_capacity=self.capacity_ah, percentage=soc, power_supply_status=status,
            power_supply_health=POWER_SUPPLY_HEALTH_GOOD if soc > 0.0 else POWER_SUPPLY_HEALTH_DEAD,
            power_supply_technology=POWER_SUPPLY_TECHNOLOGY_VRLA, present=True,
            location="p3dx")
