"""The parameters of the ``slam_toolbox`` node: slam_toolbox's names and code defaults
(reference §3.2; the node name is the top-level key of mapper_params_online_async.yaml).

Declared through core/parameters, so they are typed, ranged, described, listed, dumped and set
live like any navlab node's; slam_toolbox's own yaml files load unmodified. Parameters the
async node reads but navlab has no use for (the Ceres solver settings, ``stack_size_to_use``,
``throttle_scans`` / ``minimum_time_interval``, which the async node ignores too) are declared
so the files load, and documented as having no effect.

Where the code default and the yaml differ (``minimum_distance_penalty`` 0.05 in code, 0.5 in
the yaml; ``max_laser_range`` 25 / 20; ``map_update_interval`` 10 / 5), the dataclass holds the
code default, as slam_toolbox does when a value is not given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from core.parameters import NodeParameters, ParameterError, declare_dataclass, param

MODES = ("mapping", "localization")
NODE_NAME = "slam_toolbox"


@dataclass
class SlamToolboxParams:
    """slam_toolbox_common.cpp / slam_mapper.cpp declarations (code defaults)."""

    # plugin params (navlab optimises with GTSAM; these are accepted and have no effect)
    solver_plugin: str = param("solver_plugins::CeresSolver", "Pose-graph solver plugin "
                               "(navlab: GTSAM Levenberg-Marquardt whatever the name)", read_only=True)
    ceres_linear_solver: str = param("SPARSE_NORMAL_CHOLESKY", "Ceres linear solver (no effect)")
    ceres_preconditioner: str = param("SCHUR_JACOBI", "Ceres preconditioner (no effect)")
    ceres_trust_strategy: str = param("LEVENBERG_MARQUARDT", "Ceres trust region (no effect)")
    ceres_dogleg_type: str = param("TRADITIONAL_DOGLEG", "Ceres dogleg type (no effect)")
    ceres_loss_function: str = param("None", "Ceres loss function (no effect)")
    # ROS parameters
    odom_frame: str = param("odom", "Odometry frame", read_only=True)
    map_frame: str = param("map", "Map frame", read_only=True)
    base_frame: str = param("base_footprint", "Robot base frame", read_only=True)
    scan_topic: str = param("/scan", "Laser scan topic", read_only=True)
    use_map_saver: bool = param(True, "Offer the map_saver (navlab: Session.save_map)")
    mode: str = param("mapping", "mapping or localization (on a deserialized pose graph)",
                      read_only=True)
    map_start_pose: list[float] = param([0.0, 0.0, 0.0], "Pose (x, y, yaw) of the odom origin "
                                        "in map at start (navlab: the session gives the robot's "
                                        "start, so the map frame is the world's)", read_only=True)
    debug_logging: bool = param(False, "Debug logging (no effect)")
    throttle_scans: int = param(1, "Sync node only: process every n-th scan (no effect in async)",
                                range=(1, 1000))
    transform_publish_period: float = param(0.05, "Period of the map->odom publication (s); "
                                            "0 never publishes it", range=(0.0, 10.0))
    map_update_interval: float = param(10.0, "Seconds between two rebuilds of /map",
                                       range=(0.01, 3600.0))
    resolution: float = param(0.05, "Map resolution (m/cell); <= 0 becomes 0.05",
                              range=(-1.0, 10.0))
    max_laser_range: float = param(25.0, "Range used for rastering the map (m), clipped to the "
                                   "scan's range_max; <= 0 means range_max", range=(-1.0, 1000.0))
    minimum_time_interval: float = param(0.5, "Sync node only (no effect in async) (s)",
                                         range=(0.0, 3600.0))
    transform_timeout: float = param(0.5, "Future-dating of map->odom (s)", range=(0.0, 100.0))
    tf_buffer_duration: float = param(30.0, "TF buffer length (no effect: the session's buffer)",
                                      range=(0.0, 86400.0))
    stack_size_to_use: int = param(40000000, "Stack size for serialization (no effect)",
                                   range=(0, 2**31 - 1))
    enable_interactive_mode: bool = param(False, "Keep scans for interactive edits of the graph")
    position_covariance_scale: float = param(1.0, "Scale of /pose's x/y covariance",
                                             range=(0.0, 1e6))
    yaw_covariance_scale: float = param(1.0, "Scale of /pose's yaw covariance", range=(0.0, 1e6))
    # general / matcher
    use_scan_matching: bool = param(True, "Refine odometry by correlative scan matching")
    use_scan_barycenter: bool = param(True, "Use the barycenter of the scan for distances")
    minimum_travel_distance: float = param(0.5, "Travel before a scan is processed (m)",
                                           range=(0.0, 100.0))
    minimum_travel_heading: float = param(0.5, "Turn before a scan is processed (rad)",
                                          range=(0.0, 2 * math.pi))
    scan_buffer_size: int = param(10, "Scans in the running buffer matched against",
                                  range=(1, 1000))
    scan_buffer_maximum_scan_distance: float = param(10.0, "Maximum distance of a buffered scan "
                                                     "from the newest (m)", range=(0.0, 1000.0))
    link_match_minimum_response_fine: float = param(0.1, "Minimum response to link two scans",
                                                    range=(0.0, 1.0))
    link_scan_maximum_distance: float = param(1.5, "Maximum distance between linked scans (m)",
                                              range=(0.0, 1000.0))
    loop_search_maximum_distance: float = param(3.0, "Distance within which old scans are loop "
                                                "candidates (m)", range=(0.0, 1000.0))
    do_loop_closing: bool = param(True, "Search for loop closures")
    loop_match_minimum_chain_size: int = param(10, "Minimum chain of scans for a loop closure",
                                               range=(1, 10000))
    loop_match_maximum_variance_coarse: float = param(3.0, "Maximum coarse variance of a loop "
                                                      "match", range=(0.0, 1e6))
    loop_match_minimum_response_coarse: float = param(0.35, "Minimum coarse response of a loop "
                                                      "match", range=(0.0, 1.0))
    loop_match_minimum_response_fine: float = param(0.45, "Minimum fine response of a loop match",
                                                    range=(0.0, 1.0))
    # correlation search
    correlation_search_space_dimension: float = param(0.5, "Side of the matcher's search square "
                                                      "(m)", range=(0.001, 100.0))
    correlation_search_space_resolution: float = param(0.01, "Resolution of the matcher (m)",
                                                       range=(0.001, 1.0))
    correlation_search_space_smear_deviation: float = param(0.1, "Smearing of the matcher's "
                                                            "grid (m)", range=(0.0, 10.0))
    loop_search_space_dimension: float = param(8.0, "Side of the loop matcher's search square "
                                               "(m)", range=(0.001, 100.0))
    loop_search_space_resolution: float = param(0.05, "Resolution of the loop matcher (m)",
                                                range=(0.001, 1.0))
    loop_search_space_smear_deviation: float = param(0.03, "Smearing of the loop matcher's grid "
                                                     "(m)", range=(0.0, 10.0))
    # scan matcher
    distance_variance_penalty: float = param(0.5, "Variance of the penalty on the distance from "
                                             "the odometric pose", range=(1e-9, 1e6))
    angle_variance_penalty: float = param(1.0, "Variance of the penalty on the turn from the "
                                          "odometric pose", range=(1e-9, 1e6))
    fine_search_angle_offset: float = param(0.00349, "Range of the fine angle search (rad)",
                                            range=(0.0, math.pi))
    coarse_search_angle_offset: float = param(0.349, "Range of the coarse angle search (rad)",
                                              range=(0.0, math.pi))
    coarse_angle_resolution: float = param(0.0349, "Step of the coarse angle search (rad)",
                                           range=(1e-4, math.pi))
    minimum_angle_penalty: float = param(0.9, "Floor of the angle penalty", range=(0.0, 1.0))
    minimum_distance_penalty: float = param(0.05, "Floor of the distance penalty (code "
                                            "default; the yaml says 0.5)", range=(0.0, 1.0))
    use_response_expansion: bool = param(True, "Widen the angle search when nothing matches")


def declare_slam_parameters(node: NodeParameters, block: Mapping[str, Any]
                            ) -> tuple[SlamToolboxParams, list[str]]:
    """Declare every parameter on ``node`` with ``block``'s values (errors name file and line).
    Raises ParameterError for a value that cannot be used."""
    where = getattr(block, "where", None)
    params = declare_dataclass(node, SlamToolboxParams, block, where=where)
    warnings: list[str] = []
    reason = refusal(params)
    if reason:
        name = reason.split("'")[1]
        place = f"{where(name)}: " if callable(where) and where(name) else ""
        raise ParameterError(f"{place}node '{node.node_name}': {reason}")
    return params, warnings


def refusal(p: SlamToolboxParams) -> str:
    """Why a set of values cannot run (""); names the parameter first in quotes."""
    if len(p.map_start_pose) != 3 or not all(math.isfinite(v) for v in p.map_start_pose):
        return (f"parameter 'map_start_pose': expected 3 finite numbers [x, y, yaw], got "
                f"{p.map_start_pose!r}")
    if p.mode not in MODES:
        return f"parameter 'mode': expected one of {', '.join(MODES)}, got {p.mode!r}"
    if p.coarse_angle_resolution > max(p.coarse_search_angle_offset, 1e-4) * 2:
        return (f"parameter 'coarse_angle_resolution': expected at most twice "
                f"coarse_search_angle_offset ({p.coarse_search_angle_offset}), got "
                f"{p.coarse_angle_resolution}")
    if p.correlation_search_space_resolution > p.correlation_search_space_dimension:
        return (f"parameter 'correlation_search_space_resolution': expected at most "
                f"correlation_search_space_dimension ({p.correlation_search_space_dimension}), "
                f"got {p.correlation_search_space_resolution}")
    if p.loop_search_space_resolution > p.loop_search_space_dimension:
        return (f"parameter 'loop_search_space_resolution': expected at most "
                f"loop_search_space_dimension ({p.loop_search_space_dimension}), got "
                f"{p.loop_search_space_resolution}")
    if p.loop_search_space_dimension / p.loop_search_space_resolution > 400:
        return (f"parameter 'loop_search_space_resolution': navlab bounds the loop search to "
                f"400 steps a side (dimension {p.loop_search_space_dimension} m), got "
                f"{p.loop_search_space_resolution}")
    if p.correlation_search_space_dimension / p.correlation_search_space_resolution > 400:
        return (f"parameter 'correlation_search_space_resolution': navlab bounds the search to "
                f"400 steps a side (dimension {p.correlation_search_space_dimension} m), got "
                f"{p.correlation_search_space_resolution}")
    return ""


def effective_resolution(p: SlamToolboxParams) -> float:
    """slam_toolbox: a resolution <= 0 becomes 0.05."""
    return p.resolution if p.resolution > 0 else 0.05
