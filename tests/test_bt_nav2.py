"""bt_cases.md §C: Nav2 control nodes and decorators, and the Nav2 pitfalls of
bt_semantics.md §2.7. Each step sets the children's statuses, then runs one executeTick on
the node under test (as Nav2's gtests do)."""

from __future__ import annotations

import pytest

from core.bt import BehaviorTreeFactory, BTRuntimeError, NodeStatus
from core.bt.testing import LeafScripts
from core.nav.behavior_tree import register_nav2_nodes

L = {"S": NodeStatus.SUCCESS, "F": NodeStatus.FAILURE, "R": NodeStatus.RUNNING,
     "I": NodeStatus.IDLE, "K": NodeStatus.SKIPPED}


def make(body: str, distro: str = "main", fmt: str = ' BTCPP_format="4"'):
    f = BehaviorTreeFactory()
    register_nav2_nodes(f, distro)
    book = LeafScripts(f)
    tree = f.create_tree_from_text(f'<root{fmt}><BehaviorTree ID="T">{body}</BehaviorTree>'
                                   f'</root>')
    return f, book, tree


def kids(*names):
    return "".join(f'<Leaf name="{n}"/>' for n in names)


def run_steps(tree, book, steps):
    node = tree.root_node
    for i, (scripts, expected, after) in enumerate(steps):
        book.set(**scripts)
        book.clear_log()
        assert node.execute_tick() is L[expected], f"step {i + 1}"
        for name, letter in after.items():
            assert tree.node(name).status is L[letter], f"step {i + 1}: {name}"
    return node


ALL_I = {"A": "I", "B": "I", "C": "I"}


@pytest.mark.parametrize("steps", [
    pytest.param([({"A": "F"}, "F", ALL_I), ({"A": "S", "B": "F"}, "F", ALL_I),
                  ({"A": "S", "B": "S", "C": "F"}, "F", ALL_I),
                  ({"A": "S", "B": "S", "C": "R"}, "R", {}), ({"A": "F"}, "F", ALL_I)],
                 id="C1.2-failure"),
    pytest.param([({"A": "R"}, "R", {"B": "I", "C": "I"}), ({"A": "S", "B": "R"}, "R", {}),
                  ({"A": "R", "B": "S", "C": "R"}, "R", {"A": "R", "B": "S", "C": "R"}),
                  ({"A": "R", "B": "S", "C": "S"}, "S", ALL_I)], id="C1.3-behavior"),
    pytest.param([({"A": "K", "B": "S", "C": "S"}, "S", ALL_I),
                  ({"A": "K", "B": "S", "C": "F"}, "F", ALL_I),
                  ({"A": "K", "B": "K", "C": "K"}, "K", ALL_I)], id="C1.4-skipped"),
])
def test_C1_pipeline_sequence(steps):
    _, book, tree = make(f"<PipelineSequence>{kids('A', 'B', 'C')}</PipelineSequence>")
    run_steps(tree, book, steps)


def test_C1_1_idle_child_throws():
    _, book, tree = make(f"<PipelineSequence>{kids('A', 'B', 'C')}</PipelineSequence>")
    book.set(A="I")
    with pytest.raises(BTRuntimeError):
        tree.root_node.execute_tick()


def test_C1_3_halt_of_earlier_running_child():
    _, book, tree = make(f"<PipelineSequence>{kids('A', 'B', 'C')}</PipelineSequence>")
    run_steps(tree, book, [({"A": "R"}, "R", {}), ({"A": "S", "B": "R"}, "R", {}),
                           ({"A": "R", "B": "S", "C": "R"}, "R", {})])
    book.set(A="R", B="S", C="S")
    tree.root_node.execute_tick()
    assert book.halted == ["A"]


RECOVERY = '<RecoveryNode number_of_retries="1">' + kids("M", "R") + "</RecoveryNode>"


def test_C2_1_only_two_children():
    _, book, tree = make('<RecoveryNode>' + kids("M", "R", "X") + "</RecoveryNode>")
    with pytest.raises(BTRuntimeError, match="must only have 2 children"):
        tree.root_node.execute_tick()


def test_C2_2_running():
    _, book, tree = make(RECOVERY)
    run_steps(tree, book, [({"M": "R"}, "R", {}),
                           ({"M": "F", "R": "R"}, "R", {"M": "I", "R": "R"})])


@pytest.mark.parametrize("scripts", [{"M": "I"}, {"M": "F", "R": "I"}])
def test_C2_3_idle_child_throws(scripts):
    _, book, tree = make(RECOVERY)
    book.set(**scripts)
    with pytest.raises(BTRuntimeError):
        tree.root_node.execute_tick()


def test_C2_4_success_one_retry_same_tick():
    _, book, tree = make(RECOVERY)
    node = run_steps(tree, book, [({"M": "S"}, "S", {})])
    run_steps(tree, book, [({"M": "FS", "R": "S"}, "S", {"M": "I", "R": "I"})])
    assert node.status is NodeStatus.SUCCESS
    assert book.ticked == ["M", "R", "M"]


def test_C2_5_failure_one_retry():
    _, book, tree = make(RECOVERY)
    run_steps(tree, book, [({"M": "F", "R": "F"}, "F", {"M": "I", "R": "I"})])
    run_steps(tree, book, [({"M": "FF", "R": "S"}, "F", {"M": "I", "R": "I"})])
    assert book.ticked == ["M", "R", "M"]


def test_C2_6_skipping():
    _, book, tree = make(RECOVERY)
    node = run_steps(tree, book, [({"M": "K", "R": "S"}, "K", {"M": "I", "R": "I"})])
    assert node.status is NodeStatus.IDLE
    run_steps(tree, book, [({"M": "F", "R": "K"}, "F", {"M": "I", "R": "I"})])
    assert node.status is NodeStatus.FAILURE


def test_recovery_zero_retries_never_ticks_recovery():
    _, book, tree = make('<RecoveryNode number_of_retries="0">' + kids("M", "R") +
                         "</RecoveryNode>")
    run_steps(tree, book, [({"M": "F"}, "F", {})])
    assert book.ticked == ["M"]


RR = '<RoundRobin wrap_around="true">' + kids("A", "B", "C") + "</RoundRobin>"


@pytest.mark.parametrize("body,steps,ticked", [
    pytest.param(RR, [({"A": "F", "B": "R"}, "R", {}), ({"B": "F", "C": "R"}, "R", {}),
                      ({"C": "F"}, "F", ALL_I)], ["C"], id="C3.2-failure"),
    pytest.param(RR, [({"A": "R"}, "R", {}), ({"A": "F", "B": "R"}, "R", {}),
                      ({"A": "F", "B": "S"}, "S", {}), ({"A": "I", "B": "I", "C": "R"}, "R", {}),
                      ({"A": "R", "C": "F"}, "R", {}),
                      ({"A": "F", "B": "S", "C": "F"}, "S", ALL_I)], ["A", "B"],
                 id="C3.3-behavior"),
    pytest.param(RR, [({"A": "K", "B": "S", "C": "F"}, "S", {}),
                      ({"A": "K", "B": "K", "C": "F"}, "F", ALL_I),
                      ({"A": "K", "B": "K", "C": "K"}, "K", ALL_I)], ["A", "B", "C"],
                 id="C3.4-skipped"),
])
def test_C3_round_robin(body, steps, ticked):
    _, book, tree = make(body)
    run_steps(tree, book, steps)
    assert book.ticked == ticked


def test_C3_1_idle_child_throws():
    _, book, tree = make(RR)
    book.set(A="I")
    with pytest.raises(BTRuntimeError):
        tree.root_node.execute_tick()


def test_C3_5_wrap_around_disabled():
    _, book, tree = make('<RoundRobin wrap_around="false">' + kids("A", "B", "C") +
                         "</RoundRobin>")
    run_steps(tree, book, [({"A": "F", "B": "F", "C": "F"}, "F", {})])
    tree.root_node.halt()
    run_steps(tree, book, [({"A": "K", "B": "K", "C": "K"}, "K", ALL_I)])


def test_round_robin_main_quirk_last_child_success_gives_failure():
    """Nav2 main, wrap_around false (the default): S, F, S for two succeeding children."""
    _, book, tree = make("<RoundRobin>" + kids("A", "B") + "</RoundRobin>")
    book.set(A="S", B="S")
    assert [tree.root_node.execute_tick().name for _ in range(3)] == ["SUCCESS", "FAILURE",
                                                                      "SUCCESS"]


@pytest.mark.parametrize("distro,fmt", [("jazzy", ' BTCPP_format="4"'), ("main", "")])
def test_round_robin_always_wraps_on_jazzy_and_humble(distro, fmt):
    _, book, tree = make("<RoundRobin>" + kids("A", "B") + "</RoundRobin>", distro, fmt)
    book.set(A="S", B="S")
    assert [tree.root_node.execute_tick().name for _ in range(3)] == ["SUCCESS"] * 3
    assert book.ticked == ["A", "B", "A"]


def test_C4_1_rate_controller():
    f, book, tree = make('<RateController hz="1.0"><Leaf name="child"/></RateController>')
    node = tree.root_node
    assert node.execute_tick() is NodeStatus.SUCCESS
    assert tree.node("child").status is NodeStatus.IDLE
    got = []
    for _ in range(6):
        f.clock.advance_ms(500)
        got.append(node.execute_tick().name[0])
    assert "".join(got) == "RSRSRS"
    assert book.counts["child"] == 4


def test_C4_3_single_trigger():
    _, book, tree = make('<SingleTrigger><Leaf name="child"/></SingleTrigger>')
    run_steps(tree, book, [({"child": "S"}, "S", {"child": "I"}), ({"child": "S"}, "F", {}),
                           ({"child": "I"}, "F", {})])
    tree.root_node.halt()
    run_steps(tree, book, [({"child": "R"}, "R", {}), ({"child": "S"}, "S", {}),
                           ({"child": "S"}, "F", {})])


def test_C4_4_goal_updated_controller():
    _, book, tree = make('<GoalUpdatedController><Leaf name="child"/></GoalUpdatedController>')
    bb, node = tree.root_blackboard(), tree.root_node
    bb.set("goal", (1.0, 2.0))
    assert node.execute_tick() is NodeStatus.SUCCESS
    bb.set("goal", (3.0, 2.0))
    assert node.execute_tick() is NodeStatus.SUCCESS
    assert node.execute_tick() is NodeStatus.RUNNING
    bb.set("goals", [(1.0, 1.0)])
    assert node.execute_tick() is NodeStatus.SUCCESS
    assert book.counts["child"] == 3


def test_C4_5_goal_updated_condition():
    _, _, tree = make("<GoalUpdated/>")
    bb, node = tree.root_blackboard(), tree.root_node
    bb.set("goal", "a")
    assert node.execute_tick() is NodeStatus.FAILURE
    bb.set("goal", "b")
    assert node.execute_tick() is NodeStatus.SUCCESS
    assert node.execute_tick() is NodeStatus.FAILURE


def test_pitfall_goal_updated_never_fires_under_reactive_fallback():
    """bt_semantics §2.7.1 / Nav2 #6082: the RUNNING sibling resets GoalUpdated each tick."""
    _, book, tree = make('<ReactiveFallback><GoalUpdated/><Leaf name="recovery"/>'
                         '</ReactiveFallback>')
    book.set(recovery="R")
    bb = tree.root_blackboard()
    for i in range(5):
        bb.set("goal", i)
        assert tree.tick_once() is NodeStatus.RUNNING
    assert book.halted == []


def test_pitfall_same_tick_recovery_nav2_shape():
    """bt_semantics §2.7.3: FollowPath=F, GoalUpdated=F, Clear=S, ComputePath=S, FollowPath=R,
    all within the second tick."""
    f = BehaviorTreeFactory()
    register_nav2_nodes(f)
    book = LeafScripts(f)
    tree = f.create_tree_from_text(
        '<root BTCPP_format="4"><BehaviorTree ID="T">'
        '<RecoveryNode number_of_retries="6"><PipelineSequence>'
        '<RateController hz="1.0"><Leaf name="ComputePath"/></RateController>'
        '<Leaf name="FollowPath"/></PipelineSequence>'
        '<ReactiveFallback><Cond name="GoalUpdated"/><Leaf name="Clear"/></ReactiveFallback>'
        '</RecoveryNode></BehaviorTree></root>')
    book.set(ComputePath="S", FollowPath="R", GoalUpdated="F", Clear="S")
    assert tree.tick_once() is NodeStatus.RUNNING
    book.set(FollowPath="FR")
    book.clear_log()
    f.clock.advance_ms(100)
    assert tree.tick_once() is NodeStatus.RUNNING
    assert book.ticked == ["FollowPath", "GoalUpdated", "Clear", "ComputePath", "FollowPath"]
