"""bt_navigator end to end: Nav2 trees drive the robot in the lab, recover, preempt, cancel."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from core.bt import BTError, NodeStatus
from core.nav.actions import GoalStatus, NavigateToPoseError, TaskResult
from core.scenario import Scenario
from core.session import Session

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "nav2_trees"
ROUTE_TREES = {"navigate_on_route_graph_w_recovery.xml",
               "navigate_w_routing_global_planning_and_control_w_recovery.xml"}
GOAL = (4.6, 3.9, 0.0)  # the aisle between the two rows of tables


def session(**overrides) -> Session:
    scenario = Scenario(people=False)
    for key, value in overrides.items():
        setattr(scenario, key, value)
    s = Session(scenario)
    s.run(1.0)
    return s


def near(s: Session, goal, tol: float = 0.3) -> bool:
    p = s.ground_truth_pose()
    return math.hypot(p.x - goal[0], p.y - goal[1]) < tol


def test_go_to_pose_with_the_default_tree_arrives():
    s = session()
    s.go_to_pose(*GOAL)
    s.step(0.5)
    fb = s.get_feedback()
    assert fb.distance_remaining > 3.0
    assert s.behavior_tree.root_node.status is NodeStatus.RUNNING
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED
    assert near(s, GOAL)
    assert s.sim.collisions.total == 0
    assert s.get_feedback().navigation_time.seconds() > 5.0


def test_go_through_poses_and_follow_waypoints():
    s = session()
    s.go_through_poses([(1.45, 3.9, 0.0), GOAL])
    assert s.run_until_complete(120) is TaskResult.SUCCEEDED
    assert near(s, GOAL, 0.35)
    s.follow_waypoints([(3.0, 3.9, 0.0), (1.45, 3.9, math.pi)])
    assert s.run_until_complete(120) is TaskResult.SUCCEEDED
    assert s.current_task.result.value == []  # no missed waypoints
    assert near(s, (1.45, 3.9), 0.35)


def test_new_goal_preempts_and_cancel_stops():
    s = session()
    first = s.go_to_pose(*GOAL)
    s.run(4.0)
    second = s.go_to_pose(1.45, 3.9, math.pi)
    s.step(0.1)
    assert first.status == GoalStatus.STATUS_ABORTED
    assert second.is_active
    s.run(3.0)
    s.cancel_task()
    s.step(0.1)
    assert s.get_result() is TaskResult.CANCELED
    s.run(3.0)
    assert abs(s.sim.robot.linear) < 1e-6


def test_unreachable_goal_fails_with_the_planner_error():
    s = session()
    s.nav.planner_server.planners["GridBased"].params.tolerance = 0.0
    s.go_to_pose(9.7, 2.2, 0.0)  # inside the column
    assert s.run_until_complete(200) is TaskResult.FAILED
    code = s.current_task.result.error_code
    assert 200 <= code < 300, s.current_task.result


def test_blocked_corridor_runs_the_recovery_branch_in_tree_order():
    s = session()
    s.add_obstacle(10.75, 4.45, 1.3, 0.3)  # a box across the store-room door
    s.go_to_pose(10.5, 5.8, math.pi / 2)  # into the store room
    s.step()
    log = s.behavior_tree_log
    assert s.run_until_complete(300) is TaskResult.FAILED
    names = [e.node_name for e in log.drain() if e.current in (NodeStatus.RUNNING, NodeStatus.SUCCESS)
             or e.node_name == "Spin"]
    first = names.index("ClearLocalCostmap-Subtree")
    order = []
    for name in names[first:]:
        if name in ("ClearLocalCostmap-Subtree", "ClearGlobalCostmap-Subtree", "Spin", "Wait", "BackUp") \
                and (not order or order[-1] != name):
            order.append(name)
    assert order[:5] == ["ClearLocalCostmap-Subtree", "ClearGlobalCostmap-Subtree", "Spin", "Wait", "BackUp"]
    assert s.get_feedback().number_of_recoveries >= 3  # Spin, Wait and BackUp count
    result = s.current_task.result
    assert result.error_code in (105, 106), result  # FollowPath: no progress / collision ahead
    assert result.error_msg
    assert s.sim.collisions.total == 0


def test_live_swap_keeps_the_old_tree_on_bad_xml():
    s = session()
    s.go_to_pose(*GOAL)
    s.run(2.0)
    before = s.behavior_tree
    with pytest.raises(BTError) as err:
        s.load_tree('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequencee/></BehaviorTree></root>')
    assert "Sequencee" in str(err.value) and ":1:" in str(err.value)
    assert s.behavior_tree is before
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED


def test_live_swap_to_a_new_tree_mid_navigation():
    s = session()
    s.go_to_pose(*GOAL)
    s.run(2.0)
    xml = (Path(__file__).resolve().parents[1] / "trees" / "navigate_round_robin_recovery.xml").read_text()
    s.load_tree(xml, "navigate_round_robin_recovery.xml")
    assert s.behavior_tree_source == "navigate_round_robin_recovery.xml"
    assert s.behavior_tree.root_blackboard().get("goal").pose.position.x == pytest.approx(GOAL[0])
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED
    assert near(s, GOAL)


def test_teaching_tree_runs_on_its_own():
    s = session()
    s.load_tree_file(Path(__file__).resolve().parents[1] / "trees" / "teach_sequence_vs_reactive.xml")
    start = s.ground_truth_pose()
    s.run(3.0)
    moved = s.ground_truth_pose()
    assert math.hypot(moved.x - start.x, moved.y - start.y) + abs(moved.yaw - start.yaw) > 0.05
    assert s.behavior_tree.root_node.tick_count > 50


def _reference_trees(distro: str) -> list[Path]:
    if not REFERENCE.is_dir():
        return []
    return sorted(p for p in (REFERENCE / distro).glob("*.xml")
                  if p.name != "nav2_tree_nodes.xml" and p.name not in ROUTE_TREES
                  and p.name != "follow_point.xml" and p.name != "odometry_calibration.xml")


@pytest.mark.parametrize("tree", _reference_trees("humble") + _reference_trees("jazzy")
                         + _reference_trees("main"), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_nav2_default_tree_reaches_a_goal(tree: Path):
    s = session()
    if "through_poses" in tree.name:
        s.go_through_poses([(1.45, 3.9, 0.0), GOAL], behavior_tree=str(tree))
    else:
        s.go_to_pose(*GOAL, behavior_tree=str(tree))
    result = s.run_until_complete(120)
    assert result is TaskResult.SUCCEEDED, s.current_task.result
    assert near(s, GOAL, 0.35)
    assert s.sim.collisions.total == 0


def test_route_server_trees_get_a_clear_error():
    trees = [REFERENCE / "main" / name for name in sorted(ROUTE_TREES)]
    if not REFERENCE.is_dir():
        pytest.skip("the shared reference folder is not beside this checkout")
    s = session()
    for tree in trees:
        s.go_to_pose(*GOAL, behavior_tree=str(tree))
        s.run(0.5)
        assert s.get_result() is TaskResult.FAILED
        result = s.current_task.result
        assert "route server" in result.error_msg
        assert result.error_code in (NavigateToPoseError.FAILED_TO_LOAD_BEHAVIOR_TREE,
                                     NavigateToPoseError.UNKNOWN)


def test_a_node_failing_at_tick_time_stops_its_tree_not_the_session():
    s = session()
    s.load_tree('<root BTCPP_format="4"><BehaviorTree ID="T">'
                '<DriveFor speed="{no_such_key}" duration="1.0"/></BehaviorTree></root>')
    s.run(0.5)  # must not raise
    assert "no_such_key" in s.behavior_tree_error
    assert not s.bt_navigator.runner.running
    s.go_to_pose(*GOAL)
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED


def test_walking_people_cause_no_collisions():
    s = session(people=True)
    for goal in ((4.6, 3.9, 0.0), (8.0, 6.2, 0.0), (2.0, 6.3, math.pi), (6.0, 1.0, 0.0)):
        s.go_to_pose(*goal)
        assert s.run_until_complete(120) is TaskResult.SUCCEEDED, s.current_task.result
    assert s.sim.collisions.total == 0


def test_goal_heading_holds_after_arrival():
    """The P3DX turns slowly to a stop (ARCOS RotDecel 100°/s²): the default parameters turn
    to the goal heading slowly enough that the robot does not coast out of the tolerance."""
    s = session()
    s.go_to_pose(4.6, 3.9, math.pi / 2)
    assert s.run_until_complete(90) is TaskResult.SUCCEEDED
    s.run(3.0)
    yaw_error = math.atan2(math.sin(s.ground_truth_pose().yaw - math.pi / 2),
                           math.cos(s.ground_truth_pose().yaw - math.pi / 2))
    assert abs(yaw_error) < 0.25 + 0.05
