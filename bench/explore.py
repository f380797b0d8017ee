"""Exploration benchmark: how much of the lab's reachable floor frontier exploration maps.

    python bench/explore.py [--seeds 3] [--timeout 900] [--mapper ideal|slam] [--noise medium]
                            [--people] [--breakdown]

For each seed a session starts in the lab with no map and runs ``Session.explore()``
(core.nav.explore, explore_lite's semantics) until no frontier is left or ``--timeout``
simulated seconds pass. Printed per run: the result, the simulated time it took, the goals
sent / reached / blacklisted, the coverage (``explored_fraction``: the share of the
ground-truth map's floor reachable from the start that the final /map has observed; target
≥ 95 %, issue 12) and the CPU-time real-time factor.

``--mapper slam`` maps with the scenario's ``localization: slam`` (slam_toolbox's node,
core/estimation/slam, ``map_update_interval`` 1 s) with ``--noise`` wheel slip (medium, as
issue 12's benchmark; people only with ``--people``) and prints besides: the IoU of occupied
and of free cells against the world's geometry drawn on the SLAM grid's own cells
(tests/slam_support.py's ``lattice_truth``, as bench/slam.py scores; strict, and occupied with
one cell of tolerance), the
ATE of the SLAM vertices against the simulator's pose at their scans (rms / max), the loop
closures and near-chain links, and the real-time factor of the whole loop while it maps and
explores (simulated s / process CPU s). ``--breakdown`` adds each component's own CPU time per
simulated second (bench/loop.py's Breakdown; the timing wrappers slow the run a little).
``map_update_interval`` is 1 s here as in scenarios/lab_slam.yaml, the scenario the page
opens (slam_toolbox's yaml has 5 s, its code default 10 s; scenarios/explore_lab.yaml keeps
10 s). Measured 2026-12-23 (2 shared cores, load 12-15, both versions run side by side, 12
seeds): 9.1x before the compiled matcher / frontier search, 10.7x after (slam_toolbox's scan
processing 41 -> 28 ms CPU per simulated s, explore 2.3 -> 1.2); time to explore 84 / 87 s
(median 82 / 83 s), coverage >= 99.8 % in every run. 2026-12-24 (load 6-8), seeds 0-2 with the
correlation grid as Karto's smear and the truth's undecided band (core/sim/lattice_truth.py):
76 / 75 / 102 s, coverage 99.8-99.9 %, occupied IoU 0.943 / 0.940 / 0.969, ATE rms 1.4 / 1.1 /
1.2 cm (max 3.3), 13.2 / 15.8 / 14.1x; the matcher before it, same truth: 0.974 / 0.994 /
0.922, 1.3 / 0.8 / 1.4 cm, 13.6 / 14.2 / 12.0x. ``--mapper ideal`` with :class:`IdealScanMapper`: each /scan ray-cast into a grid at the simulator's true
laser pose, the cells it passes or ends in taking the ground-truth map's values. The ideal
mapper isolates exploration from SLAM error; the tests use it the same way.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from core.component import Component  # noqa: E402
from core.geometry import Pose2D  # noqa: E402
from core.messages import Header, LaserScan, MapMetaData, OccupancyGrid, Time  # noqa: E402
from core.nav.explore import explored_fraction, grid_cells  # noqa: E402
from core.scenario import Scenario  # noqa: E402
from core.session import Session  # noqa: E402


class IdealScanMapper(Component):
    """A stand-in for a SLAM node with a perfect pose: /scan in, a growing ``/map`` out.

    Every scan is ray-cast at the laser's true pose (the simulator's, when the scan arrives)
    into ``truth``'s geometry; a cell a beam passes or ends in becomes known with ``truth``'s
    value. ``/map`` is published every ``1 / rate_hz`` s when it changed (slam_toolbox's
    ``map_update_interval``). Beams at ``range_max`` or beyond mark free space only."""

    name = "ideal_scan_mapper"

    def __init__(self, session: Session, truth: OccupancyGrid, rate_hz: float = 1.0) -> None:
        self.session, self.truth, self.rate_hz = session, truth, rate_hz
        self.values = grid_cells(truth)
        self.known = np.zeros(self.values.shape, dtype=bool)
        self._changed = False
        session.topics.subscribe("/scan", self._on_scan)

    def _on_scan(self, scan: LaserScan) -> None:
        laser = Pose2D(*self.session.sim.robot.pose()).compose(self.session.laser_frame_offset)
        info = self.truth.info
        res = info.resolution
        ranges = np.asarray(scan.ranges, dtype=float)
        angles = scan.angle_min + scan.angle_increment * np.arange(ranges.size)
        ok = np.isfinite(ranges) & (ranges >= scan.range_min)
        hit = ok & (ranges < scan.range_max)
        length = np.where(ok, np.minimum(ranges, scan.range_max), 0.0)
        steps = np.arange(0.0, float(length.max(initial=0.0)) + res, res / 2)
        t = np.minimum(steps[None, :], length[:, None])  # samples along each beam, ending at its end
        keep = steps[None, :] <= (length + np.where(hit, res / 2, 0.0))[:, None]
        a = laser.yaw + angles[:, None]
        x = laser.x + t * np.cos(a)
        y = laser.y + t * np.sin(a)
        origin = Pose2D.from_pose(info.origin).inverse()
        c, s = math.cos(origin.yaw), math.sin(origin.yaw)
        lx = origin.x + c * x - s * y
        ly = origin.y + s * x + c * y
        cols = np.floor(lx / res).astype(int)[keep]
        rows = np.floor(ly / res).astype(int)[keep]
        inside = (rows >= 0) & (rows < self.known.shape[0]) & (cols >= 0) & (cols < self.known.shape[1])
        rows, cols = rows[inside], cols[inside]
        if rows.size and not self.known[rows, cols].all():
            self.known[rows, cols] = True
            self._changed = True

    def grid(self) -> OccupancyGrid:
        data = np.where(self.known, self.values, -1).astype(np.int8).ravel()
        info = self.truth.info
        stamp = Time.from_nanoseconds(self.session.clock.now_ns)
        return OccupancyGrid(header=Header(stamp=stamp, frame_id="map"),
                             info=MapMetaData(stamp, info.resolution, info.width, info.height,
                                              info.origin), data=data)

    def update(self, now_ns: int) -> None:
        if self._changed:
            self._changed = False
            self.session.topics.publish("/map", self.grid(), "ideal_scan_mapper")


def ideal_session(seed: int, people: bool = True) -> tuple[Session, IdealScanMapper, OccupancyGrid]:
    """The lab with its map for localization-free ground truth, /map replaced by the ideal
    mapper's growing grid (all unknown until the first scan)."""
    s = Session(Scenario(seed=seed, people=people))
    truth = s.map
    mapper = IdealScanMapper(s, truth)
    s.topics.publish("/map", mapper.grid(), "ideal_scan_mapper")
    s.scheduler.add(mapper, s.clock.now_ns)
    return s, mapper, truth


def run(seed: int, timeout: float, mapper: str, noise: str = "medium",
        people: bool = False, breakdown: bool = False) -> dict:
    recorder = None
    if mapper == "slam":
        from slam_support import TruthRecorder, slam_scenario
        s = Session(slam_scenario(seed, noise, people=people, navigation=True,
                                  parameters={"map_update_interval": 1.0}))
        truth = Session(Scenario(seed=seed)).map
        recorder = TruthRecorder(s)
    else:
        s, _, truth = ideal_session(seed)
    start = s.ground_truth_pose()
    handle = s.explore()  # before the breakdown: it wraps the components scheduled now
    timer = None
    if breakdown:
        from loop import Breakdown
        timer = Breakdown(s)
    cpu = time.process_time()
    result = s.run_until_complete(timeout)
    cpu = time.process_time() - cpu
    fb = handle.feedback
    sim_s = s.time
    if recorder is not None:
        s.run(1.1)  # the last map update
    grid = s.latest("/map")
    out = {"seed": seed, "result": str(result), "msg": handle.result.error_msg if handle.result else "",
           "sim_s": sim_s, "goals": fb.goals_sent, "reached": fb.goals_reached,
           "blacklisted": len(fb.blacklist),
           "coverage": explored_fraction(grid, truth, start.x, start.y),
           "rtf": sim_s / cpu if cpu > 0 else math.inf}
    if timer is not None:
        out["breakdown"] = [(name, spent / sim_s) for name, spent in timer.seconds.most_common(16)]
    if recorder is not None:
        from slam_support import (lattice_truth, map_iou, occupied_iou_within_one_cell,
                                  trajectory_errors)
        ref = lattice_truth(grid)
        occ, free, _ = map_iou(grid, ref)
        e = trajectory_errors(s, recorder)
        out.update(occ=occ, free=free, near=occupied_iou_within_one_cell(grid, ref),
                   ate_rms=math.sqrt(float((e ** 2).mean())), ate_max=float(e.max()),
                   loops=s.slam.loop_closures, near_chains=s.slam.near_chain_links,
                   vertices=len(s.slam.graph.poses))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--mapper", choices=("ideal", "slam"), default="ideal")
    ap.add_argument("--noise", default="medium", help="wheel slip with --mapper slam")
    ap.add_argument("--people", action="store_true", help="people walking, with --mapper slam")
    ap.add_argument("--breakdown", action="store_true", help="CPU time per component")
    args = ap.parse_args()
    rows = []
    for seed in range(args.seeds):
        r = run(seed, args.timeout, args.mapper, args.noise, args.people, args.breakdown)
        rows.append(r)
        print(f"seed {r['seed']}: {r['result']} ({r['msg']}) in {r['sim_s']:.0f} s sim, "
              f"goals {r['goals']} sent / {r['reached']} reached / {r['blacklisted']} blacklisted, "
              f"coverage {100 * r['coverage']:.1f} %, {r['rtf']:.1f}x real time (CPU)", flush=True)
        if "occ" in r:
            print(f"        IoU occupied {r['occ']:.3f} (±1 cell {r['near']:.3f}), free "
                  f"{r['free']:.3f}; ATE rms {100 * r['ate_rms']:.1f} cm, max "
                  f"{100 * r['ate_max']:.1f} cm; {r['vertices']} vertices, {r['loops']} loop "
                  f"closures, {r['near_chains']} near-chain links", flush=True)
        for name, per_s in r.get("breakdown", []):
            print(f"        {1000 * per_s:7.2f} ms CPU per simulated s  {name}")
    keys = [k for k in ("sim_s", "coverage", "rtf", "occ", "near", "free", "ate_rms", "ate_max")
            if k in rows[0]]
    print("mean: " + ", ".join(f"{k} {np.mean([r[k] for r in rows]):.3f}" for k in keys))


if __name__ == "__main__":
    main()
