"""Nav2 conditions, decorators and server-less actions (core.nav.behavior_tree.plugins),
tick by tick against Nav2 main's behaviour, with a
NavContext over a real TopicBus and TF buffer and a fake Nav2 stack; the battery model; and
every node of the reference trees being registered."""

from __future__ import annotations

from pathlib import Path as FsPath
from types import SimpleNamespace

import pytest
from lxml import etree

from core.bt import BehaviorTreeFactory, NodeStatus
from core.bt.blackboard import Blackboard
from core.bt.errors import BTError, BTRuntimeError
from core.bt.testing import LeafScripts
from core.bt.tree import ManualClock
from core.geometry import Pose2D
from core.messages import (BatteryState, Goals, Header, Odometry, Path, Point, PoseStamped,
                           Time)
from core.nav.actions import GoalHandle, GoalStatus
from core.nav.behavior_tree import NavContext, register_nav2_nodes
from core.nav.behavior_tree.conversions import (String, TrackingFeedback, WaypointStatus,
                                                goals_from_string, path_from_string,
                                                point_from_string, pose_stamped_from_string,
                                                quaternion_from_string,
                                                waypoint_statuses_from_string)
from core.nav.behavior_tree.plugins.action.follow_path import tracking_feedback_from_path
from core.sim.battery import Battery, open_circuit_voltage
from core.tf import Buffer
from core.topics import TopicBus

S, F, R = NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.RUNNING
# Nodes are ticked directly (root_node.execute_tick()), as Nav2's unit tests do: a tree's
# tick_once() resets a completed root to IDLE, which re-activates a lone condition each tick.
REF = FsPath("/work/shared/reference/nav2_trees")
SEC = 1_000_000_000


def register_nav2_support_nodes(factory, distro="main"):
    """The Nav2 nodes that need no Nav2 server (the servers' clients are left to placeholders)."""
    return register_nav2_nodes(factory, distro, server_clients=False)


# --- fixtures --------------------------------------------------------------------------------


class FakeCostmap:
    """cost_at_world from a function of (x, y)."""

    def __init__(self, cost):
        self.cost = cost

    def cost_at_world(self, x, y):
        return self.cost(x, y)


class FakeServer:
    def __init__(self):
        self.current = None


class World:
    """A NavContext over real topics/TF, a manual clock and a fake stack, plus a factory."""

    def __init__(self, cost=lambda x, y: 0, distro="main"):
        self.clock = ManualClock()
        self.topics, self.tf = TopicBus(), Buffer()
        self.servers = {n: FakeServer() for n in ("follow_path", "spin", "backup", "wait")}
        stack = SimpleNamespace(
            global_costmap=SimpleNamespace(name="global_costmap", costmap=FakeCostmap(cost)),
            local_costmap=SimpleNamespace(name="local_costmap", costmap=FakeCostmap(cost)),
            planner_server=SimpleNamespace(to_pose=FakeServer(), through_poses=FakeServer()),
            controller_server=self.servers["follow_path"],
            behavior_server=SimpleNamespace(behaviors={k: v for k, v in self.servers.items()
                                                       if k != "follow_path"}))
        self.ctx = NavContext(self.topics, self.tf, self.clock, stack)
        self.factory = BehaviorTreeFactory(clock=self.clock)
        self.book = LeafScripts(self.factory)
        register_nav2_support_nodes(self.factory, distro)
        self.robot(0.0, 0.0)

    def robot(self, x, y, yaw=0.0):
        """Put the robot at (x, y, yaw) in map (each call a newer TF stamp)."""
        self._tf_ns = getattr(self, "_tf_ns", 0) + 1_000_000
        t = Pose2D(x, y, yaw).to_transform_stamped("map", "base_footprint",
                                                   Time.from_nanoseconds(self._tf_ns))
        assert self.tf.set_transform(t)

    def tree(self, body: str, **bb):
        board = Blackboard()
        board.set("node", self.ctx)
        for k, v in bb.items():
            board.set(k, v)
        xml = f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>'
        return self.factory.create_tree_from_text(xml, blackboard=board)

    def advance(self, seconds):
        self.clock.advance(int(seconds * SEC))


def pose(x, y, yaw=0.0, frame="map", stamp_ns=0):
    return PoseStamped(Header(Time.from_nanoseconds(stamp_ns), frame),
                       Pose2D(x, y, yaw).to_pose())


def line_path(x0, x1, step=0.1, frame="map"):
    n = int(round((x1 - x0) / step))
    return Path(Header(frame_id=frame), [pose(x0 + i * step, 0.0) for i in range(n + 1)])


def odom(vx, t_s, wz=0.0):
    o = Odometry(header=Header(Time.from_seconds(t_s), "odom"))
    o.twist.twist.linear.x = vx
    o.twist.twist.angular.z = wz
    return o


@pytest.fixture
def w():
    return World()


# --- conversions -----------------------------------------------------------------------------


def test_string_formats_follow_nav2():
    assert point_from_string("1;2.5;-3") == Point(1, 2.5, -3)
    assert quaternion_from_string("0;0;0.7071;0.7071").z == pytest.approx(0.7071)
    p = pose_stamped_from_string("1500000000;map;1;2;0;0;0;0;1")
    assert p.header.stamp == Time(1, 500000000) and p.header.frame_id == "map"
    assert (p.pose.position.x, p.pose.position.y, p.pose.orientation.w) == (1, 2, 1)
    g = goals_from_string("0;map;0;map;1;0;0;0;0;0;1;0;map;2;0;0;0;0;0;1")
    assert g.header.frame_id == "map" and [q.pose.position.x for q in g.goals] == [1, 2]
    assert len(goals_from_string("0;map;1;0;0;0;0;0;1").goals) == 1  # Jazzy vector form
    path = path_from_string("0;odom;7;odom;1;1;0;0;0;0;1")
    assert path.header.frame_id == "odom" and path.poses[0].header.stamp.nanosec == 7
    ws = waypoint_statuses_from_string("0;3;0;map;1;2;0;0;0;0;1;0;ok")
    assert ws[0].waypoint_index == 3 and ws[0].waypoint_pose.pose.position.y == 2
    j = pose_stamped_from_string('json:{"__type": "geometry_msgs::msg::PoseStamped", '
                                 '"header": {"frame_id": "map"}, "pose": {"position": {"x": 4.0}}}')
    assert j.header.frame_id == "map" and j.pose.position.x == 4.0


@pytest.mark.parametrize("text,fn,msg", [
    ("1;2", point_from_string, "expected 3 numbers"),
    ("1;map;2", pose_stamped_from_string, "expected 9 fields"),
    ("0;map;1;2", path_from_string, "9 fields per pose"),
    ('json:{"pose": {"position": {"q": 1}}}', pose_stamped_from_string, "no field 'q'"),
])
def test_bad_strings_say_what_was_expected(text, fn, msg):
    with pytest.raises(ValueError, match=msg):
        fn(text)


def test_bad_literal_is_a_build_error_naming_port(w):
    with pytest.raises(BTError, match='port "goal_pose".*9 fields'):
        w.tree('<AppendGoalPoseToGoals goal_pose="1;2;3" output_goals="{g}"/>')


# --- conditions ------------------------------------------------------------------------------


def test_goal_reached_uses_tolerance_0_25(w):
    tree = w.tree('<GoalReached goal="{goal}"/>', goal=pose(1.0, 0.0))
    assert tree.root_node.execute_tick() is F
    w.robot(0.76, 0.0)
    assert tree.root_node.execute_tick() is S
    w.robot(0.74, 0.0)
    assert tree.root_node.execute_tick() is F


def test_is_stuck_on_hard_braking(w):
    tree = w.tree("<IsStuck/>")
    for i, v in enumerate([0.5, 0.5, 0.5]):
        w.topics.publish("/RosAria/pose", odom(v, i * 0.1))
        assert tree.root_node.execute_tick() is F
    w.topics.publish("/RosAria/pose", odom(0.45, 0.3))  # -0.5 m/s²: normal braking
    assert tree.root_node.execute_tick() is F
    w.topics.publish("/RosAria/pose", odom(-0.7, 0.4))  # -11.5 m/s²: a collision
    assert tree.root_node.execute_tick() is S
    assert tree.root_node.execute_tick() is S  # no new odometry: the state stays
    w.topics.publish("/RosAria/pose", odom(-0.7, 0.5))
    assert tree.root_node.execute_tick() is F


def test_transform_available_latches_and_rejects_empty_frames(w):
    tree = w.tree('<TransformAvailable child="laser" parent="base_footprint"/>')
    assert tree.root_node.execute_tick() is F
    w.tf.set_transform_static(Pose2D(0.1, 0, 0).to_transform_stamped("base_footprint", "laser",
                                                                      Time()))
    assert tree.root_node.execute_tick() is S
    w.tf.clear()
    assert tree.root_node.execute_tick() is S  # was_found_ latches
    bad = w.tree('<TransformAvailable child="laser"/>')
    with pytest.raises(BTRuntimeError, match="parent frame"):
        bad.root_node.execute_tick()


def test_distance_traveled_fires_every_distance(w):
    tree = w.tree('<DistanceTraveled distance="1.0"/>')
    assert tree.root_node.execute_tick() is F  # activation stores the start
    results = []
    for x in (0.5, 1.01, 1.5, 2.0, 2.02):
        w.robot(x, 0.0)
        results.append(tree.root_node.execute_tick())
    assert results == [F, S, F, F, S]


def test_time_expired_with_simulated_clock(w):
    tree = w.tree('<TimeExpired seconds="2.0"/>')
    assert tree.root_node.execute_tick() is F
    out = []
    for _ in range(5):
        w.advance(1.0)
        out.append(tree.root_node.execute_tick())
    assert out == [F, S, F, S, F]


def test_time_expired_never_fires_under_reactive_sequence_with_running_sibling(w):
    # Nav2 #4842: a ReactiveSequence resets the condition every tick while a sibling runs
    w.book.set(a="R")
    tree = w.tree('<ReactiveSequence><Inverter><TimeExpired seconds="1.0"/></Inverter>'
                  '<Leaf name="a"/></ReactiveSequence>')
    for _ in range(4):
        w.advance(1.5)
        assert tree.tick_once() is R


def test_path_expiring_timer_restarts_on_new_path(w):
    tree = w.tree('<PathExpiringTimer seconds="1.0" path="{path}"/>', path=line_path(0, 1))
    assert tree.root_node.execute_tick() is F
    w.advance(0.6)
    assert tree.root_node.execute_tick() is F
    tree.root_blackboard().set("path", line_path(0, 2))  # a new plan restarts the timer
    w.advance(0.6)
    assert tree.root_node.execute_tick() is F  # 1.2 s since the start, 0 since the new path
    w.advance(0.5)
    assert tree.root_node.execute_tick() is F
    w.advance(0.5)
    assert tree.root_node.execute_tick() is S


def test_initial_pose_received_from_blackboard(w):
    tree = w.tree("<InitialPoseReceived/>", initial_pose_received=False)
    assert tree.root_node.execute_tick() is F
    tree.root_blackboard().set("initial_pose_received", True)
    assert tree.root_node.execute_tick() is S


def test_battery_low_percentage_and_voltage(w):
    tree = w.tree('<Fallback><IsBatteryLow min_battery="0.2"/></Fallback>')
    assert tree.root_node.execute_tick() is F  # no message yet
    w.topics.publish("/battery_status", BatteryState(percentage=0.5, voltage=12.2))
    assert tree.root_node.execute_tick() is F
    w.topics.publish("/battery_status", BatteryState(percentage=0.2, voltage=12.0))
    assert tree.root_node.execute_tick() is S
    volt = w.tree('<IsBatteryLow min_battery="12.1" is_voltage="true"/>')
    assert volt.root_node.execute_tick() is S
    charging = w.tree("<IsBatteryCharging/>")
    assert charging.root_node.execute_tick() is F
    w.topics.publish("/battery_status", BatteryState(percentage=0.3, power_supply_status=1))
    assert charging.root_node.execute_tick() is S


def test_is_path_valid_and_validate_path():
    w = World(cost=lambda x, y: 254 if 1.45 <= x <= 1.55 else (253 if 1.25 < x < 1.45 else 0))
    blocked = line_path(0, 3)
    valid = w.tree('<IsPathValid path="{path}"/>', path=blocked)
    assert valid.root_node.execute_tick() is F
    tree = w.tree('<ValidatePath path="{path}" stop_at_first_collision="false" '
                  'collision_poses="{bad}"/>', path=blocked)
    assert tree.root_node.execute_tick() is F
    bad = [p.pose.position.x for p in tree.root_blackboard().get("bad")]
    assert bad == pytest.approx([1.3, 1.4, 1.5])  # inscribed cells count (center check)
    # only the part ahead within max_lookahead_distance is checked
    short = w.tree('<ValidatePath path="{path}" max_lookahead_distance="1.0"/>', path=blocked)
    assert short.root_node.execute_tick() is S
    w.robot(2.0, 0.0)  # the obstacle is behind the robot now
    assert tree.root_node.execute_tick() is S and tree.root_blackboard().get("bad") == []
    assert w.tree('<ValidatePath path="{path}"/>', path=Path()).root_node.execute_tick() is F
    w.tf.clear()
    assert tree.root_node.execute_tick() is F  # no robot pose: the service fails
    with pytest.raises(BTRuntimeError, match="layer_name"):
        w.tree('<ValidatePath path="{path}" layer_name="obstacle_layer"/>',
               path=blocked).root_node.execute_tick()


def test_are_poses_near(w):
    w.tf.set_transform_static(Pose2D(1.0, 0, 0).to_transform_stamped("map", "odom", Time()))
    tree = w.tree('<ArePosesNear ref_pose="{a}" target_pose="{b}" tolerance="0.5"/>',
                  a=pose(1.4, 0.0, frame="map"), b=pose(0.0, 0.0, frame="odom"))
    assert tree.root_node.execute_tick() is S  # odom (0,0) is map (1,0)
    tree.root_blackboard().set("a", pose(1.6, 0.0))
    assert tree.root_node.execute_tick() is F


def test_is_goal_nearby_measures_remaining_path(w):
    tree = w.tree('<IsGoalNearby path="{path}" proximity_threshold="1.0"/>',
                  path=line_path(0, 3))
    assert tree.root_node.execute_tick() is F
    w.robot(2.08, 0.3)  # nearest pose 2.1: 0.9 m left along the path
    assert tree.root_node.execute_tick() is S
    assert w.tree('<IsGoalNearby path="{path}"/>', path=Path()).root_node.execute_tick() is F


def test_is_goal_nearby_bounded_search_follows_the_robot(w):
    # a path out and back along the same line: the bounded search keeps the outbound match
    out_back = Path(Header(frame_id="map"), [pose(x / 10, 0) for x in range(0, 31)]
                    + [pose(x / 10, 0) for x in range(29, -1, -1)])
    tree = w.tree('<IsGoalNearby path="{path}" proximity_threshold="1.0" '
                  'max_robot_pose_search_dist="1.0"/>', path=out_back)
    w.robot(0.5, 0.0)
    assert tree.root_node.execute_tick() is F
    unbounded = w.tree('<IsGoalNearby path="{path}" proximity_threshold="1.0"/>',
                       path=out_back)
    assert unbounded.root_node.execute_tick() is S  # the last match is on the way back, 0.5 m left


def test_within_path_tracking_bounds(w):
    tree = w.tree('<IsWithinPathTrackingBounds tracking_feedback="{fb}" max_error_left="0.3" '
                  'max_error_right="0.2" max_error_heading="0.5"/>')
    assert tree.root_node.execute_tick() is S  # no feedback yet, as Nav2
    bb = tree.root_blackboard()
    for err, head, expect in [(0.25, 0.0, S), (0.35, 0.0, F), (-0.15, 0.0, S), (-0.25, 0.0, F),
                              (0.0, -0.6, F)]:
        bb.set("fb", TrackingFeedback(position_tracking_error=err, heading_tracking_error=head))
        assert tree.root_node.execute_tick() is expect, (err, head)
    bb.set("fb", SimpleNamespace(distance_to_goal=1.0))
    with pytest.raises(BTRuntimeError, match="TrackingFeedback"):
        tree.root_node.execute_tick()


def test_tracking_feedback_from_path_signs():
    path = line_path(0, 2)
    fb = tracking_feedback_from_path(path, pose(1.05, 0.2, yaw=-0.3))
    assert fb.position_tracking_error == pytest.approx(0.2)  # left of the path
    assert fb.heading_tracking_error == pytest.approx(0.3)   # rotated right
    assert fb.remaining_path_length == pytest.approx(0.95)
    assert tracking_feedback_from_path(path, pose(1.0, -0.1)).position_tracking_error \
        == pytest.approx(-0.1)


@pytest.mark.parametrize("node,code,expect", [
    ("WouldAControllerRecoveryHelp", 104, S), ("WouldAControllerRecoveryHelp", 105, S),
    ("WouldAControllerRecoveryHelp", 100, S), ("WouldAControllerRecoveryHelp", 106, S),
    ("WouldAControllerRecoveryHelp", 102, F), ("WouldAControllerRecoveryHelp", 0, F),
    ("WouldAPlannerRecoveryHelp", 208, S), ("WouldAPlannerRecoveryHelp", 207, S),
    ("WouldAPlannerRecoveryHelp", 308, S), ("WouldAPlannerRecoveryHelp", 206, F),
    ("WouldASmootherRecoveryHelp", 504, S), ("WouldASmootherRecoveryHelp", 501, F),
    ("WouldARouteRecoveryHelp", 405, S), ("WouldARouteRecoveryHelp", 402, F),
])
def test_would_a_recovery_help(w, node, code, expect):
    assert w.tree(f'<{node} error_code="{{e}}"/>', e=code).root_node.execute_tick() is expect


def test_are_error_codes_present(w):
    tree = w.tree('<AreErrorCodesPresent error_code="{e}" error_codes_to_check="101;107"/>',
                  e=107)
    assert tree.root_node.execute_tick() is S
    tree.root_blackboard().set("e", 104)
    assert tree.root_node.execute_tick() is F


# --- decorators ------------------------------------------------------------------------------


def test_distance_controller_ticks_child_after_distance(w):
    w.book.set(a="S")
    tree = w.tree('<DistanceController distance="1.0"><Leaf name="a"/></DistanceController>')
    out = []
    for x in (0.0, 0.51, 1.02, 1.53, 2.04):  # the upstream test's 0.51 m steps
        w.robot(x, 0.0)
        out.append(tree.root_node.execute_tick())
    assert out == [S, R, S, R, S]
    assert w.book.counts["a"] == 3


def test_distance_controller_fails_without_tf(w):
    w.tf.clear()
    w.book.set(a="S")
    tree = w.tree('<DistanceController><Leaf name="a"/></DistanceController>')
    assert tree.root_node.execute_tick() is F
    assert w.book.counts["a"] == 0


def test_speed_controller_rate_follows_speed(w):
    w.book.set(a="S")
    tree = w.tree('<SpeedController min_rate="0.1" max_rate="1.0" min_speed="0.0" '
                  'max_speed="0.5"><Leaf name="a"/></SpeedController>', goal=pose(5, 0))
    w.topics.publish("/RosAria/pose", odom(0.0, 0.0))
    ticks = []
    for step in range(121):  # 12 s at 10 Hz, robot standing still
        if tree.root_node.execute_tick() is S:
            ticks.append(step / 10)
        w.advance(0.1)
    # first tick, then after 1 s (period 1/max_rate), then every 10 s (min_rate at 0 m/s)
    assert ticks == pytest.approx([0.0, 1.0, 11.0])
    w.topics.publish("/RosAria/pose", odom(0.25, 12.0))  # half speed → 0.55 Hz
    node = tree.root_node
    assert node.scaled_rate(0.25) == pytest.approx(0.55)
    assert node.scaled_rate(2.0) == pytest.approx(1.0)
    tree.root_blackboard().set("goal", pose(6, 0))  # new goal: tick at once
    assert tree.root_node.execute_tick() is S


def test_speed_controller_rejects_zero_rate(w):
    with pytest.raises(BTError, match="rate <= 0.0"):
        w.tree('<SpeedController min_rate="0.0"><Leaf name="a"/></SpeedController>')


def test_goal_updater_takes_newer_goal_from_topic(w):
    w.book.set(a="S")
    tree = w.tree('<GoalUpdater input_goal="{goal}" output_goal="{updated}">'
                  '<Leaf name="a"/></GoalUpdater>', goal=pose(1, 0, stamp_ns=5 * SEC))
    bb = tree.root_blackboard()
    assert tree.root_node.execute_tick() is S and bb.get("updated").pose.position.x == 1
    w.topics.publish("/goal_update", pose(2, 0, stamp_ns=6 * SEC))
    tree.root_node.execute_tick()
    assert bb.get("updated").pose.position.x == 2
    w.topics.publish("/goal_update", pose(3, 0, stamp_ns=4 * SEC))  # older than the input
    tree.root_node.execute_tick()
    assert bb.get("updated").pose.position.x == 1
    w.topics.publish("/goal_update", pose(4, 0, stamp_ns=0))  # unstamped: ignored
    tree.root_node.execute_tick()
    assert bb.get("updated").pose.position.x == 1


def test_path_longer_on_approach(w):
    w.book.set(a="S")
    tree = w.tree('<PathLongerOnApproach path="{path}" prox_len="3.0" length_factor="2.0">'
                  '<Leaf name="a"/></PathLongerOnApproach>', path=line_path(0, 2))
    bb = tree.root_blackboard()
    assert tree.root_node.execute_tick() is S and w.book.counts["a"] == 0  # first sight of the goal
    detour = Path(Header(frame_id="map"), [pose(0, y / 10) for y in range(0, 21)]
                  + [pose(x / 10, 2.0) for x in range(1, 21)]
                  + [pose(2.0, 2.0 - y / 10) for y in range(1, 21)])
    assert detour.poses[-1].pose.position == line_path(0, 2).poses[-1].pose.position
    bb.set("path", detour)  # 6 m instead of 2 m, same goal, old path < 3 m
    assert tree.root_node.execute_tick() is S and w.book.counts["a"] == 1
    assert tree.root_node.execute_tick() is S and w.book.counts["a"] == 1  # not updated again
    bb.set("path", line_path(0, 5))  # a new goal: never ticks on first sight
    assert tree.root_node.execute_tick() is S and w.book.counts["a"] == 1


# --- utility actions -------------------------------------------------------------------------


def test_remove_passed_goals_drops_goals_within_radius(w):
    goals = Goals(Header(frame_id="map"), [pose(0.3, 0), pose(0.6, 0), pose(2, 0), pose(3, 0)])
    statuses = [WaypointStatus(0, i, g) for i, g in enumerate(goals.goals)]
    tree = w.tree('<RemovePassedGoals input_goals="{goals}" output_goals="{goals}" radius="0.5" '
                  'input_waypoint_statuses="{ws}" output_waypoint_statuses="{ws}"/>',
                  goals=goals, ws=statuses)
    w.robot(0.0, 0.0)
    assert tree.root_node.execute_tick() is S
    bb = tree.root_blackboard()
    assert [g.pose.position.x for g in bb.get("goals").goals] == [0.6, 2, 3]
    assert [s.waypoint_status for s in bb.get("ws")] == [1, 0, 0, 0]
    assert statuses[0].waypoint_status == 0  # the input is not modified
    w.robot(3.0, 0.0)
    tree.root_node.execute_tick()  # 0.6 is not within 0.5 of the robot: stops at the first far goal
    assert len(bb.get("goals").goals) == 3
    w.robot(0.6, 0.0)
    tree.root_node.execute_tick()
    assert [g.pose.position.x for g in bb.get("goals").goals] == [2, 3]
    w.robot(3.0, 0.0)
    bb.set("goals", Goals(Header(frame_id="map"), [pose(3, 0)]))
    tree.root_node.execute_tick()
    assert len(bb.get("goals").goals) == 1  # the last goal always stays


def test_truncate_path_cuts_at_distance_from_goal(w):
    tree = w.tree('<TruncatePath input_path="{p}" output_path="{out}" distance="1.0"/>',
                  p=line_path(0, 3))
    assert tree.root_node.execute_tick() is S
    out = tree.root_blackboard().get("out")
    assert out.poses[-1].pose.position.x == pytest.approx(2.0)  # first pose ≥ 1 m from the end
    assert len(out.poses) == 21
    assert out.poses[-1].pose.orientation.yaw() == pytest.approx(0.0)
    short = w.tree('<TruncatePath input_path="{p}" output_path="{out}" distance="5.0"/>',
                   p=line_path(0, 0.3))
    short.root_node.execute_tick()
    assert len(short.root_blackboard().get("out").poses) == 2


def test_truncate_path_local_window_around_robot(w):
    tree = w.tree('<TruncatePathLocal input_path="{p}" output_path="{out}" '
                  'distance_forward="1.0" distance_backward="0.5"/>', p=line_path(0, 5))
    w.robot(2.02, 0.1)
    assert tree.root_node.execute_tick() is S
    xs = [p.pose.position.x for p in tree.root_blackboard().get("out").poses]
    assert xs[0] == pytest.approx(1.5) and xs[-1] == pytest.approx(3.0)
    full = w.tree('<TruncatePathLocal input_path="{p}" output_path="{out}" '
                  'distance_forward="-1" distance_backward="0.0"/>', p=line_path(0, 5))
    full.root_node.execute_tick()
    xs = [p.pose.position.x for p in full.root_blackboard().get("out").poses]
    assert xs[0] == pytest.approx(2.0) and xs[-1] == pytest.approx(5.0)


def test_path_and_goal_helpers(w):
    p1, p2 = line_path(0, 1), line_path(1.1, 2)
    p2.poses[0].header.frame_id = ""
    tree = w.tree('<Sequence>'
                  '<GetPoseFromPath path="{p2}" index="0" pose="{first}"/>'
                  '<GetPoseFromPath path="{p1}" index="-2" pose="{second_last}"/>'
                  '<ConcatenatePaths input_path1="{p1}" input_path2="{p2}" output_path="{cat}"/>'
                  '<GetCurrentPose current_pose="{here}"/>'
                  '<AppendGoalPoseToGoals goal_pose="{here}" input_goals="{goals}" '
                  'output_goals="{goals2}"/>'
                  '<GetNextFewGoals input_goals="{goals2}" num_goals="2" output_goals="{few}"/>'
                  '</Sequence>', p1=p1, p2=p2,
                  goals=Goals(Header(frame_id="map"), [pose(5, 5), pose(6, 6)]))
    w.robot(0.5, 0.25)
    assert tree.root_node.execute_tick() is S
    bb = tree.root_blackboard()
    assert bb.get("first").header.frame_id == "map"
    assert bb.get("second_last").pose.position.x == pytest.approx(0.9)
    assert len(bb.get("cat").poses) == len(p1.poses) + len(p2.poses)
    assert bb.get("here").pose.position.y == pytest.approx(0.25)
    assert len(bb.get("goals2").goals) == 3 and bb.get("goals2").goals[-1] == bb.get("here")
    assert [g.pose.position.x for g in bb.get("few").goals] == [5, 6]
    out_of_range = w.tree('<GetPoseFromPath path="{p}" index="40" pose="{x}"/>', p=p1)
    assert out_of_range.root_node.execute_tick() is F


def test_selectors_default_and_topic(w):
    tree = w.tree('<Sequence><PlannerSelector selected_planner="{p}" default_planner="GridBased" '
                  'topic_name="planner_selector"/><ControllerSelector selected_controller="{c}" '
                  'default_controller="FollowPath"/></Sequence>')
    assert tree.root_node.execute_tick() is S
    bb = tree.root_blackboard()
    assert (bb.get("p"), bb.get("c")) == ("GridBased", "FollowPath")
    w.topics.publish("/planner_selector", String("SmacHybrid"))
    tree.root_node.execute_tick()
    assert bb.get("p") == "SmacHybrid"
    no_default = w.tree('<GoalCheckerSelector selected_goal_checker="{g}"/>')
    assert no_default.root_node.execute_tick() is F


def test_cancel_control_cancels_the_controller_goal(w):
    handle = GoalHandle("follow_path", None, 1, GoalStatus.STATUS_EXECUTING)
    w.servers["follow_path"].current = handle
    assert w.tree("<CancelControl/>").root_node.execute_tick() is S
    assert handle.cancel_requested and handle.status is GoalStatus.STATUS_CANCELING
    spin = GoalHandle("spin", None, 2, GoalStatus.STATUS_EXECUTING)
    w.servers["spin"].current = spin
    assert w.tree("<CancelSpin/>").root_node.execute_tick() is S and spin.cancel_requested
    with pytest.raises(BTRuntimeError, match="no action server 'assisted_teleop'"):
        w.tree("<CancelAssistedTeleop/>").root_node.execute_tick()


def test_route_nodes_fail_at_build_with_clear_message(w):
    with pytest.raises(BTError, match="ComputeRoute needs the Nav2 route server, which navlab "
                                      "does not provide"):
        w.tree('<ComputeRoute goal="{goal}" path="{path}" route="{route}"/>')


def test_nodes_need_a_nav_context():
    f = BehaviorTreeFactory()
    register_nav2_support_nodes(f)
    tree = f.create_tree_from_text('<root BTCPP_format="4"><BehaviorTree ID="T">'
                                   '<GoalReached goal="0;map;1;0;0;0;0;0;1"/>'
                                   '</BehaviorTree></root>')
    with pytest.raises(BTRuntimeError, match="NavContext"):
        tree.root_node.execute_tick()


# --- registration against the reference trees ------------------------------------------------

LEAD_ACTIONS = {"ComputePathToPose", "ComputePathThroughPoses", "FollowPath", "Spin", "BackUp",
                "DriveOnHeading", "Wait", "ClearEntireCostmap", "ClearCostmapAroundRobot",
                "ClearCostmapExceptRegion", "SmoothPath", "NavigateToPose",
                "NavigateThroughPoses", "AssistedTeleop", "FollowObject"}
ROUTE_TREES = {"navigate_on_route_graph_w_recovery.xml",
               "navigate_w_routing_global_planning_and_control_w_recovery.xml"}
TREES = [p for d in ("humble", "jazzy", "main") for p in sorted((REF / d).glob("*.xml"))
         if p.name != "nav2_tree_nodes.xml"] if REF.exists() else []


def _ids_in(path) -> set[str]:
    out = set()
    for el in etree.parse(str(path)).getroot().iter():
        if isinstance(el.tag, str) and el.tag not in ("root", "BehaviorTree", "TreeNodesModel"):
            out.add(el.get("ID") if el.tag in ("Action", "Condition", "Decorator", "Control")
                    else el.tag)
    return out


@pytest.mark.skipif(not REF.exists(), reason="reference trees not available")
def test_every_reference_tree_node_is_registered():
    f = BehaviorTreeFactory()
    register_nav2_support_nodes(f)
    missing = {}
    for path in TREES:
        if path.name in ROUTE_TREES:
            continue
        lost = {i for i in _ids_in(path) if not f.is_registered(i)} - LEAD_ACTIONS
        if lost:
            missing[f"{path.parent.name}/{path.name}"] = sorted(lost)
    assert not missing


NAV2_TYPES = {"double": float, "bool": bool, "int": int, "unsigned int": int, "uint16": int,
              "string": str}


@pytest.mark.skipif(not REF.exists(), reason="reference trees not available")
@pytest.mark.parametrize("distro", ["main", "jazzy"])
def test_ports_match_nav2_tree_nodes_model(distro):
    f = BehaviorTreeFactory()
    ours = register_nav2_support_nodes(f)
    root = etree.parse(str(REF / distro / "nav2_tree_nodes.xml")).getroot()
    problems = []
    for el in root.iter("Action", "Condition", "Decorator"):
        nid = el.get("ID")
        if nid not in ours:
            continue
        m = f.manifest(nid)
        assert m.kind.value == el.tag, nid
        for p in el:
            if not isinstance(p.tag, str):
                continue
            name, typ, default = p.get("name"), p.get("type"), p.get("default")
            mine = m.ports.get(name)
            if mine is None:
                problems.append(f"{nid}.{name} missing")
                continue
            if (p.tag == "output_port") != (mine.direction.value == "output"):
                problems.append(f"{nid}.{name} direction")
            if typ in NAV2_TYPES and mine.type is not NAV2_TYPES[typ] and mine.type is not None:
                problems.append(f"{nid}.{name} type {mine.type} vs {typ}")
            if typ == "geometry_msgs::msg::PoseStamped" and mine.type is not PoseStamped:
                problems.append(f"{nid}.{name} type {mine.type} vs {typ}")
            if default is not None and not (nid == "TruncatePathLocal" and name == "robot_frame"):
                want = default.strip('"').replace("numeric_limits<double>::infinity()", "inf")
                got = mine.default
                try:
                    same = float(want) == float(got)
                except (TypeError, ValueError):
                    same = want == got
                if not same:
                    problems.append(f"{nid}.{name} default {got!r} vs {want!r}")
    assert not problems


# --- battery ---------------------------------------------------------------------------------


def test_battery_drains_with_time_and_motion():
    topics = TopicBus()
    idle, moving = Battery(topics, odom_topic="/idle"), Battery(topics)
    assert idle.percentage == 1.0
    for t in range(0, 3601):  # one hour at 1 Hz, the moving robot at 0.5 m/s
        topics.publish("/ground_truth", odom(0.5, t))
        idle.update(t * SEC)
        moving.update(t * SEC)
    # 1.5 A idle, 2.5 A at 0.5 m/s, for 1 h out of 21.6 Ah
    assert idle.charge_ah == pytest.approx(21.6 - 1.5, rel=1e-6)
    assert moving.charge_ah == pytest.approx(21.6 - 2.5, rel=1e-6)
    assert moving.distance_m == pytest.approx(1800.0)
    msg = topics.latest("/battery_status")
    assert msg.percentage == pytest.approx(19.1 / 21.6)
    assert msg.current == pytest.approx(-2.5) and msg.power_supply_status == 2
    assert 12.5 < msg.voltage < 12.8
    assert open_circuit_voltage(1.0) == 12.8 and open_circuit_voltage(0.5) == 12.2


def test_battery_feeds_is_battery_low():
    w = World()
    battery = Battery(w.topics, initial_percentage=0.21, odom_topic="/RosAria/pose")
    tree = w.tree('<IsBatteryLow min_battery="0.2"/>')
    battery.update(0)
    assert tree.root_node.execute_tick() is F
    battery.update(int(0.2 * 3600 * SEC))  # 0.3 Ah at 1.5 A idle: 21 % → 19.6 %
    assert tree.root_node.execute_tick() is S
    with pytest.raises(ValueError, match="0..1"):
        Battery(w.topics, initial_percentage=80)


@pytest.mark.skipif(not REF.exists(), reason="reference trees not available")
@pytest.mark.parametrize("path", [p for p in TREES if p.name not in ROUTE_TREES],
                         ids=lambda p: f"{p.parent.name}/{p.name}")
def test_reference_trees_tick_with_our_nodes(path):
    """Each non-route reference tree builds with our nodes (the lead's actions as the
    placeholders of core.bt.tree_nodes_model) and ticks against a NavContext without errors."""
    from core.bt import input_port
    from core.bt.tree_nodes_model import register_placeholders_from_model
    w = World(distro=path.parent.name)
    extra = {"Spin": [input_port("is_recovery")]} if path.parent.name == "humble" else None
    register_placeholders_from_model(w.factory, REF / path.parent.name / "nav2_tree_nodes.xml",
                                     extra)
    board = Blackboard()
    for k, v in {"node": w.ctx, "goal": pose(3, 0), "goals": Goals(Header(frame_id="map"),
                 [pose(1, 0), pose(3, 0)]), "path": line_path(0, 3),
                 "waypoint_statuses": [], "initial_pose_received": True}.items():
        board.set(k, v)
    tree = w.factory.create_tree_from_file(path, blackboard=board)
    for _ in range(5):
        assert tree.tick_once() in (S, F, R)
        w.advance(0.01)
