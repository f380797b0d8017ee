"""What the 3D scene draws to stay light in software WebGL: the floor grid as one texture, and
the robot's link frames drawn (axes and label) only on request or when highlighted."""

from __future__ import annotations

import numpy as np

from app.scene import FLOOR_CELL, FLOOR_COLOR, FLOOR_SECTION, floor_grid_rgb, robot_frames
from app.server import Workbench
from core.session import Session


def test_floor_grid_lines_sit_on_their_spacing_from_the_centre():
    px_per_m = 40
    image = floor_grid_rgb(4.0, px_per_m)
    assert image.shape == (160, 160, 3) and image.dtype == np.uint8
    row = image[5]  # a row between two lines: only the vertical lines cross it
    section, cell, ground = (np.array(c) for c in (FLOOR_SECTION[1], FLOOR_CELL[1], FLOOR_COLOR))
    # the centre (pixels 79 | 80) is a 1 m section line, 2 px wide
    assert (row[79] == section).all() and (row[80] == section).all()
    # 0.5 m right of the centre: a cell line (1 px); 0.25 m: ground
    assert (row[80 + 20] == cell).all() and (row[79 + 20] == ground).all()
    assert (row[80 + 10] == ground).all()
    # 1 m from the centre: a section line again, on both sides
    assert (row[80 + 40] == section).all() and (row[79 - 40] == section).all()
    # nothing else is drawn: 12 line pixels an axis (sections at -2..2 m, 2 px, clipped to
    # 1 px at the borders; cells at ±0.5, ±1.5 m, 1 px), the rest ground
    assert (image == ground).all(axis=2).sum() == 148 ** 2


def test_robot_link_frames_are_drawn_only_when_asked():
    session = Session()
    wb = Workbench(session, port=0, speed=0.0)
    try:
        wb.loop.request_step(0.5)
        wb.loop.iterate(0.0)
        links = robot_frames(session) - {session.robot_description.root_frame}
        assert {"chassis", "laser"} <= links
        nodes = wb.scene._tf_nodes
        hidden = {f for f in links if f not in wb.scene.highlighted}
        assert hidden and not any(nodes[f].frame.visible or nodes[f].label.visible
                                  for f in hidden)
        root = session.robot_description.root_frame
        assert nodes[root].frame.visible and nodes[root].label.visible
        assert "robot frames)" in nodes[root].label.text
        for f in wb.scene.highlighted:  # the TF tab's pick stays drawn though on the robot
            assert nodes[f].frame.visible
        wb.scene.set_label_all_frames(True)
        wb.loop._refresh()
        assert all(nodes[f].frame.visible and nodes[f].label.visible for f in links)
    finally:
        wb.stop()


def test_labels_at_one_spot_take_different_corners():
    """At the start odom, base_footprint and the TF tab's base_link sit at one spot: their
    labels stack upwards and each takes its own corner round the point, so that seen from
    above (where the column falls on one spot) they do not cover each other."""
    session = Session()
    wb = Workbench(session, port=0, speed=0.0)
    try:
        wb.loop.request_step(0.5)
        wb.loop.iterate(0.0)
        nodes = wb.scene._tf_nodes
        shown = [f for f, n in nodes.items() if n.label.visible]
        robot = session.ground_truth_pose()
        at_robot = [f for f in shown
                    if np.hypot(*(np.asarray(nodes[f].label.position[:2]) - (robot.x, robot.y))) < 0.05]
        assert {"odom", session.robot_description.root_frame} <= set(at_robot)
        anchors = [nodes[f].label.anchor for f in at_robot]
        heights = sorted(nodes[f].label.position[2] for f in at_robot)
        assert len(set(anchors)) == len(at_robot)
        assert all(b - a > 0.1 for a, b in zip(heights, heights[1:]))
    finally:
        wb.stop()
