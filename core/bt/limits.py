"""Documented bounds of the behavior-tree engine: what a tree file, a script or a tick may cost.

BehaviorTree.CPP has none of these: in C++ a runaway tree burns one core; here it would freeze
the workbench's one loop (issue 7 §2). Every bound is far above what Nav2's trees and navlab's
``trees/*.xml`` use (figures in the comments, measured when the bounds were set), and every
refusal names the bound it met, so a user who hits one knows what to change.
"""

from __future__ import annotations

# --- loading --------------------------------------------------------------------------------
#: Largest tree XML accepted, in characters (the text of one file or editor buffer). Nav2's
#: biggest default tree is 6 KB, its whole node model (nav2_tree_nodes.xml) 58 KB.
MAX_XML_CHARS = 2_000_000

#: A tree refused for many problems reports the first this many in full, then "and K more".
MAX_DIAGNOSTICS = 20

#: Characters of a source line shown in an error excerpt (a window around the column).
EXCERPT_WIDTH = 120

#: Longest message one diagnostic or tick-time error may carry; longer ones are cut with a
#: note of their length. Quoted user text (attribute values, scripts) is excerpted well before.
MAX_MESSAGE_CHARS = 1_000

#: Longest piece of user text (an attribute value, a name) quoted inside a message.
MAX_QUOTED_CHARS = 80

# --- building -------------------------------------------------------------------------------
#: Most nodes a tree may have after SubTree expansion; counted from the XML before building.
#: Nav2's default trees and navlab's trees/*.xml have at most 49 nodes.
MAX_TREE_NODES = 100_000

#: Deepest nesting of nodes after SubTree expansion (the root is at depth 1). Ticking and
#: halting recurse through Python frames (about 4 per level); 100 levels keep a tick far from
#: Python's recursion limit. Nav2's trees and navlab's are at most 9 levels deep.
MAX_TREE_DEPTH = 100

# --- scripts --------------------------------------------------------------------------------
#: Longest script (``Script code=``, ``_skipIf`` ...), in characters.
MAX_SCRIPT_CHARS = 10_000

#: Deepest nesting of a script expression (operators, parentheses, prefix operators). The
#: parser, compiler and evaluator recurse once or twice per level.
MAX_SCRIPT_DEPTH = 64

#: Longest string a script may build with ``+``, ``..`` or ``+=`` (a script doubling a
#: string on every tick would otherwise exhaust memory within a second of simulated time).
MAX_SCRIPT_STRING = 100_000

# --- ticking --------------------------------------------------------------------------------
#: Node visits (one ``execute_tick`` of one node) one tick of the tree may make, including the
#: immediate re-ticks of ``Tree.tick_once``. A tree larger than ``TICK_VISIT_BUDGET /
#: TICK_VISITS_PER_NODE`` nodes gets ``TICK_VISITS_PER_NODE`` visits per node instead.
#: Measured over whole navigations in the lab (free and with a blocked door, recoveries
#: running), Nav2's humble/jazzy/main trees and navlab's trees/*.xml use at most 36 visits
#: in one tick (main's navigate_to_pose_w_replanning_and_recovery.xml, blocked), 3 to 10 on
#: average.
TICK_VISIT_BUDGET = 10_000
TICK_VISITS_PER_NODE = 10


def tick_budget_for(n_nodes: int) -> int:
    """The node-visit budget of one tick of a tree with ``n_nodes`` nodes."""
    return max(TICK_VISIT_BUDGET, TICK_VISITS_PER_NODE * n_nodes)
