"""app.floor_glb: the floor composite as one opaque unlit textured quad (a valid GLB, read back
here by our own reader and by trimesh), its texels the pre-images of the composite's colours
under ACES, and app.floor_composite's double-buffered swap of the GLB nodes."""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import pytest
from PIL import Image

from app import floor_glb as G
from app.baked_lighting import aces_filmic, aces_filmic_inverse, linear_to_srgb8, srgb_to_linear
from app.floor_composite import EXACT_LEVELS, FloorComposite, _paint
from app.localization_panel import likelihood_rgba
from app.map_panel import WRONG_FREE, WRONG_OCCUPIED
from app.map_panel import _PALETTE as MAP_PALETTE
from app.nav_overlays import COSTMAP_PALETTE
from app.scene import FLOOR_CELL, FLOOR_COLOR, FLOOR_SECTION

from test_floor_composite import Clock, FakeServer


def read_glb(data: bytes) -> tuple[dict, bytes]:
    """The JSON document and BIN chunk of a GLB, checking the container as the spec lays it
    out (magic, version, total length, chunk types, 4-byte padding)."""
    magic, version, total = struct.unpack_from("<4sII", data, 0)
    assert (magic, version, total) == (b"glTF", 2, len(data))
    n_json, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON" and n_json % 4 == 0
    doc = json.loads(data[20:20 + n_json])
    n_bin, kind = struct.unpack_from("<I4s", data, 20 + n_json)
    assert kind == b"BIN\0" and n_bin % 4 == 0 and 28 + n_json + n_bin == total
    binary = data[28 + n_json:]
    assert doc["buffers"][0]["byteLength"] <= len(binary)
    return doc, binary


def view(doc: dict, binary: bytes, index: int) -> bytes:
    v = doc["bufferViews"][index]
    return binary[v.get("byteOffset", 0):v.get("byteOffset", 0) + v["byteLength"]]


def accessor(doc: dict, binary: bytes, index: int) -> np.ndarray:
    a = doc["accessors"][index]
    dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[a["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[a["type"]]
    raw = np.frombuffer(view(doc, binary, a["bufferView"]), dtype=dtype)
    return raw[:a["count"] * width].reshape(a["count"], width)


def picture(n=6) -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.integers(0, 256, (n, n, 3)).astype(np.uint8)


def test_the_glb_is_one_opaque_unlit_textured_quad_with_the_chosen_sampler():
    png = G.encode_png(picture())
    data = G.floor_glb(png, (1.0, -2.0), 4.0, factor=8.0, min_filter=G.LINEAR_MIPMAP_NEAREST)
    doc, binary = read_glb(data)
    assert doc["extensionsUsed"] == ["KHR_materials_unlit"]
    (material,) = doc["materials"]
    assert material["alphaMode"] == "OPAQUE" and material["doubleSided"] is False
    assert "KHR_materials_unlit" in material["extensions"]
    pbr = material["pbrMetallicRoughness"]
    assert pbr["baseColorFactor"] == [8.0, 8.0, 8.0, 1]
    texture = doc["textures"][pbr["baseColorTexture"]["index"]]
    assert doc["samplers"][texture["sampler"]] == {
        "magFilter": 9729, "minFilter": 9985, "wrapS": 33071, "wrapT": 33071}
    image = doc["images"][texture["source"]]
    assert image["mimeType"] == "image/png"
    assert view(doc, binary, image["bufferView"]) == png   # the texture, embedded as given
    (primitive,) = doc["meshes"][0]["primitives"]
    xyz = accessor(doc, binary, primitive["attributes"]["POSITION"])
    uv = accessor(doc, binary, primitive["attributes"]["TEXCOORD_0"])
    tris = accessor(doc, binary, primitive["indices"]).reshape(-1, 3)
    assert xyz[:, :2].min(axis=0).tolist() == [-1.0, -4.0]
    assert xyz[:, :2].max(axis=0).tolist() == [3.0, 0.0]
    assert (xyz[:, 2] == 0).all()
    # glTF's v = 0 is the image's first row: row 0 at −y, column 0 at −x (as add_image)
    for p, t in zip(xyz, uv):
        assert t[0] == (p[0] > 1.0) and t[1] == (p[1] > -2.0)
    for a, b, c in tris:  # counter-clockwise seen from +z: the quad's front faces up
        assert np.cross(xyz[b] - xyz[a], xyz[c] - xyz[a])[2] > 0
    assert doc["accessors"][0]["min"] == xyz.min(axis=0).tolist()


def test_trimesh_reads_the_quad_its_uvs_and_texture():
    trimesh = pytest.importorskip("trimesh")
    image = picture(8)
    data = G.floor_glb(G.encode_png(image), (0.0, 0.0), 2.0)
    scene = trimesh.load(io.BytesIO(data), file_type="glb")
    (mesh,) = scene.geometry.values()
    assert len(mesh.faces) == 2 and mesh.area == pytest.approx(4.0)
    assert mesh.visual.uv.shape == (4, 2)
    texture = np.asarray(mesh.visual.material.baseColorTexture.convert("RGB"))
    assert np.array_equal(texture, image)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="PNG"):
        G.floor_glb(b"GIF89a", (0, 0), 1.0)
    with pytest.raises(ValueError, match="must be > 0"):
        G.floor_glb(G.encode_png(picture()), (0, 0), 0.0)
    with pytest.raises(ValueError, match="filters"):
        G.floor_glb(G.encode_png(picture()), (0, 0), 1.0, min_filter=1234)
    with pytest.raises(ValueError, match="uint8 image"):
        G.TexelTable().texels(np.zeros((2, 2, 4), np.uint8))


def test_the_aces_inverse_inverts_three_s_aces():
    y = np.array([[0.5, 0.4, 0.3], [0.855, 0.855, 0.815], [0.99, 0.99, 0.99], [0.2, 0.3, 0.25]])
    assert np.allclose(aces_filmic(aces_filmic_inverse(y)), y, atol=1e-9)


def floor_colours() -> dict[str, np.ndarray]:
    """What the composite holds: the floor's ground and lines, the map's greys, the global
    costmap, the likelihood field and the difference overlay blended over those."""
    bases = np.array([FLOOR_COLOR, FLOOR_CELL[1], FLOOR_SECTION[1], (254,) * 3, (205,) * 3,
                      (0, 0, 0)], np.uint8)

    def over(rgba):
        out = np.repeat(bases[:, None, :], len(rgba), axis=1).copy()
        _paint(out, np.repeat(rgba[None], len(bases), axis=0))
        return np.unique(out.reshape(-1, 3), axis=0)

    return {"floor and map": np.concatenate([bases, MAP_PALETTE[:101]]),
            "global costmap": over(COSTMAP_PALETTE[COSTMAP_PALETTE[:, 3] > 0]),
            "likelihood field": over(likelihood_rgba(np.linspace(0, 0.6, 80)[None], 0.2)[0]),
            "difference": over(np.array([WRONG_OCCUPIED, WRONG_FREE], np.uint8))}


def test_texels_show_the_composite_s_colours_through_aces():
    table = G.TexelTable(G.FACTOR)
    sets = floor_colours()
    for name, colours in sets.items():
        texels = table.texels(colours[None])[0][0]
        err = np.abs(G.shown(texels, G.FACTOR) - colours).max(axis=1)
        if name == "global costmap":
            # its inscribed cyan (0, 255, 255) and the ramp's bluest end lie outside what
            # ACES can show (it desaturates); the rest within a level or two
            chroma = colours.max(axis=1).astype(int) - colours.min(axis=1)
            assert np.median(err) <= 1 and np.percentile(err, 90) <= 2, name
            assert err[chroma < 170].max() <= 2, name
            assert err.max() <= 45   # the nearest ACES shows, not the clipped guess
        else:
            assert err.max() <= 2 and np.mean(err <= 1) > 0.9, (name, err.max())
    # what the default page's floor shows, exactly: the ground, its lines, the map's free,
    # unknown and occupied cells
    key = np.array([FLOOR_COLOR, FLOOR_CELL[1], FLOOR_SECTION[1], (254,) * 3, (205,) * 3,
                    (0, 0, 0)], np.uint8)
    assert np.array_equal(G.shown(table.texels(key[None])[0][0]), key)
    # the forward model is the one three.js runs: decode, × factor, ACES, encode
    texel = table.texels(np.array([[FLOOR_COLOR]], np.uint8))[0][0, 0]
    assert tuple(linear_to_srgb8(aces_filmic(G.FACTOR * srgb_to_linear(texel)))) == FLOOR_COLOR


def test_the_table_fills_once_per_colour_and_maps_whole_images():
    table = G.TexelTable()
    image = np.zeros((50, 40, 3), np.uint8)
    image[:, :20] = FLOOR_COLOR
    image[10:20] = (205, 205, 205)
    out, worst = table.texels(image)
    assert out.shape == image.shape and out.dtype == np.uint8 and table.filled == 3
    assert worst == 0                                 # the floor's and the map's colours: exact
    assert np.array_equal(out[0, 0], G.preimage(np.array([FLOOR_COLOR]))[0])
    table.texels(image[::-1])
    assert table.filled == 3   # nothing new: looked up, not recomputed


def make_glb_floor():
    server, clock = FakeServer(), Clock()
    floor = FloorComposite(server, (0.0, 0.0), 4.0, 10.0, clock=clock, swap_delay_s=1.0)
    floor.set_layer("floor", np.full((40, 40, 3), FLOOR_COLOR, np.uint8), (0, 0), 0.0, 4.0, 4.0)
    return server, clock, floor


def test_each_composite_is_a_new_glb_node_and_the_old_goes_after_the_delay():
    server, clock, floor = make_glb_floor()
    assert floor.flush()
    root, first = server.scene.added
    assert root.name == "/floor" and first.name == "/floor/v0"
    doc, binary = read_glb(first.glb)
    image = doc["images"][0]
    texels = np.asarray(Image.open(io.BytesIO(view(doc, binary, image["bufferView"]))))
    assert np.array_equal(G.shown(texels), floor.image)   # the composite, through ACES
    floor.set_layer("map", np.zeros((1, 1, 3), np.uint8), (0, 0), 0.0, 1.0, 1.0)
    clock.t = 0.6
    assert floor.flush()
    second = server.scene.added[-1]
    assert second.name == "/floor/v1" and floor.handle is second
    assert not first.removed                   # both drawn while the browser parses v1
    clock.t = 1.5
    floor.flush()
    assert not first.removed
    clock.t = 1.6
    assert not floor.flush() and first.removed and not second.removed
    assert floor.retiring == []


def test_set_kind_switches_between_the_glb_and_the_image_plane():
    server, clock, floor = make_glb_floor()
    floor.flush()
    root, glb = server.scene.added
    floor.set_kind("image")
    plane = server.scene.added[-1]
    assert glb.removed and not root.removed and plane.name.startswith("/floor/v")
    assert plane.image is floor.image and floor.shown_as == "image"
    floor.set_kind("glb", min_filter=G.LINEAR)
    assert plane.removed and server.scene.added[-1].name.startswith("/floor/v")
    doc, _ = read_glb(server.scene.added[-1].glb)
    assert doc["samplers"][0]["minFilter"] == G.LINEAR
    with pytest.raises(ValueError, match="expected one of"):
        floor.set_kind("sprite")


def test_auto_shows_the_image_plane_while_a_colour_is_beyond_the_tone_mapping():
    """The global costmap's inscribed cyan (0, 255, 255) is outside what ACES shows: while
    it is on the floor, the floor goes as viser's (untone-mapped) image; the GLB again once
    it is gone, each swap through a new node and the old one's delayed removal."""
    server, clock, floor = make_glb_floor()
    assert floor.kind == "auto" and floor.flush() and floor.shown_as == "glb"
    cyan = np.zeros((4, 4, 4), np.uint8)
    cyan[..., 1:] = 255
    floor.set_layer("global_costmap", cyan, (0.0, 0.0), 0.0, 1.0, 1.0)
    clock.t = 0.6
    assert floor.flush() and floor.shown_as == "image"
    plane = floor.handle
    assert plane.name == "/floor/v1" and plane.image is floor.image
    assert G.texel_table().texels(floor.image)[1] > EXACT_LEVELS
    cyan[..., 1] = 254                            # another image: the plane in place
    floor.set_layer("global_costmap", cyan.copy(), (0.0, 0.0), 0.0, 1.0, 1.0)
    clock.t = 1.2
    assert floor.flush() and floor.handle is plane and plane.image is floor.image
    floor.remove_layer("global_costmap")
    clock.t = 1.8
    assert floor.flush() and floor.shown_as == "glb" and floor.handle.name == "/floor/v3"
    assert not plane.removed
    clock.t = 2.9
    floor.flush()
    assert plane.removed
    _, worst = G.texel_table().texels(floor.image)
    assert worst <= EXACT_LEVELS
