"""Simulation benchmark: headless real-time factor, and lidar ray casting numpy vs pymunk.

    python bench/sim.py [--minutes 10]

1. Real-time factor of the simulation alone (physics 100 Hz + lidar + encoders + odometry + TF)
   over N minutes of simulated driving in the lab with its walking people (target ≥ 200×).
2. Lidar beams per second on the lab from 50 seeded free poses: our numpy caster against
   pymunk's ``segment_query_first`` on the same shapes, in the same run (target ≥ 1 M beams/s).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import pymunk

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.scenario import Scenario  # noqa: E402
from core.nav.wander import Wanderer  # noqa: E402
from core.session import Session  # noqa: E402
from core.sim.lidar import beam_angles, cast_rays  # noqa: E402


def close_outer_doors(session: Session) -> None:
    """Boxes in the lab's two outer doorways, so the wanderer stays in the lab."""
    session.add_obstacle(1.45, -0.05, 1.0, 0.1)  # main door, south wall
    session.add_obstacle(-0.05, 6.45, 0.1, 1.0)  # emergency door, west wall


def bench_real_time_factor(minutes: float) -> None:
    session = Session(Scenario(navigation=False, seed=1))  # simulation alone
    rng = np.random.default_rng(1)
    sim_seconds = minutes * 60.0
    steps = int(sim_seconds * 10)
    close_outer_doors(session)
    wall = 0.0  # the simulation's time only, not the bench's own driver
    driven, last = 0.0, session.ground_truth_pose()
    wanderer = Wanderer(rng)  # one for the run: it holds a turn until the way ahead is clear
    for _ in range(steps):  # commands at 10 Hz, like a teleop / controller
        wanderer(session)
        t0 = time.perf_counter()
        session.step(0.1)
        wall += time.perf_counter() - t0
        pose = session.ground_truth_pose()
        driven, last = driven + math.hypot(pose.x - last.x, pose.y - last.y), pose
    print(f"[rtf] {sim_seconds:.0f} s simulated in {wall:.2f} s wall: real-time factor "
          f"{sim_seconds / wall:.0f}x (target >= 200x); driven {driven:.0f} m, "
          f"{session.topics.message_count('/scan')} scans, 3 people walking")


def free_poses(session: Session, n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    grid = session.map
    info = grid.info
    data = np.asarray(grid.data).reshape(info.height, info.width)
    poses = []
    while len(poses) < n:
        i, j = rng.integers(0, info.height), rng.integers(0, info.width)
        window = data[max(0, i - 6):i + 7, max(0, j - 6):j + 7]
        if window.size and (window == 0).all():
            x = info.origin.position.x + (j + 0.5) * info.resolution
            y = info.origin.position.y + (i + 0.5) * info.resolution
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    return poses


def pymunk_scan(space: pymunk.Space, x: float, y: float, yaw: float, angles: np.ndarray,
                max_range: float, shape_filter: pymunk.ShapeFilter) -> np.ndarray:
    out = np.full(len(angles), np.inf)
    for k, a in enumerate(angles):
        end = (x + max_range * math.cos(yaw + a), y + max_range * math.sin(yaw + a))
        hit = space.segment_query_first((x, y), end, 0.0, shape_filter)
        if hit is not None:
            out[k] = hit.alpha * max_range
    return out


def bench_lidar() -> None:
    session = Session(Scenario(navigation=False))
    preset = session.sim.lidar.preset
    angles = beam_angles(preset)
    segments = session.sim.static_segments
    space = pymunk.Space()
    for poly in session.world.collision_polygons():
        space.add(pymunk.Poly(space.static_body, [tuple(p) for p in poly]))
    poses = free_poses(session, 50, np.random.default_rng(0))
    everything = pymunk.ShapeFilter()
    worst = 0.0
    for pose in poses:  # same answers first
        ours = cast_rays(segments, *pose, angles, preset.range_max, oriented=True)
        theirs = pymunk_scan(space, *pose, angles, preset.range_max, everything)
        both = np.isfinite(ours) & np.isfinite(theirs)
        assert (np.isfinite(ours) == np.isfinite(theirs)).mean() > 0.995
        worst = max(worst, float(np.abs(ours[both] - theirs[both]).max(initial=0.0)))
    timings = {}
    for name, fn in (("numpy (navlab)", lambda p: cast_rays(segments, *p, angles, preset.range_max, True)),
                     ("pymunk segment_query_first", lambda p: pymunk_scan(
                         space, *p, angles, preset.range_max, everything))):
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            for pose in poses:
                fn(pose)
            best = min(best, time.perf_counter() - t0)
        timings[name] = len(poses) * len(angles) / best
    ours, theirs = timings["numpy (navlab)"], timings["pymunk segment_query_first"]
    print(f"[lidar] lab: {len(segments)} segments, {preset.name} {len(angles)} beams, "
          f"{preset.range_max:.0f} m, 50 poses; max range difference {worst:.2e} m")
    print(f"[lidar] numpy (navlab): {ours / 1e6:.2f} M beams/s (target >= 1 M); "
          f"pymunk segment_query_first: {theirs / 1e6:.2f} M beams/s; ratio {ours / theirs:.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()
    bench_lidar()
    bench_real_time_factor(args.minutes)


if __name__ == "__main__":
    main()
