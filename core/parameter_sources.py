"""Where a session's nodes take their parameters from, in order, as a ROS 2 launch file's
``parameters=[nav2_params.yaml, more.yaml, {overrides}]`` gives them:

1. the scenario's ``nav2_params`` file (when it navigates),
2. its ``parameter_files``, in order,
3. its ``parameters`` (per-node overrides written in the scenario).

In each file a node's block is every matching entry, wildcards included (core.io.params); a
later source wins. A node built by the session itself (robot_state_publisher, the wheel
odometry), every Nav2 node (through :class:`ScenarioNav2Stack`) and the bt_navigator declare
their parameters from :meth:`ParameterSources.block_for`, all three merged, as ROS 2 gives a
node its parameter overrides: read-only parameters take them too, and a bad value is refused
with the file and line it came from before anything runs.

Names in a parameter file that a node does not declare are warnings (Nav2 ignores them); in
the scenario's ``parameters`` they are errors, as every other scenario field is strict.
"""

from __future__ import annotations

import difflib
from typing import Any

from core.io.params import ParameterSet, load_params, parameters_for
from core.nav.stack import Nav2Stack
from core.parameters import ParameterRegistry
from core.scenario import Scenario, ScenarioError, override_sets


class ParameterSources:
    """The parameter files and overrides of one scenario, read once."""

    def __init__(self, scenario: Scenario, warnings: list[str]) -> None:
        self.scenario = scenario
        self.nav2_file: dict[str, ParameterSet] = {}
        if scenario.navigation:  # the Nav2 stack reports this file's own warnings
            self.nav2_file = load_params(scenario.nav2_params, [])
        elif scenario.localization == "amcl":  # the file's amcl block, without the stack
            self.nav2_file = load_params(scenario.nav2_params, warnings)
        self.files: list[dict[str, ParameterSet]] = [load_params(path, warnings)
                                                     for path in scenario.parameter_files]
        self.overrides: dict[str, ParameterSet] = override_sets(scenario)

    def block_for(self, node: str) -> ParameterSet:
        """Everything node ``node`` (``/robot_state_publisher``) receives, later sources laid
        over earlier ones; ``where(name)`` names the file and line each value came from."""
        out = parameters_for(self.nav2_file, node)
        for block in self.later_blocks(node):
            out = out.merged(block)
        out.node = "/" + node.strip("/")
        return out

    def later_blocks(self, node: str) -> list[ParameterSet]:
        """The node's blocks after the nav2_params file: one per parameter file that
        mentions it, then the scenario's overrides."""
        fqn = "/" + node.strip("/")
        blocks = [parameters_for(sets, fqn) for sets in self.files]
        if fqn in self.overrides:
            blocks.append(self.overrides[fqn])
        return [b for b in blocks if len(b)]

    def check_overrides(self, registry: ParameterRegistry) -> None:
        """Every node and parameter the scenario's ``parameters`` name must exist. Raises
        ScenarioError naming the scenario file, line and the closest name."""
        scenario, nodes = self.scenario, registry.list_nodes()
        for written, values in scenario.parameters.items():
            fqn = "/" + written.strip().strip("/")
            if fqn not in nodes:
                raise ScenarioError(f"{scenario.where(f'parameters.{written}')}: no node '{fqn}' "
                                    f"in this session{_closest(fqn, nodes)}; nodes: "
                                    f"{', '.join(nodes)}")
            node = registry.node(fqn)
            for name in self.overrides[fqn].names():
                if not node.has_parameter(name):
                    raise ScenarioError(
                        f"{scenario.where(f'parameters.{written}.{name}')}: node '{fqn}' has no "
                        f"parameter '{name}'{_closest(name, node.list_parameters())}")


class ScenarioNav2Stack(Nav2Stack):
    """The Nav2 stack of a session: each node's block comes from every parameter source of
    the scenario (the nav2_params file, the later files, the overrides), not the file alone."""

    def __init__(self, sources: ParameterSources, topics: Any, tf: Any, footprint: Any) -> None:
        self.sources = sources
        super().__init__(sources.scenario.nav2_params, topics, tf, footprint)

    def block(self, node: str) -> ParameterSet:
        return self.sources.block_for(node)


def _closest(name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""

