"""Nav2's BehaviorTreeEngine (nav2_behavior_tree/behavior_tree_engine.cpp): the factory the
navigators build their trees with, the libraries of ``plugin_lib_names`` registered on it."""

from __future__ import annotations

from typing import Callable

from core.bt import BehaviorTreeFactory
from core.nav.behavior_tree.plugin_libraries import load_plugin_libraries
from core.nav.behavior_tree.teaching import RobotInterface, register_teaching_nodes


def make_factory(clock: Callable[[], int], robot: RobotInterface | None = None,
                 nav2_distro: str = "main", plugin_lib_names: list[str] | tuple = (),
                 where: str = "", warnings: list[str] | None = None) -> BehaviorTreeFactory:
    """A factory with the BT.CPP built-ins, Nav2's node libraries (the built-in ones and
    ``plugin_lib_names``, whose ``file:line`` is ``where``) and, with a ``robot``, navlab's
    teaching leaves. Raises core.plugins.PluginError for an unknown library."""
    factory = BehaviorTreeFactory(clock=clock)
    loaded = load_plugin_libraries(factory, plugin_lib_names, where, nav2_distro)
    if warnings is not None:
        warnings.extend(loaded.warnings)
    if robot is not None:
        register_teaching_nodes(factory, robot)
    return factory

