"""The page reads what RViz would read: the simulator publishes the people as a
visualization_msgs/MarkerArray and its collision count as std_msgs/UInt32, the scene and the
status line draw what those topics carry, Session.snapshot reads them, and no module of the
page reaches into the session's components (``session.nav`` / ``.sim`` / ``.bt_navigator``)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from app.server import Workbench
from core.geometry import Pose2D
from core.messages import (ColorRGBA, Header, Marker, MarkerArray, Point, Pose, UInt32, Vector3)
from core.nav.bt_navigator import NavigateFeedback
from core.scenario import Scenario
from core.session import Session
from core.sim.people import PERSON_HEIGHT
from core.sim.ros_interface import (COLLISION_COUNT_TOPIC, PEOPLE_TOPIC, BumperState,
                                    people_poses)

APP = Path(__file__).resolve().parent.parent / "app"
COMPONENTS = {"nav", "sim", "bt_navigator"}


def component_reads(source: str) -> list[tuple[int, str]]:
    """(line, text) of each ``<something>.nav`` / ``.sim`` / ``.bt_navigator`` in ``source``
    whose chain does not start at a module (``core.nav.x`` is an import path, not a read)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr in COMPONENTS:
            root = node.value
            while isinstance(root, ast.Attribute):
                root = root.value
            if not (isinstance(root, ast.Name) and root.id == "core"):
                found.append((node.lineno, ast.unparse(node)))
    return sorted(found)


def test_the_check_finds_component_reads():
    assert component_reads("x = session.nav.controller_server.current") == [
        (1, "session.nav")]
    assert component_reads("f = lambda s: s.sim.people\ny = self.loop.session.bt_navigator") == [
        (1, "s.sim"), (2, "self.loop.session.bt_navigator")]
    assert component_reads("import core.nav.actions\nz = core.nav.actions.GoalStatus") == []


def test_no_page_module_reads_the_session_components():
    reads = {path.name: component_reads(path.read_text()) for path in sorted(APP.glob("*.py"))}
    assert {name: found for name, found in reads.items() if found} == {}


# --- people ------------------------------------------------------------------------------


def test_people_are_published_as_cylinder_markers_at_20_hz():
    s = Session()
    s.run(1.0)
    markers = s.latest(PEOPLE_TOPIC)
    assert len(markers.markers) == len(s.world.people) >= 2
    for i, (marker, walker) in enumerate(zip(markers.markers, s.sim.people)):
        assert (marker.ns, marker.id, marker.type, marker.action) == ("people", i,
                                                                      Marker.CYLINDER, Marker.ADD)
        assert marker.header.frame_id == "map" and marker.header.stamp.seconds() == pytest.approx(1.0)
        state = walker.state()  # published at 1.0 s, and nothing moved since
        assert (marker.pose.position.x, marker.pose.position.y) == pytest.approx((state.x, state.y))
        assert marker.pose.orientation.yaw() == pytest.approx(state.yaw)
        assert marker.pose.position.z == pytest.approx(PERSON_HEIGHT / 2)  # standing on the floor
        assert (marker.scale.x, marker.scale.y, marker.scale.z) == pytest.approx(
            (2 * walker.radius, 2 * walker.radius, PERSON_HEIGHT))
        assert marker.color.a == 1.0 and marker.text == walker.name
    assert s.topics.message_count(PEOPLE_TOPIC) == 21  # t = 0, 0.05, ..., 1.0
    assert people_poses(markers) == [(m.pose.position.x, m.pose.position.y,
                                      m.pose.orientation.yaw()) for m in markers.markers]


def test_no_people_no_markers():
    s = Session(Scenario(people=False))
    s.run(0.5)
    assert s.latest(PEOPLE_TOPIC) is None and s.snapshot().people == []


def person(ident: int, x: float, y: float, action: int = Marker.ADD, radius: float = 0.25,
           frame: str = "map") -> Marker:
    return Marker(header=Header(frame_id=frame), ns="people", id=ident, type=Marker.CYLINDER,
                  action=action, pose=Pose(position=Point(x, y, 0.85)),
                  scale=Vector3(2 * radius, 2 * radius, 1.7), color=ColorRGBA(0.2, 0.4, 0.6, 1.0))


@pytest.fixture()
def quiet():
    """A workbench with no people and no Nav2 stack: the test publishes the markers."""
    wb = Workbench(Session(Scenario(people=False, navigation=False)), port=0, speed=0.0)
    wb.loop.request_step(0.1)
    wb.loop.iterate(0.0)
    yield wb
    wb.stop()


def test_the_scene_draws_the_markers_as_rviz_keeps_them(quiet):
    session, scene = quiet.session, quiet.scene
    publish = session.topics.publish
    publish(PEOPLE_TOPIC, MarkerArray([person(0, 2.0, 3.0), person(1, 4.0, 1.0)]), "test")
    quiet.loop._refresh()
    assert scene.people_positions == {"/people/people_0": (2.0, 3.0, 0.85),
                                      "/people/people_1": (4.0, 1.0, 0.85)}
    handle = quiet.server.scene.get_handle_by_name("/people/people_0")
    assert handle.radius == pytest.approx(0.25) and handle.height == pytest.approx(1.7)
    assert tuple(handle.color) == (51, 102, 153)
    # ADD moves (ns, id); DELETE removes it; the others stay, as in RViz
    publish(PEOPLE_TOPIC, MarkerArray([person(0, 2.5, 3.0), person(1, 0, 0, Marker.DELETE)]), "test")
    quiet.loop._refresh()
    assert scene.people_positions == {"/people/people_0": (2.5, 3.0, 0.85)}
    # a bigger person is drawn again; a marker in a frame TF does not know is not drawn
    publish(PEOPLE_TOPIC, MarkerArray([person(0, 2.5, 3.0, radius=0.4),
                                       person(2, 1.0, 1.0, frame="nowhere")]), "test")
    quiet.loop._refresh()
    assert quiet.server.scene.get_handle_by_name("/people/people_0").radius == pytest.approx(0.4)
    assert list(scene.people_positions) == ["/people/people_0"]
    # DELETEALL clears them all
    publish(PEOPLE_TOPIC, MarkerArray([Marker(action=Marker.DELETEALL)]), "test")
    quiet.loop._refresh()
    assert scene.people_positions == {}


def test_markers_in_another_frame_are_placed_through_tf(quiet):
    session = quiet.session
    odom = Pose2D.from_transform(session.tf.lookup_transform("map", "odom",
                                                             session.clock.now()).transform)
    session.topics.publish(PEOPLE_TOPIC, MarkerArray([person(0, 1.0, 0.0, frame="odom")]), "test")
    quiet.loop._refresh()
    expected = odom.compose(Pose2D(1.0, 0.0))
    assert quiet.scene.people_positions["/people/people_0"] == pytest.approx(
        (expected.x, expected.y, 0.85))


def test_walking_people_move_in_the_scene():
    wb = Workbench(Session(), port=0, speed=0.0)
    try:
        wb.loop.request_step(0.5)
        wb.loop.iterate(0.0)
        before = wb.scene.people_positions
        wb.loop.request_step(2.0)
        wb.loop.iterate(1.0)
        after = wb.scene.people_positions
        assert set(before) == set(after) and len(after) == len(wb.session.world.people)
        moved = [math.dist(before[n][:2], after[n][:2]) for n in after]
        assert max(moved) > 0.5  # people walk ~0.5-1 m/s
        markers = wb.session.latest(PEOPLE_TOPIC).markers
        assert after["/people/people_0"][:2] == pytest.approx(
            (markers[0].pose.position.x, markers[0].pose.position.y))
        # a reset puts them back where they start
        wb.sim_panel.request_reset()
        wb.loop.iterate(2.0)
        assert wb.scene.people_positions.keys() == before.keys()
    finally:
        wb.stop()


# --- collisions --------------------------------------------------------------------------


def test_the_collision_count_is_a_topic_the_status_line_shows(quiet):
    session = quiet.session
    assert session.latest(COLLISION_COUNT_TOPIC) == UInt32(0)
    assert ">0</span>" in quiet.status.text(session) and "touching" not in quiet.status.text(session)
    session.add_obstacle(1.45, 1.8, 0.6, 0.6)  # just ahead of the robot, which faces +y
    for _ in range(30):
        session.send_cmd_vel(0.4, 0.0)
        session.step(0.1)
    assert session.latest(COLLISION_COUNT_TOPIC).data == session.sim.collisions.total == 1
    bumpers = session.latest("/RosAria/bumper_state")
    assert isinstance(bumpers, BumperState) and all(bumpers.front_bumpers)
    assert not any(bumpers.rear_bumpers)
    text = quiet.status.text(session)
    assert "#c0392b\">1</span>" in text and "(touching)" in text
    assert session.snapshot().collisions == 1
    # what the page shows is what the topic says
    session.topics.publish(COLLISION_COUNT_TOPIC, UInt32(7), "test")
    assert "#c0392b\">7</span>" in quiet.status.text(session)


# --- Session.snapshot reads the topics -----------------------------------------------------


def test_snapshot_reads_the_people_scan_and_count_topics():
    s = Session(seed=1)
    s.run(1.0)
    snap = s.snapshot()
    assert snap.people == people_poses(s.latest(PEOPLE_TOPIC))
    assert len(snap.people) == len(s.world.people)
    scan = s.latest("/scan")
    assert len(snap.scan_points) == sum(scan.range_min <= r <= scan.range_max
                                        for r in scan.ranges if math.isfinite(r))
    first = next(i for i, r in enumerate(scan.ranges)
                 if math.isfinite(r) and scan.range_min <= r <= scan.range_max)
    angle = scan.angle_min + first * scan.angle_increment
    assert snap.scan_points[0] == pytest.approx((scan.ranges[first] * math.cos(angle),
                                                 scan.ranges[first] * math.sin(angle)))
    s.topics.publish(PEOPLE_TOPIC, MarkerArray([person(0, 5.0, 6.0)]), "test")
    s.topics.publish(COLLISION_COUNT_TOPIC, UInt32(4), "test")
    snap = s.snapshot()
    assert snap.people == [(5.0, 6.0, 0.0)] and snap.collisions == 4


# --- the navigation feedback the Nav panel shows ----------------------------------------------


def test_navigation_feedback_during_waypoint_following():
    s = Session(Scenario(people=False))
    assert s.get_navigation_feedback() is None
    s.follow_waypoints([(1.45, 2.6, 0.0), (3.0, 2.6, 0.0)])
    s.run(2.0)
    fb = s.get_navigation_feedback()
    assert isinstance(fb, NavigateFeedback)  # the current NavigateToPose leg's
    assert s.get_feedback().current_waypoint == 0  # FollowWaypoints' own feedback
    assert 0.0 < fb.distance_remaining < 2.0
    s.cancel_task()
    s.step()
    s.spin(0.5)
    s.run(0.5)
    assert s.get_navigation_feedback() is None  # Spin is no navigation
