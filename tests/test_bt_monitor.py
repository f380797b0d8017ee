"""Status-change log, statistics, JSON snapshot schema, profiling switch, robot nodes."""

from __future__ import annotations

import json
import math

from core.bt import BehaviorTreeFactory, NodeStatus
from core.bt.monitor import StatusChangeLog, TreeStatistics
from core.nav.behavior_tree.teaching import register_teaching_nodes
from core.bt.snapshot import SCHEMA
from core.bt.testing import LeafScripts
from core.messages import LaserScan, Odometry, Quaternion

XML = ('<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
       '<Sequence><Leaf name="a"/><SubTree ID="Sub" x="{x}"/></Sequence></BehaviorTree>'
       '<BehaviorTree ID="Sub"><Leaf name="b"/></BehaviorTree></root>')


def make():
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    book.set(a="S", b="RS")
    return f, book, f.create_tree_from_text(XML)


def test_status_change_log_records_transitions_with_sim_time():
    f, book, tree = make()
    log = StatusChangeLog(tree)
    f.clock.advance_ms(5)
    assert tree.tick_once() is NodeStatus.RUNNING
    evs = log.drain()
    got = [(e.path, e.previous.name, e.current.name) for e in evs]
    assert got == [("Sequence::1", "IDLE", "RUNNING"), ("a", "IDLE", "SUCCESS"),
                   ("Sub::3", "IDLE", "RUNNING"), ("Sub::3/b", "IDLE", "RUNNING")]
    assert all(e.stamp_ns == 5_000_000 for e in evs)
    f.clock.advance_ms(10)
    assert tree.tick_once() is NodeStatus.SUCCESS
    evs = log.drain()
    assert ("Sub::3/b", "RUNNING", "SUCCESS") in [(e.path, e.previous.name, e.current.name)
                                                  for e in evs]
    assert evs[-1].path == "Sequence::1" and evs[-1].current is NodeStatus.IDLE
    msg = log.to_behavior_tree_log(evs)
    assert msg["timestamp"].nanoseconds() == 15_000_000
    assert msg["event_log"][-1]["node_name"] == "Sequence"
    assert {"previous_status", "current_status", "uid"} <= set(msg["event_log"][0])


def test_statistics_counts_and_running_time():
    f, book, tree = make()
    stats = TreeStatistics(tree)
    tree.tick_once()
    f.clock.advance_ms(20)
    tree.tick_once()
    b = tree.node("b")
    st = stats[b.uid]
    assert (st.success_count, st.failure_count, st.last_result) == (1, 0, NodeStatus.SUCCESS)
    assert st.running_time_ns == 20_000_000
    assert b.tick_count == 2 and tree.node("a").tick_count == 1


def test_snapshot_schema_and_json():
    f, book, tree = make()
    stats = TreeStatistics(tree)
    tree.root_blackboard().set("x", 1.5)
    tree.tick_once()
    snap = json.loads(json.dumps(tree.snapshot(statistics=stats)))
    assert snap["schema"] == SCHEMA and snap["tree_id"] == "Main"
    assert snap["format_version"] == 4 and snap["tick_count"] == 1
    assert snap["root_status"] == "RUNNING"
    keys = {"uid", "name", "registration_id", "kind", "path", "parent", "children", "status",
            "last_result", "tick_count", "tick_time_ns", "ports", "source"}
    assert all(set(n) == keys for n in snap["nodes"])
    by_path = {n["path"]: n for n in snap["nodes"]}
    assert by_path["Sequence::1"]["children"] == [2, 3]
    assert by_path["Sub::3"]["kind"] == "SubTree" and by_path["Sub::3/b"]["parent"] == 3
    assert by_path["a"]["last_result"] == "SUCCESS" and by_path["a"]["status"] == "SUCCESS"
    assert by_path["a"]["source"]["line"] == 1
    main_bb, sub_bb = snap["blackboards"]
    assert main_bb["entries"]["x"] == {"value": 1.5, "type": "float", "sequence_id": 1}
    assert sub_bb["remappings"] == {"x": "x"} and sub_bb["path"] == "Sub::3"


def test_profiling_measures_time_and_keeps_results():
    f, book, tree = make()
    tree.enable_profiling()
    tree.tick_once()
    assert tree.root_node.tick_time_ns > 0
    tree.enable_profiling(False)
    assert not tree.root_node._slow


class FakeRobot:
    def __init__(self):
        self.t = 0
        self.cmds = []
        self.yaw = 0.0
        self.scan = None

    def send_cmd_vel(self, v, w):
        self.cmds.append((v, w))

    def latest(self, topic):
        if topic == "/scan":
            return self.scan
        if topic == "/ground_truth":
            o = Odometry()
            o.pose.pose.orientation = Quaternion.from_yaw(self.yaw)
            return o
        return None

    def now_ns(self):
        return self.t


def robot_tree(body):
    robot = FakeRobot()
    f = BehaviorTreeFactory(clock=robot.now_ns)
    register_teaching_nodes(f, robot)
    tree = f.create_tree_from_text(f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}'
                                   f'</BehaviorTree></root>')
    return robot, tree


def test_drive_for_sends_cmd_vel_then_stops():
    robot, tree = robot_tree('<DriveFor speed="0.3" duration="1.0"/>')
    results = []
    for _ in range(12):
        results.append(tree.tick_once())
        robot.t += 100_000_000
    assert results[:10] == [NodeStatus.RUNNING] * 10 and results[10] is NodeStatus.SUCCESS
    assert robot.cmds[0] == (0.3, 0.0) and robot.cmds[10] == (0.0, 0.0)


def test_turn_uses_odometry_yaw_across_pi():
    robot, tree = robot_tree('<Turn angle="1.0" angular_speed="0.5"/>')
    robot.yaw = 2.8
    n = 0
    while tree.tick_once() is NodeStatus.RUNNING:
        robot.yaw = (robot.yaw + 0.05 + math.pi) % (2 * math.pi) - math.pi
        n += 1
        assert n < 100
    assert n in (20, 21) and robot.cmds[0] == (0.0, 0.5) and robot.cmds[-1] == (0.0, 0.0)


def test_is_path_blocked_and_halt_stops_robot():
    robot, tree = robot_tree('<ReactiveSequence><Inverter><IsPathBlocked distance="0.5"/>'
                             '</Inverter><DriveFor speed="0.2" duration="5"/></ReactiveSequence>')
    scan = LaserScan(angle_min=-1.0, angle_max=1.0, angle_increment=0.5, range_min=0.05,
                     range_max=10.0, ranges=[5.0] * 5)
    robot.scan = scan
    assert tree.tick_once() is NodeStatus.RUNNING
    scan.ranges = [5.0, 5.0, 0.3, 5.0, 5.0]  # obstacle straight ahead
    assert tree.tick_once() is NodeStatus.FAILURE
    assert robot.cmds[-1] == (0.0, 0.0)
    scan.ranges = [0.3, 5.0, 5.0, 5.0, 0.3]  # obstacles only outside the +-0.35 rad sector
    assert tree.tick_once() is NodeStatus.RUNNING
