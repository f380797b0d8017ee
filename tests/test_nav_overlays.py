"""The navigation overlays' maths (ray ∩ floor, costmap colours, placing grids, footprints and
obstacles), the navigation panel's texts, and the overlays and floor tools on a running
workbench without a browser."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app import nav_overlays as ov
from app.nav_panel import ERROR_CODE_NAMES, result_text, task_poses
from app.server import Workbench
from core.geometry import Pose2D
from core.nav.actions import GoalHandle, GoalStatus, Result
from core.nav.costmap_2d import (INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION,
                                 Costmap2D)
from core.nav.footprint import P3DX_FOOTPRINT
from core.scenario import Scenario
from core.session import Session

# --- ray / floor ---------------------------------------------------------------------------


def test_ray_meets_the_floor_where_expected():
    # from (1, -4, 3) towards (2, 2, 0): direction (1, 6, -3)
    assert ov.ray_floor_intersection((1, -4, 3), (1, 6, -3)) == pytest.approx((2.0, 2.0))
    assert ov.ray_floor_intersection((1, -4, 3), (2, 12, -6)) == pytest.approx((2.0, 2.0))
    # a plane above the floor: halfway down
    assert ov.ray_floor_intersection((1, -4, 3), (1, 6, -3), z=1.5) == pytest.approx((1.5, -1.0))


def test_rays_that_never_reach_the_floor_give_none():
    assert ov.ray_floor_intersection((0, 0, 2), (1, 0, 0)) is None      # parallel
    assert ov.ray_floor_intersection((0, 0, 2), (0, 0.3, 1)) is None    # looking up
    assert ov.ray_floor_intersection((0, 0, -1), (0, 0, -1)) is None    # under the floor, down


def test_a_drag_point_on_the_camera_plane_is_brought_down_to_the_floor():
    eye = np.array([0.0, -6.0, 3.0])
    floor = np.array([1.5, 2.0, 0.0])
    on_drag_plane = eye + 0.4 * (floor - eye)  # somewhere along the line of sight
    assert ov.floor_point_through(eye, on_drag_plane) == pytest.approx((1.5, 2.0))


def test_heading_of_a_drag_and_a_click():
    assert ov.heading((1, 1), (1, 3)) == pytest.approx(math.pi / 2)
    assert ov.heading((1, 1), (0, 1)) == pytest.approx(math.pi)
    assert ov.heading((1, 1), (1.01, 1.0), min_length=0.05) is None  # too short: a click


# --- costmap colours ---------------------------------------------------------------------


def test_costmap_colours_follow_the_nav2_rviz_convention():
    alpha = round(255 * ov.OVERLAY_ALPHA)
    data = np.array([[0, 1, 128, 252, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION]],
                    dtype=np.uint8)
    rgba = ov.costmap_rgba(data)
    assert rgba.shape == (1, 7, 4) and rgba.dtype == np.uint8
    assert rgba[0, 0, 3] == 0                                # free space: see-through
    assert tuple(rgba[0, 5]) == (255, 0, 255, alpha)         # lethal: magenta
    assert tuple(rgba[0, 4]) == (0, 255, 255, alpha)         # inscribed: cyan
    assert rgba[0, 6, 3] == 0                                # unknown: transparent by default
    # cost 128 → OccupancyGrid 50 (Nav2's translation) → halfway along blue → red
    assert tuple(rgba[0, 2]) == (127, 0, 128, alpha)
    grey = ov.costmap_rgba(data, unknown_visible=True)
    assert tuple(grey[0, 6, :3]) == (112, 137, 134) and 0 < grey[0, 6, 3] < alpha


def test_inflated_costs_ramp_from_blue_to_red():
    rgba = ov.costmap_rgba(np.arange(1, 253, dtype=np.uint8)[None, :])
    red, blue = rgba[0, :, 0].astype(int), rgba[0, :, 2].astype(int)
    assert np.all(np.diff(red) >= 0) and np.all(np.diff(blue) <= 0)
    assert red[0] < 10 and blue[0] > 245 and red[-1] > 245 and blue[-1] < 10


def test_upsampling_keeps_cells_crisp_and_rows_in_costmap_order():
    data = np.zeros((3, 5), dtype=np.uint8)
    data[0, 1] = LETHAL_OBSTACLE   # row 0: the row at the costmap origin (viser draws it at −y)
    rgba = ov.costmap_rgba(data, upsample=4)
    assert rgba.shape == (12, 20, 4)
    block = rgba[0:4, 4:8]
    assert np.all(block[..., 0] == 255) and np.all(block[..., 3] > 0)
    assert np.count_nonzero(rgba[..., 3]) == 16           # exactly one cell, 4 × 4 pixels
    with pytest.raises(ValueError, match="2D"):
        ov.costmap_rgba(np.zeros(5, dtype=np.uint8))


def test_upsample_factor_caps_the_image_size():
    assert ov.upsample_factor(60, 60) == 4        # the local costmap: 240 px
    assert ov.upsample_factor(254, 174) == 4      # the lab's global costmap: 1016 px
    assert ov.upsample_factor(400, 100) == 2
    assert ov.upsample_factor(3000, 10) == 1


# --- placing things ----------------------------------------------------------------------


def test_costmap_image_is_centred_on_the_grid_in_the_fixed_frame():
    costmap = Costmap2D(60, 40, 0.05, origin_x=1.0, origin_y=2.0, frame_id="odom")  # 3 × 2 m
    # odom at (10, 0) turned 90°: the grid centre (2.5, 3.0) in odom is (7.0, 2.5) in map
    x, y, yaw = ov.grid_image_pose(costmap, Pose2D(10.0, 0.0, math.pi / 2))
    assert (x, y, yaw) == pytest.approx((7.0, 2.5, math.pi / 2))
    assert ov.grid_image_pose(costmap, Pose2D()) == pytest.approx((2.5, 3.0, 0.0))


def test_footprint_polygon_is_placed_at_the_robot():
    robot = Pose2D(2.0, 3.0, math.pi / 2)
    placed = ov.transform_points(P3DX_FOOTPRINT, robot)
    # facing +y: the front edge (x = 0.21 in base_link) is at y = 3.21, the rear at 3 − 0.301
    assert placed[:, 1].max() == pytest.approx(3.21)
    assert placed[:, 1].min() == pytest.approx(3.0 - 0.301)
    assert placed[:, 0].max() == pytest.approx(2.2) and placed[:, 0].min() == pytest.approx(1.8)
    segments = ov.polygon_segments(placed, z=0.02)
    assert segments.shape == (len(P3DX_FOOTPRINT), 2, 3)
    assert np.allclose(segments[-1, 1, :2], placed[0])     # closed
    assert np.allclose(segments[:-1, 1], segments[1:, 0])  # each edge starts where one ends
    assert np.all(segments[..., 2] == 0.02)


def test_polylines_and_pose_arrows():
    segs = ov.polyline_segments(np.array([[0, 0], [1, 0], [1, 2]]), z=0.1)
    assert segs.shape == (2, 2, 3)
    assert np.allclose(segs[1], [[1, 0, 0.1], [1, 2, 0.1]])
    assert ov.polyline_segments(np.array([[0, 0]]), 0.1).shape == (0, 2, 3)
    arrows = ov.pose_arrows([(1.0, 2.0, math.pi / 2)], z=0.05, length=0.5)
    assert np.allclose(arrows[0], [[1, 2, 0.05], [1, 2.5, 0.05]])


def test_obstacle_prism_is_closed_and_faces_outwards():
    box = np.array([[2.7, 3.6], [2.7, 4.2], [3.3, 4.2], [3.3, 3.6]])  # clockwise on purpose
    vertices, faces = ov.prism_mesh(box, 0.5)
    assert vertices.shape == (8, 3) and faces.shape == (12, 3)
    tri = vertices[faces].astype(float)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centroid = vertices.mean(axis=0)
    outward = np.einsum("ij,ij->i", normals, tri.mean(axis=1) - centroid)
    assert np.all(outward > 0)
    # divergence theorem: the enclosed volume is area × height = 0.36 × 0.5
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    assert volume == pytest.approx(0.18)
    with pytest.raises(ValueError, match="3 vertices"):
        ov.prism_mesh(box[:2], 0.5)


# --- panel texts -------------------------------------------------------------------------


def test_result_text_names_the_error_code():
    assert ERROR_CODE_NAMES[104] == "FollowPath.PATIENCE_EXCEEDED"
    assert ERROR_CODE_NAMES[9001] == "NavigateToPose.FAILED_TO_LOAD_BEHAVIOR_TREE"
    assert ERROR_CODE_NAMES[603] == "FollowWaypoints.STOP_ON_FAILURE"
    handle = GoalHandle("navigate_to_pose", None, 1)
    assert result_text(handle) == "running"
    handle.status, handle.result = GoalStatus.STATUS_ABORTED, Result(208, "no valid path found")
    text = result_text(handle)
    assert "FAILED" in text and "error 208 (ComputePathToPose.NO_VALID_PATH)" in text
    assert text.endswith("no valid path found")
    handle.status = GoalStatus.STATUS_SUCCEEDED
    assert "SUCCEEDED" in result_text(handle)
    handle.status = GoalStatus.STATUS_CANCELED
    assert "CANCELED" in result_text(handle)
    assert result_text(None) == "—"


# --- on a running workbench (no browser) ---------------------------------------------------


@pytest.fixture(scope="module")
def workbench():
    wb = Workbench(Session(Scenario(people=False)), port=0, speed=0.0)
    yield wb
    wb.stop()


def run(wb: Workbench, seconds: float) -> None:
    """Apply posted commands, step, and refresh the page, in the loop's own way."""
    wb.loop.request_step(seconds)
    wb.loop.iterate(0.0)
    for _ in range(ov.COSTMAP_EVERY):
        wb.loop._refresh()


def test_goal_tool_sends_a_goal_and_overlays_follow(workbench):
    wb, panel, overlays = workbench, workbench.nav_panel, workbench.nav_overlays
    panel.set_tool("Goal")
    assert wb.server.scene.get_handle_by_name("/nav/tool_surface") is not None
    panel.apply_tool((1.45, 2.6), (2.45, 2.6))   # press at the goal, drag east
    assert panel.tool == "Orbit"                  # one goal per pick, as RViz
    run(wb, 1.0)
    session = wb.session
    goal = session.current_task.goal.pose
    assert (goal.pose.position.x, goal.pose.position.y) == pytest.approx((1.45, 2.6))
    assert goal.pose.orientation.yaw() == pytest.approx(0.0, abs=1e-9)
    assert "NavigateToPose" in panel.status.content and "distance remaining" in panel.status.content
    # the plan line is the /plan path
    plan = session.latest("/plan")
    assert overlays.plan.visible
    assert np.allclose(overlays.plan.points[0, 0, :2], ov.path_points(plan)[0], atol=1e-5)
    assert np.allclose(overlays.plan.points[-1, 1, :2], ov.path_points(plan)[-1], atol=1e-5)
    # the footprint polygon is drawn in the robot frame, which sits at map → base_footprint
    robot = session.ground_truth_pose()
    assert overlays.base_frame.position[:2] == pytest.approx((robot.x, robot.y), abs=1e-6)
    assert np.allclose(overlays.base_frame.wxyz, ov.yaw_wxyz(robot.yaw), atol=1e-6)
    assert np.allclose(overlays.footprint.points[:, 0, :2], session.nav.local_costmap.footprint,
                       atol=1e-6)
    # the local costmap image sits on its grid in odom, under the frame at map → odom
    local = session.nav.local_costmap.costmap
    odom = overlays.frame_pose(session, "odom")
    assert overlays.odom_frame.position[:2] == pytest.approx((odom.x, odom.y), abs=1e-6)
    x, y, _ = ov.grid_image_pose(local, Pose2D())
    assert overlays.local_costmap.handle.name == "/nav/odom/local_costmap"
    assert overlays.local_costmap.handle.position[:2] == pytest.approx((x, y), abs=1e-5)
    assert overlays.local_costmap.handle.image.shape == (local.size_y * 4, local.size_x * 4, 4)
    # ... at the centre of the grid's middle cells, which is near the robot (rolling window)
    assert (x, y) == pytest.approx(local.map_to_world((local.size_x - 1) / 2,
                                                      (local.size_y - 1) / 2), abs=1e-9)
    in_odom = ov.transform_points(np.array([[robot.x, robot.y]]), odom.inverse())[0]
    assert math.hypot(in_odom[0] - x, in_odom[1] - y) < 2 * local.resolution
    assert overlays.trajectory.visible
    assert overlays.trajectory.points[0, 0, :2] == pytest.approx(
        session.nav.controller_server.controllers["FollowPath"].local_trajectory[0][:2], abs=1e-5)
    assert overlays.goal.visible
    for _ in range(30):
        if session.is_task_complete():
            break
        run(wb, 1.0)
    assert "SUCCEEDED" in panel.status.content
    assert not overlays.trajectory.visible  # the controller is idle again


def test_click_goal_faces_away_from_the_robot(workbench):
    panel, session = workbench.nav_panel, workbench.session
    robot = session.ground_truth_pose()
    panel.set_tool("Goal")
    panel.apply_tool((robot.x + 1.0, robot.y + 1.0), None)  # a click, no drag
    run(workbench, 0.1)
    yaw = session.current_task.goal.pose.pose.orientation.yaw()
    assert yaw == pytest.approx(math.pi / 4, abs=1e-6)
    panel._post(lambda s: s.cancel_task())
    run(workbench, 0.2)
    assert "CANCELED" in panel.status.content


def test_obstacle_tool_drops_boxes_and_walls(workbench):
    panel, session, overlays = workbench.nav_panel, workbench.session, workbench.nav_overlays
    panel.set_tool("Obstacle")
    panel.apply_tool((5.0, 5.0), None)            # a click: a 0.6 × 0.6 box
    panel.apply_tool((6.0, 6.0), (7.0, 6.0))      # a drag: a 1.0 m wall, 0.6 m thick
    run(workbench, 0.1)
    boxes = session.obstacles()
    assert len(boxes) == 2
    assert boxes[0].mean(axis=0) == pytest.approx((5.0, 5.0))
    assert np.ptp(boxes[0], axis=0) == pytest.approx((0.6, 0.6))
    assert boxes[1].mean(axis=0) == pytest.approx((6.5, 6.0))
    assert np.ptp(boxes[1], axis=0) == pytest.approx((1.0, 0.6))
    assert overlays.obstacle_node_names == ["/nav/obstacles/0", "/nav/obstacles/1"]
    assert "2 obstacles" in panel.obstacle_count.content
    panel._post(lambda s: s.clear_obstacles())
    run(workbench, 0.1)
    assert overlays.obstacle_node_names == [] and session.obstacles() == []
    panel.set_tool("Orbit")
    assert workbench.server.scene.get_handle_by_name("/nav/tool_surface") is None


def test_waypoints_collect_then_start(workbench):
    panel, session = workbench.nav_panel, workbench.session
    panel.set_tool("Waypoint")
    panel.apply_tool((1.45, 3.9), None)
    panel.apply_tool((3.0, 3.9), (3.0, 4.9))
    run(workbench, 0.1)
    assert [p[:2] for p in panel.waypoints] == [(1.45, 3.9), (3.0, 3.9)]
    assert panel.waypoints[1][2] == pytest.approx(math.pi / 2)
    assert "2. (3.00, 3.90, 90°)" in panel.waypoint_list.content
    panel.start_waypoints("follow_waypoints")
    run(workbench, 0.5)
    assert session.current_task.action == "follow_waypoints" and panel.waypoints == []
    assert [p[:2] for p in task_poses(session.current_task)] == [(1.45, 3.9), (3.0, 3.9)]
    assert "FollowWaypoints" in panel.status.content and "waypoint | 1 / 2" in panel.status.content
    panel._post(lambda s: s.cancel_task())
    run(workbench, 0.2)


def test_a_failing_command_shows_in_the_panel_and_the_loop_goes_on(workbench):
    panel = workbench.nav_panel
    panel.start_waypoints("go_through_poses")  # no waypoints collected
    run(workbench, 0.1)
    assert "no waypoints" in panel.status.content
    assert workbench.loop.last_error is None
