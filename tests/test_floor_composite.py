"""app.floor_composite: layers painted in order into one floor image, placed as viser places
an image (row 0 at −y), sent only on change and at most every MIN_PERIOD_S."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.floor_composite import FloorComposite, floor_for


class FakeNode:
    def __init__(self, scene, name, data=None, **kw):
        self.scene, self.name, self.kw, self.removed = scene, name, kw, False
        self.image = data if isinstance(data, np.ndarray) else None
        self.glb = data if isinstance(data, bytes) else None

    def remove(self):
        self.removed = True


class FakeScene:
    def __init__(self):
        self.added = []

    def add_image(self, name, image, **kw):
        self.added.append(FakeNode(self, name, image, **kw))
        return self.added[-1]

    def add_glb(self, name, glb_data, **kw):
        self.added.append(FakeNode(self, name, glb_data, **kw))
        return self.added[-1]

    def add_frame(self, name, **kw):
        self.added.append(FakeNode(self, name, **kw))
        return self.added[-1]


class FakeServer:
    def __init__(self):
        self.scene = FakeScene()


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def make(size=4.0, ppm=10.0, kind="image"):
    server, clock = FakeServer(), Clock()
    floor = FloorComposite(server, (0.0, 0.0), size, ppm, clock=clock, kind=kind)
    floor.set_layer("floor", np.full((40, 40, 3), 200, np.uint8), (0.0, 0.0), 0.0, size, size)
    return server, clock, floor


def at(floor, image, x, y):
    """The composite's pixel at world (x, y)."""
    xs, ys = floor.pixel_centres()
    return tuple(image[int(np.argmin(abs(ys - y))), int(np.argmin(abs(xs - x)))])


def test_layers_are_placed_as_viser_places_an_image_row_0_at_minus_y():
    _, _, floor = make()
    picture = np.zeros((2, 2, 3), np.uint8)
    picture[0, 0] = (255, 0, 0)     # row 0, column 0: lowest y, lowest x
    picture[1, 1] = (0, 0, 255)
    floor.set_layer("map", picture, (0.5, 0.5), 0.0, 1.0, 1.0)
    image = floor.composite()
    assert at(floor, image, 0.25, 0.25) == (255, 0, 0)
    assert at(floor, image, 0.75, 0.75) == (0, 0, 255)
    assert at(floor, image, 0.75, 0.25) == (0, 0, 0)
    assert at(floor, image, -1.0, -1.0) == (200, 200, 200)   # outside the map: the floor
    assert at(floor, image, 1.25, 0.5) == (200, 200, 200)


def test_a_rotated_layer_is_resampled_through_its_yaw():
    _, _, floor = make()
    picture = np.zeros((1, 2, 3), np.uint8)
    picture[0, 1] = (0, 255, 0)     # the +x half of the layer
    floor.set_layer("map", picture, (0.0, 0.0), math.pi / 2, 2.0, 1.0)  # +x turned to +y
    image = floor.composite()
    assert at(floor, image, 0.0, 0.6) == (0, 255, 0)
    assert at(floor, image, 0.0, -0.6) == (0, 0, 0)
    assert at(floor, image, 0.8, 0.0) == (200, 200, 200)     # outside the turned layer


def test_order_and_alpha_blending_and_visibility():
    _, _, floor = make()
    floor.set_layer("map_panel", np.full((1, 1, 3), 100, np.uint8), (0, 0), 0.0, 2.0, 2.0)
    overlay = np.zeros((1, 1, 4), np.uint8)
    overlay[0, 0] = (255, 0, 0, 128)
    floor.set_layer("likelihood_field", overlay, (0, 0), 0.0, 1.0, 1.0)
    floor.set_layer("map", np.full((1, 1, 3), 10, np.uint8), (0, 0), 0.0, 2.0, 2.0)
    image = floor.composite()
    # the map panel's grid covers the scene's map whatever the order they came in
    assert at(floor, image, 0.8, 0.8) == (100, 100, 100)
    r, g, b = at(floor, image, 0.0, 0.0)
    assert (r, g, b) == ((255 * 128 + 100 * 127 + 127) // 255, (100 * 127 + 127) // 255,
                         (100 * 127 + 127) // 255)
    floor.set_visible("likelihood_field", False)
    assert at(floor, floor.composite(), 0.0, 0.0) == (100, 100, 100)
    floor.remove_layer("map_panel")
    assert at(floor, floor.composite(), 0.0, 0.0) == (10, 10, 10)


def test_sent_once_per_change_at_most_every_min_period():
    server, clock, floor = make()
    assert floor_for(server) is floor
    assert floor.flush() and floor.sends == 1 and len(server.scene.added) == 2
    root, handle = server.scene.added
    assert root.name == "/floor" and handle.name == "/floor/v0" and handle.image.shape == (40, 40, 3)
    assert handle.kw["render_width"] == pytest.approx(4.0)
    assert not floor.flush()                      # nothing changed
    floor.set_layer("map", np.zeros((1, 1, 3), np.uint8), (0, 0), 0.0, 1.0, 1.0)
    clock.t = 0.1
    assert not floor.flush() and floor.pending   # too soon: held back, not lost
    clock.t = 0.6
    assert floor.flush() and floor.sends == 2 and not floor.pending
    assert len(server.scene.added) == 2           # the same plane, a new texture
    assert at(floor, handle.image, 0.0, 0.0) == (0, 0, 0)


def test_bad_layers_are_refused_with_the_reason():
    _, _, floor = make()
    with pytest.raises(ValueError, match="expected one of"):
        floor.set_layer("local_costmap", np.zeros((1, 1, 3), np.uint8), (0, 0), 0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="uint8 image"):
        floor.set_layer("map", np.zeros((1, 1), np.uint8), (0, 0), 0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="size"):
        floor.set_layer("map", np.zeros((1, 1, 3), np.uint8), (0, 0), 0.0, 0.0, 1.0)
