"""bt_cases.md §B4 (decorators) and the other built-in decorators, on a simulated clock."""

from __future__ import annotations

import pytest

from core.bt import BehaviorTreeFactory, NodeStatus
from core.bt.testing import LeafScripts, TimedAction

S, F, R, K = NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.RUNNING, NodeStatus.SKIPPED


def xml(body: str) -> str:
    return f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>'


def make(body: str, **scripts):
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    f.register_node_type("Timed", TimedAction)
    book.set(**scripts)
    return f, book, f.create_tree_from_text(xml(body))


def test_B4_1_timeout_triggered():
    f, _, tree = make('<Timeout msec="100"><Timed name="a" msec="150"/></Timeout>')
    assert tree.tick_once() is R
    f.clock.advance_ms(170)
    assert tree.tick_once() is F
    a = tree.node("a")
    assert a.status is NodeStatus.IDLE and a.halted == 1


def test_B4_2_timeout_not_triggered():
    f, _, tree = make('<Timeout msec="100"><Timed name="a" msec="30"/></Timeout>')
    assert tree.tick_once() is R
    f.clock.advance_ms(50)
    assert tree.tick_once() is S
    assert tree.node("a").status is NodeStatus.IDLE


def test_timeout_restarts_on_each_activation():
    f, _, tree = make('<Timeout msec="100"><Timed name="a" msec="80"/></Timeout>')
    for _ in range(3):
        assert tree.tick_once() is R
        f.clock.advance_ms(80)
        assert tree.tick_once() is S


def test_B4_3_retry():
    f, book, tree = make('<RetryUntilSuccessful num_attempts="3"><Leaf name="a"/>'
                         '</RetryUntilSuccessful>', a="F")
    assert tree.tick_once() is F
    assert book.counts["a"] == 3
    book.set(a="S")
    book.counts.clear()
    assert tree.tick_once() is S
    assert book.counts["a"] == 1


def test_retry_yields_between_attempts_with_tick_exactly_once():
    f, book, tree = make('<RetryUntilSuccessful num_attempts="3"><Leaf name="a"/>'
                         '</RetryUntilSuccessful>', a="F")
    assert [tree.tick_exactly_once() for _ in range(3)] == [R, R, F]


def test_B4_4_repeat_async():
    f, _, tree = make('<Repeat num_cycles="3"><Timed name="a" msec="20" result="{res}"/>'
                      '</Repeat>')
    tree.root_blackboard().set("res", "SUCCESS")
    assert tree.tick_while_running() is S
    assert tree.node("a").results == {S: 3}
    tree.root_blackboard().set("res", "FAILURE")
    assert tree.tick_while_running() is F
    assert tree.node("a").results == {S: 3, F: 1}


def test_B4_5_repeat_sync():
    f, book, tree = make('<Repeat num_cycles="3"><Leaf name="a"/></Repeat>', a="F")
    assert tree.tick_once() is F
    assert book.counts["a"] == 1
    book.set(a="S")
    book.counts.clear()
    assert tree.tick_once() is S
    assert book.counts["a"] == 3


def test_B4_6_timeout_and_retry_never_idle():
    f, _, tree = make('<Timeout msec="9"><RetryUntilSuccessful num_attempts="1000">'
                      '<Leaf name="a"/></RetryUntilSuccessful></Timeout>', a="F")
    seen = set()
    for _ in range(60):
        seen.add(tree.tick_once())
        f.clock.advance_ms(1)
    assert NodeStatus.IDLE not in seen and F in seen


def test_B4_7_run_once():
    f, book, tree = make('<Sequence><RunOnce><Leaf name="TestA"/></RunOnce>'
                         '<Leaf name="TestB"/></Sequence>')
    for _ in range(5):
        assert tree.tick_while_running() is S
    assert book.counts == {"TestA": 1, "TestB": 5}


def test_run_once_then_skip_false_returns_stored_status():
    f, book, tree = make('<RunOnce then_skip="false"><Leaf name="a"/></RunOnce>', a="F")
    assert [tree.tick_once() for _ in range(3)] == [F, F, F]
    assert book.counts["a"] == 1
    tree.halt_tree()
    assert tree.tick_once() is F and book.counts["a"] == 1


def test_B4_8_delay():
    f, _, tree = make('<Delay delay_msec="100"><AlwaysSuccess/></Delay>')
    assert tree.tick_once() is R
    f.clock.advance_ms(50)
    assert tree.tick_once() is R
    f.clock.advance_ms(49)
    assert tree.tick_once() is R
    f.clock.advance_ms(1)
    assert tree.tick_once() is S
    assert tree.tick_once() is R  # a new activation delays again


@pytest.mark.parametrize("body,expected", [
    ("<ForceFailure><AlwaysSuccess/></ForceFailure>", F),
    ("<ForceFailure><AlwaysFailure/></ForceFailure>", F),
    ("<ForceSuccess><AlwaysFailure/></ForceSuccess>", S),
    ("<ForceSuccess><AlwaysSuccess/></ForceSuccess>", S),
    ("<Inverter><AlwaysSuccess/></Inverter>", F),
    ("<Inverter><AlwaysFailure/></Inverter>", S),
    ("<Sequence><Inverter><AlwaysFailure/></Inverter><AlwaysSuccess/></Sequence>", S),
])
def test_B4_9_to_12_simple_decorators(body, expected):
    _, _, tree = make(body)
    assert tree.tick_once() is expected


def test_B4_13_keep_running_until_failure():
    _, book, tree = make('<KeepRunningUntilFailure><Leaf name="x"/></KeepRunningUntilFailure>',
                         x="SSF")
    assert [tree.tick_once() for _ in range(3)] == [R, R, F]
    assert book.counts["x"] == 3


def test_decorator_passes_running_and_skipped():
    _, book, tree = make('<Inverter><Leaf name="x"/></Inverter>', x="RK")
    assert tree.tick_once() is R
    assert tree.tick_once() is K


def test_loop_int_static_queue():
    f = BehaviorTreeFactory()
    seen = []
    f.register_simple_action("Record", lambda n: seen.append(n.get_input("v")) or S,
                             ports=[__import__("core.bt").bt.input_port("v", type=int)])
    tree = f.create_tree_from_text(xml('<LoopInt queue="1;2;3" value="{x}">'
                                       '<Record v="{x}"/></LoopInt>'))
    assert [tree.tick_exactly_once() for _ in range(4)] == [R, R, R, S]
    assert seen == [1, 2, 3]
    assert tree.tick_exactly_once() is R and seen == [1, 2, 3, 1]  # refilled per activation


def test_loop_double_blackboard_queue_is_consumed_and_if_empty():
    f = BehaviorTreeFactory()
    tree = f.create_tree_from_text(xml('<LoopDouble queue="{q}" value="{x}" if_empty="FAILURE">'
                                       '<AlwaysSuccess/></LoopDouble>'))
    tree.root_blackboard().set("q", [0.5, 1.5])
    assert [tree.tick_exactly_once() for _ in range(3)] == [R, R, F]
    assert tree.root_blackboard().get("x") == 1.5
    assert len(tree.root_blackboard().get("q")) == 0


def test_was_entry_updated_and_skip_unless_updated():
    f, book, tree = make('<Sequence><SkipUnlessUpdated entry="{pose}"><Leaf name="a"/>'
                         '</SkipUnlessUpdated><WasEntryUpdated entry="pose"/></Sequence>')
    bb = tree.root_blackboard()
    bb.set("pose", 1)
    # SkipUnlessUpdated consumes the update; WasEntryUpdated sees it too (own counter)
    assert tree.tick_once() is S and book.counts["a"] == 1
    assert tree.tick_once() is F  # nothing new: skipped, then WasEntryUpdated fails
    bb.set("pose", 2)
    assert tree.tick_once() is S and book.counts["a"] == 2


def test_precondition_decorator():
    f, book, tree = make('<Precondition if="A &gt; 1" else="SKIPPED"><Leaf name="a"/>'
                         '</Precondition>')
    tree.root_blackboard().set("A", 1)
    assert tree.tick_once() is K and book.counts["a"] == 0
    tree.root_blackboard().set("A", 2)
    assert tree.tick_once() is S and book.counts["a"] == 1


def test_v3_repeat_loops_synchronously_without_yield():
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    tree = f.create_tree_from_text('<root main_tree_to_execute="T"><BehaviorTree ID="T">'
                                   '<Repeat num_cycles="3"><Leaf name="a"/></Repeat>'
                                   '</BehaviorTree></root>')
    assert tree.tick_exactly_once() is S and book.counts["a"] == 3
