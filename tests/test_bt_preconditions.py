"""bt_cases.md §B10: pre/post-condition attributes and skipping (v4)."""

from __future__ import annotations

from core.bt import BehaviorTreeFactory, NodeStatus
from core.bt.testing import LeafScripts

S, F, R, K = NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.RUNNING, NodeStatus.SKIPPED


def make(body, *extra_trees):
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    extra = "".join(f'<BehaviorTree ID="{i}">{b}</BehaviorTree>' for i, b in extra_trees)
    tree = f.create_tree_from_text(f'<root BTCPP_format="4" main_tree_to_execute="T">'
                                   f'<BehaviorTree ID="T">{body}</BehaviorTree>{extra}</root>')
    return f, book, tree


def test_B10_1_order_failure_success_skip():
    _, book, tree = make('<Sequence><Script code="A:=1"/><Leaf name="TestA" _successIf="A==2" '
                         '_failureIf="A!=1" _skipIf="A==1"/><Leaf name="TestB"/></Sequence>')
    assert tree.tick_once() is S
    assert book.counts == {"TestB": 1}


def test_B10_2_skip_all():
    _, book, tree = make('<Sequence><Leaf name="a" _skipIf="true"/><Leaf name="b" _skipIf="true"/>'
                         '<Leaf name="c" _skipIf="true"/></Sequence>')
    assert tree.tick_once() is K and not book.counts


def test_B10_3_skip_subtree():
    _, book, tree = make('<Sequence><Script code="data:=true"/><SubTree ID="Sub" _skipIf="data"/>'
                         '</Sequence>', ("Sub", '<Leaf name="inner"/>'))
    assert tree.tick_once() is S and book.counts["inner"] == 0


def test_B10_4_skipping_in_reactive_sequence():
    _, book, tree = make('<ReactiveSequence><Script code="flag:=true"/>'
                         '<Leaf name="TestB" _skipIf="flag"/><Leaf name="act"/></ReactiveSequence>')
    book.set(act="RRS")
    assert [tree.tick_once() for _ in range(3)] == [R, R, S]
    assert book.counts["TestB"] == 0


def test_B10_5_while_skip():
    for doit, ticks in (("true", 1), ("false", 0)):
        _, book, tree = make(f'<Sequence><Script code="doit:={doit}"/>'
                             f'<Leaf name="a" _while="doit"/></Sequence>')
        assert tree.tick_once() is S and book.counts["a"] == ticks


def test_B10_6_basic_success_failure_if():
    _, book, tree = make('<Sequence><Script code="A:=1; B:=2"/>'
                         '<Leaf name="A" _successIf="A==1"/><Leaf name="B"/>'
                         '<Fallback><Leaf name="C" _failureIf="B==2"/><Leaf name="D"/></Fallback>'
                         '</Sequence>')
    assert tree.tick_once() is S
    assert book.counts == {"B": 1, "D": 1}


def test_B10_7_issue_533_one_leaf_per_tick():
    _, book, tree = make('<ReactiveFallback>'
                         '<Leaf name="A" _skipIf="x!=2" _onSuccess="x=3"/>'
                         '<Leaf name="B" _skipIf="x!=1" _onSuccess="x=2"/>'
                         '<Leaf name="C" _skipIf="x!=0" _onSuccess="x=1"/>'
                         '</ReactiveFallback>')
    tree.root_blackboard().set("x", 0)
    order = []
    for _ in range(3):
        book.clear_log()
        assert tree.tick_once() is S
        order += book.ticked
    assert order == ["C", "B", "A"]


def test_B10_8_skip_if_ignored_while_running():
    _, book, tree = make('<Leaf name="a" _skipIf="skip"/>')
    book.set(a="RRS")
    bb = tree.root_blackboard()
    bb.set("skip", False)
    assert tree.tick_once() is R
    bb.set("skip", True)
    assert tree.tick_once() is R and tree.tick_once() is S
    assert tree.tick_once() is K  # IDLE again: now evaluated


def test_B10_9_while_calls_on_halted():
    _, book, tree = make('<Leaf name="k" _while="A==1" _onHalted="B=69"/>')
    book.set(k="R")
    bb = tree.root_blackboard()
    bb.set("A", 1)
    bb.set("B", 0)
    assert tree.tick_once() is R
    bb.set("A", 0)
    assert tree.tick_once() is K
    assert bb.get("B") == 69 and book.halted == ["k"]
    assert tree.node("k").status is NodeStatus.IDLE


def test_B10_10_skipped_sequence_toggles():
    _, _, tree = make('<Sequence><AlwaysSuccess _skipIf="skip"/></Sequence>')
    bb = tree.root_blackboard()
    got = []
    for skip in (True, False, True, False):
        bb.set("skip", skip)
        got.append(tree.tick_once())
    assert got == [K, S, K, S]


def test_post_conditions_on_failure_and_post():
    _, book, tree = make('<Leaf name="a" _onFailure="f:=1" _onSuccess="s:=1" _post="p:=7"/>')
    book.set(a="F")
    assert tree.tick_once() is F
    bb = tree.root_blackboard()
    assert bb.get("f") == 1 and "s" not in bb and bb.get("p") == 7
