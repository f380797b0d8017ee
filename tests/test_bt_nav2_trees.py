"""Every Nav2 default tree (humble, jazzy, main, foxy) loads against our engine, with
placeholder registrations of the Nav2 navigation nodes taken from that branch's
nav2_tree_nodes.xml; and our own trees in trees/ parse with the same registrations."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.bt import BehaviorTreeFactory, NodeStatus, input_port
from core.bt.tree_nodes_model import PlaceholderAction, register_placeholders_from_model
from core.nav.behavior_tree import register_libraries

REF = Path("/work/shared/reference/nav2_trees")
ROOT = Path(__file__).resolve().parents[1]
DISTROS = ["humble", "jazzy", "main"]
FILES = [(d, p) for d in DISTROS for p in sorted((REF / d).glob("*.xml"))
         if p.name != "nav2_tree_nodes.xml"] if REF.exists() else []


# Humble's nav2_tree_nodes.xml omits Spin's is_recovery port, which Humble's Spin node
# declares (humble:nav2_behavior_tree/plugins/action/spin_action.hpp) and
# odometry_calibration.xml uses.
EXTRA = {"humble": {"Spin": [input_port("is_recovery")]}}


# The Nav2 nodes that need no navigation data run for real; the model's other nodes are
# placeholders.
GENERIC_LIBRARIES = ["nav2_pipeline_sequence_bt_node", "nav2_recovery_node_bt_node",
                     "nav2_round_robin_node_bt_node", "nav2_single_trigger_bt_node",
                     "nav2_rate_controller_bt_node", "nav2_goal_updated_controller_bt_node",
                     "nav2_goal_updated_condition_bt_node",
                     "nav2_globally_updated_goal_condition_bt_node"]


def nav2_factory(distro: str) -> BehaviorTreeFactory:
    f = BehaviorTreeFactory()
    register_libraries(f, GENERIC_LIBRARIES, distro)
    register_placeholders_from_model(f, REF / distro / "nav2_tree_nodes.xml",
                                     EXTRA.get(distro))
    return f


@pytest.mark.skipif(not REF.exists(), reason="reference trees not available")
@pytest.mark.parametrize("distro,path", FILES, ids=[f"{d}/{p.name}" for d, p in FILES])
def test_nav2_default_tree_builds(distro, path):
    f = nav2_factory(distro)
    tree = f.create_tree_from_file(path)
    expected_version = 3 if distro == "humble" else 4
    assert tree.context.version == expected_version
    assert len(tree.nodes) >= 4
    assert len({n.uid for n in tree.nodes}) == len(tree.nodes)
    # the tree ticks: placeholder leaves fail, recoveries run, the result is a real status
    tree.root_blackboard().set("goal", "g")
    assert tree.tick_once() in (NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.RUNNING)


@pytest.mark.skipif(not REF.exists(), reason="reference trees not available")
@pytest.mark.parametrize("path", sorted((REF / "foxy-devel").glob("*.xml"))
                         if REF.exists() else [], ids=lambda p: p.name)
def test_foxy_trees_build_with_humble_model(path):
    f = nav2_factory("humble")
    assert f.create_tree_from_file(path).context.version == 3


@pytest.mark.skipif(not REF.exists(), reason="reference trees not available")
def test_main_navigate_to_pose_structure():
    f = nav2_factory("main")
    tree = f.create_tree_from_file(REF / "main" / "navigate_to_pose_w_replanning_and_recovery.xml")
    root = tree.root_node
    assert root.registration_id == "RecoveryNode" and root.name == "NavigateRecovery"
    assert root.get_input("number_of_retries") == 6
    rr = tree.node("RecoveryActions")
    assert rr.registration_id == "RoundRobin"
    assert [c.registration_id for c in rr.children] == ["Sequence", "Spin", "Wait", "BackUp"]
    (rate,) = [n for n in tree.nodes if n.registration_id == "RateController"]
    assert rate.get_input("hz") == 1.0 and rate.full_path == f"RateController::{rate.uid}"


OUR_TREES = sorted((ROOT / "trees").glob("*.xml"))


@pytest.mark.parametrize("path", OUR_TREES, ids=lambda p: p.name)
def test_project_trees_parse(path):
    from core.nav.behavior_tree.teaching import register_teaching_nodes

    class Robot:
        def send_cmd_vel(self, v, w):
            pass

        def latest(self, topic):
            return None

        def now_ns(self):
            return 0

    f = nav2_factory("main")
    f.register_node_type("Explore", PlaceholderAction)  # navlab's own server leaf, as Nav2's
    register_teaching_nodes(f, Robot())
    tree = f.create_tree_from_file(path)
    tree.root_blackboard().set("patrol_waypoints", ["wp1", "wp2"])
    tree.root_blackboard().set("goal", "g")
    assert tree.tick_once() in (NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.RUNNING)
