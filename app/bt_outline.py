"""Snapshots of a large behavior tree, bounded to its outline.

A tree of 100 000 nodes takes about a second to snapshot in full, and the BT tab rebuilds
its diagram a few times a second. :class:`TreeOutline` picks the nodes the diagram will draw
once (a tree's structure never changes after it is built) and snapshots only those, with
the blackboards of its first few subtrees: the cost of a refresh no longer grows with the
tree."""

from __future__ import annotations

from typing import Any

from core.bt.snapshot import tree_snapshot

from app import bt_diagram as markup

MAX_SNAPSHOT_BLACKBOARDS = 20  # subtrees whose blackboards a large tree's snapshot carries


class _TreeView:
    """A tree seen through some of its nodes and subtrees (what ``tree_snapshot`` reads)."""

    def __init__(self, tree: Any, nodes: list, subtrees: list) -> None:
        self._tree, self.nodes, self.subtrees = tree, nodes, subtrees

    def __getattr__(self, name: str) -> Any:
        return getattr(self._tree, name)


class TreeOutline:
    """The outline of ``tree`` (at most ``limit`` nodes nearest the root) and its snapshot."""

    def __init__(self, tree: Any, limit: int = markup.MAX_DIAGRAM_NODES) -> None:
        children = {n.uid: [c.uid for c in n.children] for n in tree.nodes}
        self.kept, self.hidden = markup.outline_cut(tree.root_node.uid, children, limit)
        by_uid = {n.uid: n for n in tree.nodes}
        self.total = len(tree.nodes)
        self._view = _TreeView(tree, [by_uid[uid] for uid in self.kept],
                               list(tree.subtrees[:MAX_SNAPSHOT_BLACKBOARDS]))

    @staticmethod
    def needed(tree: Any, limit: int = markup.MAX_DIAGRAM_NODES) -> bool:
        """True when ``tree`` has more nodes than the diagram draws."""
        return len(tree.nodes) > limit

    def snapshot(self, statistics: Any = None) -> dict:
        """The snapshot schema (navlab.bt.snapshot/1) over the outline's nodes only; each
        node lists only the children the outline keeps."""
        snap = tree_snapshot(self._view, statistics=statistics)
        snap["nodes"] = [dict(n, children=self.kept[n["uid"]]) for n in snap["nodes"]]
        return snap

    def diagram(self, snapshot: dict, layout: str) -> str:
        """The outline's diagram, with its note and hidden-node counts."""
        return markup.diagram_svg(snapshot, layout, hidden=self.hidden, total=self.total)
