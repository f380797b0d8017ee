"""The navigation overlays' maths (ray ∩ floor, OccupancyGrid colours, placing grids, footprints
and obstacles), the navigation panel's texts, the overlays drawing what known messages on
their topics carry, and the overlays and floor tools on a running workbench without a browser."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app import nav_overlays as ov
from app.nav_panel import ERROR_CODE_NAMES, result_text, task_poses
from app.scene import grid_centre
from app.server import Workbench
from core.geometry import Pose2D
from core.messages import (Header, MapMetaData, OccupancyGrid, Path, Point, Point32, PointStamped,
                           Polygon, PolygonStamped, Pose, PoseStamped, Time)
from core.nav.actions import GoalHandle, GoalStatus, Result
from core.nav.costmap_2d import (COST_TRANSLATION_TABLE, INSCRIBED_INFLATED_OBSTACLE,
                                 LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D)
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


# --- OccupancyGrid colours ------------------------------------------------------------------


def test_costmap_colours_follow_the_nav2_rviz_convention():
    alpha = round(255 * ov.OVERLAY_ALPHA)
    values = np.array([[0, 1, 50, 98, 99, 100, -1]], dtype=np.int8)  # what Nav2 publishes
    rgba = ov.costmap_rgba(values)
    assert rgba.shape == (1, 7, 4) and rgba.dtype == np.uint8
    assert rgba[0, 0, 3] == 0                                # free space: see-through
    assert tuple(rgba[0, 5]) == (255, 0, 255, alpha)         # 100, lethal: magenta
    assert tuple(rgba[0, 4]) == (0, 255, 255, alpha)         # 99, inscribed: cyan
    assert rgba[0, 6, 3] == 0                                # -1, unknown: transparent by default
    assert tuple(rgba[0, 2]) == (127, 0, 128, alpha)         # 50: halfway along blue → red
    assert tuple(rgba[0, 1]) == (2, 0, 253, alpha) and tuple(rgba[0, 3]) == (249, 0, 6, alpha)
    grey = ov.costmap_rgba(values, unknown_visible=True)
    assert tuple(grey[0, 6, :3]) == (112, 137, 134) and 0 < grey[0, 6, 3] < alpha


def test_nav2_costs_through_the_translation_table_keep_their_colours():
    """What the page drew from the costmap's cells before, it draws now from the
    OccupancyGrid Nav2 publishes: cost 128 → 50, 253 → 99, 254 → 100, 255 → -1."""
    costs = np.array([[0, 1, 128, 252, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE,
                       NO_INFORMATION]], dtype=np.uint8)
    values = COST_TRANSLATION_TABLE[costs]
    assert values.tolist() == [[0, 1, 50, 98, 99, 100, -1]]
    rgba = ov.costmap_rgba(values)
    assert tuple(rgba[0, 2, :3]) == (127, 0, 128)
    assert rgba[0, 6, 3] == 0 and tuple(rgba[0, 5, :3]) == (255, 0, 255)


def test_inflated_costs_ramp_from_blue_to_red():
    rgba = ov.costmap_rgba(np.arange(1, 99, dtype=np.int8)[None, :])
    red, blue = rgba[0, :, 0].astype(int), rgba[0, :, 2].astype(int)
    assert np.all(np.diff(red) > 0) and np.all(np.diff(blue) < 0)
    assert red[0] < 10 and blue[0] > 245 and red[-1] > 245 and blue[-1] < 10


def test_bytes_no_costmap_sends_are_transparent():
    rgba = ov.costmap_rgba(np.array([[101, 127, -100, -2]], dtype=np.int8))
    assert np.all(rgba[..., 3] == 0)


def test_upsampling_keeps_cells_crisp_and_rows_in_grid_order():
    cells = np.zeros((3, 5), dtype=np.int8)
    cells[0, 1] = 100   # row 0: the row at the grid origin (viser draws it at −y)
    rgba = ov.costmap_rgba(cells, upsample=4)
    assert rgba.shape == (12, 20, 4)
    block = rgba[0:4, 4:8]
    assert np.all(block[..., 0] == 255) and np.all(block[..., 3] > 0)
    assert np.count_nonzero(rgba[..., 3]) == 16           # exactly one cell, 4 × 4 pixels
    with pytest.raises(ValueError, match="2D"):
        ov.costmap_rgba(np.zeros(5, dtype=np.int8))


def test_the_image_buffer_is_reused():
    cells = np.zeros((3, 5), dtype=np.int8)
    first = ov.costmap_rgba(cells, upsample=2)
    cells[2, 4] = 100
    again = ov.costmap_rgba(cells, upsample=2, out=first)
    assert again is first and tuple(again[5, 9]) == (255, 0, 255, round(255 * ov.OVERLAY_ALPHA))
    other = ov.costmap_rgba(cells, upsample=3, out=first)   # another shape: a new buffer
    assert other is not first and other.shape == (9, 15, 4)


def test_occupancy_cells_view_the_grid_without_a_copy():
    data = np.array([0, 100, -1, 50, 0, 99], dtype=np.int8)
    grid = OccupancyGrid(info=MapMetaData(resolution=0.1, width=3, height=2), data=data)
    cells = ov.occupancy_cells(grid)
    assert cells.shape == (2, 3) and np.shares_memory(cells, data)
    assert cells.tolist() == [[0, 100, 255], [50, 0, 99]]  # -1 is the byte 255
    listed = OccupancyGrid(info=grid.info, data=data.tolist())
    assert np.array_equal(ov.occupancy_cells(listed), cells)
    with pytest.raises(ValueError, match="6 cells in data, but info says 4 x 2"):
        ov.occupancy_cells(OccupancyGrid(info=MapMetaData(resolution=0.1, width=4, height=2),
                                         data=data))


def test_upsample_factor_caps_the_image_size():
    assert ov.upsample_factor(60, 60) == 4        # the local costmap: 240 px
    assert ov.upsample_factor(254, 174) == 4      # the lab's global costmap: 1016 px
    assert ov.upsample_factor(400, 100) == 2
    assert ov.upsample_factor(3000, 10) == 1


# --- placing things ----------------------------------------------------------------------


def test_a_grid_image_is_centred_on_the_grid_in_its_frame():
    costmap = Costmap2D(60, 40, 0.05, origin_x=1.0, origin_y=2.0, frame_id="odom")  # 3 × 2 m
    info = costmap.to_occupancy_grid().info
    assert grid_centre(info) == Pose2D(2.5, 3.0, 0.0)
    # an origin turned 90°: the centre is 1.5 m along the grid's x (+y) and 1 m along its y (−x)
    info.origin = Pose2D(1.0, 2.0, math.pi / 2).to_pose()
    centre = grid_centre(info)
    assert (centre.x, centre.y, centre.yaw) == pytest.approx((0.0, 3.5, math.pi / 2))


def test_footprint_polygon_is_placed_at_the_robot():
    msg = PolygonStamped(header=Header(frame_id="base_footprint"),
                         polygon=Polygon([Point32(x, y) for x, y in P3DX_FOOTPRINT]))
    local = ov.polygon_points(msg)
    assert np.allclose(local, P3DX_FOOTPRINT)
    robot = Pose2D(2.0, 3.0, math.pi / 2)
    placed = np.array([(q.x, q.y) for q in (robot.compose(Pose2D(x, y)) for x, y in local)])
    # facing +y: the front edge (x = 0.21 in base_link) is at y = 3.21, the rear at 3 − 0.301
    assert placed[:, 1].max() == pytest.approx(3.21)
    assert placed[:, 1].min() == pytest.approx(3.0 - 0.301)
    assert placed[:, 0].max() == pytest.approx(2.2) and placed[:, 0].min() == pytest.approx(1.8)
    segments = ov.polygon_segments(local, z=0.02)
    assert segments.shape == (len(P3DX_FOOTPRINT), 2, 3)
    assert np.allclose(segments[-1, 1, :2], local[0])      # closed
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


# --- the overlays draw what their topics carry (no Nav2 stack: the test publishes) ---------


def stamped(session: Session, frame: str) -> Header:
    return Header(stamp=Time.from_nanoseconds(session.now_ns()), frame_id=frame)


def path_msg(session: Session, frame: str, points) -> Path:
    return Path(header=stamped(session, frame),
                poses=[PoseStamped(header=stamped(session, frame), pose=Pose2D(x, y).to_pose())
                       for x, y in points])


def tf_pose(session: Session, frame: str) -> Pose2D:
    return Pose2D.from_transform(session.tf.lookup_transform("map", frame, Time()).transform)


@pytest.fixture()
def bare():
    """A workbench whose session runs no Nav2 stack and no people: what the overlays show
    comes only from the messages a test publishes."""
    wb = Workbench(Session(Scenario(navigation=False, people=False, odometry="wheel")), port=0, speed=0.0)
    run(wb, 0.2)
    yield wb
    wb.stop()


def test_plan_and_local_plan_are_drawn_in_their_frames(bare):
    session, overlays = bare.session, bare.nav_overlays
    plan = [(1.45, 1.0), (2.0, 1.5), (3.0, 1.5)]
    local = [(0.0, 0.0), (0.3, 0.05), (0.6, 0.2)]      # in odom
    session.topics.publish("/plan", path_msg(session, "map", plan), "test")
    session.topics.publish("/local_plan", path_msg(session, "odom", local), "test")
    bare.loop._refresh()
    assert overlays.plan.handle.name == "/nav/tf/map/plan" and overlays.plan.visible
    assert np.allclose(overlays.plan.handle.points[:, 0, :2], plan[:-1])
    assert np.allclose(overlays.plan.handle.points[-1, 1], (*plan[-1], ov.Z_PLAN))
    handle = overlays.local_plan.handle
    assert handle.name == "/nav/tf/odom/local_plan" and handle.visible
    assert np.allclose(handle.points[:, 0, :2], local[:-1])
    assert np.allclose(handle.points[:, :, 2], ov.Z_TRAJECTORY)
    odom = tf_pose(session, "odom")                     # (1.45, 1.0) turned 90° at the start
    node = overlays.frames.handles["odom"]
    assert node.position[:2] == pytest.approx((odom.x, odom.y), abs=1e-6)
    assert np.allclose(node.wxyz, ov.yaw_wxyz(odom.yaw), atol=1e-6)
    assert abs(odom.yaw - math.pi / 2) < 1e-6           # so the frame matters
    # the local plan stops when the controller stops: gone STALE_AFTER_S later
    run(bare, ov.STALE_AFTER_S + 0.1)
    assert not overlays.local_plan.visible and overlays.plan.visible
    session.topics.publish("/local_plan", path_msg(session, "odom", local[:2]), "test")
    bare.loop._refresh()
    assert overlays.local_plan.visible and len(overlays.local_plan.handle.points) == 1


def test_a_path_in_an_unknown_frame_is_not_drawn(bare):
    session, overlays = bare.session, bare.nav_overlays
    session.topics.publish("/plan", path_msg(session, "nowhere", [(0, 0), (1, 1)]), "test")
    bare.loop._refresh()
    assert not overlays.plan.visible
    session.topics.publish("/plan", path_msg(session, "map", []), "test")   # an empty plan
    bare.loop._refresh()
    assert not overlays.plan.visible


def test_carrot_and_footprint_follow_their_topics(bare):
    session, overlays = bare.session, bare.nav_overlays
    session.send_cmd_vel(0.5, 0.0)   # away from the odom origin, so the frames differ
    run(bare, 1.0)
    session.topics.publish("/lookahead_point", PointStamped(
        header=stamped(session, "base_footprint"), point=Point(0.6, -0.1, 0.0)), "test")
    # Nav2 sends the footprint placed at the robot, in the costmap's frame (odom)
    robot = Pose2D.from_transform(session.tf.lookup_transform(
        "odom", "base_footprint", session.clock.now()).transform)
    assert robot.x > 0.05
    corners = [(0.3, 0.2), (-0.3, 0.2), (-0.3, -0.2), (0.3, -0.2)]
    placed = [robot.compose(Pose2D(x, y)) for x, y in corners]
    session.topics.publish("/local_costmap/published_footprint", PolygonStamped(
        header=stamped(session, "odom"), polygon=Polygon([Point32(p.x, p.y) for p in placed])),
        "test")
    bare.loop._refresh()
    carrot = overlays.carrot.handle
    assert carrot.name == "/nav/tf/base_footprint/carrot" and carrot.visible
    assert carrot.position == pytest.approx((0.6, -0.1, ov.Z_TRAJECTORY))
    base = tf_pose(session, "base_footprint")
    assert overlays.frames.handles["base_footprint"].position[:2] == pytest.approx((base.x, base.y))
    # ... drawn in the robot's frame (brought there through TF at its stamp), it moves with
    # the robot between two messages and is re-sent only when its shape changes
    footprint = overlays.footprint.handle
    assert footprint.name == "/nav/tf/base_footprint/footprint" and footprint.visible
    assert np.allclose(footprint.points[:, 0, :2], corners, atol=1e-9)
    assert len(footprint.points) == 4
    sent = footprint.points.copy()
    footprint.points = np.zeros((1, 2, 3))   # what the page would show if it were sent again
    session.topics.publish("/local_costmap/published_footprint", PolygonStamped(
        header=stamped(session, "odom"), polygon=Polygon([Point32(p.x + 1e-4, p.y)
                                                          for p in placed])), "test")
    bare.loop._refresh()
    assert len(footprint.points) == 1        # the same outline within 2 mm: not re-sent
    footprint.points = sent
    overlays.set_visibility(footprint=False, trajectory=False)
    bare.loop._refresh()
    assert not overlays.footprint.visible and not overlays.carrot.visible
    overlays.set_visibility(footprint=True, trajectory=True)
    bare.loop._refresh()
    assert overlays.footprint.visible and overlays.carrot.visible   # the same messages again


def test_costmaps_are_drawn_from_the_occupancy_grids(bare):
    session, overlays = bare.session, bare.nav_overlays
    values = np.zeros((40, 60), dtype=np.int8)
    values[10, 20], values[11, 20], values[0, 0] = 100, 99, -1
    grid = OccupancyGrid(header=stamped(session, "odom"),
                         info=MapMetaData(resolution=0.05, width=60, height=40,
                                          origin=Pose(position=Point(-1.0, -0.5))),
                         data=values.reshape(-1))
    session.topics.publish("/local_costmap/costmap", grid, "test")
    overlays.set_visibility(global_costmap=True)
    session.topics.publish("/global_costmap/costmap", OccupancyGrid(
        header=stamped(session, "map"), info=MapMetaData(resolution=0.1, width=2, height=1,
                                                         origin=Pose(position=Point(3.0, 4.0))),
        data=[0, 50]), "test")
    bare.loop._refresh()
    image = overlays.local_costmap.handle
    assert image.name == "/nav/tf/odom/local_costmap" and image.visible
    assert image.image.shape == (160, 240, 4)            # 4 pixels a cell
    assert image.position == pytest.approx((0.5, 0.5, ov.Z_LOCAL_COSTMAP))  # the grid's centre
    assert (image.render_width, image.render_height) == pytest.approx((3.0, 2.0))
    # the local costmap has its own palette (lethal dark red, inscribed yellow)
    assert tuple(image.image[40, 80]) == tuple(ov.LOCAL_COSTMAP_PALETTE[100])            # (20, 10)
    assert tuple(image.image[40, 80]) == (140, 0, 0, round(255 * ov.OVERLAY_ALPHA))
    assert tuple(image.image[44, 80, :3]) == (255, 225, 0)                              # (20, 11)
    assert np.count_nonzero(image.image[..., 3]) == 2 * 16   # unknown stays transparent
    # the global costmap (in the fixed frame) is painted into the one floor plane, a pixel a cell
    layer = bare.scene.floor.layers["global_costmap"]
    assert overlays.global_costmap.handle is None and bare.scene.floor.shows("global_costmap")
    assert layer.image.shape == (1, 2, 4) and tuple(layer.image[0, 1, :3]) == (127, 0, 128)
    assert layer.centre == pytest.approx((3.1, 4.05)) and layer.width == pytest.approx(0.2)
    # the same cells published again are not sent again; new cells are, into the same buffer
    sends, buffer = overlays.local_costmap.sends, image.image
    session.topics.publish("/local_costmap/costmap", OccupancyGrid(
        header=grid.header, info=grid.info, data=values.reshape(-1).copy()), "test")
    run(bare, 0.0)
    assert overlays.local_costmap.sends == sends
    values[10, 20] = 0
    session.topics.publish("/local_costmap/costmap", OccupancyGrid(
        header=grid.header, info=grid.info, data=values.reshape(-1).copy()), "test")
    run(bare, 0.0)
    assert overlays.local_costmap.sends == sends + 1 and overlays.local_costmap.handle is image
    assert image.image is buffer and image.image[40, 80, 3] == 0
    assert bare.nav_panel.checkboxes["global_costmap"].value  # the panel shows what is drawn
    overlays.set_visibility(local_costmap=False, global_costmap=False)
    bare.loop._refresh()
    assert not image.visible and not bare.scene.floor.shows("global_costmap")
    assert not bare.nav_panel.checkboxes["local_costmap"].value
    overlays.set_visibility(local_costmap=True)


def test_a_reset_forgets_what_the_topics_had_shown(bare):
    session, overlays = bare.session, bare.nav_overlays
    session.topics.publish("/plan", path_msg(session, "map", [(1, 1), (2, 2)]), "test")
    bare.loop._refresh()
    assert overlays.plan.visible
    bare.sim_panel.request_reset()
    bare.loop.iterate(1.0)
    assert session.time == 0.0 and not overlays.plan.visible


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
    # the plan line is the /plan path, drawn in its frame
    plan = session.latest("/plan")
    assert overlays.plan.visible and overlays.plan.handle.name == "/nav/tf/map/plan"
    assert np.allclose(overlays.plan.handle.points[0, 0, :2], ov.path_points(plan)[0], atol=1e-5)
    assert np.allclose(overlays.plan.handle.points[-1, 1, :2], ov.path_points(plan)[-1], atol=1e-5)
    # the footprint is /local_costmap/published_footprint (in odom), drawn in the robot frame:
    # brought back to its frame through TF at its stamp, it is the published polygon
    footprint = session.latest("/local_costmap/published_footprint")
    assert footprint.header.frame_id == "odom"
    drawn = overlays.footprint.handle
    assert drawn.name == "/nav/tf/base_footprint/footprint" and drawn.visible
    t = session.tf.lookup_transform("odom", "base_footprint", footprint.header.stamp)
    back = [Pose2D.from_transform(t.transform).compose(Pose2D(x, y))
            for x, y in drawn.points[:, 0, :2]]
    assert np.allclose([(p.x, p.y) for p in back], ov.polygon_points(footprint), atol=2e-3)
    robot = session.ground_truth_pose()
    base = overlays.frames.handles["base_footprint"]
    assert base.position[:2] == pytest.approx((robot.x, robot.y), abs=1e-6)
    # ... it surrounds the robot's origin, with the P3DX's front 0.21 m ahead and rear 0.301 m
    # behind, plus the costmap's footprint_padding
    xs = drawn.points[:, 0, 0]
    assert 0.21 <= xs.max() < 0.25 and -0.34 < xs.min() <= -0.301
    # the local costmap image is the /local_costmap/costmap grid, centred on it in odom
    grid = session.latest("/local_costmap/costmap")
    image = overlays.local_costmap.handle
    assert image.name == "/nav/tf/odom/local_costmap" and grid.header.frame_id == "odom"
    centre = grid_centre(grid.info)
    assert image.position[:2] == pytest.approx((centre.x, centre.y), abs=1e-6)
    assert image.image.shape == (grid.info.height * 4, grid.info.width * 4, 4)
    lethal = np.argwhere(ov.occupancy_cells(grid) == 100)
    if len(lethal):
        my, mx = lethal[0]
        assert tuple(image.image[4 * my, 4 * mx, :3]) == tuple(ov.LOCAL_COSTMAP_PALETTE[100][:3])
    # ... a rolling window: its centre is near where the robot was when it was published
    then = session.tf.lookup_transform("odom", "base_footprint", grid.header.stamp)
    at = Pose2D.from_transform(then.transform)
    assert math.hypot(at.x - centre.x, at.y - centre.y) < 2 * grid.info.resolution
    # the local plan and the carrot are /local_plan and /lookahead_point
    local = session.latest("/local_plan")
    assert overlays.local_plan.visible
    assert overlays.local_plan.handle.name == f"/nav/tf/{local.header.frame_id}/local_plan"
    assert overlays.local_plan.handle.points[0, 0, :2] == pytest.approx(
        ov.path_points(local)[0], abs=1e-5)
    carrot = session.latest("/lookahead_point")
    assert overlays.carrot.visible
    assert overlays.carrot.handle.position[:2] == pytest.approx((carrot.point.x, carrot.point.y))
    assert overlays.goal.visible
    for _ in range(30):
        if session.is_task_complete():
            break
        run(wb, 1.0)
    assert "SUCCEEDED" in panel.status.content
    run(wb, 1.0)
    assert not overlays.local_plan.visible and not overlays.carrot.visible  # controller idle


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


def test_cells_beyond_the_world_walls_are_not_drawn_and_each_costmap_has_a_legend():
    """A grid reaching past the world's bounds: those cells are left out of the image (the
    inflation Nav2 spreads into unknown space outside the south wall), the others kept."""
    from core.geometry import Pose2D

    info = MapMetaData(resolution=0.1, width=4, height=3, origin=Pose(position=Point(-0.2, -0.2)))
    outside = ov.cells_outside(info, Pose2D(), (-0.1, -0.1, 12.0, 8.0))
    # cell centres x -0.15, -0.05, 0.05, 0.15; y -0.15, -0.05, 0.05
    assert outside[0].all() and outside[:, 0].all()
    assert not outside[1:, 1:].any()
    # the same grid in a frame 1 m east: its first column comes inside
    moved = ov.cells_outside(info, Pose2D(1.0, 0.0, 0.0), (-0.1, -0.1, 12.0, 8.0))
    assert not moved[1:].any() and moved[0].all()
    legend = ov.costmap_legend_html("Local costmap", ov.LOCAL_COSTMAP_TOPIC, ov.LOCAL_COSTMAP_PALETTE)
    assert "rgba(140,0,0,0.70)" in legend and "lethal (100)" in legend
    glob = ov.costmap_legend_html("Global costmap", ov.GLOBAL_COSTMAP_TOPIC, ov.COSTMAP_PALETTE)
    assert "rgba(255,0,255,0.70)" in glob and "rgba(0,255,255,0.70)" in glob
