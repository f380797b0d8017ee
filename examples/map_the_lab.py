"""Map the lab with SLAM: explore the unmapped lab, save the map as map_saver does, and score it.

    python examples/map_the_lab.py [--seconds 120] [--out lab_slam]

The scenario has no map (``map: null``); slam_toolbox's mapper builds /map from the scans
(``localization: slam``) while frontier exploration (Session.explore, as explore_lite) drives
the robot to the unexplored edges. At the end the map is written as lab_slam.yaml +
lab_slam.pgm (Session.save_map, map_saver_cli's files) and compared with the lab's own map
(free-space IoU, core.run_scenario.map_iou).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core import Session  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--out", default="lab_slam")
    args = parser.parse_args()
    s = Session({"world": str(ROOT / "maps" / "lab_world.yaml"), "map": None,
                 "localization": "slam", "people": False, "start": [1.45, 1.0, 90],
                 "task": {"kind": "explore"}, "duration": args.seconds, "end": "duration"})
    if not hasattr(s, "explore"):
        sys.exit("this navlab has no frontier exploration (Session.explore)")
    r = s.run_scenario()
    saved = s.save_map(args.out)
    print(f"explored for {r.sim_time_s:.0f} s, drove {r.path_length_m:.1f} m, "
          f"{r.collisions} collisions; slam_toolbox's pose ATE {r.estimates['slam'].ate_rmse_m:.3f} m")
    print(f"free-space IoU against maps/lab.yaml: {r.map_iou:.3f}")
    print(f"wrote {saved.yaml_path} and {saved.image_path}")


if __name__ == "__main__":
    main()
