"""The lab's baked lighting (app.baked_lighting) against three.js r186's MeshStandardMaterial
formulas worked out by hand here, and the unlit GLB it travels in (app.lab_mesh)."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from app.baked_lighting import (HemisphereLight, aces_filmic, dfg, linear_to_srgb8, shade,
                                srgb_to_linear, three_to_world)
from app.lab_mesh import baked_box_mesh, box_faces, unlit_glb
from core.sim.world import VisualBox

SKY = HemisphereLight(sky=(255, 255, 255), ground=(120, 120, 110), intensity=1.6)


def lin(c8: float) -> float:
    """IEC 61966-2-1's sRGB decoding of one 8-bit value."""
    c = c8 / 255
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def test_three_world_maps_onto_viser_z_up():
    # viser's root node turns world +z into three.js's +y, and (set_up_direction) +x, +y
    # toward the camera of App.tsx at three (-3, 3, -3): three x = -world y, z = -world x
    assert np.allclose(three_to_world((0, 1, 0)), (0, 0, 1))
    assert np.allclose(three_to_world((1, 0, 0)), (0, -1, 0))
    assert np.allclose(three_to_world((0, 0, 1)), (-1, 0, 0))
    assert np.allclose(three_to_world((-0.2, 1.0, -0.2)), (0.2, 0.2, 1.0))


def test_dfg_at_normal_incidence_is_the_closed_form():
    # roughness 1 (alpha 1), v = n: h has pdf ∝ n·h, l = reflect; with u = 1 - (n·h)^2,
    # G_vis = 2 n·l / (n·l + 1) and n·l = 1 - 2u, so ∫ G_vis = ∫_0^½ (1-2u)/(1-u) du = 1 - ln 2
    # (the Fresnel-weighted part is ∫ (1 - √(1-u))^5 G_vis du, a few 1e-5)
    x, y = dfg(1.0, 1.0, samples=4096)[0]
    u = (np.arange(200_000) + 0.5) / 200_000 * 0.5
    g_vis = (1 - 2 * u) / (1 - u)
    fc = (1 - np.sqrt(1 - u)) ** 5
    assert x + y == pytest.approx(1 - math.log(2), abs=2e-3)
    assert y == pytest.approx(0.5 * np.mean(fc * g_vis), abs=2e-5)


def test_a_face_facing_the_main_light_gets_three_js_colour():
    rgb = (200, 150, 100)
    n = np.array([0.2, 0.2, 1.0]) / math.sqrt(1.08)   # toward viser's 3.0 light
    got = shade(rgb, n[None], n[None], hemisphere=SKY)[0]   # seen straight on
    c = np.array([lin(v) for v in rgb])
    # n·l = n·v = n·h = v·h = 1; the 0.4 light from below does not reach an upward face
    f = 0.04 * (1 - 2 ** (-5.55473 - 6.98316)) + 2 ** (-5.55473 - 6.98316)   # F_Schlick(1)
    ess = 1 - math.log(2)                              # the closed form above (+ a few 1e-5)
    direct_diffuse = 3.0 * c / math.pi * (1 - f)
    direct_specular = 3.0 * f * (0.5 / 2) * (1 / math.pi) * (1 + 0.04 * (1 / ess - 1))
    # the hemisphere light at the origin: direction 0, weight ½ for every normal
    e = 1.6 * (np.ones(3) + np.array([lin(120), lin(120), lin(110)])) / 2
    fss_ess = 0.04 * ess
    f_avg = 0.04 + 0.96 / 21
    ems = 1 - ess
    fms = fss_ess * f_avg / (1 - ems * f_avg)
    indirect = e * c / math.pi * (1 - fss_ess - fms * ems)
    want = direct_diffuse + direct_specular + indirect
    assert got == pytest.approx(want, rel=2e-3)
    # and without the specular lobe only that term goes
    plain = shade(rgb, n[None], n[None], hemisphere=SKY, specular=False)[0]
    assert got - plain == pytest.approx(np.full(3, direct_specular), rel=2e-3)


def test_faces_away_from_both_lights_get_only_the_hemisphere():
    n = np.array([[-1.0, -1.0, 0.0]]) / math.sqrt(2)  # ⟂ to the lower light, away from the main
    assert float(n[0] @ three_to_world((-0.2, 1, -0.2))) < 0
    got = shade((90, 90, 90), n, n, hemisphere=SKY, specular=False)[0]
    c = lin(90)
    e = 1.6 * (1 + lin(120)) / 2
    assert got[0] == pytest.approx(e * c / math.pi, rel=0.02)   # (1 − Fss − Fms) ≈ 0.99
    assert got[0] < e * c / math.pi


def test_tone_mapping_and_output_of_a_mid_grey():
    # ACES filmic (three.js) of linear 0.18: exposure/0.6, the RRT+ODT fit, the output matrix
    v = 0.18 / 0.6
    fit = (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)
    row_in = np.array([0.59719 + 0.35458 + 0.04823, 0.07600 + 0.90834 + 0.01566,
                       0.02840 + 0.13383 + 0.83777])  # a grey stays (nearly) grey
    assert np.allclose(row_in, 1.0, atol=1e-4)
    mapped = aces_filmic([0.18, 0.18, 0.18])
    assert mapped == pytest.approx(np.full(3, fit), abs=2e-3)
    assert tuple(linear_to_srgb8(srgb_to_linear((37, 128, 250)))) == (37, 128, 250)


def _glb_chunks(data: bytes) -> tuple[dict, bytes]:
    magic, version, total = struct.unpack_from("<4sII", data)
    assert (magic, version, total) == (b"glTF", 2, len(data))
    n, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON" and n % 4 == 0
    doc = json.loads(data[20:20 + n])
    m, kind = struct.unpack_from("<I4s", data, 20 + n)
    assert kind == b"BIN\0" and m % 4 == 0
    return doc, data[28 + n:28 + n + m]


def test_the_glb_is_unlit_with_float_vertex_colours():
    boxes = [VisualBox("w", "wall", (1.0, 2.0, 0.5), (2.0, 0.2, 1.0), 0.3, (90, 90, 90)),
             VisualBox("t", "table", (3.0, 1.0, 0.4), (1.0, 0.6, 0.05), 0.0, (200, 150, 100))]
    eye = np.array([0.0, -3.0, 5.0])
    positions, colours, triangles = baked_box_mesh(
        boxes, lambda rgb, n, c: shade(rgb, n, eye - c, hemisphere=SKY))
    doc, binary = _glb_chunks(unlit_glb(positions, colours, triangles))
    assert doc["extensionsUsed"] == ["KHR_materials_unlit"]
    assert "KHR_materials_unlit" in doc["materials"][0]["extensions"]
    prim = doc["meshes"][0]["primitives"][0]
    acc = doc["accessors"]
    views = doc["bufferViews"]

    def read(i, dtype, width):
        v = views[acc[i]["bufferView"]]
        raw = binary[v["byteOffset"]:v["byteOffset"] + v["byteLength"]]
        return np.frombuffer(raw, dtype).reshape(-1, width) if width > 1 else \
            np.frombuffer(raw, dtype)

    assert acc[prim["attributes"]["COLOR_0"]]["componentType"] == 5126   # float, linear
    got_pos = read(prim["attributes"]["POSITION"], "<f4", 3)
    got_col = read(prim["attributes"]["COLOR_0"], "<f4", 3)
    got_idx = read(prim["indices"], "<u4", 1)
    assert np.array_equal(got_pos, positions) and np.array_equal(got_col, colours)
    assert np.array_equal(got_idx, triangles.ravel())
    assert np.allclose(acc[0]["min"], positions.min(0)) and len(got_pos) == 48
    # every face: one colour on its four corners; the top of the table is lighter than
    # its side facing away from the main light
    quads = got_col.reshape(-1, 4, 3)
    assert np.ptp(quads, axis=1).max() == 0
    _, normals, _, _ = box_faces(boxes)
    table = slice(6, 12)
    top = np.argmax(normals[table][:, 2])
    bottom = np.argmin(normals[table][:, 2])
    assert quads[table][top].sum() > quads[table][bottom].sum()


def test_triangles_face_outward():
    box = VisualBox("s", "shelf", (0.0, 0.0, 0.0), (1.0, 2.0, 3.0), 0.7, (1, 2, 3))
    positions, normals, centres, triangles = box_faces([box])
    for k, tri in enumerate(triangles):
        a, b, c = positions[tri]
        assert np.dot(np.cross(b - a, c - a), normals[k // 2]) > 0
    assert np.allclose(np.linalg.norm(centres - box.center, axis=1).max(), 1.5)


def test_bad_geometry_is_refused_with_what_is_wrong():
    with pytest.raises(ValueError, match="N × 3"):
        unlit_glb(np.zeros((4, 3)), np.zeros((4, 4)), np.zeros((1, 3), np.uint32))
    with pytest.raises(ValueError, match="no vertices"):
        unlit_glb(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.uint32))
    assert [len(a) for a in box_faces([])] == [0, 0, 0, 0]   # a world of a map only
    with pytest.raises(ValueError, match="index 9"):
        unlit_glb(np.zeros((4, 3)), np.zeros((4, 3)), np.array([[0, 1, 9]], np.uint32))
