"""slam_toolbox in a session (scenario ``localization: slam``, ``map: null``): a scripted cmd_vel
tour of the lab maps it (IoU against the world's truth on the SLAM grid's own lattice), the
trajectory stays within centimetres of the truth, a loop closes and helps, the map saves and
reloads for AMCL, the pose graph serializes and localizes, and Nav2 runs on the growing /map.

Measured (seed 0, medium slip, no people, ekf odometry, 86 s tour): IoU occupied 0.98, free
0.999 (0.93 / 0.998 before the correlation grid became Karto's smear of all points, 2026-12-24)
over 31 900 known cells (truth: slam_support.lattice_truth, which leaves the free-side
neighbour of a face within 1.28 σ of a cell boundary undecided: none on seed 0's lattice);
vertex error rms 0.006 m, max 0.014 m (0.010 / 0.017 before); 2 loop closures. Seed 2: 0.96
(0.76 against the noiseless truth). Against maps/lab.yaml's lattice, whose cell boundaries hold the
lab's wall faces, the same map scored 0.49 (see
test_strict_occupied_iou_is_where_the_lattice_puts_the_wall_faces). Localization mode
started 0.5 m off snaps back through the relocalization search.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from slam_support import (LOOP_TOUR, TruthRecorder, drive_to, drive_tour, grid_array,  # noqa: E402
                          grid_on_lattice, lattice_truth, map_iou, occupied_iou_within_one_cell,
                          slam_scenario, trajectory_errors, truth_grid, wall_face_analysis)

from core.io.map_server import load_map  # noqa: E402
from core.scenario import Scenario  # noqa: E402
from core.session import Session  # noqa: E402
from core.validate import CommandError  # noqa: E402

IOU_OCCUPIED_MIN, IOU_FREE_MIN = 0.90, 0.95  # issue 12's target 0.90; measured 0.98 / 0.999
IOU_OCCUPIED_WITHIN_ONE_CELL_MIN = 0.90  # issue 12's target; measured 0.998 (seed 0)
ATE_RMS_MAX, ATE_MAX = 0.03, 0.05  # measured 0.006 / 0.014 m


@pytest.fixture(scope="module")
def toured():
    s = Session(slam_scenario(0, "medium", parameters={"map_update_interval": 1.0}))
    truth = TruthRecorder(s)
    maps = []
    s.topics.subscribe("/map", lambda m: maps.append(s.time))
    drive_tour(s)
    s.run(1.1)
    return s, truth, maps


def test_tour_map_matches_the_world_and_trajectory_is_bounded(toured):
    s, truth, _ = toured
    grid = s.latest("/map")
    ref = lattice_truth(grid)
    occupied, free, known = map_iou(grid, ref)
    assert occupied > IOU_OCCUPIED_MIN and free > IOU_FREE_MIN, (occupied, free)
    assert occupied_iou_within_one_cell(grid, ref) > IOU_OCCUPIED_WITHIN_ONE_CELL_MIN
    assert known > 25_000  # most of the lab's 12 x 8 m seen
    errors = trajectory_errors(s, truth)
    assert len(errors) > 40
    assert math.sqrt((errors ** 2).mean()) < ATE_RMS_MAX and errors.max() < ATE_MAX, errors
    assert s.slam.loop_closures >= 1


def test_seed_2_map_scores_on_the_cells_the_truth_decides():
    """bench/slam.py's seed 2 scored 0.78 (occupied IoU) against the noiseless truth: its grid
    origin (-0.1026, -0.1099; -0.0983, -0.1094 since the matcher's smear, 0.76) puts the lab's
    x faces 2.6 mm (1.7) and its y faces 9.9 mm (9.4) from cell boundaries, so with the
    lidar's range noise (σ 1 cm) over 10 % of the readings ending on a face end in its
    free-side neighbour and Karto's rule marks that cell too, at exact poses as well (ATE
    6 mm, no doubled part). Those cells are the truth's undecided band; on the cells it
    decides the map scores above issue 12's 0.90, and what the noiseless truth counted as
    extra lies (almost) all in that band."""
    s = Session(slam_scenario(2, "medium", parameters={"map_update_interval": 1.0}))
    truth = TruthRecorder(s)
    drive_tour(s)
    s.run(1.1)
    grid = s.latest("/map")
    ref, noiseless = lattice_truth(grid), lattice_truth(grid, range_sigma=0.0)
    occupied, free, _ = map_iou(grid, ref)
    assert occupied > IOU_OCCUPIED_MIN and free > IOU_FREE_MIN, (occupied, free)
    assert occupied_iou_within_one_cell(grid, ref) > IOU_OCCUPIED_WITHIN_ONE_CELL_MIN
    noiseless_occupied, _, _ = map_iou(grid, noiseless)
    # measured 0.76 (0.78 before the smear)
    assert noiseless_occupied < occupied - 0.1, (noiseless_occupied, occupied)
    slam, b0 = grid_array(grid), grid_array(noiseless)
    band = (grid_array(ref) == -1) & (b0 == 0)
    extra = (slam == 100) & (b0 == 0)
    in_band = int((extra & band).sum())
    assert extra.sum() > 100 and in_band >= 0.95 * extra.sum(), (extra.sum(), in_band)
    errors = trajectory_errors(s, truth)
    assert math.sqrt((errors ** 2).mean()) < ATE_RMS_MAX and errors.max() < ATE_MAX


def test_grid_is_kartos_geometry_and_equals_a_full_rebuild(toured):
    """The origin is the raw minimum of the scans' bounding boxes (laser positions and valid
    end points), width / height Round(size / resolution); the published grid, made from
    running counts (rebuilt when the origin moved), equals all scans raytraced again."""
    s, _, _ = toured
    grid, node = s.latest("/map"), s.slam
    points = []
    for rec, pose in zip(node.records, node.graph.poses):
        c, si = math.cos(pose[2]), math.sin(pose[2])
        lo = node.laser_offset
        laser = np.array([pose[0] + c * lo[0] - si * lo[1], pose[1] + si * lo[0] + c * lo[1]])
        r = rec.ranges.astype(float)
        a = pose[2] + lo[2] + rec.angle_min + rec.angle_increment * np.arange(len(r))
        ok = np.isfinite(r) & (r > rec.range_min) & (r < min(rec.range_max, node.params.max_laser_range))
        points += [laser[None], laser + np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], 1)]
    pts = np.vstack(points)
    lo_, hi_ = pts.min(axis=0), pts.max(axis=0)
    res = grid.info.resolution
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == pytest.approx(tuple(lo_), abs=1e-9)
    assert abs(lo_[0] / res - round(lo_[0] / res)) > 1e-3  # not snapped to the resolution
    assert (grid.info.width, grid.info.height) == tuple(int(math.floor(v + 0.5)) for v in (hi_ - lo_) / res)
    assert node.lattice_rebuilds >= 1  # the origin moved while the lab was being seen
    published = grid_array(grid).copy()
    node._retrace_all()
    assert np.array_equal(grid_array(node.occupancy_grid()), published)


def test_strict_occupied_iou_is_where_the_lattice_puts_the_wall_faces(toured):
    """The strict occupied IoU was 0.49 against maps/lab.yaml: that lattice (multiples of 5 cm)
    has the lab's wall faces on cell boundaries, so at the TRUE poses half the end points fall
    in the free-side cell (range noise σ 1 cm) and Karto's rule (hits / passes > 0.1) marks it
    too. slam_toolbox's raw origin (the box minimum, a door jamb's outer face minus the noise)
    puts the faces inside cells: few end points on the free side, the SLAM wall one cell thick
    like the truth's known part. The same scans at the same poses rebuilt on the 5 cm lattice
    score far lower against the truth on that lattice."""
    s, truth, _ = toured
    grid = s.latest("/map")
    ref = lattice_truth(grid, range_sigma=0.0)  # the noiseless truth: no undecided cells
    own = wall_face_analysis(s, truth, grid, ref)
    assert own["free_side_share"] < 0.1, own
    assert own["extra_beside_wall"] >= 0.95 * own["extra"], own
    assert own["missed"] <= 0.02 * own["true_occupied"], own
    occupied, _, _ = map_iou(grid, ref)
    res = grid.info.resolution
    ox, oy = grid.info.origin.position.x, grid.info.origin.position.y
    snapped = grid_on_lattice(s, (math.floor(ox / res) * res, math.floor(oy / res) * res))
    snapped_ref = lattice_truth(snapped, range_sigma=0.0)
    # maps/lab.yaml's cells are the polygons' (positive overlap): half the end points free-side
    on_5cm = wall_face_analysis(s, truth, snapped, truth_grid())
    assert 0.4 < on_5cm["free_side_share"] < 0.6, on_5cm
    file_occupied, _, _ = map_iou(snapped, truth_grid())  # the old measure
    assert file_occupied < 0.6, file_occupied
    # the lattice truth counts a +x / +y face's end points in the free-side cell: a quarter
    assert 0.15 < wall_face_analysis(s, truth, snapped, snapped_ref)["free_side_share"] < 0.35
    snapped_occupied, _, _ = map_iou(snapped, snapped_ref)
    assert snapped_occupied < occupied - 0.15, (snapped_occupied, occupied)
    assert np.array_equal(grid_array(s.slam.occupancy_grid()), grid_array(grid))  # node restored


def test_topics_as_slam_toolbox_publishes_them(toured):
    s, truth_at, maps = toured
    grid = s.latest("/map")
    assert set(np.unique(np.asarray(grid.data)).tolist()) == {-1, 0, 100}
    assert grid.header.frame_id == "map" and grid.info.resolution == 0.05
    assert len(grid.data) == grid.info.width * grid.info.height
    # at most once per map_update_interval (1 s here)
    assert len(maps) <= s.time / 1.0 + 1 and np.all(np.diff(maps) >= 1.0 - 1e-6)
    pose = s.latest("/pose")
    assert pose.header.frame_id == "map" and pose.pose.covariance[0] > 0
    assert pose.pose.covariance[35] > 0 and pose.pose.covariance[14] == 0
    truth = truth_at.poses[pose.header.stamp.nanoseconds()]  # the last processed scan's
    assert math.hypot(pose.pose.pose.position.x - truth.x, pose.pose.pose.position.y - truth.y) < 0.05
    markers = s.latest("/slam_toolbox/graph_visualization").markers
    by_ns = {m.ns: m for m in markers}
    assert set(by_ns) == {"nodes", "edges", "loop_closures"}
    assert len(by_ns["nodes"].points) == s.slam.status().vertices
    assert len(by_ns["loop_closures"].points) == 2 * s.slam.loop_closures
    # map → odom, future-dated by transform_timeout (code default 0.5 s) past the last scan
    chain = s.tf.lookup_transform("map", "odom", 0)
    scan = s.latest("/scan")
    # (the newest scan may still wait for its odom → base_footprint: then the one before)
    assert chain.header.stamp.nanoseconds() - 500_000_000 in (
        scan.header.stamp.nanoseconds(), scan.header.stamp.nanoseconds() - 100_000_000)


def test_saved_map_reloads_identically_and_amcl_localizes_on_it(toured, tmp_path):
    s, _, _ = toured
    saved = s.save_map(tmp_path / "slam_lab")
    grid = s.latest("/map")
    loaded = load_map(tmp_path / "slam_lab.yaml")
    assert (loaded.info.width, loaded.info.height) == (grid.info.width, grid.info.height)
    assert loaded.info.origin.position.x == pytest.approx(grid.info.origin.position.x, abs=1e-3)
    assert np.array_equal(grid_array(loaded), grid_array(grid))
    assert saved is not None
    sc = Scenario(map=tmp_path / "slam_lab.yaml", localization="amcl", navigation=False,
                  people=False, encoder_noise="medium")
    sc.parameters = {"amcl": {"set_initial_pose": True, "initial_pose.x": 1.45,
                              "initial_pose.y": 1.0, "initial_pose.yaw": math.pi / 2}}
    a = Session(sc)
    drive_to(a, 1.45, 3.0)
    drive_to(a, 3.5, 3.3)
    est = a.tf.lookup_transform("map", "base_footprint", 0).transform.translation
    truth = a.ground_truth_pose()  # map → odom (AMCL) · odom → base (ekf) against the truth
    assert math.hypot(est.x - truth.x, est.y - truth.y) < 0.1


def test_serialized_graph_localizes_without_growing(toured, tmp_path):
    s, _, _ = toured
    path = s.serialize_map(tmp_path / "lab_graph")
    vertices = s.slam.status().vertices
    loc = Session(slam_scenario(1, "medium", parameters={"mode": "localization"}))
    loc.deserialize_map(path)
    before = grid_array(loc.latest("/map"))
    assert loc.slam.status().vertices == vertices
    truth = TruthRecorder(loc)
    drive_to(loc, 1.45, 2.8)
    drive_to(loc, 3.0, 3.4)
    assert loc.slam.status().vertices == vertices and loc.slam.scans_processed >= 3
    pose = loc.latest("/pose")
    t = truth.poses[pose.header.stamp.nanoseconds()]
    assert math.hypot(pose.pose.pose.position.x - t.x, pose.pose.pose.position.y - t.y) < 0.05
    loc.run(loc.slam.params.map_update_interval + 0.1)
    assert np.array_equal(grid_array(loc.latest("/map")), before)


@pytest.mark.parametrize("closing", [True, False])
def test_localization_started_half_a_metre_off_snaps_back(toured, tmp_path, closing):
    """slam_toolbox's localization mode told the robot is 0.5 m from where it is: the first
    scan's match against the graph (± 0.25 m sequential search) lands 12 cm off (response
    0.73); the relocalization search (the loop matcher's 8 m coarse search on the graph's
    chains, response 0.98) puts it back within 2 cm. Without loop closing there is no such
    search and the estimate stays about 12 cm off (measured 0.12, 0.12, 0.13 m)."""
    s, _, _ = toured
    path = tmp_path / "graph.npz"
    if not path.exists():
        s.serialize_map(path)
    loc = Session(slam_scenario(1, "medium", parameters={"mode": "localization",
                                                          "do_loop_closing": closing}))
    truth = TruthRecorder(loc)
    start = loc.ground_truth_pose()
    off = (start.x + 0.3, start.y + 0.4, start.yaw)  # 0.5 m off
    loc.deserialize_map(path, initial_pose=off)
    poses = []
    loc.topics.subscribe("/pose", poses.append)
    drive_to(loc, 1.45, 2.2)
    assert loc.slam.scans_processed >= 2 and len(poses) >= 2
    errors = []
    for msg in poses:
        t = truth.poses[msg.header.stamp.nanoseconds()]
        errors.append(math.hypot(msg.pose.pose.position.x - t.x, msg.pose.pose.position.y - t.y))
    if closing:
        assert loc.slam.relocalizations >= 1
        assert errors[0] < 0.05 and max(errors) < 0.05, errors  # snapped back at the first scan
    else:
        assert loc.slam.relocalizations == 0
        assert min(errors) > 0.08, errors


def test_loop_closure_reduces_the_error_of_the_same_scans():
    """Odometry alone (wheel, low slip; no scan matching), with and without loop closing: the
    simulator does not depend on SLAM, so both runs see the same scans."""
    finals, rms = {}, {}
    for closing in (False, True):
        sc = slam_scenario(0, "low", parameters={"do_loop_closing": closing,
                                                  "use_scan_matching": False})
        sc.odometry = "wheel"
        s = Session(sc)
        truth = TruthRecorder(s)
        drive_tour(s)
        e = trajectory_errors(s, truth)
        finals[closing], rms[closing] = e[-1], math.sqrt((e ** 2).mean())
        assert (s.slam.loop_closures > 0) is closing
    # measured (bench/slam.py --odometry wheel --noise low): final 0.376 → 0.012 m, rms 0.409 → 0.014 m
    assert finals[True] < 0.5 * finals[False] and rms[True] < 0.6 * rms[False], (finals, rms)


def test_pause_new_measurements_and_services_need_slam(tmp_path):
    s = Session(slam_scenario(0, "low"))
    s.run(0.5)
    assert s.slam.status().vertices == 1
    s.pause_new_measurements(True)
    drive_to(s, 1.45, 2.2)
    assert s.slam.status().vertices == 1 and s.slam.status().paused
    s.pause_new_measurements(False)
    drive_to(s, 1.45, 2.9)
    assert s.slam.status().vertices >= 2
    s.clear_changes()
    with pytest.raises(CommandError, match="pause_new_measurements: paused must be a bool"):
        s.pause_new_measurements("yes")
    plain = Session(Scenario(navigation=False, people=False))
    for call in (lambda: plain.serialize_map(tmp_path / "x"), plain.clear_changes,
                 lambda: plain.deserialize_map(tmp_path / "x.npz")):
        with pytest.raises(CommandError, match="not 'slam'"):
            call()


def test_nav2_runs_on_the_growing_map():
    s = Session("scenarios/lab_slam.yaml")
    assert s.latest("/map") is None
    s.run(1.5)
    first = s.latest("/global_costmap/costmap")
    assert first is not None and s.latest("/map") is not None
    drive_to(s, 1.45, 3.5)
    drive_to(s, 8.0, 3.5)
    s.run(1.5)
    grown = s.latest("/map")
    assert grown.info.width * grown.info.height >= first.info.width * first.info.height
    costmap = s.latest("/global_costmap/costmap")
    assert (costmap.info.width, costmap.info.height) == (grown.info.width, grown.info.height)
    s.go_to_pose(4.0, 3.4, math.pi)
    assert str(s.run_until_complete(120)).endswith("SUCCEEDED")
    p = s.ground_truth_pose()
    assert math.hypot(p.x - 4.0, p.y - 3.4) < 0.3
