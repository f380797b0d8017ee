"""The tick budget: which node to blame when one tick of a tree visits too many nodes.

Every ``execute_tick`` spends one visit of ``TreeContext.visits_left``; ``Tree`` refills it
at the start of each tick (``limits.tick_budget_for``) and the visit that would overrun it
raises :class:`~core.bt.errors.TickBudgetError` from here. A tick can only run long through a
node that loops inside one tick (Repeat, RetryUntilSuccessful, Nav2's RecoveryNode: they
define ``budget_explanation()``) or through nodes asking ``Tree.tick_once`` for immediate
re-ticks (the wake-up signal, v4). So the node blamed is the innermost looping ancestor of the
visit that overran, preferring one that loops forever, else the last node that emitted the
wake-up signal.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from core.bt.errors import TickBudgetError, shorten

if TYPE_CHECKING:
    from core.bt.node import TreeNode


def describe(node: "TreeNode") -> str:
    """``Repeat 'name' (line 12)``: the node's type, instance name and source line."""
    line = node.config.source_line
    where = f" (line {line})" if line else ""
    return f"{node.registration_id} '{shorten(node.name)}'{where}"


def _explanation(node: "TreeNode") -> str | None:
    explain = getattr(node, "budget_explanation", None)
    return explain() if explain is not None else None


def _looping_ancestors(node: "TreeNode") -> list[tuple["TreeNode", str, bool]]:
    """(node, explanation, loops forever) for ``node`` and its ancestors that loop inside a
    tick, innermost first."""
    out = []
    n: TreeNode | None = node
    while n is not None:
        text = _explanation(n)
        if text is not None:
            out.append((n, text, bool(getattr(n, "loops_forever", lambda: False)())))
        n = n.parent
    return out


def _blame(node: "TreeNode") -> tuple["TreeNode", str]:
    loops = _looping_ancestors(node)
    if loops:
        forever = [entry for entry in loops if entry[2]]
        culprit, text, _ = forever[0] if forever else loops[0]
        outer = [entry for entry in loops if entry[0] is not culprit]
        if outer and not forever:
            text += "".join(f", inside {describe(n)}: {t}" for n, t, _ in outer[:3])
        return culprit, text
    waker = node._ctx.waker
    if waker is not None:
        text = _explanation(waker)
        if text is None:
            text = ("emits the wake-up signal and returns RUNNING on every tick, so "
                    "Tree.tick_once re-ticks the tree at once without end")
        return waker, text
    return node, "the tree has more node visits in one tick than its budget allows"


def tick_budget_error(node: "TreeNode") -> TickBudgetError:
    """The error for the visit of ``node`` that overran the budget of its tree's tick."""
    tree = node._ctx.tree
    budget = tree.tick_budget if tree is not None else 0
    culprit, text = _blame(node)
    message = (f"{describe(culprit)}: {text}: {budget} node visits in one tick "
               f"(budget {budget})")
    return TickBudgetError(message, culprit.full_path, budget, budget)
