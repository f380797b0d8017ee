"""bt_cases.md §B8 (SubTree and remapping) and §B9 (blackboard and ports), v3 SubTree
remapping and __shared_blackboard."""

from __future__ import annotations

import pytest

from core.bt import (BehaviorTreeFactory, Blackboard, NodeStatus, PortError, SyncActionNode,
                     input_port, output_port)

S, F = NodeStatus.SUCCESS, NodeStatus.FAILURE


class Copy(SyncActionNode):
    @staticmethod
    def provided_ports():
        return [input_port("in"), output_port("out")]

    def tick(self):
        self.set_output("out", self.get_input("in"))
        return S


class Double(SyncActionNode):
    @staticmethod
    def provided_ports():
        return [input_port("in_port", type=int), output_port("out_port", type=int)]

    def tick(self):
        if not self.set_output("out_port", self.get_input("in_port") * 2):
            raise PortError("out_port not connected", self.full_path)
        return S


class Say(SyncActionNode):
    log: list = []

    @staticmethod
    def provided_ports():
        return [input_port("message", type=str)]

    def tick(self):
        Say.log.append(self.get_input("message"))
        return S


class Ports(SyncActionNode):
    @staticmethod
    def provided_ports():
        return [input_port("in_port_A", 42, "with default"), input_port("in_port_B", type=int),
                input_port("logger", "my_default_logger")]

    def tick(self):
        assert self.get_input("in_port_A") == 42
        assert self.get_input("in_port_B") == 66
        assert self.get_input("logger") == "my_default_logger"
        return S


def factory():
    f = BehaviorTreeFactory()
    for name, cls in [("Copy", Copy), ("Double", Double), ("Say", Say), ("Ports", Ports)]:
        f.register_node_type(name, cls)
    f.register_simple_condition("Assert", lambda n: n.get_input("condition"),
                                ports=[input_port("condition", type=bool)])
    Say.log = []
    return f


def doc(*trees, main="Main", fmt=' BTCPP_format="4"'):
    body = "".join(f'<BehaviorTree ID="{i}">{b}</BehaviorTree>' for i, b in trees)
    return f'<root{fmt} main_tree_to_execute="{main}">{body}</root>'


def test_B8_1_sibling_subtrees_get_one_instance_each():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><Script code="myParam:=\'hello\'"/>'
                 '<SubTree ID="mySubtree" name="s1" param="{myParam}"/>'
                 '<Script code="myParam:=\'world\'"/>'
                 '<SubTree ID="mySubtree" name="s2" param="{myParam}"/></Sequence>'),
        ("mySubtree", '<Say message="{param}"/>')))
    assert tree.tick_once() is S
    assert len(tree.subtrees) == 3
    assert Say.log == ["hello", "world"]


def test_B8_2_good_remapping():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<SubTree ID="CopySubtree" in_arg="{thoughts}" out_arg="{greetings}"/>'),
        ("CopySubtree", '<Copy in="{in_arg}" out="{out_arg}"/>')))
    tree.root_blackboard().set("thoughts", "hi")
    assert tree.tick_once() is S
    assert tree.root_blackboard().get("greetings") == "hi"


def test_B8_3_bad_remapping_fails_at_tick():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<SubTree ID="CopySubtree" out_arg="{greetings}"/>'),
        ("CopySubtree", '<Copy in="{in_arg}" out="{out_arg}"/>')))
    tree.root_blackboard().set("thoughts", "hi")
    with pytest.raises(PortError, match="in_arg"):
        tree.tick_once()
    tree2 = f.create_tree_from_text(doc(
        ("Main", '<SubTree ID="CopySubtree" in_arg="{thoughts}"/>'),
        ("CopySubtree", '<Copy in="{in_arg}" out="{out_arg}"/>')))
    tree2.root_blackboard().set("thoughts", "hi")
    assert tree2.tick_once() is S
    assert not tree2.root_blackboard().contains("out_arg")  # isolated


def test_B8_4_B8_5_literals_and_autoremap():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><Script code="myParam:=\'Hello\'"/>'
                 '<SubTree ID="S" name="a" param="{myParam}"/>'
                 '<SubTree ID="S" name="b" param="World"/>'
                 '<SubTree ID="S" name="c" _autoremap="1"/>'
                 '<SubTree ID="T" _autoremap="1" param1="{myParam}" param2="Straight Talking"/>'
                 '</Sequence>'),
        ("S", '<Say message="{param}"/>'),
        ("T", '<Sequence><Say message="{param1}"/><Say message="{param2}"/>'
              '<Say message="{myParam}"/></Sequence>')))
    tree.root_blackboard().set("param", "from root")
    assert tree.tick_once() is S
    assert Say.log == ["Hello", "World", "from root", "Hello", "Straight Talking", "Hello"]


def test_B8_6_entries_set_before_creation_are_visible():
    f = factory()
    bb = Blackboard()
    bb.set("ros_node", "node-handle")
    tree = f.create_tree_from_text(doc(
        ("Main", '<SubTree ID="A" _autoremap="true"/>'),
        ("A", '<SubTree ID="B" _autoremap="true"/>'),
        ("B", '<Sequence><Say message="{ros_node}"/><Script code="reply:=\'done\'"/></Sequence>')),
        blackboard=bb)
    assert tree.root_blackboard() is bb
    assert tree.tick_once() is S
    assert Say.log == ["node-handle"] and bb.get("reply") == "done"


def test_B8_7_script_remap():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><Script code="value:=0"/><SubTree ID="S" value="{value}"/>'
                 '</Sequence>'),
        ("S", '<Script code="value:=1"/>')))
    assert tree.tick_once() is S
    assert tree.root_blackboard().get("value") == 1
    assert tree.subtrees[1].blackboard.get("value") == 1


def test_B8_9_explicit_remap_through_three_levels():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<SubTree ID="A" ros_node="{ros_node}"/>'),
        ("A", '<SubTree ID="B" ros_node="{ros_node}"/>'),
        ("B", '<Say message="{ros_node}"/>')))
    tree.root_blackboard().set("ros_node", "x")
    assert tree.tick_once() is S and Say.log == ["x"]


def test_B8_11_set_blackboard_in_subtree():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><SubTree ID="S" test="{test}"/><Assert condition="{test}"/>'
                 '</Sequence>'),
        ("S", '<SetBlackboard output_key="test" value="true"/>')))
    assert tree.tick_once() is S


def test_B8_12_subtree_models():
    f = factory()
    f.register_simple_action("Compute", lambda n: n.set_output("out_result", n.get_input(
        "in_value") + 27) and S, ports=[input_port("in_value", type=int),
                                        output_port("out_result")])
    tree = f.create_tree_from_text(
        '<root BTCPP_format="4" main_tree_to_execute="Main">'
        '<BehaviorTree ID="Main"><SubTree ID="MySub" in_name="{n}" out_state="{s}"/>'
        '</BehaviorTree>'
        '<BehaviorTree ID="MySub"><Compute in_value="{in_value}" out_result="{out_result}"/>'
        '</BehaviorTree>'
        '<TreeNodesModel><SubTree ID="MySub">'
        '<input_port name="in_value" default="42"/><input_port name="in_name"/>'
        '<output_port name="out_result" default="{output}"/><output_port name="out_state"/>'
        '</SubTree></TreeNodesModel></root>')
    assert tree.tick_once() is S
    assert tree.root_blackboard().get("output") == 69


def test_B8_13_remapping_issue_696():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<SubTree ID="Subtree2" msg2="bar"/>'),
        ("Subtree2", '<Sequence><SubTree ID="Subtree1" name="one" msg1="foo1" _autoremap="true"/>'
                     '<SubTree ID="Subtree1" name="two" msg1="foo2" _autoremap="true"/>'
                     '</Sequence>'),
        ("Subtree1", '<Sequence><Say message="{msg1}"/><Say message="{msg2}"/></Sequence>')))
    assert tree.tick_once() is S
    assert Say.log == ["foo1", "bar", "foo2", "bar"]


def test_B8_14_private_keys_are_not_autoremapped():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><SubTree ID="S" _autoremap="true"/><Say message="{public_value}"/>'
                 '<Say message="{_private_value}"/></Sequence>'),
        ("S", '<Sequence><Script code="public_value:=\'hello\'"/>'
              '<Script code="_private_value:=\'secret\'"/></Sequence>')))
    with pytest.raises(PortError, match="_private_value"):
        tree.tick_once()
    assert Say.log == ["hello"]


def test_B8_17_substring_ids_are_not_recursive():
    f = factory()
    tree = f.create_tree_from_text(doc(("Tree", '<SubTree ID="TreeABC"/>'),
                                       ("TreeABC", "<AlwaysSuccess/>"), main="Tree"))
    assert tree.tick_once() is S


def test_B8_19_unique_paths():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><SubTree ID="W" name="w1"/><SubTree ID="W" name="w2"/>'
                 '<SubTree ID="W"/></Sequence>'), ("W", "<AlwaysSuccess/>")))
    assert tree.tick_once() is S
    assert len(tree.subtrees) == 4
    paths = [n.full_path for n in tree.nodes]
    assert len(set(paths)) == len(paths)
    assert "w1/AlwaysSuccess::3" in paths and "W::6/AlwaysSuccess::7" in paths


def test_B8_20_literal_numeric_ports_keep_type():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><Script code="from_parent:=100"/><SubTree ID="S" int_val="42" '
                 'dbl_val="3.14" str_val="hello" remapped_val="{from_parent}"/></Sequence>'),
        ("S", '<Sequence><ScriptCondition code="int_val+1==43"/>'
              '<ScriptCondition code="dbl_val&gt;3.0"/>'
              '<ScriptCondition code="remapped_val+1==101"/></Sequence>')))
    assert tree.tick_once() is S
    sub_bb = tree.subtrees[1].blackboard
    assert sub_bb.get("int_val") == 42 and isinstance(sub_bb.get("int_val"), int)
    assert sub_bb.get("str_val") == "hello"


def test_B9_1_to_3_remapping_and_chain():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main",
        '<Sequence><Double in_port="11" out_port="{x}"/><Double in_port="{x}" out_port="{x}"/>'
        '<Double in_port="{x}" out_port="{y}"/></Sequence>')))
    assert tree.tick_once() is S
    assert tree.root_blackboard().get("x") == 44 and tree.root_blackboard().get("y") == 88
    tree = f.create_tree_from_text(doc(("Main", '<Double in_port="11" out_port="{=}"/>')))
    assert tree.tick_once() is S and tree.root_blackboard().get("out_port") == 22


def test_B9_2_string_blackboard_values_convert_to_port_type():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main", '<Double in_port="{v}" out_port="{w}"/>')))
    tree.root_blackboard().set("v", "21")
    assert tree.tick_once() is S and tree.root_blackboard().get("w") == 42


def test_B9_5_set_blackboard_and_padded_pointer():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><SetBlackboard value="42" output_key="value"/>'
                 '<SubTree ID="S" value="{value}  "/></Sequence>'),
        ("S", '<Double in_port="{value}" out_port="{value}"/>')))
    assert tree.tick_once() is S
    assert tree.root_blackboard().get("value") == 84


def test_B9_6_set_blackboard_copies_typed_value():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main",
        '<SetBlackboard value="{first_point}" output_key="other_point"/>')))
    tree.root_blackboard().set("first_point", (1.0, 2.0))
    assert tree.tick_once() is S
    assert tree.root_blackboard().get("other_point") == (1.0, 2.0)


def test_B9_7_null_output_remapping_throws_at_tick():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main", '<Double in_port="1" out_port=""/>')))
    with pytest.raises(PortError, match="not a blackboard pointer"):
        tree.tick_once()


def test_B9_8_root_blackboard_pointers():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><Script code="@var1:=1"/><SubTree ID="A"/></Sequence>'),
        ("A", '<Sequence><Script code="@var2:=2"/><SubTree ID="B"/></Sequence>'),
        ("B", '<Sequence><Script code="@var3:=3"/><Double in_port="2" out_port="{@var4}"/>'
              '<Copy in="{@var4}" out="{@var5}"/></Sequence>')))
    assert tree.tick_once() is S
    bb = tree.root_blackboard()
    assert [bb.get(f"var{i}") for i in range(1, 6)] == [1, 2, 3, 4, 4]


def test_B9_9_B9_15_default_ports():
    f = factory()
    assert f.create_tree_from_text(doc(("Main", '<Ports in_port_B="66"/>'))).tick_once() is S


def test_B9_10_missing_port_throws_at_tick():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main", "<Ports/>")))
    with pytest.raises(PortError, match="in_port_B"):
        tree.tick_once()


def test_B9_12_description_attributes_accepted():
    f = factory()
    tree = f.create_tree_from_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Main" _description="tree">'
        '<AlwaysSuccess _description="leaf" _uid="9"/></BehaviorTree></root>')
    assert tree.tick_once() is S


def test_B9_13_pointer_defaults():
    f = factory()
    f.register_simple_action("P", lambda n: n.set_output("out", n.get_input("a") +
                                                         n.get_input("b")) and S,
                             ports=[input_port("a", "{point}"), input_port("b", "{=}"),
                                    output_port("out", "{=}")])
    tree = f.create_tree_from_text(doc(("Main", "<P/>")))
    tree.root_blackboard().set("point", 1)
    tree.root_blackboard().set("b", 2)
    assert tree.tick_once() is S and tree.root_blackboard().get("out") == 3


def test_v3_subtree_remapping_without_braces_and_shared_blackboard():
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><SubTree ID="Iso" inner="outer"/><SubTree ID="Shared" '
                 '__shared_blackboard="true"/></Sequence>'),
        ("Iso", '<Copy in="{inner}" out="{inner_out}"/>'),
        ("Shared", '<Copy in="{outer}" out="{shared_out}"/>'), fmt=""))
    bb = tree.root_blackboard()
    bb.set("outer", "v")
    assert tree.tick_once() is S
    assert bb.get("shared_out") == "v"
    assert not bb.contains("inner_out")
    assert tree.subtrees[1].blackboard.get("inner_out") == "v"


def test_blackboard_sequence_ids_and_unset():
    bb = Blackboard()
    child = Blackboard(bb, autoremap=True)
    child.set("a", 1)
    child.set("a", 2)
    assert bb.get_entry("a").sequence_id == 2
    child.set("_p", 1)
    assert "_p" not in bb and "_p" in child
    assert child.unset("a") and "a" not in bb
    with pytest.raises(KeyError):
        bb.get("a")


def test_unset_blackboard_node():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main", '<Sequence><SetBlackboard value="1" '
                                                'output_key="k"/><UnsetBlackboard key="k"/>'
                                                '</Sequence>')))
    assert tree.tick_once() is S and "k" not in tree.root_blackboard()


def test_B8_1_plain_assignment_to_an_entry_a_port_created():
    """BT.CPP's own form of B8.1: `myParam='hello'` (plain `=`) works because remapping a port
    to {myParam} created the entry, empty, when the tree was built."""
    f = factory()
    tree = f.create_tree_from_text(doc(
        ("Main", '<Sequence><Script code="myParam=\'hello\'"/>'
                 '<SubTree ID="mySubtree" name="s1" param="{myParam}"/>'
                 '<Script code="myParam=\'world\'"/>'
                 '<SubTree ID="mySubtree" name="s2" param="{myParam}"/></Sequence>'),
        ("mySubtree", '<Say message="{param}"/>')))
    assert tree.tick_once() is S
    assert Say.log == ["hello", "world"]


def test_B9_7b_set_output_unconnected_unknown_and_spaced_pointer():
    f = factory()
    tree = f.create_tree_from_text(doc(("Main", '<Double in_port="1"/>')))
    with pytest.raises(PortError, match="out_port not connected"):  # set_output gave False
        tree.tick_once()
    node = tree.nodes[-1]
    with pytest.raises(PortError, match="no such port"):
        node.set_output("nope", 1)
    tree = f.create_tree_from_text(doc(("Main", '<Double in_port="4" out_port=" { y } "/>')))
    assert tree.tick_once() is S and tree.root_blackboard().get("y") == 8
    tree.root_blackboard().set("y", 0)  # the key written once resolved is written again
    assert tree.tick_once() is S and tree.root_blackboard().get("y") == 8
