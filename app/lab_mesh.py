"""The static lab as ONE unlit mesh whose face colours carry the page's lighting.

The boxes of the world (walls, doors, tables, shelves, legs: core.sim.world.VisualBox) go as
one glTF binary (GLB) with per-vertex colours (``COLOR_0``, linear float RGB, four vertices a
box face so each face has its own colour) and a material with the ``KHR_materials_unlit``
extension: three-stdlib's GLTFLoader in viser's client makes that a ``MeshBasicMaterial``
with ``vertexColors``, which costs a software-WebGL pixel far less than the lit
``MeshStandardMaterial`` of ``add_mesh_simple``. The colours are what the lit material would
show under the page's default lights (app.baked_lighting). The writer is our own (the glTF
2.0 spec's GLB layout: a 12-byte header, a JSON chunk and a BIN chunk, each padded to 4
bytes): trimesh's exporter writes no unlit extension and 8-bit colours only.
"""

from __future__ import annotations

import json
import math
import struct
from typing import Callable

import numpy as np

# The six faces of a unit box centred at 0: outward normal and four corners, counter-clockwise
# seen from outside (the front face for three.js).
_FACES = []
for axis in range(3):
    for sign in (-1.0, 1.0):
        u, w = [a for a in range(3) if a != axis]
        corners = []
        for du, dw in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = [0.0, 0.0, 0.0]
            p[axis], p[u], p[w] = 0.5 * sign, 0.5 * du, 0.5 * dw
            corners.append(p)
        normal = [0.0, 0.0, 0.0]
        normal[axis] = sign
        c = np.array(corners)
        if np.dot(np.cross(c[1] - c[0], c[2] - c[0]), normal) < 0:
            corners = corners[::-1]
        _FACES.append((normal, corners))
_NORMALS = np.array([n for n, _ in _FACES])            # 6 × 3
_CORNERS = np.array([c for _, c in _FACES])            # 6 × 4 × 3


def box_faces(boxes: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions (24 a box: 4 a face), face normals and face centres (6 a box) in the world,
    triangles (12 a box) of ``boxes`` (centre, size, yaw), and the index of each face's box."""
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.uint32)
    positions, normals, centres = [], [], []
    for box in boxes:
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        local = _CORNERS * np.asarray(box.size, dtype=float)
        world = local @ rot.T + np.asarray(box.center, dtype=float)
        positions.append(world.reshape(-1, 3))
        normals.append(_NORMALS @ rot.T)
        centres.append(world.mean(axis=1))
    quads = np.arange(6 * len(boxes))[:, None] * 4
    triangles = np.concatenate([quads + [0, 1, 2], quads + [0, 2, 3]], axis=1).reshape(-1, 3)
    return (np.concatenate(positions), np.concatenate(normals), np.concatenate(centres),
            triangles.astype(np.uint32))


def baked_box_mesh(boxes: list, shade: Callable[[tuple, np.ndarray, np.ndarray], np.ndarray]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, linear vertex colours and triangles of ``boxes``, each face coloured by
    ``shade(rgb8, normals, centres)`` (linear RGB a face) for its box's ``color``."""
    positions, normals, centres, triangles = box_faces(boxes)
    colours = np.zeros((len(normals), 3))
    by_colour: dict[tuple, list[int]] = {}
    for k, box in enumerate(boxes):
        by_colour.setdefault(tuple(box.color), []).append(k)
    for rgb, ks in by_colour.items():
        faces = (np.asarray(ks)[:, None] * 6 + np.arange(6)).ravel()
        colours[faces] = shade(rgb, normals[faces], centres[faces])
    return positions.astype(np.float32), np.repeat(colours, 4, axis=0).astype(np.float32), \
        triangles


def unlit_glb(positions: np.ndarray, colours: np.ndarray, triangles: np.ndarray) -> bytes:
    """One glTF 2.0 binary: one mesh of ``triangles`` over ``positions`` (metres, viser's
    world as it is) with linear RGB vertex ``colours``, material KHR_materials_unlit."""
    positions = np.ascontiguousarray(positions, dtype="<f4")
    colours = np.ascontiguousarray(colours, dtype="<f4")
    indices = np.ascontiguousarray(triangles, dtype="<u4").ravel()
    if positions.ndim != 2 or positions.shape[1] != 3 or colours.shape != positions.shape:
        raise ValueError(f"unlit_glb: positions {positions.shape} and colours "
                         f"{colours.shape} must both be N × 3")
    if not len(positions) or not indices.size:
        raise ValueError("unlit_glb: no vertices or no triangles (glTF accessors need one)")
    if indices.max() >= len(positions):
        raise ValueError(f"unlit_glb: triangle index {indices.max()} ≥ {len(positions)} "
                         "vertices")
    blobs = [positions.tobytes(), colours.tobytes(), indices.tobytes()]
    offsets = np.cumsum([0] + [len(b) for b in blobs])
    doc = {
        "asset": {"version": "2.0", "generator": "navlab app.lab_mesh"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1},
                                    "indices": 2, "material": 0, "mode": 4}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1],
                                                "metallicFactor": 0, "roughnessFactor": 1},
                       "extensions": {"KHR_materials_unlit": {}}}],
        "buffers": [{"byteLength": int(offsets[-1])}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": int(offsets[0]), "byteLength": len(blobs[0]),
             "target": 34962},
            {"buffer": 0, "byteOffset": int(offsets[1]), "byteLength": len(blobs[1]),
             "target": 34962},
            {"buffer": 0, "byteOffset": int(offsets[2]), "byteLength": len(blobs[2]),
             "target": 34963}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3",
             "min": positions.min(axis=0).tolist(), "max": positions.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5126, "count": len(colours), "type": "VEC3"},
            {"bufferView": 2, "componentType": 5125, "count": int(indices.size),
             "type": "SCALAR"}],
    }
    return glb_bytes(doc, b"".join(blobs))


def glb_bytes(doc: dict, binary: bytes) -> bytes:
    """A glTF 2.0 binary of the JSON ``doc`` and its one buffer ``binary``: the 12-byte
    header, the JSON chunk (padded with spaces) and the BIN chunk (padded with zeros), each
    a multiple of 4 bytes, as the spec's GLB layout asks."""
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total)
            + struct.pack("<I4s", len(text), b"JSON") + text
            + struct.pack("<I4s", len(binary), b"BIN\0") + binary)
