"""Malformed trees: each gives one precise diagnostic (message, line, column, node), and the
factory keeps no half-built state."""

from __future__ import annotations

import pytest

from core.bt import BehaviorTreeFactory, BTError, input_port, output_port, SyncActionNode
from core.bt import NodeStatus


class Move(SyncActionNode):
    @staticmethod
    def provided_ports():
        return [input_port("speed", 0.5, "m/s"), input_port("count", 1, "times"),
                output_port("result")]

    def tick(self):
        return NodeStatus.SUCCESS


def factory():
    f = BehaviorTreeFactory()
    f.register_node_type("Move", Move)
    return f


V4 = '<root BTCPP_format="4">\n'

# (id, xml, line, column, message fragment, node)
CASES = [
    ("xml-syntax", V4 + '<BehaviorTree ID="T">\n<Sequence>\n</Fallback>\n</BehaviorTree></root>',
     4, 12, "XML syntax error: Opening and ending tag mismatch", ""),
    ("not-root", '<tree>\n</tree>', 1, 1, "root element called <root>", ""),
    ("bad-format", '<root BTCPP_format="5">\n<BehaviorTree ID="T"><AlwaysSuccess/>'
     '</BehaviorTree></root>', 1, 7, "BTCPP_format must be", ""),
    ("unknown-root-child", V4 + '<Tree ID="T"/>\n</root>', 2, 1, "unexpected element <Tree>", ""),
    ("unknown-node", V4 + '<BehaviorTree ID="T">\n  <Sequence>\n    <Mvoe speed="1"/>\n'
     '  </Sequence>\n</BehaviorTree></root>', 4, 5, 'unknown node "Mvoe": did you mean Move', "Mvoe"),
    ("unknown-node-typo-builtin", V4 + '<BehaviorTree ID="T">\n<Sequense/>\n</BehaviorTree></root>',
     3, 1, "did you mean Sequence", "Sequense"),
    ("sequence-star-in-v4", V4 + '<BehaviorTree ID="T">\n<SequenceStar><AlwaysSuccess/>'
     '</SequenceStar>\n</BehaviorTree></root>', 3, 1, "SequenceWithMemory", "SequenceStar"),
    ("unknown-port", V4 + '<BehaviorTree ID="T">\n<Move sped="1.0"/>\n</BehaviorTree></root>',
     3, 7, "port \"sped\" is not a port of Move; did you mean 'speed'?", "Move"),
    ("bad-literal-float", V4 + '<BehaviorTree ID="T">\n<Move name="m"\n   speed="fast"/>\n'
     '</BehaviorTree></root>', 4, 4, "bad value for port \"speed\"", "m"),
    ("bad-literal-int", V4 + '<BehaviorTree ID="T">\n<Repeat num_cycles="2.5"><AlwaysSuccess/>'
     '</Repeat>\n</BehaviorTree></root>', 3, 9, "expected int", "Repeat"),
    ("empty-overrides-default", V4 + '<BehaviorTree ID="T">\n<Move count=""/>\n'
     '</BehaviorTree></root>', 3, 7, "bad value for port \"count\"", "Move"),
    ("missing-required-port", V4 + '<BehaviorTree ID="T">\n<Sequence>\n<Timeout>'
     '<AlwaysSuccess/></Timeout>\n</Sequence></BehaviorTree></root>', 4, 1,
     "missing required port \"msec\"", "Timeout"),
    ("output-literal", V4 + '<BehaviorTree ID="T">\n<Move result="done"/>\n</BehaviorTree></root>',
     3, 7, "must be a blackboard pointer", "Move"),
    ("decorator-two-children", V4 + '<BehaviorTree ID="T">\n<Inverter>\n<AlwaysSuccess/>'
     '<AlwaysFailure/>\n</Inverter></BehaviorTree></root>', 3, 1, "exactly 1 child (found 2)",
     "Inverter"),
    ("decorator-no-child", V4 + '<BehaviorTree ID="T">\n<Inverter/>\n</BehaviorTree></root>',
     3, 1, "exactly 1 child (found 0)", "Inverter"),
    ("control-no-child", V4 + '<BehaviorTree ID="T">\n<Sequence/>\n</BehaviorTree></root>',
     3, 1, "at least 1 child", "Sequence"),
    ("action-with-child", V4 + '<BehaviorTree ID="T">\n<AlwaysSuccess>\n<AlwaysFailure/>\n'
     '</AlwaysSuccess></BehaviorTree></root>', 3, 1, "cannot have children", "AlwaysSuccess"),
    ("try-catch-one-child", V4 + '<BehaviorTree ID="T">\n<TryCatch><AlwaysSuccess/></TryCatch>\n'
     '</BehaviorTree></root>', 3, 1, "at least 2 children", "TryCatch"),
    ("switch-children", V4 + '<BehaviorTree ID="T">\n<Switch2 variable="{v}" case_1="a" '
     'case_2="b"><AlwaysSuccess/><AlwaysSuccess/></Switch2>\n</BehaviorTree></root>', 3, 1,
     "exactly 3 children", "Switch2"),
    ("tree-two-children", V4 + '<BehaviorTree ID="T">\n<AlwaysSuccess/><AlwaysSuccess/>\n'
     '</BehaviorTree></root>', 2, 1, "exactly 1 child element, found 2", "T"),
    ("duplicate-tree-id", V4 + '<BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree>\n'
     '<BehaviorTree ID="T"><AlwaysFailure/></BehaviorTree>\n</root>', 3, 15,
     "duplicate BehaviorTree ID \"T\"", "T"),
    ("tree-id-is-node", V4 + '<BehaviorTree ID="Sequence"><AlwaysSuccess/></BehaviorTree>\n'
     '</root>', 2, 15, "is the name of a registered node", "Sequence"),
    ("ambiguous-main", V4 + '<BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>\n'
     '<BehaviorTree ID="B"><AlwaysSuccess/></BehaviorTree>\n</root>', 1, 1,
     "main_tree_to_execute] was not specified correctly", ""),
    ("main-not-found", '<root BTCPP_format="4" main_tree_to_execute="Mian">\n'
     '<BehaviorTree ID="Main"><AlwaysSuccess/></BehaviorTree>\n</root>', 1, 24,
     "main tree \"Mian\" not found; did you mean Main", ""),
    ("no-tree", V4 + '</root>', 0, 0, "no <BehaviorTree>", ""),
    ("tree-without-id", V4 + '<BehaviorTree><AlwaysSuccess/></BehaviorTree>\n'
     '<BehaviorTree ID="B"><AlwaysSuccess/></BehaviorTree>\n</root>', 2, 1,
     "needs an ID attribute", ""),
    ("recursive-subtree", V4 + '<BehaviorTree ID="T">\n<Sequence>\n<SubTree ID="T"/>\n'
     '</Sequence></BehaviorTree></root>', 4, 10, "recursive subtree: T -> T", "T"),
    ("recursive-cycle", '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
     '<BehaviorTree ID="Main"><SubTree ID="A"/></BehaviorTree>\n'
     '<BehaviorTree ID="A"><SubTree ID="B"/></BehaviorTree>\n'
     '<BehaviorTree ID="B">\n<SubTree ID="Main"/></BehaviorTree>\n</root>', 5, 10,
     "recursive subtree: Main -> A -> B -> Main", "Main"),
    ("unknown-subtree", V4 + '<BehaviorTree ID="Main">\n<SubTree ID="Mian"/>\n</BehaviorTree>'
     '</root>', 3, 10, "unknown subtree \"Mian\": did you mean Main", "Mian"),
    ("duplicate-subtree-path", '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
     '<BehaviorTree ID="Main"><Sequence>\n<SubTree ID="W" name="my_worker"/>\n'
     '<SubTree ID="W" name="my_worker"/>\n</Sequence></BehaviorTree>\n'
     '<BehaviorTree ID="W"><AlwaysSuccess/></BehaviorTree></root>', 4, 17,
     "Duplicate SubTree path \"my_worker\"", "my_worker"),
    ("id-on-compact", V4 + '<BehaviorTree ID="T">\n<Sequence ID="x"><AlwaysSuccess/></Sequence>\n'
     '</BehaviorTree></root>', 3, 11, "attribute ID is not allowed on <Sequence>", "Sequence"),
    ("explicit-without-id", V4 + '<BehaviorTree ID="T">\n<Action name="x"/>\n'
     '</BehaviorTree></root>', 3, 1, "<Action> needs an ID attribute", ""),
    ("explicit-kind-mismatch", V4 + '<BehaviorTree ID="T">\n<Condition ID="Move"/>\n'
     '</BehaviorTree></root>', 3, 1, "Move is a Action, not a Condition", "Move"),
    ("two-async-in-reactive", V4 + '<BehaviorTree ID="T">\n<ReactiveSequence>\n'
     '<AsyncSequence><AlwaysSuccess/></AsyncSequence><AsyncSequence><AlwaysSuccess/>'
     '</AsyncSequence>\n</ReactiveSequence></BehaviorTree></root>', 3, 1,
     "more than one asynchronous child", "ReactiveSequence"),
    ("v4-node-in-v3-file", '<root main_tree_to_execute="T">\n<BehaviorTree ID="T">\n'
     '<Script code="a:=1"/>\n</BehaviorTree></root>', 3, 1, "exists only in BehaviorTree.CPP v4",
     "Script"),
    ("precondition-in-v3", '<root main_tree_to_execute="T">\n<BehaviorTree ID="T">\n'
     '<AlwaysSuccess _skipIf="x"/>\n</BehaviorTree></root>', 3, 16, "needs BTCPP_format=\"4\"",
     "AlwaysSuccess"),
    ("v4-port-in-v3-parallel", '<root main_tree_to_execute="T">\n<BehaviorTree ID="T">\n'
     '<Parallel success_threshold="1" success_count="1"><AlwaysSuccess/></Parallel>\n'
     '</BehaviorTree></root>', 3, 33,
     "port \"success_count\" is not a port of Parallel", "Parallel"),
    ("script-syntax", V4 + '<BehaviorTree ID="T">\n<Script code="a := "/>\n'
     '</BehaviorTree></root>', 3, 20, "script error", "Script"),
    ("precondition-script-syntax", V4 + '<BehaviorTree ID="T">\n<AlwaysSuccess _skipIf="a ==="/>\n'
     '</BehaviorTree></root>', 3, 0, "script error in _skipIf", "AlwaysSuccess"),
    ("subtree-model-missing-port", '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
     '<BehaviorTree ID="Main">\n<SubTree ID="Sub"/>\n</BehaviorTree>\n'
     '<BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree>\n'
     '<TreeNodesModel><SubTree ID="Sub"><input_port name="goal"/></SubTree></TreeNodesModel>'
     '</root>', 3, 1, "missing port \"goal\" of subtree Sub", "Sub"),
    ("tree-as-node", '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
     '<BehaviorTree ID="Main">\n<Sub/>\n</BehaviorTree>\n'
     '<BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree></root>', 3, 1,
     "<SubTree ID=\"Sub\"/>", "Sub"),
    ("include-without-base", V4 + '<include path="other.xml"/>\n'
     '<BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>', 2, 10,
     "without a base directory", ""),
]


@pytest.mark.parametrize("cid,text,line,col,fragment,node", CASES, ids=[c[0] for c in CASES])
def test_malformed_tree(cid, text, line, col, fragment, node):
    f = factory()
    with pytest.raises(BTError) as info:
        f.create_tree_from_text(text, file_name="bad.xml")
    diags = info.value.diagnostics
    assert len(diags) == 1, str(info.value)
    d = diags[0]
    assert fragment in d.message, d.message
    assert d.line == line, str(d)
    if col:
        assert d.column == col, str(d)
    assert d.node == node
    if line:
        assert d.file == "bad.xml"
        assert f"bad.xml:{line}" in str(info.value)
    assert f.registered_behavior_trees() == []


def test_several_problems_reported_together():
    f = factory()
    with pytest.raises(BTError) as info:
        f.create_tree_from_text(V4 + '<BehaviorTree ID="T"><Sequence>\n<Mvoe/>\n'
                                '<Move sped="2"/>\n<Inverter/>\n</Sequence></BehaviorTree></root>')
    lines = [d.line for d in info.value.diagnostics]
    assert lines == [3, 4, 5]
    assert str(info.value).startswith("3 problems")


def test_include_outside_allowed_directory(tmp_path):
    inner = tmp_path / "trees"
    inner.mkdir()
    (tmp_path / "secret.xml").write_text(V4 + '<BehaviorTree ID="S"><AlwaysSuccess/>'
                                         '</BehaviorTree></root>')
    main = inner / "main.xml"
    main.write_text(V4 + '<include path="../secret.xml"/>\n<BehaviorTree ID="T">'
                    '<SubTree ID="S"/></BehaviorTree></root>')
    f = factory()
    with pytest.raises(BTError, match="outside the allowed directories") as info:
        f.register_behavior_tree_from_file(main)
    assert info.value.first.line == 2


def test_include_relative_path(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "lib.xml").write_text(V4 + '<BehaviorTree ID="Lib"><AlwaysSuccess/>'
                                              '</BehaviorTree></root>')
    main = tmp_path / "main.xml"
    main.write_text('<root BTCPP_format="4" main_tree_to_execute="T">'
                    '<include path="sub/lib.xml"/><BehaviorTree ID="T"><SubTree ID="Lib"/>'
                    '</BehaviorTree></root>')
    f = factory()
    f.register_behavior_tree_from_file(main)
    assert sorted(f.registered_behavior_trees()) == ["Lib", "T"]
    assert f.create_tree().tick_once() is NodeStatus.SUCCESS


def test_missing_include_file(tmp_path):
    main = tmp_path / "main.xml"
    main.write_text(V4 + '<include path="nope.xml"/><BehaviorTree ID="T"><AlwaysSuccess/>'
                    '</BehaviorTree></root>')
    with pytest.raises(BTError, match="not found"):
        factory().register_behavior_tree_from_file(main)


def test_duplicate_node_registration():
    f = factory()
    with pytest.raises(BTError, match="already registered"):
        f.register_node_type("Move", Move)


def test_external_entities_are_never_read(tmp_path):
    """A tree file cannot make navlab read another file through an XML entity."""
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET")
    xml = (f'<?xml version="1.0"?><!DOCTYPE root [<!ENTITY x SYSTEM "file://{secret}">]>'
           '<root BTCPP_format="4"><BehaviorTree ID="T">'
           '<SetBlackboard output_key="k" value="&x;"/></BehaviorTree></root>')
    from core.bt import BehaviorTreeFactory, BTError
    try:
        tree = BehaviorTreeFactory().create_tree_from_text(xml)
    except BTError:
        return  # refused: fine
    tree.tick_once()
    assert "TOP-SECRET" not in str(tree.root_blackboard().get("k", ""))
