"""The Nav2 servers of one session, built from a Nav2 parameter file (nav2_params.yaml).

global_costmap + planner_server, local_costmap + controller_server, smoother_server and
behavior_server; the bt_navigator and its waypoint_follower (built by the session from
:meth:`Nav2Stack.block` ``("/bt_navigator")`` and ``("/waypoint_follower")``) sit on top.
Each node reads its own block (``planner_server: ros__parameters: …``,
``local_costmap: local_costmap: ros__parameters: …``, wildcards merged), so a user's Nav2 file
loads unmodified; nodes missing from the file run on Nav2's defaults. Each node declares its
parameters (``node.parameters``, a :class:`core.parameters.NodeParameters`); bad values are
refused with file:line, names a node does not declare are gathered in :attr:`Nav2Stack.warnings`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.component import Component
from core.io.params import ParameterSet, load_params, parameters_for
from core.nav.behavior_server import BehaviorServer
from core.nav.controller_server import ControllerServer
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.planner_server import PlannerServer
from core.nav.smoother_server import SmootherServer
from core.parameters import NodeParameters
from core.tf import Buffer
from core.topics import TopicBus


class Nav2Stack:
    """Costmaps and servers; ``components()`` lists what the session loop must schedule and
    ``parameter_nodes()`` the nodes' parameter interfaces."""

    def __init__(self, params_file: str | Path, topics: TopicBus, tf: Buffer,
                 footprint: np.ndarray) -> None:
        self.params_file = Path(params_file)
        self.file_warnings: list[str] = []  # duplicate keys, file:line
        self.sets = load_params(self.params_file, self.file_warnings)
        self.topics, self.tf = topics, tf
        self.global_costmap = Costmap2DROS("global_costmap", self.block("/global_costmap/global_costmap"),
                                           topics, tf, footprint)
        self.local_costmap = Costmap2DROS("local_costmap", self.block("/local_costmap/local_costmap"),
                                          topics, tf, footprint)
        self.planner_server = PlannerServer(self.block("/planner_server"), self.global_costmap, topics)
        self.controller_server = ControllerServer(self.block("/controller_server"), self.local_costmap,
                                                  topics, tf)
        self.smoother_server = SmootherServer(self.block("/smoother_server"), self.global_costmap)
        self.behavior_server = BehaviorServer(self.block("/behavior_server"), self.local_costmap,
                                              topics, tf)
        self.bt_navigator_block = self.block("/bt_navigator")
        self.bt_navigator_params = self.bt_navigator_block.nested()

    def block(self, node: str) -> ParameterSet:
        """What node ``node`` (``/planner_server``) receives from the file, wildcards merged."""
        return parameters_for(self.sets, node)

    def nodes(self) -> list:
        """The Nav2 nodes of this stack, in the order they are built."""
        return [self.global_costmap, self.local_costmap, self.planner_server, self.controller_server,
                self.smoother_server, self.behavior_server]

    def parameter_nodes(self) -> list[NodeParameters]:
        """Every node's parameter interface (``/planner_server``, ``/local_costmap/local_costmap``, ...)."""
        return [node.parameters for node in self.nodes()]

    @property
    def warnings(self) -> list[str]:
        """The file's warnings, then each node's (undeclared names, stand-ins, left-out plugins)."""
        return self.file_warnings + [w for node in self.nodes() for w in node.warnings]

    def components(self) -> list[Component]:
        return [self.global_costmap, self.local_costmap, *self.planner_server.components(),
                self.smoother_server, self.controller_server, *self.behavior_server.components()]

    def clear_all_costmaps(self) -> None:
        self.global_costmap.clear_entirely()
        self.local_costmap.clear_entirely()
