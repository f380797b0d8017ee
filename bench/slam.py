"""slam_toolbox benchmark: the map and trajectory of the online async mapper on a scripted tour.

    python bench/slam.py [--seeds 3] [--noise medium] [--odometry ekf] [--people] [--png DIR]

For each seed the lab is toured without a map (tests/slam_support.py's LOOP_TOUR, a cmd_vel
operator who steers on the true pose, so every run of a seed sees the same scans) three times:

* ``slam``     slam_toolbox's defaults (scan matching, loop closing),
* ``no loop``  the same with ``do_loop_closing: false``,
* ``odometry`` ``use_scan_matching: false`` and no loop closing: the map from raw odometry
  (the scenario's odom → base_footprint) on the same processed scans,
* ``odom+loop`` raw odometry with loop closing: what loop closure alone corrects.

Printed per run: IoU of occupied and of free cells against the world's truth on the SLAM
grid's own lattice (tests/slam_support.py's ``lattice_truth``: slam_toolbox's origin is the raw
box minimum of the scans) over the cells both know and the truth decides (``undec``: the known
cells it leaves undecided, the free-side neighbours of faces within 1.28 σ of a cell boundary,
σ the lidar's range noise; core/sim/lattice_truth.py), the occupied IoU against the noiseless
truth (``occ σ0``: those cells scored as free, the figure bench/slam.py printed as ``IoU occ``
until 2026-12-24), the occupied IoU with one cell (5 cm) of
tolerance, the strict occupied IoU against maps/lab.yaml's 5 cm lattice (``file``: the lab's
wall faces lie on its cell boundaries, so it stays near 0.5), the grid's full rebuilds because
its origin moved (``rebuilds``), the vertex position error
(rms / max, "ATE") against the simulator's pose at each scan, the loop closures, the
near-chain links (Karto's LinkNearChains), the links to a running scan other than the
previous one (``run``: Karto's LinkChainToScan on the running scans), the
correction by loop closure (ATE without − with), and the real-time factor of the whole loop
in CPU time (simulated seconds / process CPU seconds, the tour only).
Issue 12's targets: IoU ≥ 0.90, ATE ≤ 5 cm, ≥ 10× real time while mapping. ``--png DIR``
writes each seed's ``slam`` map, its truth and their difference (slam_support.save_map_pngs:
red occupied in the map only, blue in the truth only) as ``DIR/seed<N>_{slam,truth,diff}.png``.

Measured 2026-12-24, ``slam`` rows, occupied IoU (noiseless truth) / ATE rms / RTF:
* before (load 1.6-2.2): seeds 0-2 0.932 (0.932) / 0.901 (0.901) / 0.973 (0.778); 10 / 11 /
  6 mm; 22.5 / 23.3 / 19.4x;
* after the matcher's smear (scan_matcher: Karto's SmearPoint), ``--seeds 6`` (load 5-8):
  0.981 (0.887) / 0.958 (0.726) / 0.958 (0.757) / 0.991 (0.894) / 0.956 (0.956) / 0.859
  (0.859); 6 / 8 / 6 / 6 / 6 / 14 mm; 25-28x. Seed 5's map is turned by its vertices' yaw
  offset of 0.2-0.37°, which the loop closures do not remove; the ±1 cell IoU 0.991.
  At these errors (≤ 1.5 cm, ≤ 0.3°) the strict figure moves by ±0.05 with small changes to
  the matcher (all scan points instead of 400: seed 5 0.938, seed 1 0.921), since a lab of
  axis-aligned walls moves whole walls by one cell.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from slam_support import (TruthRecorder, drive_tour, lattice_truth, map_iou,  # noqa: E402
                          occupied_iou_within_one_cell, save_map_pngs, slam_scenario,
                          trajectory_errors, truth_grid)

from core.session import Session  # noqa: E402

VARIANTS = {"slam": {}, "no loop": {"do_loop_closing": False},
            "odometry": {"do_loop_closing": False, "use_scan_matching": False},
            "odom+loop": {"use_scan_matching": False}}


def run(seed: int, noise: str, odometry: str, people: bool, params: dict,
        png: str | None = None) -> dict:
    sc = slam_scenario(seed, noise, people=people, parameters={"map_update_interval": 1.0, **params})
    sc.odometry = odometry
    s = Session(sc)
    truth = TruthRecorder(s)
    t0, sim0 = time.process_time(), s.time
    drive_tour(s)
    cpu = time.process_time() - t0
    sim = s.time - sim0
    s.run(1.1)  # the last map update
    grid = s.latest("/map")
    ref = lattice_truth(grid)
    occ, free, known = map_iou(grid, ref)
    if png:
        save_map_pngs(grid, ref, Path(png) / f"seed{seed}")
    noiseless = lattice_truth(grid, range_sigma=0.0)
    occ0, _, known0 = map_iou(grid, noiseless)
    file_occ, _, _ = map_iou(grid, truth_grid())
    e = trajectory_errors(s, truth)
    return {"occ": occ, "free": free, "known": known, "occ0": occ0,
            "undecided": known0 - known, "near": occupied_iou_within_one_cell(grid, ref),
            "file": file_occ, "rebuilds": s.slam.lattice_rebuilds,
            "rms": math.sqrt(float((e ** 2).mean())), "max": float(e.max()),
            "final": float(e[-1]), "loops": s.slam.loop_closures, "rtf": sim / cpu,
            "near_chains": s.slam.near_chain_links, "running": s.slam.running_links,
            "vertices": s.slam.status().vertices}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--noise", default="medium")
    ap.add_argument("--odometry", default="ekf")
    ap.add_argument("--people", action="store_true")
    ap.add_argument("--png", default=None, help="folder for each seed's map / truth / diff PNGs")
    a = ap.parse_args()
    print(f"tour: {a.noise} slip, odometry {a.odometry}, people {a.people}")
    print(f"{'seed':>4} {'run':>9} {'IoU occ':>8} {'IoU free':>8} {'undec':>5} {'occ σ0':>7} "
          f"{'occ ±1cell':>10} {'file':>5} "
          f"{'ATE rms':>8} {'ATE max':>8} {'final':>7} {'loops':>5} {'near':>4} {'run':>3} {'rebuilds':>8} "
          f"{'RTF':>6}")
    rows: dict[str, list[dict]] = {k: [] for k in VARIANTS}
    for seed in range(a.seeds):
        for name, params in VARIANTS.items():
            r = run(seed, a.noise, a.odometry, a.people, params, a.png if name == "slam" else None)
            rows[name].append(r)
            print(f"{seed:>4} {name:>9} {r['occ']:8.3f} {r['free']:8.3f} {r['undecided']:5d} "
                  f"{r['occ0']:7.3f} {r['near']:10.3f} "
                  f"{r['file']:5.2f} {r['rms']:8.3f} {r['max']:8.3f} {r['final']:7.3f} "
                  f"{r['loops']:5d} {r['near_chains']:4d} {r['running']:3d} {r['rebuilds']:8d} "
                  f"{r['rtf']:6.1f}",
                  flush=True)
        corr = rows["no loop"][-1]["rms"] - rows["slam"][-1]["rms"]
        corr_odom = rows["odometry"][-1]["rms"] - rows["odom+loop"][-1]["rms"]
        print(f"{seed:>4} correction by loop closure (ATE rms without - with): "
              f"{corr * 100:+.2f} cm with scan matching, {corr_odom * 100:+.2f} cm on raw odometry")
    print("mean:")
    for name, rs in rows.items():
        m = {k: float(np.mean([r[k] for r in rs])) for k in rs[0]}
        print(f"{'':>4} {name:>9} {m['occ']:8.3f} {m['free']:8.3f} {m['undecided']:5.0f} "
              f"{m['occ0']:7.3f} {m['near']:10.3f} "
              f"{m['file']:5.2f} {m['rms']:8.3f} {m['max']:8.3f} {m['final']:7.3f} "
              f"{m['loops']:5.1f} {m['near_chains']:4.1f} {m['running']:3.1f} {m['rebuilds']:8.1f} "
              f"{m['rtf']:6.1f}")


if __name__ == "__main__":
    main()
