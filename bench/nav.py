"""Navigation benchmark: seeded random start/goal pairs in the lab with walking people.

    python bench/nav.py [--pairs 50] [--timeout 120] [--localization ground_truth|amcl]

For each pair a fresh session (seed = pair index) starts the robot at the start pose and runs
NavigateToPose with navlab's default tree. Printed: success rate, collisions, time to goal,
driven path length against the shortest collision-free path on the static map (a grid
Dijkstra over the cells the robot's inscribed circle fits in), planner latency p50/p95 (every
plan of the runs, and a goal across the lab), and the real-time factor of the whole loop.
Targets (issue 4): ≥ 95 % success, 0 collisions, path ≤ 1.2 × shortest, planner p50 ≤ 50 ms
across the lab, headless real-time factor ≥ 20×. ``--localization amcl``: map → odom from
nav2_amcl (scenarios/params/nav2_params.yaml's amcl block), its initial pose the start pose, as
a user's 2D Pose Estimate (issue 11: still ≥ 95 % success).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.geometry import normalize_angle  # noqa: E402
from core.io.map_server import grid_array  # noqa: E402
from core.messages import Header, PoseStamped  # noqa: E402
from core.nav.actions import TaskResult  # noqa: E402
from core.nav.footprint import inscribed_radius  # noqa: E402
from core.scenario import Scenario  # noqa: E402
from core.session import Session  # noqa: E402
from core.geometry import Pose2D  # noqa: E402

CLEARANCE = 0.45  # m of free space around sampled start and goal positions
WALKWAY_CLEARANCE = 0.9  # m between sampled poses and the people's paths


class FreeSpace:
    """The static map's cells where the robot fits, with shortest-path queries between them."""

    def __init__(self, session: Session) -> None:
        grid = session.map
        info = grid.info
        self.res = float(info.resolution)
        self.ox, self.oy = info.origin.position.x, info.origin.position.y
        occ = grid_array(grid)
        free = occ == 0
        dist = ndimage.distance_transform_edt(free) * self.res
        self.clearance = dist
        radius = inscribed_radius(np.asarray(session.robot_description.footprint))
        self.fits = dist > radius
        self.h, self.w = free.shape
        self.graph = self._graph(self.fits)
        self.walkways = [seg for person in session.world.people for seg in person.segments()]

    def _graph(self, fits: np.ndarray):
        """8-connected grid graph over the cells where the robot fits, edge = step length."""
        h, w = fits.shape
        idx = np.arange(h * w).reshape(h, w)
        rows, cols, weights = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a_sl = (slice(0, h - dy), slice(max(0, -dx), w - max(0, dx)))
            b_sl = (slice(dy, h), slice(max(0, dx), w - max(0, -dx)))
            ok = fits[a_sl] & fits[b_sl]
            rows.append(idx[a_sl][ok])
            cols.append(idx[b_sl][ok])
            weights.append(np.full(int(ok.sum()), math.hypot(dx, dy) * self.res))
        r, c, wt = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        n = h * w
        return coo_matrix((np.concatenate([wt, wt]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                          shape=(n, n)).tocsr()

    def cell(self, x: float, y: float) -> int:
        return int((y - self.oy) / self.res) * self.w + int((x - self.ox) / self.res)

    def shortest(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        d = dijkstra(self.graph, indices=self.cell(*a), min_only=True)
        return float(d[self.cell(*b)])

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        ys, xs = np.nonzero(self.clearance > CLEARANCE)
        while True:
            k = rng.integers(len(xs))
            x, y = self.ox + (xs[k] + 0.5) * self.res, self.oy + (ys[k] + 0.5) * self.res
            if self.off_walkways(x, y):
                return x, y

    def off_walkways(self, x: float, y: float) -> bool:
        """Not parked on a person's path (people yield to a robot ahead, but a robot put down
        on a walkway is run into from the side before anyone can react)."""
        p = np.array([x, y])
        for a, b in self.walkways:
            ab = b - a
            t = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
            if np.linalg.norm(a + t * ab - p) < WALKWAY_CLEARANCE:
                return False
        return True


def pairs(space: FreeSpace, n: int) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    rng = np.random.default_rng(2026)
    out = []
    while len(out) < n:
        a, b = space.sample(rng), space.sample(rng)
        if math.hypot(a[0] - b[0], a[1] - b[1]) < 3.0 or not math.isfinite(space.shortest(a, b)):
            continue
        out.append(((*a, rng.uniform(-math.pi, math.pi)), (*b, rng.uniform(-math.pi, math.pi))))
    return out


def timed_planner(session: Session, sink: list[float]) -> None:
    """Record the wall time of every plan (bench-side wrapper; core stays clock-free)."""
    for planner in session.nav.planner_server.planners.values():
        original = planner.create_plan

        def create_plan(*args, _original=original, **kwargs):
            t0 = time.perf_counter()
            try:
                return _original(*args, **kwargs)
            finally:
                sink.append((time.perf_counter() - t0) * 1e3)

        planner.create_plan = create_plan


def run_pair(index: int, start, goal, timeout: float, latencies: list[float],
             localization: str = "ground_truth") -> dict:
    scenario = Scenario(start=start, seed=index, localization=localization)
    if localization == "amcl":
        scenario.parameters = {"amcl": {"set_initial_pose": True, "initial_pose.x": start[0],
                                        "initial_pose.y": start[1], "initial_pose.yaw": start[2]}}
    session = Session(scenario)
    timed_planner(session, latencies)
    session.run(1.0)
    session.go_to_pose(*goal)
    length, last = 0.0, session.ground_truth_pose()
    t0, wall0 = session.time, time.perf_counter()
    end = session.time + timeout
    while not session.is_task_complete() and session.time < end:
        session.step(0.1)
        p = session.ground_truth_pose()
        length += math.hypot(p.x - last.x, p.y - last.y)
        last = p
    wall = time.perf_counter() - wall0
    if not session.is_task_complete():
        session.cancel_task()
        session.step(0.1)
    result = session.get_result()
    final = session.ground_truth_pose()
    error = math.hypot(final.x - goal[0], final.y - goal[1])
    return {"result": result, "collisions": session.sim.collisions.total, "time": session.time - t0,
            "length": length, "wall": wall, "sim": session.time - t0, "error": error,
            "yaw_error": abs(normalize_angle(final.yaw - goal[2])),
            "recoveries": (session.get_feedback().number_of_recoveries
                           if session.get_feedback() is not None else 0),
            "message": session.current_task.result.error_msg if session.current_task.result else ""}


def across_the_lab_latency(runs: int = 30) -> list[float]:
    session = Session(Scenario(people=False, start=(0.6, 0.6, 0.0)))
    session.run(1.5)
    planner = session.nav.planner_server.planner("")
    costmap = session.nav.global_costmap.costmap
    start = PoseStamped(header=Header(frame_id="map"), pose=Pose2D(0.6, 0.6, 0.0).to_pose())
    goal = PoseStamped(header=Header(frame_id="map"), pose=Pose2D(10.5, 6.0, 0.0).to_pose())
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        planner.create_plan(costmap, start, goal)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--localization", choices=("ground_truth", "amcl"), default="ground_truth")
    args = parser.parse_args()
    space = FreeSpace(Session(Scenario(navigation=False, people=False)))
    latencies: list[float] = []
    runs = []
    for i, (start, goal) in enumerate(pairs(space, args.pairs)):
        run = run_pair(i, start, goal, args.timeout, latencies, args.localization)
        run["shortest"] = space.shortest(start[:2], goal[:2])
        runs.append(run)
        status = "ok " if run["result"] == TaskResult.SUCCEEDED else "FAIL"
        print(f"  {i:2d} {status} ({start[0]:5.2f},{start[1]:5.2f}) -> ({goal[0]:5.2f},{goal[1]:5.2f}) "
              f"t={run['time']:5.1f}s len={run['length']:5.2f}/{run['shortest']:5.2f} m "
              f"coll={run['collisions']} rec={run['recoveries']} {run['message'][:60]}")
    ok = [r for r in runs if r["result"] == TaskResult.SUCCEEDED]
    ratios = [r["length"] / r["shortest"] for r in ok if r["shortest"] > 0]
    sim = sum(r["sim"] for r in runs)
    wall = sum(r["wall"] for r in runs)
    lab = across_the_lab_latency()
    print(f"[nav] localization: {args.localization}")
    print(f"[nav] success {len(ok)}/{len(runs)} = {100 * len(ok) / len(runs):.0f} % (target >= 95 %)")
    print(f"[nav] collisions {sum(r['collisions'] for r in runs)} (target 0)")
    if ok:
        print(f"[nav] time to goal: median {statistics.median(r['time'] for r in ok):.1f} s, "
              f"max {max(r['time'] for r in ok):.1f} s")
        print(f"[nav] path / shortest collision-free: median {statistics.median(ratios):.2f}, "
              f"p95 {percentile(ratios, 95):.2f}, max {max(ratios):.2f} (target <= 1.2)")
    print(f"[nav] planner latency, all plans in the runs: p50 {percentile(latencies, 50):.1f} ms, "
          f"p95 {percentile(latencies, 95):.1f} ms ({len(latencies)} plans)")
    print(f"[nav] planner latency across the lab (0.6,0.6)->(10.5,6.0): p50 {percentile(lab, 50):.1f} ms, "
          f"p95 {percentile(lab, 95):.1f} ms (target p50 <= 50 ms)")
    print(f"[nav] full loop: {sim:.0f} s simulated in {wall:.1f} s wall, real-time factor "
          f"{sim / wall:.1f}x (target >= 20x)")


if __name__ == "__main__":
    main()
