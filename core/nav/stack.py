"""The Nav2 servers of one session, built from a Nav2 parameter file (nav2_params.yaml).

global_costmap + planner_server, local_costmap + controller_server, behavior_server, and the
bt_navigator on top. Each node reads its own section (``planner_server: ros__parameters: …``,
``local_costmap: local_costmap: ros__parameters: …``), so a user's Nav2 file loads unmodified;
nodes missing from the file run on Nav2's defaults.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.component import Component
from core.io.params import load_params, parameters_for
from core.nav.behavior_server import BehaviorServer
from core.nav.controller_server import ControllerServer
from core.nav.costmap_2d_ros import Costmap2DROS
from core.nav.planner_server import PlannerServer
from core.nav.smoother_server import SmootherServer
from core.tf import Buffer
from core.topics import TopicBus


class Nav2Stack:
    """Costmaps and servers; ``components()`` lists what the session loop must schedule."""

    def __init__(self, params_file: str | Path, topics: TopicBus, tf: Buffer,
                 footprint: np.ndarray) -> None:
        self.params_file = Path(params_file)
        file_warnings: list[str] = []  # duplicate keys, file:line
        self.sets = load_params(self.params_file, file_warnings)
        self.topics, self.tf = topics, tf

        def section(node: str) -> dict:
            return parameters_for(self.sets, node).nested()

        where = str(self.params_file)
        self.global_costmap = Costmap2DROS("global_costmap", section("/global_costmap/global_costmap"),
                                           topics, tf, footprint, f"{where}: global_costmap")
        self.local_costmap = Costmap2DROS("local_costmap", section("/local_costmap/local_costmap"),
                                          topics, tf, footprint, f"{where}: local_costmap")
        self.planner_server = PlannerServer(section("/planner_server"), self.global_costmap, topics,
                                            f"{where}: planner_server")
        self.controller_server = ControllerServer(section("/controller_server"), self.local_costmap,
                                                  topics, tf, f"{where}: controller_server")
        self.smoother_server = SmootherServer(section("/smoother_server"), self.global_costmap,
                                              f"{where}: smoother_server")
        self.behavior_server = BehaviorServer(section("/behavior_server"), self.local_costmap, topics,
                                              tf, f"{where}: behavior_server")
        self.bt_navigator_params = section("/bt_navigator")
        self.warnings = (file_warnings + self.controller_server.warnings
                         + self.behavior_server.warnings)

    def components(self) -> list[Component]:
        return [self.global_costmap, self.local_costmap, *self.planner_server.components(),
                self.smoother_server, self.controller_server, *self.behavior_server.components()]

    def clear_all_costmaps(self) -> None:
        self.global_costmap.clear_entirely()
        self.local_costmap.clear_entirely()
