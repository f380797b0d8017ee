"""Generate the P3DX meshes in urdf/meshes/ (ASCII STL) with trimesh.

Run from the repository root: ``.venv/bin/python urdf/make_meshes.py``. The output is
deterministic; p3dx.urdf refers to the files by relative path.

Every part is a prism over a chamfered rectangle ("octagon"), which is how the Pioneer body reads
from above. Numbers and their sources:

* footprint.stl (collision of base_link, in base_link coordinates): MobileSim / AMRISim's p2ce /
  p3dx octagon, ``size [0.511 0.4]``, ``origin [-0.04465 0 0]``; vertices of the unit polygon
  (±0.2 in x, ±0.2555 in y) scaled to the size: x·1.2775 − 0.04465, y·0.7828
  (reference/p3dx.md §2 and §6): front 0.211 m, rear 0.300 m from the rotation centre.
  Height from 0.02 m (ground clearance) to 0.237 m (AMRISim top-plate height 0.23711 m).
* chassis.stl (link ``chassis``, centred): the red aluminium body between the wheels,
  0.42 × 0.27 × 0.165 m (wheels are at y = ±0.165, 0.05 wide, so the body must end at |y| < 0.14).
* top_plate.stl (link ``top_plate``, top surface at z = 0): 0.47 × 0.38 × 0.01 m
  (Webots guide: robot width 0.381 m; public URDFs use a 0.45 × 0.38 top plate).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

MESH_DIR = Path(__file__).resolve().parent / "meshes"

# MobileSim p3dx polygon (x forward, y left), unit vertices before scaling, counter-clockwise.
_MOBILESIM_POLYGON = [
    (0.2, -0.12), (0.2, 0.12), (0.12, 0.2555), (-0.12, 0.2555),
    (-0.2, 0.12), (-0.2, -0.12), (-0.12, -0.2555), (0.12, -0.2555),
]
_SIZE_X, _SIZE_Y, _ORIGIN_X = 0.511, 0.400, -0.04465
_SCALE_X = _SIZE_X / 0.4  # 1.2775: polygon x span 0.4 scaled to 0.511 m
_SCALE_Y = _SIZE_Y / 0.511  # 0.7828: polygon y span 0.511 scaled to 0.400 m


def footprint_polygon() -> list[tuple[float, float]]:
    """The P3DX footprint octagon in base_link (metres, counter-clockwise)."""
    return [(round(x * _SCALE_X + _ORIGIN_X, 5), round(y * _SCALE_Y, 5))
            for x, y in _MOBILESIM_POLYGON]


def chamfered_rectangle(half_x: float, half_y: float, chamfer: float,
                        cx: float = 0.0) -> list[tuple[float, float]]:
    """Octagon: a rectangle with its four corners cut at 45°, counter-clockwise."""
    c = chamfer
    return [
        (cx + half_x, -half_y + c), (cx + half_x, half_y - c),
        (cx + half_x - c, half_y), (cx - half_x + c, half_y),
        (cx - half_x, half_y - c), (cx - half_x, -half_y + c),
        (cx - half_x + c, -half_y), (cx + half_x - c, -half_y),
    ]


def prism(polygon: list[tuple[float, float]], z0: float, z1: float) -> trimesh.Trimesh:
    """Closed prism over a convex counter-clockwise polygon, from z0 to z1."""
    n = len(polygon)
    xy = np.asarray(polygon, dtype=float)
    vertices = np.vstack([np.column_stack([xy, np.full(n, z0)]),
                          np.column_stack([xy, np.full(n, z1)])])
    faces = []
    for i in range(1, n - 1):
        faces.append((0, i + 1, i))  # bottom, normal down
        faces.append((n, n + i, n + i + 1))  # top, normal up
    for i in range(n):
        j = (i + 1) % n
        faces.append((i, j, n + j))
        faces.append((i, n + j, n + i))
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.asarray(faces), process=False)
    assert mesh.is_watertight and mesh.volume > 0, "prism faces must point outwards"
    return mesh


def build() -> dict[str, trimesh.Trimesh]:
    """All meshes by file name."""
    return {
        "footprint.stl": prism(footprint_polygon(), 0.02, 0.237),
        "chassis.stl": prism(chamfered_rectangle(0.21, 0.135, 0.05), -0.0825, 0.0825),
        "top_plate.stl": prism(chamfered_rectangle(0.235, 0.19, 0.09), -0.01, 0.0),
    }


def main() -> None:
    MESH_DIR.mkdir(exist_ok=True)
    for name, mesh in build().items():
        path = MESH_DIR / name
        data = mesh.export(file_type="stl_ascii")
        path.write_bytes(data.encode() if isinstance(data, str) else data)
        print(f"wrote {path} ({len(mesh.faces)} faces, extents {np.round(mesh.extents, 4)})")


if __name__ == "__main__":
    main()
