"""Hostile behavior trees (issue 7 §2): inputs that would hang the loop or exhaust memory are
refused or halted fast, with a precise message, in bounded memory, and the session runs on.

Bounds under test are in core.bt.limits: the tick budget (node visits per tick), the first 20
problems of a tree, the node and depth bounds after SubTree expansion, the script size and
nesting bounds, the XML size bound.
"""

from __future__ import annotations

import time
import tracemalloc
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.bt import (BehaviorTreeFactory, BTError, BTRuntimeError, NodeStatus,
                     StatefulActionNode)
from core.bt.errors import TickBudgetError, source_excerpt
from core.bt.expansion import tree_shape
from core.bt.limits import (MAX_DIAGNOSTICS, MAX_MESSAGE_CHARS, MAX_SCRIPT_CHARS,
                            MAX_SCRIPT_DEPTH, MAX_TREE_DEPTH, MAX_TREE_NODES, MAX_XML_CHARS,
                            TICK_VISIT_BUDGET)
from core.bt.xml_doc import DocumentReader
from core.nav.behavior_tree import register_nav2_nodes

TREES = Path(__file__).resolve().parents[1] / "trees"
V4 = '<root BTCPP_format="4">\n'
V3 = "<root>\n"
FAST_S = 3.0  # "a couple of seconds", generous for a slow CI machine


@contextmanager
def bounded(seconds: float = FAST_S):
    """Assert the block ends within ``seconds``."""
    t0 = time.monotonic()
    yield
    elapsed = time.monotonic() - t0
    assert elapsed < seconds, f"took {elapsed:.2f} s"


def refused(load, megabytes: float, seconds: float = FAST_S):
    """Run ``load`` (which must raise BTError) once timed, then once under tracemalloc
    (which slows Python down several times) for its memory peak. The ExceptionInfo."""
    with bounded(seconds), pytest.raises(BTError) as err:
        load()
    tracemalloc.start()
    try:
        with pytest.raises(BTError):
            load()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < megabytes * 1e6, f"peak {peak / 1e6:.1f} MB"
    return err


def tree_xml(body: str, header: str = V4, tree_id: str = "Main") -> str:
    return f'{header}<BehaviorTree ID="{tree_id}">\n{body}\n</BehaviorTree>\n</root>'


def depth(tree) -> int:
    """Nodes on the longest root-to-leaf path of a built tree."""
    def level(node) -> int:
        return 1 if node.parent is None else 1 + level(node.parent)
    return max(level(n) for n in tree.nodes)


def all_idle(tree) -> bool:
    return all(n.status is NodeStatus.IDLE for n in tree.nodes)


# --- 1. the tick budget -------------------------------------------------------------------

BUDGET_TAIL = f": {TICK_VISIT_BUDGET} node visits in one tick (budget {TICK_VISIT_BUDGET})"
LOOPS = [
    ("v3-repeat-forever", V3, '<Repeat name="forever" num_cycles="-1"><AlwaysSuccess/></Repeat>',
     "forever", "Repeat 'forever' (line 3): num_cycles=-1 over a child that always succeeds "
                "never yields"),
    ("v4-repeat-forever", V4, '<Repeat name="forever" num_cycles="-1"><AlwaysSuccess/></Repeat>',
     "forever", "Repeat 'forever' (line 3): num_cycles=-1 over a child that always succeeds "
                "never yields"),
    ("v3-retry-forever", V3, '<RetryUntilSuccessful name="again" num_attempts="-1">'
                             '<AlwaysFailure/></RetryUntilSuccessful>',
     "again", "RetryUntilSuccessful 'again' (line 3): num_attempts=-1 over a child that always "
              "fails never yields"),
    ("v3-repeat-1e9", V3, '<Repeat name="big" num_cycles="1000000000"><Sequence>'
                          '<AlwaysSuccess/></Sequence></Repeat>',
     "big", "Repeat 'big' (line 3): num_cycles=1000000000 over a child that always succeeds "
            "does not yield for 1000000000 cycles"),
    ("recovery-1e9", V4, '<RecoveryNode name="rec" number_of_retries="1000000000">'
                         '<AlwaysFailure/><AlwaysSuccess/></RecoveryNode>',
     "rec", "RecoveryNode 'rec' (line 3): number_of_retries=1000000000: the first child fails "
            "and the recovery succeeds at once, so it retries 1000000000 times within one tick"),
    ("repeat-under-reactive", V4, '<ReactiveSequence><AlwaysSuccess/><Repeat name="forever" '
                                  'num_cycles="-1"><AlwaysSuccess/></Repeat></ReactiveSequence>',
     "forever", "Repeat 'forever' (line 3): num_cycles=-1 over a child that always succeeds "
                "never yields"),
]


@pytest.mark.parametrize("header,body,path,message", [c[1:] for c in LOOPS],
                         ids=[c[0] for c in LOOPS])
def test_a_loop_that_never_yields_is_halted_with_the_node_and_why(header, body, path, message):
    factory = BehaviorTreeFactory()
    register_nav2_nodes(factory)  # RecoveryNode is Nav2's
    tree = factory.create_tree_from_text(tree_xml(body, header))
    for _ in range(2):  # halted, it can be ticked again and fails the same way
        with bounded(), pytest.raises(TickBudgetError) as err:
            tree.tick_once()
        assert str(err.value) == f"[{path}] {message}{BUDGET_TAIL}"
        assert err.value.node_path == path and err.value.budget == TICK_VISIT_BUDGET
        assert isinstance(err.value, BTRuntimeError)
        assert all_idle(tree)
        assert tree.last_tick_visits == TICK_VISIT_BUDGET


def test_nested_finite_loops_name_the_inner_loop_inside_the_outer():
    body = ('<Repeat name="outer" num_cycles="1000">\n'
            '<Repeat name="inner" num_cycles="1000"><AlwaysSuccess/></Repeat></Repeat>')
    tree = BehaviorTreeFactory().create_tree_from_text(tree_xml(body, V3))
    with bounded(), pytest.raises(TickBudgetError) as err:
        tree.tick_once()
    assert err.value.detail == (
        "Repeat 'inner' (line 4): num_cycles=1000 over a child that always succeeds does not "
        "yield for 1000 cycles, inside Repeat 'outer' (line 3): num_cycles=1000 over a child "
        "that always succeeds does not yield for 1000 cycles" + BUDGET_TAIL)


class Pinger(StatefulActionNode):
    """Asks for an immediate re-tick on every tick and never finishes."""

    def on_start(self):
        self.emit_wake_up_signal()
        return NodeStatus.RUNNING

    on_running = on_start


def test_endless_wake_up_reticks_name_the_node_that_asks_for_them():
    factory = BehaviorTreeFactory()
    factory.register_node_type("Pinger", Pinger)
    tree = factory.create_tree_from_text(tree_xml('<Sequence>\n<Pinger name="p"/></Sequence>'))
    assert tree.tick_exactly_once() is NodeStatus.RUNNING  # one tick: no re-ticks, no error
    with bounded(), pytest.raises(TickBudgetError) as err:
        tree.tick_once()
    assert err.value.detail == (
        "Pinger 'p' (line 4): emits the wake-up signal and returns RUNNING on every tick, so "
        "Tree.tick_once re-ticks the tree at once without end" + BUDGET_TAIL)


def test_v4_repeat_yields_each_cycle_under_tick_exactly_once():
    """BT.CPP v4 semantics are kept: one tick_exactly_once is one cycle, never over budget."""
    body = '<Repeat num_cycles="-1"><AlwaysSuccess/></Repeat>'
    tree = BehaviorTreeFactory().create_tree_from_text(tree_xml(body))
    for _ in range(3):
        assert tree.tick_exactly_once() is NodeStatus.RUNNING
        assert tree.last_tick_visits == 2


@pytest.mark.parametrize("leaves", [5_000, 30_000])
def test_large_sane_trees_get_a_budget_that_scales_with_their_size(leaves):
    """A Sequence of many leaves visits each once per tick: within budget (10 visits per node
    beyond 1 000 nodes), and the last tick's visits are counted exactly."""
    xml = tree_xml("<Sequence>" + "<AlwaysSuccess/>" * leaves + "</Sequence>")
    tree = BehaviorTreeFactory().create_tree_from_text(xml)
    assert tree.tick_once() is NodeStatus.SUCCESS
    assert tree.last_tick_visits == leaves + 1
    assert tree.tick_budget == max(TICK_VISIT_BUDGET, 10 * (leaves + 1))


def test_sane_loops_within_budget_keep_bt_cpp_semantics():
    body = '<Repeat num_cycles="3"><Sequence><AlwaysSuccess/><AlwaysSuccess/></Sequence></Repeat>'
    tree = BehaviorTreeFactory().create_tree_from_text(tree_xml(body, V3))
    assert tree.tick_once() is NodeStatus.SUCCESS
    assert tree.last_tick_visits == 1 + 3 * 3


def session_with_people_off():
    from core.scenario import Scenario
    from core.session import Session
    s = Session(Scenario(people=False))
    s.step()
    return s


LOOP_TREE = tree_xml('<Repeat name="forever" num_cycles="-1"><AlwaysSuccess/></Repeat>', V3,
                     "Loop")
GOOD_TREE = tree_xml('<KeepRunningUntilFailure><Sequence><Script code="n := 1"/>'
                     '<AlwaysSuccess/></Sequence></KeepRunningUntilFailure>', V4, "Good")


def test_session_halts_a_tree_over_budget_and_steps_on():
    s = session_with_people_off()
    s.load_tree(LOOP_TREE, "loop.xml")
    t0 = s.time
    with bounded():
        s.step(0.5)  # must not raise
    assert s.time == pytest.approx(t0 + 0.5)
    assert s.behavior_tree_error == ("[forever] Repeat 'forever' (line 3): num_cycles=-1 over a "
                                     "child that always succeeds never yields" + BUDGET_TAIL)
    assert not s.bt_navigator.runner.running and all_idle(s.behavior_tree)
    s.run_tree()  # Run again: the same error, the loop goes on
    with bounded():
        s.step(0.1)
    assert "never yields" in s.behavior_tree_error and s.time == pytest.approx(t0 + 0.6)
    s.halt_tree()
    s.step()
    s.reset()
    assert s.time == 0.0
    s.step(0.1)
    assert s.time == pytest.approx(0.1)


def test_a_navigation_tree_over_budget_fails_its_task_and_the_next_goal_runs():
    from core.nav.actions import TaskResult
    s = session_with_people_off()
    xml = tree_xml('<Sequence><Repeat name="spin" num_cycles="-1"><AlwaysSuccess/></Repeat>'
                   '<ComputePathToPose goal="{goal}" path="{path}"/></Sequence>', V3, "Nav")
    s.go_to_pose(4.6, 3.9, 0.0, behavior_tree=xml)
    with bounded():
        s.step(0.2)
    assert s.get_result() is TaskResult.FAILED
    assert s.current_task.result.error_msg == (
        "behavior tree error: [spin] Repeat 'spin' (line 3): num_cycles=-1 over a child that "
        "always succeeds never yields" + BUDGET_TAIL)
    s.go_to_pose(4.6, 3.9, 0.0)
    s.step(0.5)
    assert s.behavior_tree.root_node.status is NodeStatus.RUNNING


def test_nav2_default_tree_uses_a_few_dozen_visits_per_tick():
    """Measured over whole runs of every Nav2 and navlab tree (blocked corridors included),
    the most is 36 visits per tick; this spot check keeps the default tree far from it."""
    s = session_with_people_off()
    s.go_to_pose(4.6, 3.9, 0.0)
    most = 0
    for _ in range(300):
        s.step()
        most = max(most, s.behavior_tree.last_tick_visits)
    assert 0 < most <= 40 < TICK_VISIT_BUDGET


def test_a_failing_condition_script_is_a_tick_time_error_naming_the_attribute():
    """Found by the fuzzer below: a pre-condition script that fails at tick time used to
    escape as a bare ScriptRuntimeError."""
    body = '<Sequence><AlwaysSuccess name="a" _skipIf="missing > 3"/></Sequence>'
    tree = BehaviorTreeFactory().create_tree_from_text(tree_xml(body))
    with pytest.raises(BTRuntimeError) as err:
        tree.tick_once()
    assert str(err.value) == ("[a] the _skipIf script failed: ScriptRuntimeError: column 1: "
                              "Variable not found: missing")


def test_a_failing_on_halted_script_does_not_stop_halt_or_the_session():
    body = ('<Parallel success_count="2"><Sleep name="s" msec="1000" _onHalted="x := y"/>'
            '<Sleep msec="1000"/></Parallel>')
    s = session_with_people_off()
    s.load_tree(tree_xml(body), "halt.xml")
    s.step(0.1)
    tree = s.behavior_tree
    assert tree.root_node.status is NodeStatus.RUNNING
    s.halt_tree()  # must not raise
    assert all_idle(tree) and not s.bt_navigator.runner.running
    errors = tree.halt_tree()
    assert [str(e) for e in errors] == ["[s] the _onHalted script failed: ScriptRuntimeError: "
                                        "column 6: Variable not found: y"]
    s.step(0.1)


# --- 2. many problems -----------------------------------------------------------------------

def test_twenty_thousand_unknown_nodes_on_one_line_report_the_first_20_fast():
    n = 20_000
    xml = V4 + '<BehaviorTree ID="M"><Sequence>' + "<Foo/>" * n + "</Sequence></BehaviorTree></root>"
    err = refused(lambda: BehaviorTreeFactory().create_tree_from_text(xml), megabytes=50)
    e = err.value
    assert len(e.diagnostics) == MAX_DIAGNOSTICS and e.more == n - MAX_DIAGNOSTICS
    assert e.total == n
    first = e.diagnostics[0]
    assert (first.file, first.line, first.column, first.node) == ("<string>", 2, 32, "Foo")
    assert first.message == 'unknown node "Foo": register it with factory.register_node_type()'
    assert [d.column for d in e.diagnostics[:3]] == [32, 38, 44]
    text = str(e)
    assert text.startswith(f"{n} problems in the behavior tree:\n")
    assert text.endswith(f"\n  ... and {n - MAX_DIAGNOSTICS} more")
    assert len(text) < 3_000
    piece, caret = source_excerpt(xml, first.line, e.diagnostics[-1].column)
    assert len(piece) <= 120 and len(caret) <= 120
    assert piece[caret.index("^")] == "<"


def test_many_problems_under_root_are_counted_not_described():
    n = 20_000
    xml = V4 + "<Tree/>" * n + "</root>"
    err = refused(lambda: BehaviorTreeFactory().create_tree_from_text(xml), megabytes=50)
    assert err.value.total == n and len(err.value.diagnostics) == MAX_DIAGNOSTICS
    assert err.value.first.message.startswith("unexpected element <Tree> under <root>")


def test_source_excerpt_of_a_long_line_is_a_window_with_the_caret_inside():
    line = "x" * 50_000 + "<Foo/>" + "y" * 50_000
    piece, caret = source_excerpt("first\n" + line + "\nlast", 2, 50_001)
    assert len(piece) == 120 and piece.startswith("…") and piece.endswith("…")
    assert piece[caret.index("^"):].startswith("<Foo/>")
    assert source_excerpt("a\n\tb", 2, 2) == ("    b", "    ^")
    assert source_excerpt("a", 3, 1) == ("", "")


def test_long_attribute_values_are_excerpted_in_messages():
    value = "v" * 100_000
    xml = tree_xml(f'<SetBlackboard value="x" output_key="k" name="{value}"/>'
                   f'<Sequence><Repeat num_cycles="{value}"><AlwaysSuccess/></Repeat></Sequence>')
    with bounded(), pytest.raises(BTError) as err:
        BehaviorTreeFactory().create_tree_from_text(xml)
    assert len(str(err.value)) < 2 * MAX_MESSAGE_CHARS
    assert all(len(d.message) <= MAX_MESSAGE_CHARS and len(d.node) <= 80
               for d in err.value.diagnostics)


# --- 3. SubTree expansion -----------------------------------------------------------------

def doubling(levels: int) -> str:
    """Each level calls the next twice: 2**(levels + 2) - 3 nodes after expansion."""
    parts = [f'<root BTCPP_format="4" main_tree_to_execute="L0">']
    for i in range(levels):
        parts.append(f'<BehaviorTree ID="L{i}"><Sequence><SubTree ID="L{i + 1}" name="a"/>'
                     f'<SubTree ID="L{i + 1}" name="b"/></Sequence></BehaviorTree>')
    parts.append(f'<BehaviorTree ID="L{levels}"><AlwaysSuccess/></BehaviorTree></root>')
    return "\n".join(parts)


@pytest.mark.parametrize("levels,count", [(17, "524285"), (30, "4294967293"),
                                          (200, "about 10^60")])
def test_exponential_subtree_expansion_is_refused_before_building(levels, count):
    xml = doubling(levels)
    assert len(xml) < 30_000
    err = refused(lambda: BehaviorTreeFactory().create_tree_from_text(xml), megabytes=5)
    d = err.value.first
    assert (d.file, d.line, d.column, d.node) == ("<string>", 2, 1, "L0")
    assert d.message == (f"tree would have {count} nodes after SubTree expansion; the limit is "
                         f"{MAX_TREE_NODES} (core.bt.limits.MAX_TREE_NODES)")


def test_expansion_count_matches_the_built_tree():
    xml = doubling(8)
    reader = DocumentReader()
    reader.read_text(xml)
    tree = BehaviorTreeFactory().create_tree_from_text(xml)
    assert tree_shape(reader.out, "L0") == (len(tree.nodes), depth(tree))
    assert (len(tree.nodes), depth(tree)) == (2 ** (8 + 2) - 3, 2 * 8 + 1)


def test_just_over_the_node_bound_is_refused_with_the_exact_count():
    calls = "".join(f'<SubTree ID="Leaf" name="s{i}"/>' for i in range(MAX_TREE_NODES // 2))
    xml = (V4 + f'<BehaviorTree ID="Main"><Sequence>{calls}</Sequence></BehaviorTree>\n'
           '<BehaviorTree ID="Leaf"><AlwaysSuccess/></BehaviorTree></root>')
    with bounded(), pytest.raises(BTError) as err:
        BehaviorTreeFactory().create_tree_from_text(xml, tree_id="Main")
    assert err.value.first.message.startswith(
        f"tree would have {MAX_TREE_NODES + 1} nodes after SubTree expansion")


def test_unused_trees_count_toward_the_node_bound_they_are_built_to_be_checked():
    """Each unused tree of a text is built to check it: 30 of them calling one 65 533-node
    subtree (and that subtree's 15 levels, unused too) would build two million nodes."""
    big = doubling(14).replace('main_tree_to_execute="L0"', 'main_tree_to_execute="Main"')
    unused = "".join(f'\n<BehaviorTree ID="U{i}"><SubTree ID="L0"/></BehaviorTree>'
                     for i in range(30))
    xml = big.replace("</root>", '\n<BehaviorTree ID="Main"><AlwaysSuccess/></BehaviorTree>'
                      + unused + "</root>")
    err = refused(lambda: BehaviorTreeFactory().create_tree_from_text(xml), megabytes=5)
    d = err.value.first
    levels = sum(2 ** (k + 2) - 3 for k in range(15))  # L0 (2**16 - 3 nodes) ... L14
    total = 1 + 30 * (1 + 2 ** 16 - 3) + levels
    assert d.node == "Main"
    assert d.message == (f"the trees of this text would have {total} nodes after "
                         f"SubTree expansion (1 in the main tree, the rest in 45 trees it does "
                         f"not use, which are built to be checked); the limit is "
                         f"{MAX_TREE_NODES} (core.bt.limits.MAX_TREE_NODES)")


def chain(levels: int, body: str = "<AlwaysSuccess/>") -> str:
    """A chain of SubTrees, each a ForceSuccess around the next: 2 nodes deeper per level."""
    parts = [f'<root BTCPP_format="4" main_tree_to_execute="C0">']
    for i in range(levels):
        parts.append(f'<BehaviorTree ID="C{i}"><ForceSuccess><SubTree ID="C{i + 1}"/>'
                     f'</ForceSuccess></BehaviorTree>')
    parts.append(f'<BehaviorTree ID="C{levels}">{body}</BehaviorTree></root>')
    return "\n".join(parts)


def test_a_deep_subtree_chain_is_refused_with_its_depth():
    with bounded(), pytest.raises(BTError) as err:
        BehaviorTreeFactory().create_tree_from_text(chain(3_000))
    d = err.value.first
    assert (d.line, d.node) == (2, "C0")
    assert d.message == (f"tree would be 6001 nodes deep after SubTree expansion; the limit is "
                         f"{MAX_TREE_DEPTH} (core.bt.limits.MAX_TREE_DEPTH)")


def test_the_deepest_tree_allowed_ticks_halts_and_snapshots_inside_a_session():
    """Depth 100 with a script of the deepest nesting at the bottom: no RecursionError in the
    build, the tick, the halt or the snapshot."""
    script = "(" * (MAX_SCRIPT_DEPTH - 1) + "1" + ")" * (MAX_SCRIPT_DEPTH - 1)
    deepest = chain((MAX_TREE_DEPTH - 2) // 2,
                    f'<Sequence><ScriptCondition code="{script} == 1"/><Sleep msec="50"/>'
                    '</Sequence>')
    reader = DocumentReader()
    reader.read_text(deepest)
    assert tree_shape(reader.out, "C0")[1] == MAX_TREE_DEPTH
    with pytest.raises(BTError, match="tree would be 101 nodes deep"):
        BehaviorTreeFactory().create_tree_from_text(chain(MAX_TREE_DEPTH // 2))
    s = session_with_people_off()
    s.load_tree(deepest, "deep.xml")
    s.step(0.2)
    assert s.behavior_tree_error == ""
    assert s.behavior_tree.root_node.tick_count > 1
    s.snapshot()
    s.behavior_tree.snapshot()
    s.halt_tree()


# --- 4. scripts and sizes -------------------------------------------------------------------

def test_a_huge_script_is_refused_by_the_xml_size_bound_at_once():
    code = "1" + "+1" * 2_500_000
    xml = tree_xml(f'<Script name="big" code="{code}"/>')
    err = refused(lambda: BehaviorTreeFactory().create_tree_from_text(xml, file_name="big.xml"), megabytes=60)
    assert str(err.value) == (f"big.xml: the tree XML is {len(xml)} characters long; the limit "
                              f"is {MAX_XML_CHARS} (core.bt.limits.MAX_XML_CHARS)")


def test_a_script_over_the_size_bound_is_refused_with_an_excerpt():
    code = "1" + "+1" * 700_000
    xml = tree_xml(f'<Script name="big" code="{code}"/>')
    assert len(xml) < MAX_XML_CHARS
    err = refused(lambda: BehaviorTreeFactory().create_tree_from_text(xml), megabytes=60)
    d = err.value.first
    assert (d.line, d.column, d.node) == (3, 26, "big")  # the first character of the script
    assert d.message.startswith('script error in code="1+1+1+1')
    assert d.message.endswith(f'…": the script is {len(code)} characters long; the limit is '
                              f'{MAX_SCRIPT_CHARS} (core.bt.limits.MAX_SCRIPT_CHARS)')
    assert len(str(err.value)) < 300


@pytest.mark.parametrize("code,column", [
    ("1" + "+1" * 100, 1 + 2 * (100 - MAX_SCRIPT_DEPTH) + 1),
    ("(" * 70 + "1" + ")" * 70, MAX_SCRIPT_DEPTH),
    ("-" * 70 + "1", MAX_SCRIPT_DEPTH),
    ("x := " + "1 ? 2 : " * 70 + "3", None),
])
def test_scripts_nested_too_deep_are_refused(code, column):
    xml = tree_xml(f'<Script name="deep" code="{code}"/>')
    with bounded(), pytest.raises(BTError) as err:
        BehaviorTreeFactory().create_tree_from_text(xml)
    d = err.value.first
    assert d.node == "deep" and d.line == 3
    assert d.message.endswith(f"the expression nests deeper than {MAX_SCRIPT_DEPTH} levels "
                              f"(core.bt.limits.MAX_SCRIPT_DEPTH)")
    if column is not None:  # the script's column, inside the code="..." value at column 28
        assert d.column == 28 + column - 1


def test_a_script_at_the_depth_bound_runs():
    code = "x := " + "(" * (MAX_SCRIPT_DEPTH - 2) + "2" + ")" * (MAX_SCRIPT_DEPTH - 2)
    tree = BehaviorTreeFactory().create_tree_from_text(tree_xml(f'<Script code="{code}"/>'))
    assert tree.tick_once() is NodeStatus.SUCCESS
    assert tree.root_blackboard().get("x") == 2


def test_a_script_doubling_a_string_is_stopped_at_the_string_bound():
    body = ('<Sequence><Script code="s := \'ab\'"/><Repeat num_cycles="40">'
            '<Script name="double" code="s := s .. s"/></Repeat></Sequence>')
    tree = BehaviorTreeFactory().create_tree_from_text(tree_xml(body))
    tracemalloc.start()
    try:
        with bounded(), pytest.raises(BTRuntimeError) as err:
            tree.tick_once()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert str(err.value) == ("[double] ScriptRuntimeError: column 8: the string would be "
                              "131072 characters long; the limit is 100000 "
                              "(core.bt.limits.MAX_SCRIPT_STRING)")
    assert peak < 5e6


def test_tree_files_over_the_size_bound_or_not_utf8_are_refused_unread(tmp_path):
    big = tmp_path / "big.xml"
    big.write_text(tree_xml("<AlwaysSuccess/>") + " " * (4 * MAX_XML_CHARS))
    factory = BehaviorTreeFactory()
    err = refused(lambda: factory.create_tree_from_file(big), megabytes=5)
    assert str(err.value) == (f"{big}: the file is {big.stat().st_size} bytes long; the limit "
                              f"is {MAX_XML_CHARS} characters (core.bt.limits.MAX_XML_CHARS)")
    mid = tmp_path / "mid.xml"
    mid.write_text(tree_xml("<AlwaysSuccess/>") + " " * MAX_XML_CHARS)
    with pytest.raises(BTError, match=r"mid.xml: the file is \d+ characters long; the limit"):
        factory.create_tree_from_file(mid)
    binary = tmp_path / "bin.xml"
    binary.write_bytes(b"<root>\n\xff\xfe</root>")
    with pytest.raises(BTError) as err:
        factory.create_tree_from_file(binary)
    assert (err.value.first.file, err.value.first.line) == (str(binary), 2)
    assert err.value.first.message == ("the file is not UTF-8 text (invalid start byte at "
                                       "byte 7)")


def test_text_with_a_lone_surrogate_is_a_bt_error():
    with pytest.raises(BTError) as err:
        BehaviorTreeFactory().create_tree_from_text(tree_xml('<AlwaysSuccess name="\ud800"/>'))
    assert (err.value.first.line, err.value.first.column) == (3, 22)
    assert "not valid Unicode" in err.value.first.message


BAD_TREES = {
    "loop-validation": V4 + '<BehaviorTree ID="M"><Sequence>' + "<Foo/>" * 20_000
                       + "</Sequence></BehaviorTree></root>",
    "expansion": doubling(30),
    "deep": chain(3_000),
    "script": tree_xml('<Script code="' + "1" + "+1" * 700_000 + '"/>'),
    "xml-size": tree_xml("<AlwaysSuccess/>" + " " * MAX_XML_CHARS),
}


@pytest.mark.parametrize("name", sorted(BAD_TREES))
def test_a_refused_tree_leaves_the_running_one_in_place(name):
    s = session_with_people_off()
    s.load_tree(GOOD_TREE, "good.xml")
    s.step(0.1)
    good = s.behavior_tree
    ticks = good.root_node.tick_count
    with bounded(), pytest.raises(BTError):
        s.load_tree(BAD_TREES[name], f"{name}.xml")
    assert s.behavior_tree is good and s.behavior_tree_source == "good.xml"
    s.step(0.1)
    assert s.bt_navigator.runner.running
    assert good.root_node.tick_count > ticks and s.behavior_tree_error == ""


# --- 5. fuzzing: BTError or a tree; ticking raises only BTRuntimeError within budget --------

LOOP = ["-1", "0", "3", "1000000000"]
CODE = ["n := 1", "n := n + 1", "n > 2", "x := 'a' .. 1", "n := 1; m := n * 2", "n := ("]
# node -> (children: "leaf" | "one" | "many", {port: values})
NODES = {
    "Sequence": ("many", {}), "Fallback": ("many", {}), "ReactiveSequence": ("many", {}),
    "ReactiveFallback": ("many", {}), "SequenceWithMemory": ("many", {}),
    "Parallel": ("many", {"success_count": ["1", "-1", "5"], "failure_count": ["1"]}),
    "IfThenElse": ("many", {}), "PipelineSequence": ("many", {}), "RoundRobin": ("many", {}),
    "RecoveryNode": ("many", {"number_of_retries": LOOP}),
    "Switch2": ("many", {"variable": ["{n}", "2"], "case_1": ["1"], "case_2": ["2"]}),
    "Inverter": ("one", {}), "ForceSuccess": ("one", {}), "RunOnce": ("one", {}),
    "KeepRunningUntilFailure": ("one", {}), "Repeat": ("one", {"num_cycles": LOOP}),
    "RetryUntilSuccessful": ("one", {"num_attempts": LOOP + ["{n}"]}),
    "Timeout": ("one", {"msec": ["0", "10"]}), "Delay": ("one", {"delay_msec": ["0", "20"]}),
    "AlwaysSuccess": ("leaf", {}), "AlwaysFailure": ("leaf", {}),
    "Script": ("leaf", {"code": CODE}), "ScriptCondition": ("leaf", {"code": CODE}),
    "Sleep": ("leaf", {"msec": ["0", "10"]}),
    "SetBlackboard": ("leaf", {"value": ["1", "{n}"], "output_key": ["n", "{n}"]}),
    "SubTree": ("leaf", {"ID": ["T1", "T2", "T1", "T2", "T0", "Nope"]}),
}
LEAVES = sorted(k for k, (kids, _) in NODES.items() if kids == "leaf")
WRONG_NAMES = ["Foo", "SequenceStar", "Sequense", "BehaviorTree", "root", "Action"]
WRONG_ATTRS = {"num_cycles": ["x", "1e9", "99999999999999999999"], "bogus": ["1"],
               "_skipIf": ["n > 3", "(("], "_while": ["true"], "name": ["a", "\ud800"],
               "ID": ["T1", ""]}
JUNK = ["<", "&", "&amp;", "<!-- c -->", "]]>", "\x00", "<?pi?>", "text", "\ud800", "<x>"]


def rarely(draw, p: int = 12) -> bool:
    return draw(st.integers(0, p - 1)) == 0


@st.composite
def elements(draw, depth: int = 0) -> str:
    """A node from the grammar of known nodes and their ports, now and then with a wrong
    name, a wrong attribute, a wrong child count or junk."""
    tag = draw(st.sampled_from(LEAVES if depth >= 4 else sorted(NODES)))
    kids_kind, ports = NODES[tag]
    if rarely(draw, 40):
        tag = draw(st.sampled_from(WRONG_NAMES))
    attrs = {k: draw(st.sampled_from(v)) for k, v in ports.items() if not rarely(draw, 40)}
    if rarely(draw, 40):
        k = draw(st.sampled_from(sorted(WRONG_ATTRS)))
        attrs[k] = draw(st.sampled_from(WRONG_ATTRS[k]))
    text = "".join(f' {k}="{v}"' for k, v in attrs.items())
    junk = draw(st.sampled_from(JUNK)) if rarely(draw, 80) else ""
    n = {"leaf": 0, "one": 1, "many": draw(st.integers(1, 3))}[kids_kind]
    if rarely(draw, 40):
        n = draw(st.integers(0, 3))
    if n == 0:
        return f"<{tag}{text}/>{junk}"
    kids = "".join(draw(elements(depth + 1)) for _ in range(n))
    return f"<{tag}{text}>{junk}{kids}</{tag}>"


@st.composite
def documents(draw) -> str:
    header = V4
    if rarely(draw, 20):
        header = draw(st.sampled_from([V3, '<root BTCPP_format="9">', "<tree>", ""]))
    trees = [f'<BehaviorTree ID="T{i}">{draw(elements())}</BehaviorTree>'
             for i in range(draw(st.integers(1, 3)))]
    end = "</root>" if not rarely(draw, 20) else draw(st.sampled_from(["", "</root>junk"]))
    return header + "\n".join(trees) + end


def run_fuzzed(xml: str, tree_id: str | None = "T0", factory=None) -> None:
    factory = factory if factory is not None else BehaviorTreeFactory()
    try:
        tree = factory.create_tree_from_text(xml, tree_id=tree_id)
    except BTError as exc:
        assert exc.diagnostics and len(str(exc)) < 40 * MAX_MESSAGE_CHARS
        return
    for _ in range(4):
        try:
            tree.tick_once()
        except TickBudgetError as exc:
            assert tree.last_tick_visits == tree.tick_budget == exc.budget
            assert all_idle(tree)
        except BTRuntimeError:
            pass
        assert tree.last_tick_visits <= tree.tick_budget
        factory.clock.advance_ms(10)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents())
def test_fuzzed_trees_load_or_raise_bt_error_and_tick_within_budget(xml):
    run_fuzzed(xml)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200), st.integers(0, 6000), st.sampled_from(sorted(TREES.glob("*.xml"))))
def test_mangled_tree_files_load_or_raise_bt_error(junk, at, path):
    from core.bt.tree import ManualClock
    from core.nav.bt_navigator import make_factory
    text = path.read_text()
    run_fuzzed(text[:at] + junk + text[at:], None, make_factory(ManualClock()))
