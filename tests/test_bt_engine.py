"""core.bt is BehaviorTree.CPP and nothing else: it imports nothing of navigation, simulation or
the session; and its ConditionNode may return RUNNING (bt_semantics.md §1.6: IfThenElse and
WhileDoElse pass a RUNNING condition on), while a SyncActionNode may not."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from core.bt import (BehaviorTreeFactory, BTRuntimeError, ConditionNode, NodeStatus,
                     SyncActionNode)

ROOT = Path(__file__).resolve().parents[1]
BT = ROOT / "core" / "bt"
#: What the engine may not reach: the navigation stack, the simulator, the session, estimation,
#: the GUI.
FORBIDDEN = ("core.nav", "core.sim", "core.session", "core.estimation", "core.scenario", "app")
S, F, R, I = NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.RUNNING, NodeStatus.IDLE


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in a file, relative imports resolved within core.bt."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                module = ".".join(["core", "bt"][:3 - node.level] + ([module] if module else []))
            out.append((node.lineno, module))
    return out


def test_core_bt_imports_nothing_of_nav_sim_or_the_session():
    files = sorted(BT.rglob("*.py"))
    assert len(files) >= 15  # the walk sees the engine's modules
    found = [f"{path.relative_to(ROOT)}:{line}: imports {module}"
             for path in files for line, module in imported_modules(path)
             if module == "app" or any(module == f or module.startswith(f + ".")
                                       for f in FORBIDDEN)]
    assert found == []


def test_the_import_walk_sees_a_forbidden_import(tmp_path):
    """The walk itself: an import of core.nav, plain, from-, nested in a function, is found."""
    probe = tmp_path / "probe.py"
    probe.write_text("import core.sim.world\nfrom core.nav import stack\n"
                     "def f():\n    from core.session import Session\n")
    assert [m for _, m in imported_modules(probe)] == ["core.sim.world", "core.nav",
                                                       "core.session"]


def test_importing_core_bt_loads_no_navigation_module():
    code = ("import sys, core.bt, core.bt.snapshot, core.bt.tree_nodes_model, core.bt.testing\n"
            "print(sorted(m for m in sys.modules if m.startswith(('core.nav', 'core.sim', "
            "'core.session', 'core.estimation'))))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


def test_a_new_factory_knows_only_bt_cpp_nodes():
    f = BehaviorTreeFactory()
    for nav2_id in ("PipelineSequence", "RecoveryNode", "RoundRobin", "RateController",
                    "GoalUpdated", "DriveFor"):
        assert not f.is_registered(nav2_id)
    assert f.is_registered("ReactiveSequence") and f.is_registered("Sleep")


# --- ConditionNode may return RUNNING ------------------------------------------------------------


class Scripted(ConditionNode):
    """A condition whose i-th tick returns the i-th letter of ``script`` (the last repeats)."""

    script = "R"

    def __init__(self, name, config):
        super().__init__(name, config)
        self.ticks = 0

    def tick(self):
        letter = self.script[min(self.ticks, len(self.script) - 1)]
        self.ticks += 1
        return {"S": S, "F": F, "R": R}[letter]


class Busy(SyncActionNode):
    def tick(self):
        return R


def build(body: str, script: str):
    f = BehaviorTreeFactory()
    cls = type("Cond", (Scripted,), {"script": script})
    f.register_node_type("Cond", cls)
    f.register_node_type("Busy", Busy)
    tree = f.create_tree_from_text(f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}'
                                   f'</BehaviorTree></root>')
    return tree


def test_if_then_else_passes_a_running_condition_on_then_takes_the_branch():
    """bt_semantics §1.6 IfThenElse: condition RUNNING → RUNNING; SUCCESS → branch 1."""
    tree = build('<IfThenElse><Cond name="c"/><AlwaysSuccess name="then"/>'
                 '<AlwaysFailure name="else"/></IfThenElse>', "RRS")
    root, cond = tree.root_node, tree.node("c")
    assert root.execute_tick() is R and cond.status is R
    assert root.execute_tick() is R
    assert tree.node("then").tick_count == 0
    assert root.execute_tick() is S  # third tick: the condition succeeds, branch 1 runs
    assert tree.node("then").tick_count == 1 and tree.node("else").tick_count == 0
    assert cond.ticks == 3


def test_while_do_else_passes_a_running_condition_on():
    """bt_semantics §1.6 WhileDoElse: the condition is re-ticked every tick; RUNNING → RUNNING."""
    tree = build('<WhileDoElse><Cond name="c"/><AlwaysSuccess name="do"/>'
                 '<AlwaysSuccess name="else"/></WhileDoElse>', "RF")
    root = tree.root_node
    assert root.execute_tick() is R
    assert tree.node("do").tick_count == 0 and tree.node("else").tick_count == 0
    assert root.execute_tick() is S
    assert tree.node("else").tick_count == 1


def test_a_running_condition_is_halted_to_idle():
    tree = build('<Sequence><Cond name="c"/><AlwaysSuccess/></Sequence>', "R")
    assert tree.tick_once() is R and tree.node("c").status is R
    tree.halt_tree()
    assert tree.node("c").status is I


def test_a_sync_action_still_may_not_return_running():
    tree = build('<Busy name="b"/>', "S")
    with pytest.raises(BTRuntimeError, match="a SyncActionNode must not return RUNNING"):
        tree.tick_once()
