"""The Nav2 nodes' parameters (core.nav.*): declared with descriptors, checked from files with
file:line, live sets in a running navigation (refusals change nothing; accepted values apply
on the next cycle, re-inflate, resize, re-rate), one plugin policy per kind, dump → load →
identical node, and what the nodes publish for RViz."""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.ndimage import distance_transform_edt

from core import paths
from core.io.params import load_params
from core.messages import (Header, OccupancyGrid, Path as NavPath, Point, PointStamped, PolygonStamped,
                           Pose, PoseStamped)
from core.nav.actions import ComputePathToPoseError, ComputePathToPoseGoal, GoalStatus, TaskResult
from core.nav.costmap_2d import COST_TRANSLATION_TABLE, LETHAL_OBSTACLE
from core.nav.footprint import p3dx_footprint
from core.nav.stack import Nav2Stack
from core.nav.waypoint_follower import WaypointFollower
from core.parameters import ParameterError, ParameterRegistry, ParameterType
from core.plugins import PluginError
from core.scenario import Scenario
from core.session import Session
from core.tf import Buffer
from core.topics import TopicBus

NAVLAB = paths.SCENARIOS / "params" / "nav2_params.yaml"
NAV2_FULL = Path(__file__).resolve().parents[2] / "shared/reference/ros_params/nav2_params__full__main.yaml"
NODES = ["/global_costmap/global_costmap", "/local_costmap/local_costmap", "/planner_server",
         "/controller_server", "/smoother_server", "/behavior_server", "/waypoint_follower"]
needs_full = pytest.mark.skipif(not NAV2_FULL.exists(), reason="shared reference parameters not present")


class Nodes(Nav2Stack):
    """The Nav2 servers of a file and its waypoint_follower (the session has the bt_navigator
    build that one)."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, TopicBus(), Buffer(), p3dx_footprint())
        self.waypoint_follower = WaypointFollower(None, self.block("/waypoint_follower"))

    def nodes(self) -> list:
        return super().nodes() + [self.waypoint_follower]


def stack(path: Path) -> Nodes:
    return Nodes(path)


def edited(tmp_path: Path, edit, source: Path = NAVLAB) -> Path:
    """navlab's parameter file with ``edit(doc)`` applied, written to a new file."""
    doc = yaml.safe_load(source.read_text())
    edit(doc)
    out = tmp_path / "nav2_params.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def line_of(path: Path, node: str, name: str) -> str:
    return f"{path}:{load_params(path)[node].lines[name]}"


def session(**overrides) -> Session:
    scenario = Scenario(people=False, encoder_noise="ideal")
    for key, value in overrides.items():
        setattr(scenario, key, value)
    s = Session(scenario)
    s.run(1.2)  # the costmaps have the map and a scan
    return s


def navigating(seconds: float = 4.0) -> Session:
    s = session()
    s.go_to_pose(4.6, 3.9, 0.0)  # the aisle between the table rows
    s.run(seconds)
    assert not s.is_task_complete()
    return s


def controller_cmds(s: Session) -> list:
    out: list = []
    s.topics.subscribe_with_info("/cmd_vel", lambda msg, info: out.append(msg)
                                 if info.publisher == "controller_server" else None)
    return out


# --- declared parameters ---------------------------------------------------------------------


@pytest.mark.parametrize("path", [NAVLAB, pytest.param(NAV2_FULL, marks=needs_full)],
                         ids=["navlab", "nav2_full"])
def test_every_parameter_of_every_nav2_node_has_a_descriptor(path):
    nav = stack(path)
    assert [n.node_name for n in nav.parameter_nodes()] == NODES
    for node in nav.parameter_nodes():
        names = node.list_parameters()
        assert names, node.node_name
        for name, d in zip(names, node.describe_parameters(names)):
            assert d.name == name and d.type is not ParameterType.PARAMETER_NOT_SET, (node.node_name, name)
            assert d.description.strip(), (node.node_name, name)
    controller = nav.controller_server.parameters
    assert controller.describe_parameter("FollowPath.desired_linear_vel").floating_point_range[0].to_value == 10.0
    assert controller.describe_parameter("controller_plugins").read_only
    assert controller.describe_parameter("controller_plugins").type is ParameterType.PARAMETER_STRING_ARRAY
    local = nav.local_costmap.parameters
    for name in ("inflation_layer.inflation_radius", "resolution", "footprint", "filters"):
        assert local.has_parameter(name), name
    assert any(n.endswith("_layer.scan.raytrace_max_range") for n in local.list_parameters())
    assert nav.planner_server.parameters.has_parameter("GridBased.tolerance")


def test_navlabs_own_file_declares_everything_it_sets():
    nav = stack(NAVLAB)
    assert nav.warnings == []
    assert nav.controller_server.parameters.get_parameter("FollowPath.max_angular_accel") == 1.7
    assert nav.global_costmap.parameters.get_parameter("inflation_layer.cost_scaling_factor") == 3.0


def test_set_get_describe_round_trip():
    nav = stack(NAVLAB)
    node = nav.controller_server.parameters
    result = node.set_parameters_atomically({"FollowPath.lookahead_dist": 0.8, "failure_tolerance": 1})
    assert result.successful, result.reason
    assert node.get_parameters(["FollowPath.lookahead_dist", "failure_tolerance"]) == [0.8, 1.0]
    assert nav.controller_server.controllers["FollowPath"].params.lookahead_dist == 0.8
    assert nav.controller_server.params.failure_tolerance == 1.0
    d = node.describe_parameter("FollowPath.lookahead_dist")
    assert d.type is ParameterType.PARAMETER_DOUBLE and "carrot" in d.description


def test_undeclared_names_are_warnings_with_file_line_and_the_closest_name(tmp_path):
    path = edited(tmp_path, lambda d: d["controller_server"]["ros__parameters"]["FollowPath"]
                  .update(desired_linear_velocity=0.4))
    warnings = stack(path).warnings
    assert warnings == [f"{line_of(path, '/controller_server', 'FollowPath.desired_linear_velocity')}: "
                        "node '/controller_server' has no parameter 'FollowPath.desired_linear_velocity' "
                        "(did you mean 'FollowPath.desired_linear_vel'?); ignored"]


# --- values from files ---------------------------------------------------------------------------


def _set(*keys):
    *head, last = keys[:-1]
    value = keys[-1]

    def edit(doc):
        node = doc
        for k in head:
            node = node.setdefault(k, {})
        node[last] = value
    return edit


LOCAL = ("local_costmap", "local_costmap", "ros__parameters")
GLOBAL = ("global_costmap", "global_costmap", "ros__parameters")
CONTROLLER = ("controller_server", "ros__parameters")

BAD_FILE_VALUES = [
    (GLOBAL, "resolution", 0.0, "/global_costmap/global_costmap",
     "Parameter {resolution} doesn't comply with floating point range. (expected 0.001 to 100.0, got 0.0)"),
    (CONTROLLER, "controller_frequency", -20.0, "/controller_server",
     "Parameter {controller_frequency} doesn't comply with floating point range. (expected 0.1 to 100.0, got -20.0)"),
    (LOCAL, "update_frequency", math.nan, "/local_costmap/local_costmap",
     "parameter {update_frequency}: expected a number, got nan"),
    (CONTROLLER, "controller_plugins", "FollowPath", "/controller_server",
     "Wrong parameter type, parameter {controller_plugins} is of type {string_array}, setting it to "
     "{string} is not allowed."),
]


@pytest.mark.parametrize("keys, name, value, node, reason", BAD_FILE_VALUES,
                         ids=["zero resolution", "negative rate", "NaN rate", "plugins as a string"])
def test_bad_file_values_are_refused_with_file_line_parameter_expected(tmp_path, keys, name, value, node, reason):
    path = edited(tmp_path, _set(*keys, name, value))
    with pytest.raises(ParameterError) as err:
        stack(path)
    assert str(err.value) == (f"{line_of(path, node, name)}: node '{node}': parameter '{name}' "
                              f"could not be set: {reason}")


NODE_CHECKS = [
    (CONTROLLER + ("FollowPath",), "min_lookahead_dist", 2.0, "/controller_server",
     "FollowPath.min_lookahead_dist", "2.0 exceeds 'max_lookahead_dist' (0.9)"),
    (CONTROLLER + ("FollowPath",), "desired_linear_vel", 1.5, "/controller_server",
     "FollowPath.desired_linear_vel", "expected 0 < v <= 1.2 (max_linear_vel, the robot limit), got 1.5"),
    (("behavior_server", "ros__parameters"), "min_rotational_vel", 2.0, "/behavior_server",
     "min_rotational_vel", "2.0 exceeds 'max_rotational_vel' (1.0)"),
    (LOCAL + ("obstacle_layer", "scan"), "data_type", "PointCloud2", "/local_costmap/local_costmap",
     "obstacle_layer.scan.data_type", "navlab supports 'LaserScan', got 'PointCloud2'"),
    (LOCAL, "resolution", 0.001, "/local_costmap/local_costmap", "resolution",
     "'width' 3 m x 'height' 3 m at 'resolution' 0.001 m is 3000 x 3000 = 9000000 cells; costmaps "
     "are limited to 4194304 cells (2048 x 2048)"),
    (LOCAL, "width", 100_000, "/local_costmap/local_costmap", "width",
     "'width' 100000 m x 'height' 3 m at 'resolution' 0.05 m is 2000000 x 60 = 120000000 cells"),
]


@pytest.mark.parametrize("keys, name, value, node, reported, reason", NODE_CHECKS,
                         ids=["lookahead min > max", "speed over the robot limit", "spin min > max",
                              "not a laser scan", "too fine", "too wide"])
def test_the_nodes_own_checks_refuse_file_values_too(tmp_path, keys, name, value, node, reported, reason):
    path = edited(tmp_path, _set(*keys, name, value))
    with pytest.raises(ParameterError) as err:
        stack(path)
    text = str(err.value)
    assert text.startswith(f"{line_of(path, node, reported)}: node '{node}': parameter '{reported}': "), text
    assert reason in text


def test_a_session_refuses_a_bad_file_before_it_starts(tmp_path):
    path = edited(tmp_path, _set(*CONTROLLER, "controller_plugins", "FollowPath"))
    with pytest.raises(ParameterError, match=re.escape(line_of(path, "/controller_server", "controller_plugins"))):
        Session(Scenario(people=False, nav2_params=path))


# --- one plugin policy for every kind -------------------------------------------------------------


def _plugin_at(node_keys: tuple, plugin_id: str, type_name: str, extra: dict | None = None):
    def edit(doc):
        node = doc
        for k in node_keys:
            node = node.setdefault(k, {})
        node.update(extra or {})
        node.setdefault(plugin_id, {})["plugin"] = type_name
    return edit


def _name(obj) -> str | None:
    return None if obj is None else type(obj).__name__


BEHAVIORS = ("behavior_server", "ros__parameters")
SMOOTHER = ("smoother_server", "ros__parameters")
WAYPOINTS = ("waypoint_follower", "ros__parameters")
# kind: (where in the file, plugin id, extra node values, what runs, provided, stand-in, left out, misspelt)
KINDS = {
    "costmap layer": (LOCAL, "obstacle_layer", None,
                      lambda n: _name(next((l for l in n.local_costmap.layered.layers if l.name == "obstacle_layer"), None)),
                      ("nav2_costmap_2d::ObstacleLayer", "ObstacleLayer"),
                      ("nav2_costmap_2d::VoxelLayer", "ObstacleLayer"), "nav2_costmap_2d::DenoiseLayer",
                      "nav2_costmap_2d::ObstacleLayr"),
    "planner": (("planner_server", "ros__parameters"), "GridBased", None,
                lambda n: _name(n.planner_server.planners.get("GridBased")),
                ("nav2_navfn_planner/NavfnPlanner", "NavfnPlanner"),
                ("nav2_smac_planner::SmacPlannerHybrid", "NavfnPlanner"), None, "nav2_navfn_planner::NavFnPlanner"),
    "controller": (CONTROLLER, "FollowPath", None, lambda n: _name(n.controller_server.controllers.get("FollowPath")),
                   ("nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController",
                    "RegulatedPurePursuitController"),
                   ("dwb_core::DWBLocalPlanner", "RegulatedPurePursuitController"), None, "dwb_core::DWBPlanner"),
    "smoother": (SMOOTHER, "simple_smoother", {"smoother_plugins": ["simple_smoother"]},
                 lambda n: _name(n.smoother_server.smoothers.get("simple_smoother")),
                 ("nav2_smoother::SimpleSmoother", "SimpleSmoother"),
                 ("nav2_constrained_smoother/ConstrainedSmoother", "SimpleSmoother"), None,
                 "nav2_smoother::SimplerSmoother"),
    "goal checker": (CONTROLLER, "general_goal_checker", None,
                     lambda n: _name(n.controller_server.goal_checkers.get("general_goal_checker")),
                     ("nav2_controller::StoppedGoalChecker", "StoppedGoalChecker"), None, None,
                     "nav2_controller::PreciseGoalChecker"),
    "progress checker": (CONTROLLER, "progress_checker", None,
                         lambda n: _name(n.controller_server.progress_checkers.get("progress_checker")),
                         ("nav2_controller::SimpleProgressChecker", "SimpleProgressChecker"),
                         ("nav2_controller::PoseProgressChecker", "SimpleProgressChecker"), None,
                         "nav2_controller::ProgressChecker"),
    "behavior": (BEHAVIORS, "wait", None, lambda n: _name(n.behavior_server.behaviors.get("wait")),
                 ("nav2_behaviors::Wait", "Wait"), None, "nav2_behaviors::AssistedTeleop",
                 "nav2_behaviors::Waiting"),
    "waypoint task executor": (WAYPOINTS, "wait_at_waypoint", None,
                               lambda n: _name(n.waypoint_follower.task_executor),
                               ("nav2_waypoint_follower::WaitAtWaypoint", "WaitAtWaypoint"), None,
                               "nav2_waypoint_follower::PhotoAtWaypoint", "nav2_waypoint_follower::WaitAtWaypoints"),
}


def _node_of(keys: tuple) -> str:
    return "/" + "/".join(keys[:-1])


@pytest.mark.parametrize("kind", list(KINDS))
def test_one_plugin_policy_for_every_kind(tmp_path, kind):
    keys, pid, extra, runs, provided, stand_in, left_out, misspelt = KINDS[kind]
    node = _node_of(keys)
    path = edited(tmp_path, _plugin_at(keys, pid, provided[0], extra))
    nav = stack(path)
    assert runs(nav) == provided[1] and nav.warnings == []
    if stand_in is not None:
        path = edited(tmp_path, _plugin_at(keys, pid, stand_in[0], extra))
        nav = stack(path)
        assert runs(nav) == stand_in[1]
        where = f"{line_of(path, node, pid + '.plugin')}: {node.strip('/')}.{pid}.plugin"
        assert nav.warnings[0].startswith(f"{where}: {stand_in[0].replace('/', '::')} is not available in "
                                          f"navlab; "), nav.warnings
        assert "runs in its place" in nav.warnings[0]
    if left_out is not None:
        path = edited(tmp_path, _plugin_at(keys, pid, left_out, extra))
        nav = stack(path)
        assert runs(nav) is None
        assert nav.warnings == [f"{line_of(path, node, pid + '.plugin')}: {node.strip('/')}.{pid}.plugin: "
                                f"{left_out} is not available in navlab; this {kind} is left out"]
    path = edited(tmp_path, _plugin_at(keys, pid, misspelt, extra))
    with pytest.raises(PluginError) as err:
        stack(path)
    text = str(err.value)
    assert text.startswith(f"{line_of(path, node, pid + '.plugin')}: {node.strip('/')}.{pid}.plugin: unknown "
                           f"{kind} plugin type '{misspelt}'"), text
    assert "navlab provides " in text


@needs_full
def test_nav2s_own_file_loads_with_stand_ins_left_outs_and_undeclared_names_as_warnings():
    nav = stack(NAV2_FULL)
    text = "\n".join(nav.warnings)
    for expected in ("MPPIController is not available in navlab; nav2_regulated_pure_pursuit_controller::"
                     "RegulatedPurePursuitController runs in its place",
                     "VoxelLayer is not available in navlab; nav2_costmap_2d::ObstacleLayer runs in its place",
                     "KeepoutFilter is not available in navlab; this costmap layer is left out",
                     "SpeedFilter is not available in navlab; this costmap layer is left out",
                     "AssistedTeleop is not available in navlab; this behavior is left out",
                     "FeasiblePathHandler is not available in navlab; this path handler is left out",
                     "node '/planner_server' has no parameter 'allow_partial_planning'; ignored"):
        assert expected in text
    # The stood-in and left-out plugins' own parameters are not reported one by one.
    assert "critics" not in text and "KEEPOUT_ZONE_ENABLED" not in text and "z_voxels" not in text
    voxel = nav.local_costmap.layered.layer("voxel_layer")
    assert list(voxel.sources) == ["scan"] and voxel.sources["scan"].raytrace_max_range == 3.0
    assert nav.global_costmap.parameters.get_parameter("inflation_layer.inflation_radius") == 0.7
    assert nav.waypoint_follower.params.stop_on_failure is False
    assert nav.waypoint_follower.task_executor.params.waypoint_pause_duration == 200


# --- dump and load ---------------------------------------------------------------------------


@pytest.mark.parametrize("path", [NAVLAB, pytest.param(NAV2_FULL, marks=needs_full)],
                         ids=["navlab", "nav2_full"])
def test_a_dump_loads_back_in_nav2s_layout_and_rebuilds_identical_nodes(tmp_path, path):
    nav = stack(path)
    changes = {"/controller_server": {"FollowPath.desired_linear_vel": 0.35},
               "/local_costmap/local_costmap": {"inflation_layer.inflation_radius": 0.45, "resolution": 0.1},
               "/planner_server": {"GridBased.tolerance": 0.2}}
    for node_name, values in changes.items():
        node = next(n for n in nav.parameter_nodes() if n.node_name == node_name)
        assert node.set_parameters_atomically(values).successful
    registry = ParameterRegistry()
    for node in nav.parameter_nodes():
        registry.add(node)
    dumped = {name: registry.dump_yaml(name) for name in NODES}
    layout = yaml.safe_load(dumped["/local_costmap/local_costmap"])
    assert layout["local_costmap"]["local_costmap"]["ros__parameters"]["inflation_layer"]["inflation_radius"] == 0.45
    controller = yaml.safe_load(dumped["/controller_server"])["controller_server"]["ros__parameters"]
    assert controller["FollowPath"]["desired_linear_vel"] == 0.35
    assert controller["controller_plugins"] == ["FollowPath"]
    out = tmp_path / "dumped.yaml"
    out.write_text("".join(dumped.values()))
    rebuilt = stack(out)

    def unavailable(warnings: list[str]) -> list[str]:  # the stand-ins and left-outs, without file:line
        return [w.split(": ", 2)[2].split("; the parameters both declare")[0]
                for w in warnings if "is not available in navlab" in w]
    assert unavailable(rebuilt.warnings) == unavailable(nav.warnings)
    assert len(rebuilt.warnings) == len(unavailable(nav.warnings))  # nothing undeclared in a dump
    for before, after in zip(nav.parameter_nodes(), rebuilt.parameter_nodes()):
        assert after.values() == before.values(), before.node_name
    assert rebuilt.local_costmap.costmap.resolution == 0.1
    assert rebuilt.controller_server.controllers["FollowPath"].params.desired_linear_vel == 0.35


# --- live sets in a running navigation ---------------------------------------------------------


def test_refusals_name_what_was_wrong_and_change_nothing_while_navigating():
    s = navigating()
    nav = s.nav
    follow = nav.controller_server.controllers["FollowPath"]
    before = {n: s.parameters.node(n).values() for n in s.list_nodes()}
    refusals = [
        ("/controller_server", {"FollowPath.desired_linear_vel": "fast"},
         "Wrong parameter type, parameter {FollowPath.desired_linear_vel} is of type {double}, setting it "
         "to {string} is not allowed."),
        ("/local_costmap/local_costmap", {"inflation_layer.inflation_radius": -1.0},
         "Parameter {inflation_layer.inflation_radius} doesn't comply with floating point range. "
         "(expected 0.0 to 50.0, got -1.0)"),
        ("/controller_server", {"controller_plugins": ["MPPI"]},
         "parameter 'controller_plugins' cannot be set because it is read-only"),
        ("/controller_server", {"FollowPath.lookahead_dist": 0.7, "FollowPath.min_lookahead_dist": 1.2},
         "parameter 'FollowPath.min_lookahead_dist': 1.2 exceeds 'max_lookahead_dist' (0.9); expected "
         "min_lookahead_dist <= max_lookahead_dist"),
        ("/controller_server", {"FollowPath.desired_linear_vel": 1.5},
         "parameter 'FollowPath.desired_linear_vel': expected 0 < v <= 1.2 (max_linear_vel, the robot "
         "limit), got 1.5"),
        ("/behavior_server", {"min_rotational_vel": 1.5},
         "parameter 'min_rotational_vel': 1.5 exceeds 'max_rotational_vel' (1.0); expected "
         "min_rotational_vel <= max_rotational_vel"),
        ("/global_costmap/global_costmap", {"resolution": 0.1},
         "parameter 'resolution': cannot change to 0.1 while running: /global_costmap/global_costmap takes "
         "its size, resolution and origin from the map (a static layer, no rolling window)"),
        ("/planner_server", {"GridBased.tolerance": math.nan},
         "parameter {GridBased.tolerance}: expected a number, got nan"),
    ]
    for node, values, reason in refusals:
        result = s.set_parameters_atomically(node, values)
        assert not result.successful and result.reason.startswith(reason), (values, result.reason)
        s.step(0.1)
    after = {n: s.parameters.node(n).values() for n in s.list_nodes()}
    assert after == before
    assert follow.params.lookahead_dist == 0.6 and follow.params.desired_linear_vel == 0.5
    assert nav.global_costmap.costmap.resolution == 0.05
    assert s.run_until_complete(60) is TaskResult.SUCCEEDED


def test_a_changed_desired_linear_vel_takes_effect_on_the_next_control_cycle():
    s = navigating(1.0)
    cmds = controller_cmds(s)
    for _ in range(800):  # until the robot cruises on a straight stretch
        s.step(0.01)
        if len(cmds) >= 3 and all(c.linear.x == 0.5 for c in cmds[-3:]):
            break
    assert cmds[-1].linear.x == 0.5
    assert s.set_parameters("/controller_server", {"FollowPath.desired_linear_vel": 0.3})[0].successful
    count = len(cmds)
    while len(cmds) == count:
        s.step(0.01)
    assert len(cmds) == count + 1 and cmds[-1].linear.x == pytest.approx(0.3)
    s.run(1.0)
    assert max(c.linear.x for c in cmds[count:]) <= 0.3 + 1e-9
    assert s.run_until_complete(60) is TaskResult.SUCCEEDED


def nav2_inflation(d_cells: np.ndarray, res: float, r_in: float, k: float, r_inf: float) -> np.ndarray:
    """Nav2 InflationLayer::computeCost for cells neither lethal nor inscribed, written out."""
    cost = np.floor(252 * np.exp(-k * (d_cells * res - r_in)))
    return np.where(d_cells <= math.ceil(r_inf / res), cost, 0)


def test_a_changed_inflation_radius_reinflates_at_once_without_the_static_map():
    s = navigating(1.0)
    glob = s.nav.global_costmap
    static = glob.layered.layer("static_layer")
    grid, maps = static.grid, static.maps_received
    static_before = grid.data.copy()
    data = glob.costmap.data
    res, r_in = glob.costmap.resolution, glob.layered.inscribed_radius
    dist = distance_transform_edt(data != LETHAL_OBSTACLE)
    ring = (data == 0) & (dist * res > 0.6) & (dist * res < 0.85)   # free at 0.55 m, inflated at 0.9 m
    beyond = (data == 0) & (dist * res > 0.95)
    assert ring.sum() > 100
    result = s.set_parameters("/global_costmap/global_costmap", {"inflation_layer.inflation_radius": 0.9})
    assert result[0].successful
    after = glob.costmap.data
    assert np.array_equal(after[ring], nav2_inflation(dist[ring], res, r_in, 3.0, 0.9))
    assert (after[ring] > 0).all() and (after[beyond] == 0).all()
    assert glob.layered.inflations == 1
    assert static.grid is grid and static.maps_received == maps and np.array_equal(grid.data, static_before)
    s.set_parameters("/global_costmap/global_costmap", {"inflation_layer.cost_scaling_factor": 10.0})
    assert np.array_equal(glob.costmap.data[ring], nav2_inflation(dist[ring], res, r_in, 10.0, 0.9))
    s.run(1.5)  # the next updates keep the new inflation
    assert glob.layered.layer("inflation_layer").params.inflation_radius == 0.9


def test_controller_frequency_changes_the_loop_rate():
    s = navigating(2.0)
    cmds = controller_cmds(s)
    s.run(1.0)
    assert len(cmds) == 20
    assert s.set_parameters("/controller_server", {"controller_frequency": 10.0})[0].successful
    s.run(0.1)
    count = len(cmds)
    s.run(1.0)
    assert len(cmds) - count == 10
    assert s.nav.controller_server.controllers["FollowPath"].controller_frequency == 10.0


def test_a_rolling_costmap_resizes_and_a_planner_tolerance_applies_to_the_next_plan():
    s = navigating(2.0)
    local = s.nav.local_costmap
    assert s.set_parameters_atomically("/local_costmap/local_costmap", {"resolution": 0.1, "width": 4}).successful
    assert (local.costmap.size_x, local.costmap.size_y, local.costmap.resolution) == (40, 30, 0.1)
    s.run(0.5)
    assert (local.costmap.data == LETHAL_OBSTACLE).any()  # the next scans mark the new grid
    assert s.run_until_complete(60) is TaskResult.SUCCEEDED
    planner = s.nav.planner_server.to_pose
    column = ComputePathToPoseGoal(goal=PoseStamped(header=Header(frame_id="map"),
                                                    pose=Pose(position=Point(9.7, 2.2, 0.0))))
    h = planner.send_goal(column)
    s.run(0.2)
    assert h.status == GoalStatus.STATUS_SUCCEEDED  # within 0.5 m of the column's centre
    assert s.set_parameters("/planner_server", {"GridBased.tolerance": 0.0})[0].successful
    h = planner.send_goal(copy.deepcopy(column))
    s.run(0.2)
    assert h.status == GoalStatus.STATUS_ABORTED
    assert h.result.error_code in (ComputePathToPoseError.GOAL_OCCUPIED, ComputePathToPoseError.NO_VALID_PATH)


# --- what RViz reads -------------------------------------------------------------------------------


def test_controller_and_costmaps_publish_what_rviz_shows():
    s = navigating(3.0)
    counts = {t: 0 for t in ("/local_plan", "/lookahead_point")}
    for topic in counts:
        s.topics.subscribe(topic, lambda msg, topic=topic: counts.__setitem__(topic, counts[topic] + 1))
    local = s.nav.local_costmap.costmap
    grids: list[bool] = []  # each published grid is the costmap through Nav2's table, when published
    s.topics.subscribe("/local_costmap/costmap", lambda msg: grids.append(
        np.array_equal(msg.data, COST_TRANSLATION_TABLE[local.data].reshape(-1))))
    s.run(1.0)
    assert counts == {"/local_plan": 20, "/lookahead_point": 20}  # every control cycle
    plan = s.latest("/local_plan")
    assert isinstance(plan, NavPath) and plan.header.frame_id == "odom" and len(plan.poses) > 3
    controller = s.nav.controller_server.controllers["FollowPath"]
    assert [(p.pose.position.x, p.pose.position.y) for p in plan.poses] == \
        [(x, y) for x, y, _ in controller.local_trajectory]
    assert plan.header.stamp.nanoseconds() > s.clock.now_ns - 60_000_000  # stamped this cycle
    carrot = s.latest("/lookahead_point")
    assert isinstance(carrot, PointStamped) and carrot.header.frame_id == "base_footprint"
    assert (carrot.point.x, carrot.point.y) == controller.carrot
    assert math.hypot(carrot.point.x, carrot.point.y) == pytest.approx(0.6, abs=0.05)
    for name in ("local_costmap", "global_costmap"):
        grid = s.latest(f"/{name}/costmap")
        costmap = getattr(s.nav, name)
        assert isinstance(grid, OccupancyGrid) and grid.header.frame_id == costmap.global_frame
        assert grid.info.width == costmap.costmap.size_x and grid.info.resolution == costmap.costmap.resolution
        assert isinstance(grid.data, np.ndarray) and grid.data.dtype == np.int8
        footprint = s.latest(f"/{name}/published_footprint")
        assert isinstance(footprint, PolygonStamped) and footprint.header.frame_id == costmap.global_frame
        assert len(footprint.polygon.points) == len(costmap.footprint)
    robot = s.nav.local_costmap.robot_pose()
    ring = s.latest("/local_costmap/published_footprint").polygon.points
    centre = (np.mean([p.x for p in ring]), np.mean([p.y for p in ring]))
    assert math.hypot(centre[0] - robot.x, centre[1] - robot.y) < 0.15
    s.run(4.0)
    assert grids == [True] * 10  # each one the costmap through Nav2's table; publish_frequency 2 Hz
    assert s.run_until_complete(60) is TaskResult.SUCCEEDED
    assert s.latest("/local_plan").poses == []  # the follow ended
