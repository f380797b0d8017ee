"""Rasterise maps/lab_world.yaml into the map_server map maps/lab.yaml + maps/lab.pgm.

Run from anywhere: ``python maps/make_lab_map.py [--resolution 0.05]``. The map holds the
collision geometry (walls, furniture, table legs; no people) at 0.05 m: occupied 0 (black),
free 254, unknown 205 outside the walls, as nav2 map_saver writes trinary maps.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # runnable as a plain script from a checkout

from core.io.map_server import save_map  # noqa: E402
from core.sim.world import load_world  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", type=Path, default=HERE / "lab_world.yaml")
    parser.add_argument("--out", type=Path, default=HERE / "lab.yaml", help="map YAML to write")
    parser.add_argument("--resolution", type=float, default=0.05, help="metres per cell")
    args = parser.parse_args(argv)
    world = load_world(args.world)
    grid = world.to_occupancy_grid(resolution=args.resolution)
    image = save_map(grid, args.out, image_format="pgm", mode="trinary")
    print(f"wrote {args.out} and {image}: {grid.info.width} x {grid.info.height} cells "
          f"at {grid.info.resolution} m, origin ({grid.info.origin.position.x:.3f}, "
          f"{grid.info.origin.position.y:.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
