"""bt_cases.md §B1-B3, B5-B7: control nodes with scripted leaves (tick by tick)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from core.bt import BehaviorTreeFactory, LogicError, NodeStatus, StatefulActionNode
from core.bt.controls import check_string_equality
from core.bt.testing import LeafScripts

L = {"S": NodeStatus.SUCCESS, "F": NodeStatus.FAILURE, "R": NodeStatus.RUNNING,
     "I": NodeStatus.IDLE, "K": NodeStatus.SKIPPED}


def xml(body: str, fmt: str = ' BTCPP_format="4"') -> str:
    return f'<root{fmt}><BehaviorTree ID="T">{body}</BehaviorTree></root>'


@dataclass
class Step:
    result: str
    set: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    halted: list | None = None
    tick: str = "exactly"
    advance_ms: int = 0
    bb: dict = field(default_factory=dict)


@dataclass
class Case:
    id: str
    body: str
    scripts: dict
    steps: list


def run_case(case: Case):
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    book.set(**case.scripts)
    tree = f.create_tree_from_text(xml(case.body))
    for i, st in enumerate(case.steps):
        book.set(**st.set)
        for k, v in st.bb.items():
            tree.root_blackboard().set(k, v)
        f.clock.advance_ms(st.advance_ms)
        book.halted.clear()
        r = tree.tick_once() if st.tick == "once" else tree.tick_exactly_once()
        assert r is L[st.result], f"{case.id} step {i + 1}: {r}"
        for name, letter in st.after.items():
            assert tree.node(name).status is L[letter], f"{case.id} step {i + 1}: {name}"
        for name, n in st.counts.items():
            assert book.counts[name] == n, f"{case.id} step {i + 1}: ticks of {name}"
        if st.halted is not None:
            assert sorted(book.halted) == sorted(st.halted), f"{case.id} step {i + 1}: halted"
    return tree, book


C = "Cond"
A = "Leaf"


def seq(tag, *kids, **attrs):
    a = "".join(f' {k}="{v}"' for k, v in attrs.items())
    return f"<{tag}{a}>{''.join(kids)}</{tag}>"


def leaf(name, kind=A, **attrs):
    a = "".join(f' {k}="{v}"' for k, v in attrs.items())
    return f'<{kind} name="{name}"{a}/>'


B13 = seq("ReactiveSequence", seq("Sequence", leaf("c1", C), leaf("c2", C), name="seq"),
          leaf("a1"))
B110 = seq("SequenceWithMemory",
           seq("SequenceWithMemory", leaf("c1", C), leaf("c2", C), name="cs"),
           seq("SequenceWithMemory", leaf("a1"), leaf("a2"), name="as"))
B27 = seq("Fallback", seq("Fallback", leaf("c1", C), leaf("c2", C), name="fc"),
          seq("Fallback", leaf("a1"), leaf("a2"), name="fa"))
PAR = [leaf("c1", C), leaf("a1"), leaf("c2", C), leaf("a2")]


def complex_par(left=None, right=None):
    left = left or {"success_count": 3}
    right = right or {"success_count": 1}
    return seq("Parallel",
               seq("Parallel", leaf("cL1", C), leaf("aL1"), leaf("cL2", C), leaf("aL2"),
                   name="left", **left),
               seq("Parallel", leaf("cR", C), leaf("aR"), name="right", **right),
               name="root", success_count=2)


CASES = [
    Case("B1.1", seq("Sequence", leaf("c", C), leaf("a")), {"c": "S", "a": "R"},
         [Step("R", after={"a": "R", "c": "S"})]),
    Case("B1.2", seq("Sequence", leaf("c", C), leaf("a")), {"c": "F", "a": "R"},
         [Step("F", after={"c": "I", "a": "I"}), Step("F", after={"c": "I", "a": "I"},
                                                      counts={"a": 0})]),
    Case("B1.3", B13, {"c1": "S", "c2": "S", "a1": "R"},
         [Step("R", after={"seq": "I", "c1": "I", "c2": "I", "a1": "R"})]),
    Case("B1.4", B13, {"c1": "S", "c2": "S", "a1": "R"},
         [Step("R"), Step("F", set={"c1": "F"}, after={"seq": "I", "c1": "I", "c2": "I",
                                                       "a1": "I"}, halted=["a1"])]),
    Case("B1.5", B13, {"c1": "S", "c2": "S", "a1": "R"},
         [Step("R"), Step("F", set={"c2": "F"}, after={"seq": "I", "a1": "I"},
                          halted=["a1"])]),
    Case("B1.6", seq("Sequence", leaf("c", C), leaf("a1"), leaf("a2"), leaf("a3")),
         {"c": "S", "a1": "RS", "a2": "S", "a3": "RS"},
         [Step("R", after={"a1": "R", "a2": "I", "a3": "I"}),
          Step("R", after={"a1": "S", "a2": "S", "a3": "R"}),
          Step("S", after={"c": "I", "a1": "I", "a2": "I", "a3": "I"},
               counts={"c": 1, "a2": 1})]),
    Case("B1.7", seq("Sequence", seq("Sequence", leaf("c1", C), leaf("a1"), name="seq1"),
                     seq("Sequence", leaf("c2", C), leaf("a2"), name="seq2")),
         {"c1": "S", "a1": "RRS", "c2": "S", "a2": "R"},
         [Step("R", after={"seq1": "R", "c1": "S", "a1": "R", "seq2": "I", "c2": "I",
                           "a2": "I"}),
          Step("R", after={"seq1": "R", "a1": "R", "seq2": "I"}),
          Step("R", after={"seq1": "S", "c1": "I", "a1": "I", "seq2": "R", "c2": "S",
                           "a2": "R"})]),
    Case("B1.8", seq("SequenceWithMemory", leaf("c", C), leaf("a")), {"c": "S", "a": "R"},
         [Step("R", tick="once", after={"c": "S", "a": "R"})]),
    Case("B1.9", seq("SequenceWithMemory", leaf("c", C), leaf("a")), {"c": "S", "a": "R"},
         [Step("R", tick="once"), Step("R", tick="once", set={"c": "F"},
                                       after={"c": "S", "a": "R"}, counts={"c": 1})]),
    Case("B1.10", B110, {"c1": "S", "c2": "S", "a1": "R", "a2": "R"},
         [Step("R", tick="once", after={"cs": "S", "c1": "I", "c2": "I", "as": "R",
                                        "a1": "R", "a2": "I"})]),
    Case("B1.11", B110, {"c1": "S", "c2": "S", "a1": "R", "a2": "R"},
         [Step("R", tick="once"),
          Step("R", tick="once", set={"c1": "F"}, counts={"c1": 1},
               after={"cs": "S", "c1": "I", "c2": "I", "as": "R", "a1": "R", "a2": "I"})]),
    Case("B2.1", seq("Fallback", leaf("c", C), leaf("a")), {"c": "S", "a": "R"},
         [Step("S", after={"c": "I", "a": "I"}, counts={"a": 0})]),
    Case("B2.2", seq("Fallback", leaf("c", C), leaf("a")), {"c": "F", "a": "R"},
         [Step("R", after={"c": "F", "a": "R"}),
          Step("R", set={"c": "S"}, after={"c": "F", "a": "R"}, counts={"c": 1})]),
    Case("B2.3", seq("ReactiveFallback", leaf("c1", C), leaf("c2", C), leaf("a")),
         {"c1": "F", "c2": "F", "a": "R"},
         [Step("R", after={"c1": "I", "c2": "I", "a": "R"}),
          Step("S", set={"c1": "S"}, after={"c1": "I", "c2": "I", "a": "I"}, halted=["a"])]),
    Case("B2.4", seq("ReactiveFallback", leaf("c1", C), leaf("c2", C), leaf("a")),
         {"c1": "F", "c2": "F", "a": "R"},
         [Step("R"), Step("S", set={"c2": "S"}, after={"a": "I"}, halted=["a"])]),
    Case("B2.5/B2.6", seq("Fallback", leaf("c", C), leaf("a")), {"c": "F", "a": "R"},
         [Step("R", after={"c": "F", "a": "R"}),
          Step("R", set={"c": "S"}, after={"c": "F", "a": "R"})]),
    Case("B2.7", B27, {"c1": "S", "c2": "S"},
         [Step("S", after={"fc": "I", "c1": "I", "c2": "I", "fa": "I"})]),
    Case("B2.8", B27, {"c1": "F", "c2": "S"}, [Step("S", after={"fc": "I", "c1": "I"})]),
    Case("B2.9", B27, {"c1": "F", "c2": "F", "a1": "R"},
         [Step("R", after={"fc": "F", "c1": "I", "c2": "I", "fa": "R", "a1": "R",
                           "a2": "I"})]),
    Case("B2.10", B27, {"c1": "F", "c2": "F", "a1": "R"},
         [Step("R"), Step("R", set={"c1": "S"}, counts={"c1": 1},
                          after={"fc": "F", "fa": "R", "a1": "R"})]),
    Case("B2.11", B27, {"c1": "F", "c2": "F", "a1": "R"},
         [Step("R"), Step("R", set={"c2": "S"}, counts={"c2": 1},
                          after={"fc": "F", "fa": "R", "a1": "R"})]),
    Case("B2.12", B27, {"c1": "F", "c2": "F", "a1": "RRF", "a2": "R"},
         [Step("R"), Step("R"),
          Step("R", after={"fc": "F", "fa": "R", "a1": "F", "a2": "R"})]),
    Case("B3.1", seq("Parallel", *PAR), {"a1": "RS", "a2": "RRS"},
         [Step("R", after={"c1": "S", "c2": "S", "a1": "R", "a2": "R"}),
          Step("R", after={"a1": "S", "a2": "R"}),
          Step("S", after={"c1": "I", "a1": "I", "c2": "I", "a2": "I"})]),
    Case("B3.2", seq("Parallel", *PAR, success_count=3), {"a1": "RS", "a2": "RRRRS"},
         [Step("R"), Step("S", after={"a2": "I", "a1": "I"}, halted=["a2"])]),
    Case("B3.3", seq("Parallel", *PAR, success_count=-2), {"a1": "RS", "a2": "RRRRS"},
         [Step("R"), Step("S", after={"a2": "I"}, halted=["a2"])]),
    Case("B3.4", seq("Parallel", *PAR, success_count=-1), {"a1": "RS", "a2": "RRS"},
         [Step("R"), Step("R", after={"a1": "S", "a2": "R"}), Step("S")]),
    Case("B3.5", seq("Parallel", *PAR, success_count=1, failure_count=-1),
         {"c1": "F", "c2": "F", "a1": "RF", "a2": "RF"}, [Step("R"), Step("F")]),
    Case("B3.6", seq("Parallel", *PAR, success_count=2), {"a1": "R", "a2": "R"},
         [Step("S", after={"c1": "I", "a1": "I", "c2": "I", "a2": "I"}, halted=["a1"],
               counts={"a2": 0})]),
    Case("B3.7", complex_par(), {"aL1": "RS", "aL2": "RRS", "aR": "R"},
         [Step("R", after={"left": "R", "cL1": "S", "cL2": "S", "aL1": "R", "aL2": "R",
                           "right": "S", "cR": "I", "aR": "I"}, counts={"aR": 0}),
          Step("S", after={"left": "I", "right": "I", "aL2": "I"})]),
    Case("B3.8", complex_par({"success_count": 3, "failure_count": 3}),
         {"cL1": "F", "cL2": "F", "aL1": "R", "aL2": "R", "aR": "R"},
         [Step("F", after={"left": "I", "right": "I", "aL1": "I"}, counts={"cR": 0})]),
    Case("B3.9", complex_par(), {"cR": "F", "aL1": "R", "aL2": "R"},
         [Step("F", after={"left": "I", "aL1": "I", "aL2": "I", "right": "I"},
               halted=["aL1", "aL2"])]),
    Case("B3.10", complex_par(right={"success_count": 1, "failure_count": 2}),
         {"cR": "F", "aL1": "RS", "aL2": "RS", "aR": "RS"},
         [Step("R", after={"right": "R", "cR": "F", "aR": "R"}), Step("S")]),
    Case("B3.11", complex_par({"success_count": 4}, {"success_count": 1, "failure_count": 2}),
         {"cR": "F", "aL1": "RS", "aL2": "RS", "aR": "RRS"},
         [Step("R"), Step("R", after={"left": "S", "aL1": "I", "cL1": "I", "right": "R"}),
          Step("S")]),
    Case("B3.12", seq("Parallel", leaf("first"), leaf("second"), leaf("third"),
                      success_count=1, failure_count=3),
         {"first": "RRS", "second": "RF", "third": "RRRS"},
         [Step("R"), Step("R"), Step("S", halted=["third"])]),
    Case("B3.13", seq("ParallelAll", leaf("first"), leaf("second"), leaf("third"),
                      max_failures=1), {"first": "RF", "second": "RRS", "third": "RRS"},
         [Step("R"), Step("R"), Step("F", counts={"first": 2, "second": 3, "third": 3})]),
    Case("B3.14", seq("ParallelAll", leaf("first"), leaf("second"), leaf("third"),
                      max_failures=2), {"first": "RF", "second": "RRS", "third": "RRS"},
         [Step("R"), Step("R"), Step("S")]),
    Case("B5.1", seq("ReactiveSequence", seq("Sequence", leaf("A"), leaf("B"), leaf("C")),
                     seq("AsyncSequence", leaf("D"), leaf("E"), leaf("F"))), {},
         [Step("R"), Step("R"), Step("S", counts={"A": 3, "B": 3, "C": 3, "D": 1, "E": 1,
                                                  "F": 1})]),
    Case("B5.6", seq("ReactiveSequence", "<AlwaysFailure/>", leaf("TestA")), {},
         [Step("F", counts={"TestA": 0})]),
    Case("B5.7", seq("ReactiveSequence", leaf("cond", C), leaf("track")),
         {"cond": "SSF", "track": "R"},
         [Step("R"), Step("R"), Step("F", halted=["track"], after={"track": "I"})]),
    Case("B5.8", seq("ReactiveFallback", "<AlwaysSuccess/>", leaf("TestA")), {},
         [Step("S", counts={"TestA": 0})]),
    Case("B5.9", seq("ReactiveFallback", "<AlwaysFailure/>", "<AlwaysFailure/>",
                     "<AlwaysFailure/>"), {}, [Step("F")]),
    Case("B5.10", seq("ReactiveFallback", "<AlwaysFailure/>", leaf("TestA")), {},
         [Step("S", counts={"TestA": 1})]),
    Case("B5.11", seq("ReactiveSequence", leaf("TestA"), leaf("TestB"), leaf("TestC")), {},
         [Step("S", counts={"TestA": 1, "TestB": 1, "TestC": 1})]),
    Case("B5.earlier-running", seq("ReactiveSequence", leaf("a"), leaf("b")),
         {"a": "SR", "b": "R"}, [Step("R"), Step("R", halted=["b"], after={"b": "I"})]),
    Case("B6.1", seq("IfThenElse", "<AlwaysSuccess/>", leaf("A"), leaf("B")), {},
         [Step("S", counts={"A": 1, "B": 0})]),
    Case("B6.2", seq("IfThenElse", "<AlwaysFailure/>", leaf("A"), leaf("B")), {},
         [Step("S", counts={"A": 0, "B": 1})]),
    Case("B6.3", seq("IfThenElse", "<AlwaysFailure/>", leaf("A")), {},
         [Step("F", counts={"A": 0})]),
    Case("B6.4", seq("IfThenElse", "<AlwaysSuccess/>", "<AlwaysFailure/>", leaf("A")), {},
         [Step("F", counts={"A": 0})]),
    Case("B6.5", seq("IfThenElse", "<AlwaysFailure/>", leaf("A"), "<AlwaysFailure/>"), {},
         [Step("F")]),
    Case("B6.6", seq("IfThenElse", leaf("c", C), leaf("A"), leaf("B")), {"c": "RS"},
         [Step("R", counts={"A": 0}), Step("S", counts={"A": 1})]),
    Case("B6.9a", seq("WhileDoElse", "<AlwaysSuccess/>", leaf("A"), leaf("B")), {},
         [Step("S", counts={"A": 1, "B": 0})]),
    Case("B6.9b", seq("WhileDoElse", "<AlwaysFailure/>", leaf("A"), leaf("B")), {},
         [Step("S", counts={"A": 0, "B": 1})]),
    Case("B6.9c", seq("WhileDoElse", "<AlwaysSuccess/>", "<AlwaysFailure/>", leaf("B")), {},
         [Step("F")]),
    Case("B6.9d", seq("WhileDoElse", "<AlwaysFailure/>", leaf("A"), "<AlwaysFailure/>"), {},
         [Step("F")]),
    Case("B6.10", seq("WhileDoElse", "<AlwaysFailure/>", leaf("A")), {},
         [Step("F", counts={"A": 0})]),
    Case("B6.11-halts-else", seq("WhileDoElse", leaf("c", C), leaf("A"), leaf("B")),
         {"c": "FS", "A": "R", "B": "R"},
         [Step("R", after={"B": "R"}), Step("R", after={"A": "R", "B": "I"}, halted=["B"])]),
    Case("B6.11-halts-do", seq("WhileDoElse", leaf("c", C), leaf("A"), leaf("B")),
         {"c": "SF", "A": "R", "B": "R"},
         [Step("R", after={"A": "R"}), Step("R", after={"B": "R", "A": "I"}, halted=["A"])]),
    Case("B6.13", seq("WhileDoElse", leaf("c", C), leaf("A"), leaf("B")), {"c": "RS"},
         [Step("R", counts={"A": 0, "B": 0}), Step("S", counts={"A": 1})]),
]

SW = seq("Switch2", leaf("a1"), leaf("a42"), leaf("def"), variable="{my_var}", case_1="1",
         case_2="42")
CASES += [
    Case("B7.1", SW, {"a1": "RS", "a42": "RS", "def": "RS"},
         [Step("R", after={"def": "R", "a1": "I", "a42": "I"}),
          Step("S", advance_ms=300, after={"def": "I"})]),
    Case("B7.2", SW, {"a1": "RS"}, [Step("R", bb={"my_var": "1"}, after={"a1": "R"}),
                                    Step("S")]),
    Case("B7.3", SW, {"a42": "RS"}, [Step("R", bb={"my_var": "42"}, after={"a42": "R"}),
                                     Step("S")]),
    Case("B7.4", SW, {"def": "RS"}, [Step("R", bb={"my_var": "none"}, after={"def": "R"})]),
    Case("B7.5", SW, {"a1": "RRRS", "def": "RS"},
         [Step("R", bb={"my_var": "1"}), Step("R", after={"a1": "R"}),
          Step("R", bb={"my_var": ""}, after={"a1": "I", "def": "R"}, halted=["a1"]),
          Step("S")]),
    Case("B7.6", SW, {"a1": "RRS", "a42": "RS"},
         [Step("R", bb={"my_var": "1"}, after={"a1": "R"}),
          Step("R", bb={"my_var": "42"}, after={"a1": "I", "a42": "R"}, halted=["a1"]),
          Step("S")]),
    Case("B7.7", SW, {"a1": "RF"},
         [Step("R", bb={"my_var": "1"}), Step("F", after={"a1": "I", "def": "I"})]),
]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case):
    run_case(case)


def test_B1_12_sequence_with_memory_issue_636():
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    tree = f.create_tree_from_text(xml(
        '<SequenceWithMemory><Script code="var:=0"/><Leaf name="TestA"/>'
        '<ScriptCondition code="var+=1; var>=5"/><Leaf name="TestB"/><Leaf name="TestC"/>'
        '</SequenceWithMemory>'))
    results = []
    while not results or results[-1] is not NodeStatus.SUCCESS:
        results.append(tree.tick_once())
        assert len(results) < 10
    assert len(results) == 5
    assert book.counts == {"TestA": 1, "TestB": 1, "TestC": 1}


def _sleep_tree(body):
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    return f, book, f.create_tree_from_text(xml(body))


def test_B3_15_skipped_children_count_toward_success():
    f, book, tree = _sleep_tree(
        '<Sequence><Script code="test:=true"/><Parallel success_count="-1" failure_count="1">'
        '<Leaf name="TestA" _skipIf="test == true"/><Sleep msec="100"/></Parallel></Sequence>')
    assert tree.tick_while_running() is NodeStatus.SUCCESS
    assert book.counts["TestA"] == 0
    assert f.clock() == 100_000_000


def test_B3_16_pause_with_retry():
    f, book, tree = _sleep_tree(
        '<Parallel><Sequence><Sleep msec="150"/><Script code="paused:=false"/>'
        '<Sleep msec="150"/></Sequence><Sequence><Script code="paused:=true; done:=false"/>'
        '<RetryUntilSuccessful num_attempts="-1" _while="paused" _onHalted="done = true">'
        '<AlwaysFailure/></RetryUntilSuccessful></Sequence></Parallel>')
    bb = tree.root_blackboard()
    done_at = None
    while True:
        s = tree.tick_exactly_once()
        if done_at is None and bb.get("done", 0) == 1:  # script bools may be 1.0
            done_at = f.clock()
        if s is not NodeStatus.RUNNING:
            break
        f.clock.advance_ms(10)
    assert s is NodeStatus.SUCCESS
    assert done_at == 150_000_000
    assert f.clock() == 300_000_000


@pytest.mark.parametrize("control,ticks", [("Sequence", 1), ("ReactiveSequence", 2)])
def test_B3_17_18_issue_819(control, ticks):
    f, book, tree = _sleep_tree(
        f'<Parallel success_count="2" failure_count="1">'
        f'<{control}><Cond name="cond1"/><Sleep msec="200"/></{control}>'
        f'<{control}><Cond name="cond2"/><Sleep msec="200"/></{control}></Parallel>')
    assert tree.tick_exactly_once() is NodeStatus.RUNNING
    assert book.counts == {"cond1": 1, "cond2": 1}
    f.clock.advance_ms(50)
    assert tree.tick_exactly_once() is NodeStatus.RUNNING
    assert book.counts == {"cond1": ticks, "cond2": ticks}


def test_B5_2_issue_587_skip_after_success():
    f, book, tree = _sleep_tree(
        '<Sequence><Script code="test:=false"/><ReactiveSequence>'
        '<RetryUntilSuccessful num_attempts="-1" _skipIf="test">'
        '<Leaf name="TestA" _onSuccess="test = true"/></RetryUntilSuccessful>'
        '<RetryUntilSuccessful num_attempts="5"><AlwaysFailure/></RetryUntilSuccessful>'
        '</ReactiveSequence></Sequence>')
    assert tree.tick_while_running() is NodeStatus.FAILURE
    assert book.counts["TestA"] == 1


def test_B5_12_reactive_reevaluates_every_tick():
    f, book, tree = _sleep_tree(
        '<ReactiveSequence><Cond name="count"/><Sleep msec="50"/></ReactiveSequence>')
    assert tree.tick_while_running() is NodeStatus.SUCCESS
    assert book.counts["count"] == 6  # ticks at 0, 10, ..., 50 ms


def test_B5_13_backchaining_ensure_warm():
    f = BehaviorTreeFactory()
    stats = {"warm_S": 0, "warm_F": 0, "wear_S": 0}

    def is_warm(node):
        ok = node.blackboard().get("is_warm")
        stats["warm_S" if ok else "warm_F"] += 1
        return ok

    class WearJacket(StatefulActionNode):
        def on_start(self):
            self.n = 0
            return NodeStatus.RUNNING

        def on_running(self):
            self.n += 1
            if self.n == 2:
                self.blackboard().set("is_warm", True)
                stats["wear_S"] += 1
                return NodeStatus.SUCCESS
            return NodeStatus.RUNNING

    f.register_simple_condition("IsWarm", is_warm)
    f.register_simple_condition("IsHoldingJacket",
                                lambda n: n.blackboard().get("holding_jacket"))
    f.register_node_type("WearJacket", WearJacket)
    tree = f.create_tree_from_text(xml(
        '<ReactiveFallback><IsWarm/><ReactiveSequence><IsHoldingJacket/><WearJacket/>'
        '</ReactiveSequence></ReactiveFallback>'))
    tree.root_blackboard().set("is_warm", False)
    tree.root_blackboard().set("holding_jacket", True)
    assert [tree.tick_once().name for _ in range(4)] == ["RUNNING", "RUNNING", "SUCCESS",
                                                         "SUCCESS"]
    assert stats == {"warm_S": 1, "warm_F": 3, "wear_S": 1}


def test_B6_7_halt_then_run_again():
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    tree = f.create_tree_from_text(xml(seq("IfThenElse", "<AlwaysSuccess/>", leaf("A"),
                                           leaf("B"))))
    assert tree.tick_while_running() is NodeStatus.SUCCESS
    tree.halt_tree()
    assert tree.tick_while_running() is NodeStatus.SUCCESS
    assert book.counts["A"] == 2


@pytest.mark.parametrize("control", ["IfThenElse", "WhileDoElse"])
@pytest.mark.parametrize("n", [1, 4])
def test_B6_8_B6_12_wrong_child_count_throws_at_tick(control, n):
    f = BehaviorTreeFactory()
    tree = f.create_tree_from_text(xml(seq(control, *["<AlwaysSuccess/>"] * n)))
    with pytest.raises(LogicError, match="children"):
        tree.tick_exactly_once()


def test_B6_10_v3_while_do_else_needs_three_children():
    f = BehaviorTreeFactory()
    tree = f.create_tree_from_text(xml(seq("WhileDoElse", "<AlwaysFailure/>",
                                           "<AlwaysSuccess/>"), fmt=""))
    with pytest.raises(LogicError, match="3 children"):
        tree.tick_exactly_once()


@pytest.mark.parametrize("a,b,eq", [
    ("5", "5", True), ("5", "5.0", True), ("42", "42", True), ("-7", "-7", True),
    ("5abc", "5", False), ("42xxxx", "42", False), ("1.0junk", "1.0", False),
    ("5 ", "5", False), ("none", "1", False)])
def test_B7_8_check_string_equality(a, b, eq):
    assert check_string_equality(a, b) is eq


def test_switch_matches_scripting_enum():
    f = BehaviorTreeFactory()
    f.register_scripting_enum("BLUE", 2)
    book = LeafScripts(f)
    tree = f.create_tree_from_text(xml(seq("Switch2", leaf("x"), leaf("y"), leaf("d"),
                                           variable="BLUE", case_1="1", case_2="2")))
    assert tree.tick_once() is NodeStatus.SUCCESS
    assert book.ticked == ["y"]


def test_reactive_sequence_skipped_child_is_reset_and_retried():
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    tree = f.create_tree_from_text(xml(seq("ReactiveSequence", leaf("a"), leaf("b"))))
    book.set(a="K", b="K")
    assert tree.tick_once() is NodeStatus.SKIPPED
    book.set(a="K", b="S")
    assert tree.tick_once() is NodeStatus.SUCCESS


def test_try_catch_runs_catch_on_failure():
    f = BehaviorTreeFactory()
    book = LeafScripts(f)
    book.set(t2="F", c="RS")
    tree = f.create_tree_from_text(xml(seq("TryCatch", leaf("t1"), leaf("t2"), leaf("t3"),
                                           leaf("c"))))
    assert tree.tick_exactly_once() is NodeStatus.RUNNING
    assert tree.tick_exactly_once() is NodeStatus.FAILURE
    assert book.ticked == ["t1", "t2", "c", "c"]
    book.set(t2="S")
    book.clear_log()
    assert tree.tick_exactly_once() is NodeStatus.SUCCESS
    assert book.ticked == ["t1", "t2", "t3"]
