"""The floor is cut around an opaque map lying on it (software WebGL fills those pixels once,
not twice), and the pieces still make the same floor grid everywhere else."""

from __future__ import annotations

import numpy as np
import pytest

from app.scene import FLOOR_PX_PER_M, floor_grid_rgb, floor_pieces, grid_rect
from core.messages import MapMetaData, Point, Pose


def paste(pieces, size: float, centre, px: int = FLOOR_PX_PER_M) -> np.ndarray:
    """The pieces put back on one canvas (-1 where none lies), row 0 at -y as viser draws."""
    n = int(round(size * px))
    canvas = np.full((n, n, 3), -1, np.int16)
    x0, y0 = centre[0] - size / 2, centre[1] - size / 2
    for _side, image, (cx, cy), (w, h) in pieces:
        assert image.shape[:2] == (round(h * px), round(w * px))
        c = int(round((cx - w / 2 - x0) * px))
        r = int(round((cy - h / 2 - y0) * px))
        canvas[r:r + image.shape[0], c:c + image.shape[1]] = image
    return canvas


def test_without_a_hole_the_floor_is_one_piece():
    pieces = floor_pieces(8.0, (1.0, 2.0), None)
    assert [p[0] for p in pieces] == [""]
    assert pieces[0][2] == (1.0, 2.0) and pieces[0][3] == (8.0, 8.0)
    assert np.array_equal(pieces[0][1], floor_grid_rgb(8.0))


def test_a_hole_leaves_four_pieces_that_are_the_floor_around_it():
    size, centre, hole = 8.0, (1.0, 2.0), (-1.0, 0.5, 3.0, 4.0)
    pieces = floor_pieces(size, centre, hole)
    assert sorted(p[0] for p in pieces) == ["east", "north", "south", "west"]
    canvas, full = paste(pieces, size, centre), floor_grid_rgb(size).astype(np.int16)
    covered = canvas[..., 0] >= 0
    assert np.array_equal(canvas[covered], full[covered])     # the same grid, line for line
    # the hole: inside the rectangle by one pixel, nothing else left out
    px = FLOOR_PX_PER_M
    x0, y0 = centre[0] - size / 2, centre[1] - size / 2
    rows = slice(int((hole[1] - y0) * px) + 1, int((hole[3] - y0) * px) - 1)
    cols = slice(int((hole[0] - x0) * px) + 1, int((hole[2] - x0) * px) - 1)
    expected = np.ones(covered.shape, bool)
    expected[rows, cols] = False
    assert np.array_equal(covered, expected)


def test_a_hole_off_the_floor_or_too_small_leaves_the_floor_whole():
    assert [p[0] for p in floor_pieces(4.0, (0.0, 0.0), (10.0, 10.0, 12.0, 12.0))] == [""]
    assert [p[0] for p in floor_pieces(4.0, (0.0, 0.0), (0.0, 0.0, 0.02, 0.02))] == [""]


def test_a_hole_over_the_whole_floor_leaves_nothing():
    assert floor_pieces(4.0, (0.0, 0.0), (-5.0, -5.0, 5.0, 5.0)) == []


def test_grid_rect_of_an_unturned_grid_only():
    info = MapMetaData(resolution=0.05, width=200, height=100,
                       origin=Pose(position=Point(-1.0, 0.5)))
    assert grid_rect(info) == pytest.approx((-1.0, 0.5, 9.0, 5.5))
    turned = MapMetaData(resolution=0.05, width=200, height=100,
                         origin=Pose(position=Point(-1.0, 0.5)))
    turned.origin.orientation.z, turned.origin.orientation.w = np.sin(0.25), np.cos(0.25)
    assert grid_rect(turned) is None


def test_the_scene_cuts_the_floor_under_its_own_map_only_while_it_is_shown():
    from app.server import Workbench
    from core.session import Session

    wb = Workbench(Session(), port=0)
    try:
        scene, session = wb.scene, wb.session
        with wb.loop.lock:
            session.step(0.2)
            scene.set_show_map(True)
            scene.refresh(session)
            assert session.latest("/map") is not None
            names = sorted(h.name for h in scene._floor_handles)
            assert names == ["/floor_east", "/floor_north", "/floor_south", "/floor_west"]
            scene.set_show_map(False)           # another panel draws the map: whole floor
            assert [h.name for h in scene._floor_handles] == ["/floor"]
            scene.set_floor_hole((0.0, 0.0, 4.0, 4.0))  # ... and says where it lies
            assert len(scene._floor_handles) == 4
            scene.set_floor_hole(None)
            assert [h.name for h in scene._floor_handles] == ["/floor"]
    finally:
        wb.stop()
