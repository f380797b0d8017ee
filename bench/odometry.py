"""Odometry benchmark: wheel, lidar (KISS-ICP) and fused (EKF, UKF) odometry on a fixed tour.

    python bench/odometry.py [--distance 100] [--seeds 0 1 2] [--noise medium] [--variant file]

The P3DX drives laps of a fixed loop around the lab's first row of tables (20.4 m a lap, until
``--distance`` metres are driven) with
the three people walking, steered by pure pursuit on the simulator's ground truth (so every
estimator sees the same drive), and stops when the scan shows something close ahead. For each
seed it reports, for the wheel odometry (/RosAria/pose), the lidar odometry (/laser_odom) and
the fused estimates of ekf_filter_node and ukf_filter_node:

* drift: the final position error as % of the distance driven (targets: lidar ≤ 1 %);
* ATE: the RMS position error over the run, the estimate anchored at the true start pose
  (target: fused below the better single source);

and the speeds: lidar scans/s (target ≥ 200) and the filters' time per measurement, predict +
correct (target EKF ≤ 50 µs). The filters run with scenarios/params/ekf.yaml; ``--variant``
swaps in other input configurations for comparison.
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

from core.estimation.robot_localization import UkfFilterNode  # noqa: E402
from core.geometry import Pose2D, normalize_angle  # noqa: E402
from core.io.params import load_params, parameters_for  # noqa: E402
from core.scenario import Scenario  # noqa: E402
from core.session import Session  # noqa: E402

TOUR = [(0.5, 1.0), (8.4, 1.0), (8.4, 3.3), (0.5, 3.3)]  # a closed loop, counter-clockwise
EKF_YAML = ROOT / "scenarios" / "params" / "ekf.yaml"
SOURCES = {"wheel": "/RosAria/pose", "lidar": "/laser_odom", "ekf": "/odometry/filtered",
           "ukf": "/odometry/ukf"}

XYZ_VYAW = [True, True, True, False, False, False, False, False, False, False, False, True,
            False, False, False]
VARIANTS = {
    "file": {},  # scenarios/params/ekf.yaml as it is
    "seed": {"odom0_differential": False, "odom1_differential": False},  # both absolute
    "both_differential": {"odom0_differential": True, "odom1_differential": True},
    "twist": {"odom0_config": [False] * 6 + [True, False, False, False, False, True] + [False] * 3,
              "odom1_config": [False] * 6 + [True, True, False, False, False, True] + [False] * 3,
              "odom0_differential": False, "odom1_differential": False},
    # the file's inputs with the scan matcher's yaw fused as well: no yaw lag while turning
    # (tests/test_ekf_yaw_lag.py: vyaw-only yaw comes one measurement period late)
    "lidar_yaw": {"odom1_config": [True, True, True, False, False, True] + [False] * 5 + [True]
                  + [False] * 3},
    "lidar_pose": {"odom0_config": [False] * 6 + [True, False, False, False, False, True] + [False] * 3,
                   "odom1_config": [True, True, False, False, False, True] + [False] * 9,
                   "odom0_differential": False, "odom1_differential": False},
}


def tour_points(laps: int) -> list[tuple[float, float]]:
    return TOUR * laps + [TOUR[0]]


class PurePursuit:
    """Follows the tour on ground truth; waits while something is within 0.5 m ahead."""

    def __init__(self, points: list[tuple[float, float]], speed: float = 0.5,
                 lookahead: float = 0.45) -> None:
        self.points, self.speed, self.lookahead = points, speed, lookahead
        self.segment = 0

    def command(self, pose: Pose2D, scan) -> tuple[float, float] | None:
        """(v, ω), or None at the end of the tour."""
        while self.segment < len(self.points) - 1:
            bx, by = self.points[self.segment + 1]
            if math.hypot(bx - pose.x, by - pose.y) > self.lookahead:
                break
            self.segment += 1
        if self.segment >= len(self.points) - 1:
            return None
        tx, ty = self.points[self.segment + 1]
        heading = normalize_angle(math.atan2(ty - pose.y, tx - pose.x) - pose.yaw)
        if abs(heading) > 0.6:  # a corner: turn on the spot
            return 0.0, math.copysign(0.8, heading)
        v = self.speed if not _blocked(scan) else 0.0
        return v, 2.0 * v * math.sin(heading) / self.lookahead + 0.8 * heading * (v == 0.0)


def _blocked(scan) -> bool:
    if scan is None:
        return False
    r = np.asarray(scan.ranges)
    a = scan.angle_min + scan.angle_increment * np.arange(len(r))
    ahead = np.isfinite(r) & (np.abs(a) < 0.6) & (r * np.cos(a) < 0.55) & (np.abs(r * np.sin(a)) < 0.3)
    return bool(ahead.any())


def build(seed: int, noise: str, variant: str) -> tuple[Session, dict]:
    """The session's own odometry stack (scenario odometry: ekf, scenarios/params/ekf.yaml:
    laser_scan_matcher, ekf_filter_node, the wheel odometry's covariances), the variant set
    live on ekf_filter_node, and a ukf_filter_node beside it on the same inputs."""
    s = Session(Scenario(navigation=False, seed=seed, encoder_noise=noise,
                         start=(TOUR[0][0], TOUR[0][1], 0.0), odometry="ekf", ekf=EKF_YAML))
    ekf = s.odometry.filter
    if VARIANTS[variant]:
        result = s.set_parameters_atomically("/ekf_filter_node", VARIANTS[variant])
        assert result.successful, result.reason
    block = parameters_for(load_params(EKF_YAML), "ekf_filter_node")
    overrides = {**block.values, **VARIANTS[variant], "publish_tf": False}
    ukf = UkfFilterNode(s.topics, s.tf, overrides, now_ns=s.now_ns,
                        remappings={"/odometry/filtered": SOURCES["ukf"],
                                    "/accel/filtered": "/accel/ukf"})
    s.scheduler.add(ukf)
    fused: list = []  # every measurement the EKF fuses, for the replay timing
    process = ekf.filter.process_measurement
    ekf.filter.process_measurement = lambda m: (fused.append(m), process(m))
    return s, {"lsm": s.odometry.laser_scan_matcher, "ekf": ekf, "ukf": ukf, "fused": fused}


def replay_us(node, measurements: list, repeats: int = 3) -> float:
    """CPU µs per measurement (predict + correct) re-fusing the run's measurements in a fresh filter
    of the same configuration: the filter alone, best of ``repeats`` (the loop's own figure
    also carries the cache misses of the simulation and KISS-ICP running between)."""
    best = math.inf
    for _ in range(repeats):
        f = type(node.filter)()
        f.process_noise, f.initial_covariance = node.filter.process_noise, node.filter.initial_covariance
        f.reset()
        start = time.process_time()
        for m in measurements:
            f.process_measurement(m)
        best = min(best, time.process_time() - start)
    return 1e6 * best / max(1, len(measurements))


def run(seed: int, distance_m: float, noise: str, variant: str) -> dict:
    s, nodes = build(seed, noise, variant)
    laps = math.ceil(distance_m / (_perimeter() - 0.3)) + 1
    truth: dict[int, Pose2D] = {s.now_ns(): s.ground_truth_pose()}
    records: dict[str, list[tuple[int, Pose2D]]] = {k: [] for k in SOURCES}
    for key, topic in SOURCES.items():
        s.topics.subscribe(topic, lambda m, key=key: records[key].append(
            (m.header.stamp.nanoseconds(), Pose2D.from_pose(m.pose.pose))))
    driver = PurePursuit(tour_points(laps))
    wall, cpu, driven, last = time.perf_counter(), time.process_time(), 0.0, s.ground_truth_pose()
    while driven < distance_m and s.time < laps * 120:
        cmd = driver.command(s.ground_truth_pose(), s.latest("/scan"))
        if cmd is None:
            break
        s.send_cmd_vel(*cmd)
        for _ in range(10):
            s.step()
            pose = s.ground_truth_pose()
            truth[s.now_ns()] = pose
            driven, last = driven + math.hypot(pose.x - last.x, pose.y - last.y), pose
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    stamps = sorted(truth)
    distance = sum(math.hypot(truth[b].x - truth[a].x, truth[b].y - truth[a].y)
                   for a, b in zip(stamps, stamps[1:]))
    start = truth[stamps[0]]
    out = {"distance": distance, "sim_s": s.time, "wall_s": wall, "cpu_s": cpu,
           "collisions": s.sim.collisions.total}
    for key, samples in records.items():
        errors = [_error(start, truth[t], est) for t, est in samples if t in truth]
        e = np.array(errors)
        out[key] = {"ate": float(np.sqrt(np.mean(e[:, 0] ** 2))),
                    "drift": 100.0 * float(e[-1, 0]) / distance,
                    "yaw_deg": math.degrees(float(e[-1, 1]))}
    lsm, ekf, ukf = nodes["lsm"], nodes["ekf"], nodes["ukf"]
    out["scans_per_s"] = lsm.scans / lsm.seconds
    out["ekf_us"] = 1e6 * ekf.fuse_seconds / max(1, ekf.updates)
    out["ukf_us"] = 1e6 * ukf.fuse_seconds / max(1, ukf.updates)
    out["ekf_tick_us"] = 1e6 * ekf.update_seconds / max(1, ekf.updates)
    out["ekf_replay_us"] = replay_us(ekf, nodes["fused"])
    out["flags"] = dict(lsm.flag_counts)
    return out


def _error(start: Pose2D, truth: Pose2D, estimate: Pose2D) -> tuple[float, float]:
    """Position and yaw error of an odom-frame estimate, anchored at the true start."""
    est = start.compose(estimate)
    return math.hypot(est.x - truth.x, est.y - truth.y), normalize_angle(est.yaw - truth.yaw)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distance", type=float, default=100.0, help="metres to drive")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--noise", default="medium")
    parser.add_argument("--variant", default="file", choices=sorted(VARIANTS))
    parser.add_argument("--profile", action="store_true", help="cProfile the first seed")
    args = parser.parse_args()
    if args.profile:
        import cProfile
        import pstats

        cProfile.runctx("run(args.seeds[0], args.distance, args.noise, args.variant)", globals(),
                        {"args": args, "run": run}, "/tmp/odometry.prof")
        pstats.Stats("/tmp/odometry.prof").sort_stats("tottime").print_stats(25)
        return
    print(f"tour: {args.distance:.0f} m in laps of {_perimeter():.1f} m, encoder noise "
          f"'{args.noise}', ekf variant '{args.variant}'")
    rows = []
    for seed in args.seeds:
        r = run(seed, args.distance, args.noise, args.variant)
        rows.append(r)
        print(f"seed {seed}: {r['distance']:.1f} m in {r['sim_s']:.0f} s sim ({r['wall_s']:.1f} s "
              f"wall, {r['sim_s'] / r['cpu_s']:.1f}x real time on CPU time, the UKF beside it), "
              f"{r['collisions']} collisions")
        for key in SOURCES:
            m = r[key]
            print(f"  {key:6s} drift {m['drift']:6.2f} %  ATE {m['ate']:.3f} m  final yaw "
                  f"{m['yaw_deg']:+6.2f} deg")
        print(f"  lidar {r['scans_per_s']:.0f} scans/s, flagged {r['flags']}; per measurement: "
              f"EKF {r['ekf_us']:.0f} us in the loop, {r['ekf_replay_us']:.0f} us replayed alone; "
              f"UKF {r['ukf_us']:.0f} us (EKF timer tick with message preparation "
              f"{r['ekf_tick_us']:.0f} us)")
    print("mean over seeds:")
    for key in SOURCES:
        print(f"  {key:6s} drift {np.mean([r[key]['drift'] for r in rows]):6.2f} %  ATE "
              f"{np.mean([r[key]['ate'] for r in rows]):.3f} m")
    best = min(np.mean([r[k]['ate'] for r in rows]) for k in ("wheel", "lidar"))
    fused = np.mean([r["ekf"]["ate"] for r in rows])
    print(f"targets: lidar drift <= 1 %: {np.mean([r['lidar']['drift'] for r in rows]):.2f} %; "
          f"fused ATE {fused:.3f} m below the better single source {best:.3f} m: "
          f"{'yes' if fused < best else 'no'}; scans/s >= 200: "
          f"{np.mean([r['scans_per_s'] for r in rows]):.0f}; EKF <= 50 us: "
          f"{np.mean([r['ekf_replay_us'] for r in rows]):.0f} us replayed, "
          f"{np.mean([r['ekf_us'] for r in rows]):.0f} us in the loop")


def _perimeter() -> float:
    pts = TOUR + [TOUR[0]]
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))


if __name__ == "__main__":
    main()
