"""Nav2's behavior-tree node library (nav2_behavior_tree), on the core.bt engine.

Laid out as Nav2 keeps it: ``plugins/control`` (PipelineSequence, RecoveryNode, RoundRobin),
``plugins/decorator`` (RateController, GoalUpdatedController, SingleTrigger,
DistanceController, SpeedController, GoalUpdater, PathLongerOnApproach), ``plugins/condition``
and ``plugins/action`` (BtActionNode clients of the Nav2 servers, service calls, goal, path and
selector utilities); ``bt_utils`` and ``conversions`` are Nav2's ``bt_utils.hpp``; the nodes
reach TF, topics and servers through the :class:`NavContext` the bt_navigator seeds on the
blackboard under ``node``. ``teaching`` holds navlab's own teaching leaves.

The bt_navigator registers the nodes by Nav2 library name, as its ``plugin_lib_names`` does
(:func:`load_plugin_libraries`, used by ``behavior_tree_engine.make_factory``);
:func:`register_nav2_nodes` registers every built-in library at once and
:func:`register_libraries` a chosen few (tests, tools).
"""

from core.nav.behavior_tree.nav_context import NavContext, nav_context
from core.nav.behavior_tree.plugin_libraries import (BT_NODE_LIBRARIES, BUILTIN_PLUGIN_LIBS,
                                                     LoadedLibraries, load_plugin_libraries,
                                                     register_libraries, register_nav2_nodes)

__all__ = ["BT_NODE_LIBRARIES", "BUILTIN_PLUGIN_LIBS", "LoadedLibraries", "NavContext",
           "load_plugin_libraries", "nav_context", "register_libraries", "register_nav2_nodes"]
