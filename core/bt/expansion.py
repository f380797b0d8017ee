"""The size of a tree after SubTree expansion, counted from the parsed XML before building.

Two SubTree calls per level double a tree each level: 30 levels in 2 KB of XML would make a
billion nodes. :class:`TreeShapes` counts nodes and depth per ``<BehaviorTree>`` ID once
(memoised), so the count costs time linear in the XML however large the expansion, and the
factory refuses a tree over :data:`~core.bt.limits.MAX_TREE_NODES` or
:data:`~core.bt.limits.MAX_TREE_DEPTH` before building a node. Nothing here recurses in
Python: a chain of thousands of SubTrees is counted as easily as a short one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from core.bt.xml_doc import DocumentSet, TreeDef

SUBTREE_TAGS = ("SubTree", "SubTreePlus")


@dataclass
class _Local:
    """What one tree's own XML holds: its elements, its depth and the SubTrees it calls."""

    nodes: int
    depth: int
    calls: list[tuple[str, int]] = field(default_factory=list)  # (subtree ID, depth of call)


def _local_shape(td: TreeDef) -> _Local:
    kids = [c for c in td.element if isinstance(c.tag, str)]
    if not kids:
        return _Local(0, 0)
    local = _Local(0, 0)
    stack = [(kids[0], 1)]
    while stack:
        el, depth = stack.pop()
        local.nodes += 1
        local.depth = max(local.depth, depth)
        if el.tag in SUBTREE_TAGS:
            sub_id = el.get("ID")
            if sub_id:
                local.calls.append((sub_id, depth))
            continue  # a SubTree's own children are an error the builder reports
        stack.extend((c, depth + 1) for c in el if isinstance(c.tag, str))
    return local


class TreeShapes:
    """Nodes and depth of the trees of a DocumentSet after SubTree expansion, each tree's
    XML read once however often it is called."""

    def __init__(self, docs: DocumentSet):
        self.docs = docs
        self._locals: dict[str, _Local] = {}
        self._done: dict[str, tuple[int, int]] = {}

    def _local(self, tid: str) -> _Local:
        local = self._locals.get(tid)
        if local is None:
            local = self._locals[tid] = _local_shape(self.docs.trees[tid])
        return local

    def shape(self, tree_id: str) -> tuple[int, int]:
        """(nodes, depth) of ``tree_id`` expanded. Unknown and recursive SubTree calls count
        as their SubTree node only (the builder reports them)."""
        done, trees = self._done, self.docs.trees
        on_stack: set[str] = set()
        stack: list[tuple[str, bool]] = [(tree_id, False)]
        while stack:  # a post-order walk of the call graph, without recursion
            tid, expanded = stack.pop()
            if tid in done or (not expanded and tid in on_stack):
                continue
            local = self._local(tid)
            if not expanded:
                on_stack.add(tid)
                stack.append((tid, True))
                stack.extend((c, False) for c, _ in local.calls
                             if c in trees and c not in done and c not in on_stack)
                continue
            nodes, depth = local.nodes, local.depth
            for callee, at in local.calls:
                sub = done.get(callee)
                if sub is not None:
                    nodes += sub[0]
                    depth = max(depth, at + sub[1])
            done[tid] = (nodes, depth)
            on_stack.discard(tid)
        return done[tree_id]

    def reachable(self, tree_id: str) -> set[str]:
        """``tree_id`` and every tree it calls, directly or not."""
        seen, todo = {tree_id}, [tree_id]
        while todo:
            for callee, _ in self._local(todo.pop()).calls:
                if callee in self.docs.trees and callee not in seen:
                    seen.add(callee)
                    todo.append(callee)
        return seen


def tree_shape(docs: DocumentSet, tree_id: str) -> tuple[int, int]:
    """(nodes, depth) of tree ``tree_id`` once every SubTree is expanded."""
    return TreeShapes(docs).shape(tree_id)


def big_number(n: int) -> str:
    """``n`` in digits, or as a power of ten when it has more than 15 of them."""
    text = str(n)
    return text if len(text) <= 15 else f"about 10^{len(text) - 1}"
