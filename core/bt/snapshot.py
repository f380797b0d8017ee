"""JSON snapshot of a tree: structure, statuses, statistics and blackboards.

Schema ``navlab.bt.snapshot/1`` (all keys always present unless marked optional)::

    {
      "schema": "navlab.bt.snapshot/1",
      "tree_id": str,                # main tree ID
      "format_version": 3 | 4,       # BTCPP_format of the main tree's file
      "stamp_ns": int,               # simulated clock when taken
      "tick_count": int,             # root ticks so far
      "root_status": str,            # last result of the root tick (IDLE before the first)
      "root_uid": int,
      "nodes": [                     # depth-first order, parents before children
        {"uid": int, "name": str, "registration_id": str,
         "kind": "Action" | "Condition" | "Control" | "Decorator" | "SubTree",
         "path": str,                # unique full path ("name" or "name::uid", "sub/...")
         "parent": int | null, "children": [int, ...],
         "status": "IDLE" | "RUNNING" | "SUCCESS" | "FAILURE",
         "last_result": "SUCCESS" | "FAILURE" | null,   # needs a TreeStatistics, else null
         "tick_count": int, "tick_time_ns": int,        # tick_time_ns: profiling only
         "ports": {port: xml_text},  # inputs and outputs as written (or defaulted)
         "source": {"file": str, "line": int}}
      ],
      "blackboards": [               # main tree first, then one per SubTree instance
        {"tree_id": str, "path": str, "autoremap": bool, "remappings": {inner: outer},
         "entries": {key: {"value": json, "type": str, "sequence_id": int}}}
      ]
    }

Values that are not JSON-native are turned into dicts (dataclasses), lists, or ``repr``
strings.
"""

from __future__ import annotations

import dataclasses
import math
from enum import Enum
from typing import Any

SCHEMA = "navlab.bt.snapshot/1"


def to_json_value(v: Any, depth: int = 0) -> Any:
    """A JSON-compatible rendering of a blackboard value."""
    if v is None or isinstance(v, (bool, int, str)):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else repr(v)
    if isinstance(v, Enum):
        return v.name
    if depth > 6 or getattr(v, "snapshot_as_repr", False):  # handles, contexts: their repr
        return repr(v)
        return repr(v)
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: to_json_value(getattr(v, f.name), depth + 1)
                for f in dataclasses.fields(v)}
    if isinstance(v, dict):
        return {str(k): to_json_value(x, depth + 1) for k, x in v.items()}
    if isinstance(v, (list, tuple, set, frozenset)) or type(v).__name__ == "deque":
        items = list(v)
        if len(items) > 200:
            items = items[:200]
        return [to_json_value(x, depth + 1) for x in items]
    if hasattr(v, "tolist"):
        return to_json_value(v.tolist(), depth + 1)
    return repr(v)


def tree_snapshot(tree, statistics=None, include_blackboard: bool = True) -> dict:
    """Build the snapshot dict of ``tree`` (see the module docstring for the schema)."""
    nodes = []
    for n in tree.nodes:
        last = None
        if statistics is not None and n.uid in statistics.stats:
            lr = statistics.stats[n.uid].last_result
            last = lr.name if lr.is_completed() else None
        cfg = n.config
        ports = dict(cfg.input_ports)
        ports.update(cfg.output_ports)
        nodes.append({
            "uid": n.uid, "name": n.name, "registration_id": n.registration_id,
            "kind": str(cfg.kind), "path": n.full_path,
            "parent": n.parent.uid if n.parent is not None else None,
            "children": [c.uid for c in n.children], "status": n.status.name,
            "last_result": last, "tick_count": n.tick_count, "tick_time_ns": n.tick_time_ns,
            "ports": ports, "source": {"file": cfg.source_file, "line": cfg.source_line}})
    bbs = []
    if include_blackboard:
        seen = set()
        for st in tree.subtrees:
            bb = st.blackboard
            if id(bb) in seen:
                continue
            seen.add(id(bb))
            bbs.append({"tree_id": st.tree_id, "path": st.path, "autoremap": bb.autoremap,
                        "remappings": bb.remappings,
                        "entries": {k: {"value": to_json_value(e.value),
                                        "type": type(e.value).__name__,
                                        "sequence_id": e.sequence_id}
                                    for k, e in bb.items()}})
    return {"schema": SCHEMA, "tree_id": tree.tree_id, "format_version": tree.context.version,
            "stamp_ns": tree.clock(), "tick_count": tree.tick_count,
            "root_status": tree.last_status.name, "root_uid": tree.root_node.uid,
            "nodes": nodes, "blackboards": bbs}
