"""BT.CPP's pre/post tick functions (setPreTickFunction / setPostTickFunction)."""

from __future__ import annotations

from core.bt import BehaviorTreeFactory, NodeStatus
from core.bt.tree import ManualClock

XML = """<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">
  <ReactiveSequence>
    <AlwaysFailure name="failureA"/><AlwaysFailure name="failureB"/><Sleep msec="100"/>
  </ReactiveSequence></BehaviorTree></root>"""


def test_B5_3_pre_tick_hooks_replace_the_result():
    clock = ManualClock()
    tree = BehaviorTreeFactory(clock=clock).create_tree_from_text(XML)
    for node in tree.nodes:
        if node.registration_id == "AlwaysFailure":
            node.set_pre_tick_function(lambda n: NodeStatus.SUCCESS)
    assert tree.tick_once() is NodeStatus.RUNNING
    clock.advance_ms(150)
    assert tree.tick_once() is NodeStatus.SUCCESS


def test_post_tick_hook_sees_and_may_replace_the_status():
    tree = BehaviorTreeFactory().create_tree_from_text(
        '<root BTCPP_format="4"><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>')
    seen = []
    leaf = next(n for n in tree.nodes if n.registration_id == "AlwaysSuccess")
    leaf.set_post_tick_function(lambda n, s: seen.append(s) or NodeStatus.FAILURE)
    assert tree.tick_once() is NodeStatus.FAILURE
    assert seen == [NodeStatus.SUCCESS]
    leaf.set_post_tick_function(lambda n, s: NodeStatus.IDLE)  # IDLE: keep the node's result
    assert tree.tick_once() is NodeStatus.SUCCESS
