"""slam_toolbox's node on hand-made scans: the OccupancyGrid's cell rules, the travel gating,
the scan matcher, the pose-graph files, and its parameters (slam_toolbox's yaml unmodified,
precise refusals). The session-level tour is tests/test_slam_session.py."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from slam_support import ONLINE_ASYNC  # noqa: E402

from core.estimation.slam import PoseGraphFileError, SlamToolboxNode  # noqa: E402
from core.estimation.slam.occupancy_grid import occupancy_from_counts  # noqa: E402
from core.estimation.slam.scan_matcher import MatcherSettings, ScanMatcher  # noqa: E402
from core.geometry import Pose2D  # noqa: E402
from core.io.params import load_params, parameters_for  # noqa: E402
from core.messages import Header, LaserScan, TFMessage, Time  # noqa: E402
from core.parameters import ParameterError  # noqa: E402
from core.scenario import Scenario  # noqa: E402
from core.session import Session  # noqa: E402
from core.tf import Buffer  # noqa: E402
from core.topics import TopicBus  # noqa: E402

EXACT = {"use_scan_matching": False, "do_loop_closing": False, "minimum_travel_distance": 0.0,
         "resolution": 0.1, "map_update_interval": 1.0}


def node(params: dict | None = None, laser=(0.0, 0.0, 0.0)) -> SlamToolboxNode:
    tf = Buffer()
    tf.set_transform(Pose2D(*laser).to_transform_stamped("base_footprint", "laser", Time()),
                     "test", True)
    return SlamToolboxNode(TopicBus(), tf, {**EXACT, **(params or {})})


def scan(ranges, angle_min=0.0, increment=0.01, stamp_ns=0, range_max=12.0,
         range_min=0.15) -> LaserScan:
    return LaserScan(header=Header(stamp=Time.from_nanoseconds(stamp_ns), frame_id="laser"),
                     angle_min=angle_min, angle_max=angle_min + increment * (len(ranges) - 1),
                     angle_increment=increment, range_min=range_min, range_max=range_max,
                     ranges=list(ranges))


def feed(n: SlamToolboxNode, scans_and_poses) -> None:
    for i, (s, pose) in enumerate(scans_and_poses):
        s.header.stamp = Time.from_nanoseconds(i * 100_000_000)
        n.add_scan(s, np.asarray(pose, dtype=float))


def cells(n: SlamToolboxNode) -> tuple[np.ndarray, float, float]:
    g = n.occupancy_grid()
    return (np.asarray(g.data).reshape(g.info.height, g.info.width), g.info.origin.position.x,
            g.info.origin.position.y)


def row_at(n: SlamToolboxNode, y: float = 0.0) -> tuple[np.ndarray, int]:
    """The map row through y, and the column of x = 0."""
    data, ox, oy = cells(n)
    return data[int(math.floor((y - oy) / 0.1 + 1e-9))], int(round(-ox / 0.1))


# --- the OccupancyGrid's rules -------------------------------------------------------------


# Ranges end 0.07 past a cell boundary: the grid's width is Karto's Round(box width /
# resolution), so an end point in the last half cell of the box falls off the grid.


def test_min_pass_through_two_a_cell_needs_three_passes():
    n = node()
    feed(n, [(scan([1.07]), (0, 0, 0))] * 2)
    assert set(np.unique(n.occupancy_grid().data)) == {-1}  # 2 passes: not > MinPassThrough
    feed(n, [(scan([1.07]), (0, 0, 0))])
    row, x0 = row_at(n)
    assert list(row[x0:x0 + 10]) == [0] * 10  # the laser's cell to the one before the hit
    assert row[x0 + 10] == 100  # 3 passes, 3 hits
    assert set(np.unique(n.occupancy_grid().data)) <= {-1, 0, 100}


@pytest.mark.parametrize("through, hits, expected", [
    (10, 1, 0),    # 1 / 11 = 0.09 ≤ 0.1: free
    (9, 1, 0),     # 1 / 10 = 0.1, not > 0.1: free
    (8, 1, 100),   # 1 / 9 = 0.11 > 0.1: occupied
    (10, 2, 100),  # 2 / 12
])
def test_occupancy_threshold_on_the_hit_ratio(through, hits, expected):
    n = node()
    feed(n, [(scan([2.07]), (0, 0, 0))] * through + [(scan([1.07]), (0, 0, 0))] * hits)
    row, x0 = row_at(n)
    assert row[x0 + 10] == expected
    assert row[x0 + 20] == (100 if through >= 3 else -1)


def test_max_range_and_bad_readings():
    n = node({"max_laser_range": 1.0})
    # along +x: beyond max_laser_range (traced to 1 m, no hit); at range_max: skipped; NaN and
    # below range_min: skipped; one valid reading (0.99 m at 0.2 rad) spans the box
    rays = [(5.0, 0.0), (12.0, math.pi / 2), (float("nan"), math.pi), (0.1, -math.pi / 2),
            (0.99, 0.2)]
    for r, a in rays:
        feed(n, [(scan([r], angle_min=a), (0, 0, 0))] * 3)
    data, ox, oy = cells(n)
    assert (ox, oy) == (0.0, 0.0)  # the box minimum: the laser
    # the box is the laser and the valid end point only (Karto's LocalizedRangeScan::Update):
    # x 0 .. 0.975, y 0 .. 0.197, Round(9.75) x Round(1.97) cells; the end of the traced ray
    # (x 1.0, cell 10) falls off the grid
    assert data.shape == (2, 10)
    assert list(data[0]) == [0] * 10  # free up to the threshold
    assert data[1, 9] == 100 and (data == 100).sum() == 1  # only the valid reading's end


def test_grid_grows_with_the_scans_bounding_box():
    n = node()
    feed(n, [(scan([1.07]), (0, 0, 0))] * 3)
    g1 = n.occupancy_grid()
    feed(n, [(scan([1.07]), (-3.0, 2.0, math.pi / 2))] * 3)
    g2 = n.occupancy_grid()
    assert g2.info.origin.position.x == pytest.approx(-3.0) and g2.info.origin.position.y == 0.0
    assert g2.info.width > g1.info.width + 25 and g2.info.height > g1.info.height + 25
    data, ox, oy = cells(n)
    # the first scan's hit cell keeps its place in the grown grid
    assert data[int(round(-oy / 0.1)), int(round((1.0 - ox) / 0.1))] == 100


def test_origin_is_the_raw_box_minimum_and_the_counts_equal_a_full_rebuild():
    """Karto's ComputeDimensions: the origin is the minimum of the scans' boxes (laser positions
    and valid end points), not snapped to the resolution; a scan that moves the minimum moves
    the lattice, and the counts kept across it equal the scans raytraced afresh."""
    fan = scan(list(np.linspace(1.3, 2.9, 40)), angle_min=2.2, increment=0.05)
    poses = [(0.0, 0.0, 0.0), (0.33, -0.21, 0.4), (-0.47, 0.12, -0.3), (0.2, 0.3, 0.1)]
    grown, fresh = node(), node()
    origins = []
    for i, pose in enumerate(poses):
        feed(grown, [(fan, pose)] * (i + 1))  # publishes between scans
        origins.append(grown.occupancy_grid().info.origin.position)
    for i, pose in enumerate(poses):
        feed(fresh, [(fan, pose)] * (i + 1))
    g, f = grown.occupancy_grid(), fresh.occupancy_grid()
    # the first three scans move the minimum, the fourth is added to the counts on its lattice
    assert len({(o.x, o.y) for o in origins}) == 3 and (origins[2].x, origins[2].y) == (origins[3].x, origins[3].y)
    assert grown.lattice_rebuilds == 3
    assert (g.info.width, g.info.height) == (f.info.width, f.info.height)
    assert np.array_equal(np.asarray(g.data), np.asarray(f.data))
    pts = []
    for pose in poses:
        a = pose[2] + 2.2 + 0.05 * np.arange(40)
        r = np.asarray(fan.ranges, dtype=np.float32).astype(float)
        pts += [np.array([pose[:2]]), np.stack([pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)], 1)]
    lo, hi = np.vstack(pts).min(axis=0), np.vstack(pts).max(axis=0)
    assert (g.info.origin.position.x, g.info.origin.position.y) == pytest.approx(tuple(lo), abs=1e-9)
    assert abs(lo[0] / 0.1 - round(lo[0] / 0.1)) > 1e-3
    assert (g.info.width, g.info.height) == tuple(int(math.floor(v + 0.5)) for v in (hi - lo) / 0.1)


def test_counts_rule_vectorised():
    passes = np.array([[0, 2, 3, 3, 10, 10]])
    hits = np.array([[0, 2, 0, 1, 1, 2]])
    assert occupancy_from_counts(passes, hits).tolist() == [[-1, -1, 0, 100, 0, 100]]


# --- processing -----------------------------------------------------------------------------


def test_travel_gating_distance_heading_and_no_throttle():
    n = node({"minimum_travel_distance": 0.5, "minimum_travel_heading": 0.5,
              "throttle_scans": 5}, laser=(0.1, 0.0, 0.0))
    s = [0.0]
    processed = []
    for i, pose in enumerate([(0, 0, 0), (0.2, 0, 0), (0.45, 0, 0), (0.5, 0, 0), (0.6, 0, 0),
                              (0.6, 0, 0.3), (0.6, 0, 0.55), (0.6, 0.0, 0.55)]):
        processed.append(n.add_scan(scan([3.0] * 10, stamp_ns=i * 10**8), np.array(pose, float)))
    # first always; 0.5 m of laser travel; then a 0.55 rad turn (the laser, 0.1 m ahead of the
    # base, also moves 0.03 m: below the distance gate); throttle_scans has no effect (async)
    assert processed == [True, False, False, True, False, False, True, False]
    assert n.status().vertices == 3 and n.scans_processed == 3


def test_scans_wait_for_tf_and_map_to_odom_is_future_dated():
    topics, tf = TopicBus(), Buffer()
    tf.set_transform(Pose2D().to_transform_stamped("base_footprint", "laser", Time()), "t", True)
    n = SlamToolboxNode(topics, tf, {"transform_timeout": 0.2, "use_scan_matching": False})
    out = []
    topics.subscribe("/tf", lambda m: out.extend(m.transforms))
    topics.publish("/scan", scan([2.0] * 50, stamp_ns=10**9))
    assert n.status().vertices == 0  # no odom → base at that stamp yet
    for t_ns in (9 * 10**8, 11 * 10**8):
        tf.set_transform(Pose2D(0.3, 0.1, 0.2).to_transform_stamped(
            "odom", "base_footprint", Time.from_nanoseconds(t_ns)), "ekf")
    topics.publish("/tf", TFMessage())
    assert n.status().vertices == 1
    n.update(12 * 10**8)
    sent = [t for t in out if t.child_frame_id == "odom"]
    assert sent and sent[-1].header.frame_id == "map"
    assert sent[-1].header.stamp.nanoseconds() == 10**9 + 2 * 10**8  # scan stamp + timeout
    # the first vertex is the odom pose from map_start_pose (0, 0, 0): map → odom = identity
    m2o = Pose2D.from_transform(sent[-1].transform)
    assert (m2o.x, m2o.y, m2o.yaw) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    pose = topics.latest("/pose")
    assert (pose.pose.pose.position.x, pose.pose.pose.position.y) == pytest.approx((0.3, 0.1))


def test_pause_new_measurements_and_bad_scans():
    n = node()
    n.pause_new_measurements(True)
    topics_scan = scan([1.0] * 5)
    n._pending = topics_scan
    n.tf.set_transform(Pose2D().to_transform_stamped("odom", "base_footprint", Time()), "t")
    n._drain()
    assert n.status().vertices == 0 and n.status().paused
    n.pause_new_measurements(False)
    assert n.add_scan(scan([1.0] * 5), np.zeros(3))
    assert not n.add_scan(scan([1.0] * 5, increment=float("nan")), np.zeros(3))
    assert not n.add_scan(scan([]), np.zeros(3))
    assert any("discarded" in w and "non-finite" in w for w in n.warnings)
    assert n.status().vertices == 1


def room_points(step: float = 0.02) -> np.ndarray:
    """The outline of an L-shaped room with a pillar (world points)."""
    def seg(a, b):
        k = int(math.hypot(b[0] - a[0], b[1] - a[1]) / step)
        return np.linspace(a, b, k, endpoint=False)
    corners = [(0, 0), (6, 0), (6, 3), (3, 3), (3, 5), (0, 5), (0, 0)]
    parts = [seg(corners[i], corners[i + 1]) for i in range(len(corners) - 1)]
    parts += [seg((2, 1.5), (2.4, 1.5)), seg((2.4, 1.5), (2.4, 1.9))]
    return np.concatenate(parts)


def settings(**kw) -> MatcherSettings:
    base = dict(search_dimension=0.5, resolution=0.01, smear_deviation=0.1,
                coarse_angle_offset=0.349, coarse_angle_resolution=0.0349,
                fine_angle_offset=0.00349, distance_variance_penalty=0.5,
                angle_variance_penalty=1.0, minimum_distance_penalty=0.5,
                minimum_angle_penalty=0.9, use_response_expansion=True)
    return MatcherSettings(**{**base, **kw})


def base_points(world: np.ndarray, pose) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = world - np.array(pose[:2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def test_correlative_matcher_recovers_an_odometry_error():
    world = room_points()
    truth = np.array([1.3, 1.1, 0.4])
    matcher = ScanMatcher(settings())
    grid = matcher.grid_for(world)
    result = matcher.match(grid, base_points(world, truth), truth + np.array([0.13, -0.09, 0.12]))
    assert np.hypot(*(result.pose[:2] - truth[:2])) < 0.01
    assert abs(result.pose[2] - truth[2]) < 0.005
    assert result.response > 0.95
    assert 0 < result.covariance[0, 0] < 0.01 and 0 < result.covariance[2, 2] < 0.01


def test_response_expansion_widens_the_angle_search():
    truth = np.array([1.3, 1.1, 0.0])
    posts = [(2.0, 10), (3.0, 100), (2.5, 200), (3.5, 290)]  # range (m), bearing (degrees)
    world = np.concatenate([
        truth[:2] + r * np.array([math.cos(math.radians(b)), math.sin(math.radians(b))])
        + 0.05 * np.stack([np.cos(t), np.sin(t)], axis=1)
        for (r, b), t in zip(posts, [np.linspace(0, 2 * math.pi, 16)] * 4)])
    wrong = truth + np.array([0.0, 0.0, 0.6])  # beyond coarse_search_angle_offset (0.349)
    pts = base_points(world, truth)
    for expand, found in ((True, True), (False, False)):
        m = ScanMatcher(settings(smear_deviation=0.03, use_response_expansion=expand,
                                 search_dimension=0.2))
        r = m.match(m.grid_for(world), pts, wrong)
        assert bool(abs(r.pose[2] - truth[2]) < 0.01) is found
        assert bool(r.response > 0.5) is found


# --- pose-graph files -------------------------------------------------------------------------


def mapped_node() -> SlamToolboxNode:
    n = node({"minimum_travel_distance": 0.5, "use_scan_matching": True, "resolution": 0.05})
    world = room_points(0.01)
    for i, pose in enumerate([(1.0, 1.0, 0.0), (1.6, 1.0, 0.1), (2.2, 1.1, 0.3), (2.8, 1.2, 0.5)]):
        pts = base_points(world, pose)
        ranges, angles = np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 1], pts[:, 0])
        bins = np.full(360, np.inf)
        k = ((angles + math.pi) / (2 * math.pi) * 360).astype(int) % 360
        np.minimum.at(bins, k, ranges)
        bins[~np.isfinite(bins)] = 12.0
        n.add_scan(scan(bins, angle_min=-math.pi + math.pi / 360, increment=2 * math.pi / 360,
                        stamp_ns=i * 10**9), np.array(pose))
    return n


def test_serialize_deserialize_round_trip(tmp_path):
    a = mapped_node()
    path = a.serialize_map(tmp_path / "lab")
    assert path.name == "lab.npz"
    b = node({"resolution": 0.05})
    b.deserialize_map(path)
    assert np.allclose(np.array(a.graph.poses), np.array(b.graph.poses))
    assert [(e.source, e.target, e.kind) for e in a.graph.edges] == \
           [(e.source, e.target, e.kind) for e in b.graph.edges]
    ga, gb = a.occupancy_grid(), b.occupancy_grid()
    assert (ga.info.width, ga.info.height) == (gb.info.width, gb.info.height)
    assert np.array_equal(np.asarray(ga.data), np.asarray(gb.data))
    assert b.topics.latest("/map") is not None  # published at once
    assert [r.ranges.tolist() for r in a.records] == [r.ranges.tolist() for r in b.records]


def test_bad_pose_graph_files_are_refused_and_change_nothing(tmp_path):
    good = mapped_node()
    path = good.serialize_map(tmp_path / "g.npz")
    n = mapped_node()
    before = np.array(n.graph.poses)
    arrays = dict(np.load(path))
    cases = {
        "missing": ({k: v for k, v in arrays.items() if k != "edges"}, "key 'edges' missing"),
        "shape": ({**arrays, "poses": arrays["poses"][:, :2]}, "key 'poses': expected shape (n, 3)"),
        "edge": ({**arrays, "edges": arrays["edges"] + 50}, "key 'edges': vertex indices"),
        "nan": ({**arrays, "poses": arrays["poses"] * np.nan}, "key 'poses': values must be finite"),
        "format": ({**arrays, "format": np.array("other")}, "key 'format'"),
        "pickle": ({**arrays, "ranges": np.array([object()], dtype=object)}, "key 'ranges'"),
        "covariance": ({**arrays, "edge_covariance": -arrays["edge_covariance"]},
                       "key 'edge_covariance': entry 0 is not symmetric positive definite"),
    }
    for name, (content, words) in cases.items():
        f = tmp_path / f"{name}.npz"
        np.savez(f, **content)
        with pytest.raises(PoseGraphFileError) as err:
            n.deserialize_map(f)
        assert str(f) in str(err.value) and words in str(err.value), name
        assert np.array_equal(np.array(n.graph.poses), before)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(PoseGraphFileError, match="not a readable pose-graph file"):
        n.deserialize_map(tmp_path / "junk.npz")


# --- parameters -------------------------------------------------------------------------------


def slam_session(**fields) -> Session:
    sc = Scenario(localization="slam", map=None, navigation=False, people=False)
    for k, v in fields.items():
        setattr(sc, k, v)
    return Session(sc)


def test_slam_toolbox_online_async_yaml_loads_unmodified():
    s = slam_session(parameter_files=[ONLINE_ASYNC])
    get = lambda name: s.get_parameters("/slam_toolbox", [name])[0]
    assert get("minimum_distance_penalty") == 0.5  # the yaml's (code default 0.05)
    assert get("map_update_interval") == 5.0 and get("max_laser_range") == 20.0
    assert get("transform_timeout") == 0.2 and get("enable_interactive_mode") is True
    assert get("solver_plugin") == "solver_plugins::CeresSolver" and get("mode") == "mapping"
    assert get("position_covariance_scale") == 1.0  # not in the yaml: the code default
    assert not [w for w in s.warnings if "slam_toolbox" in w]
    assert s.slam.params.loop_search_space_dimension == 8.0
    # without the file, the code defaults
    d = slam_session()
    assert d.get_parameters("/slam_toolbox", ["minimum_distance_penalty"])[0] == 0.05
    assert d.get_parameters("/slam_toolbox", ["map_start_pose"])[0] == pytest.approx(
        [1.45, 1.0, math.pi / 2])  # the session puts the map frame on the world's


@pytest.mark.parametrize("name", ["online_sync", "offline", "lifelong", "localization"])
def test_slam_toolboxs_other_configs_load_too(name):
    """Every mapper_params file slam_toolbox ships loads (offline's tf_buffer_duration is 4 h)."""
    path = ONLINE_ASYNC.with_name(f"slam_toolbox__config__mapper_params_{name}.yaml")
    s = slam_session(parameter_files=[path])
    assert s.slam is not None
    assert not [w for w in s.warnings if "slam_toolbox" in w and "expected" in w]


def test_bad_parameters_refused_precisely_and_change_nothing():
    s = slam_session()
    before = s.dump_parameters("/slam_toolbox")
    cases = [
        ({"coarse_angle_resolution": 1.0}, ["'coarse_angle_resolution'", "coarse_search_angle_offset"]),
        ({"minimum_travel_distance": -1.0}, ["minimum_travel_distance"]),
        ({"scan_buffer_size": "ten"}, ["scan_buffer_size"]),
        ({"mode": "lifelong"}, ["read-only"]),
        ({"loop_search_space_resolution": 0.001}, ["'loop_search_space_resolution'", "400"]),
        ({"do_loop_closing": False, "correlation_search_space_resolution": 0.9},
         ["'correlation_search_space_resolution'", "correlation_search_space_dimension"]),
    ]
    for values, words in cases:
        r = s.set_parameters_atomically("/slam_toolbox", values)
        assert not r.successful, values
        for w in words:
            assert w in r.reason, (values, r.reason)
    assert s.dump_parameters("/slam_toolbox") == before
    assert s.slam.params.do_loop_closing is True
    ok = s.set_parameters_atomically("/slam_toolbox", {"minimum_travel_distance": 0.3})
    assert ok.successful and s.slam.params.minimum_travel_distance == 0.3


@pytest.mark.parametrize("body, line, words", [
    ("mode: mapping\nresolution: fine", 4, ["'resolution'", "type"]),
    ("mode: lifelong", 3, ["'mode'", "expected one of mapping, localization"]),
    ("scan_buffer_size: 0", 3, ["'scan_buffer_size'"]),
])
def test_bad_parameter_files_name_file_and_line(tmp_path, body, line, words):
    f = tmp_path / "slam.yaml"
    f.write_text("slam_toolbox:\n  ros__parameters:\n" + "".join(f"    {l}\n" for l in body.split("\n")))
    block = parameters_for(load_params(f), "slam_toolbox")
    topics = TopicBus()
    with pytest.raises(ParameterError) as err:
        SlamToolboxNode(topics, Buffer(), block)
    assert f"{f}:{line}" in str(err.value)
    for w in words:
        assert w in str(err.value)
    assert not topics._topic("/scan").subscribers  # nothing subscribed


# --- Karto's LinkNearChains ---------------------------------------------------------------------

ROOM = [(0, 0), (6, 0), (6, 3), (3, 3), (3, 5), (0, 5), (0, 0)]
PILLAR = [(2.0, 1.5), (2.4, 1.5), (2.4, 1.9), (2.0, 1.9), (2.0, 1.5)]


def room_scan(pose, stamp_ns: int, beams: int = 360) -> LaserScan:
    """An exact ray-cast scan of ROOM + PILLAR from ``pose`` (laser = base)."""
    from core.sim.lidar import cast_rays
    segs = np.array([[*a, *b] for outline in (ROOM, PILLAR) for a, b in zip(outline, outline[1:])],
                    dtype=float)
    inc = 2 * math.pi / beams
    angles = -math.pi + inc * np.arange(beams)
    r = cast_rays(segs, pose[0], pose[1], pose[2], angles, 12.0)
    return scan(np.where(np.isfinite(r), r, np.inf), angle_min=-math.pi, increment=inc,
                stamp_ns=stamp_ns)


def test_a_new_scan_links_to_the_closest_running_scan():
    """Karto's AddEdges → LinkChainToScan on the running scans: driving back, the third scan
    is linked to the first (5 cm away) as well as to the previous one (55 cm); going on
    forward the closest running scan is the previous one and no second edge is added."""
    from core.estimation.slam.pose_graph import SEQUENTIAL
    n = node({"use_scan_matching": True, "resolution": 0.05, "minimum_travel_distance": 0.5})
    poses = [(1.0, 0.8, 0.0), (1.6, 0.8, 0.0), (1.05, 0.82, 0.0), (1.05, 1.5, 0.0)]
    for i, pose in enumerate(poses):
        assert n.add_scan(room_scan(pose, i * 10**9), np.array(pose))
    pairs = [(e.source, e.target) for e in n.graph.edges if e.kind == SEQUENTIAL]
    assert pairs == [(0, 1), (1, 2), (0, 2), (2, 3)], pairs
    assert n.running_links == 1
    edge = next(e for e in n.graph.edges if (e.source, e.target) == (0, 2))
    assert edge.measurement[:2] == pytest.approx(np.subtract(n.graph.poses[2], n.graph.poses[0])[:2], abs=1e-9)
    assert np.hypot(*(n.graph.poses[2][:2] - np.array(poses[2][:2]))) < 0.02


def lap_poses(step: float = 0.3) -> list[np.ndarray]:
    """Round the pillar anticlockwise from (1, 0.8), then along the first leg again."""
    corners = [(1.0, 0.8), (4.0, 0.8), (4.0, 2.4), (1.0, 2.4), (1.0, 0.8), (3.4, 0.8)]
    out = []
    for a, b in zip(corners, corners[1:]):
        k = int(round(math.hypot(b[0] - a[0], b[1] - a[1]) / step))
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        out += [np.array([a[0] + (b[0] - a[0]) * i / k, a[1] + (b[1] - a[1]) * i / k, yaw])
                for i in range(k)]
    return out


def lap_node(**params) -> tuple[SlamToolboxNode, list[np.ndarray]]:
    n = node({"use_scan_matching": True, "do_loop_closing": True, "resolution": 0.05,
              "minimum_travel_distance": 0.25, "loop_match_minimum_chain_size": 4, **params})
    truth = lap_poses()
    for i, pose in enumerate(truth):
        drift = np.array([0.004 * i, -0.002 * i, 0.0015 * i])  # odometry drifting away
        n.add_scan(room_scan(pose, i * 10**9), pose + drift)
    return n, truth


def test_near_chains_link_the_second_pass_to_the_first():
    from core.estimation.slam.pose_graph import NEAR_CHAIN, relative
    n, truth = lap_node()
    assert n.loop_closures >= 1  # what connects the second pass to the first in the graph
    first_lap = 30  # vertices 0..29 go round the pillar once (9.2 m in 0.3 m steps)
    near = [e for e in n.graph.edges if e.kind == NEAR_CHAIN]
    assert near, "no near-chain edge"
    assert n.status().near_chain_links == len(near)
    for e in near:
        # from the lap's first leg (y 0.8, x 1..4) to a scan of the return, far past the
        # running buffer's reach in the sequence
        assert e.source < 10 and e.target - e.source > 20, (e.source, e.target)
        # the edge measures the true relative pose (the odometry had drifted by then)
        expected = relative(truth[e.source], truth[e.target])
        assert np.hypot(*(e.measurement[:2] - expected[:2])) < 0.03, (e.measurement, expected)
        assert abs(e.measurement[2] - expected[2]) < 0.02
    last = len(truth) - 1
    chains = n.near_chains(last)
    assert chains and all(last not in c and max(c) < first_lap for c in chains)  # not its own run
    assert any(e.target >= first_lap for e in near)  # the second pass along the first leg
    assert all(len(c) >= 4 for c in chains)
    # the running chain of the last scan is never a near chain
    assert not any(last - 1 in c for c in chains)
    # without loop closing nothing connects the passes: no near chain is reachable
    m, _ = lap_node(do_loop_closing=False)
    assert not any(e.kind == NEAR_CHAIN for e in m.graph.edges) and m.near_chains(last) == []
    # a chain shorter than loop_match_minimum_chain_size is not matched
    k, _ = lap_node(loop_match_minimum_chain_size=40)
    assert not any(e.kind == NEAR_CHAIN for e in k.graph.edges)


def test_karto_weighted_mean_of_matches():
    from core.estimation.slam.pose_graph import weighted_mean
    a, b = np.array([1.0, 2.0, 0.1]), np.array([1.2, 2.4, 0.3])
    same = np.diag([0.01, 0.01, 0.001])
    assert weighted_mean([a, b], [same, same]) == pytest.approx([1.1, 2.2, 0.2], abs=1e-9)
    tight = np.diag([0.0001, 0.0001, 0.001])  # a hundred times surer of b's position
    m = weighted_mean([a, b], [same, tight])
    assert m[:2] == pytest.approx(b[:2] + (a[:2] - b[:2]) / 101, abs=1e-9)
    # headings: the circular mean, across ±π too
    m = weighted_mean([np.array([0, 0, math.pi - 0.1]), np.array([0, 0, -math.pi + 0.1])],
                      [same, same])
    assert abs(abs(m[2]) - math.pi) < 1e-9



@pytest.mark.parametrize("closing", [True, False])
def test_localization_relocalizes_after_a_poor_match(tmp_path, closing):
    """Localization on a serialized graph; the odometry then claims 1.1 m more than the robot
    moved: the match around that prediction is poor (measured response 0.16 < 0.45), the
    relocalization search finds the true pose (response 0.98); without loop closing it
    stays off (measured 0.87 m)."""
    lap, _ = lap_node()
    path = lap.serialize_map(tmp_path / "lap")
    n = node({"use_scan_matching": True, "resolution": 0.05, "mode": "localization",
              "loop_match_minimum_chain_size": 4, "do_loop_closing": closing})
    n.deserialize_map(path, initial_pose=(1.5, 0.8, 0.0))
    here, there = np.array([1.5, 0.8, 0.0]), np.array([2.1, 0.8, 0.0])
    assert n.add_scan(room_scan(here, 0), here)  # odom = map for this scan
    assert np.hypot(*(n._last_localized[1][:2] - here[:2])) < 0.02
    first = n.relocalizations
    assert first == (1 if closing else 0)  # the first scan after deserialize_map searches
    assert n.add_scan(room_scan(there, 10**9), here + np.array([1.6, 0.5, 0.0]))
    error = np.hypot(*(n._last_localized[1][:2] - there[:2]))
    if closing:
        assert n.relocalizations == first + 1 and n.last_response > 0.9
        assert error < 0.02, n._last_localized
    else:
        assert error > 0.5 and n.last_response < 0.45
    assert n.status().vertices == lap.status().vertices  # nothing added to the graph
