"""The simulated P3DX, lidar and encoders against analytic ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.estimation.wheel_odometry import _integrate_arc
from core.geometry import Pose2D
from core.sim.encoders import ENCODER_NOISE_PRESETS, WheelEncoders
from core.sim.lidar import LIDAR_PRESETS, Lidar, LidarPreset, beam_angles, cast_rays, polygon_edges
from core.sim.p3dx import P3DXParams
from core.sim.simulator import PersonSpec, SimConfig, Simulator

# A 10 × 6 m room with a 1 × 1 m box, as polygons and segments.
ROOM = [(-5.0, -3.0), (5.0, -3.0), (5.0, 3.0), (-5.0, 3.0)]
BOX = np.array([(2.0, -0.5), (3.0, -0.5), (3.0, 0.5), (2.0, 0.5)])
FOOTPRINT = [(0.21, -0.2), (0.21, 0.2), (-0.30, 0.2), (-0.30, -0.2)]


def _walls(thickness: float = 0.1) -> list[np.ndarray]:
    t = thickness
    return [np.array(p) for p in (
        [(-5 - t, -3 - t), (5 + t, -3 - t), (5 + t, -3), (-5 - t, -3)],
        [(-5 - t, 3), (5 + t, 3), (5 + t, 3 + t), (-5 - t, 3 + t)],
        [(-5 - t, -3), (-5, -3), (-5, 3), (-5 - t, 3)],
        [(5, -3), (5 + t, -3), (5 + t, 3), (5, 3)],
    )]


def _segments(polygons: list[np.ndarray]) -> np.ndarray:
    rows = []
    for poly in polygons:
        for i in range(len(poly)):
            a, b = poly[i], poly[(i + 1) % len(poly)]
            rows.append([a[0], a[1], b[0], b[1]])
    return np.array(rows)


def make_sim(noise: str = "ideal", lidar: str = "rplidar_a2", seed: int = 0,
             start=(0.0, 0.0, 0.0), people=()) -> Simulator:
    polygons = _walls() + [BOX]
    config = SimConfig(polygons=polygons, footprint=FOOTPRINT,
                       drive=P3DXParams(), lidar=LIDAR_PRESETS[lidar],
                       encoder_noise=ENCODER_NOISE_PRESETS[noise], start=start,
                       people=list(people))
    return Simulator(config, np.random.default_rng(seed))


def drive(sim: Simulator, v: float, w: float, seconds: float, t0_ns: int = 0) -> int:
    now = t0_ns
    for _ in range(int(round(seconds * 100))):
        sim.robot.command(v, w, now)
        sim.step(now, 0.01)
        now += 10_000_000
    return now


def test_speed_limits_and_acceleration():
    sim = make_sim()
    sim.robot.command(5.0, 0.0, 0)
    assert sim.robot.cmd_linear == pytest.approx(1.2)
    sim.step(0, 0.01)
    # ARCOS TransAccel 0.3 m/s²: after one 10 ms tick the motors run at 3 mm/s.
    assert sim.robot.linear == pytest.approx(0.003)
    assert sim.robot.pose()[0] == 0.0  # the body moves on the next tick
    drive(sim, 5.0, 0.0, 2.0)
    assert sim.robot.linear == pytest.approx(0.6, abs=0.004)


def test_cmd_vel_watchdog_stops_robot_after_0_6_s():
    sim = make_sim()
    now = drive(sim, 0.3, 0.0, 1.5)
    assert sim.robot.linear == pytest.approx(0.3)
    for _ in range(59):  # 0.59 s without a command: still driving
        sim.step(now, 0.01)
        now += 10_000_000
    assert sim.robot.cmd_linear == pytest.approx(0.3)
    for _ in range(3):
        sim.step(now, 0.01)
        now += 10_000_000
    assert sim.robot.cmd_linear == 0.0


def test_free_arc_follows_unicycle_model():
    sim = make_sim(start=(-3.0, -1.0, 0.0))
    sim.robot.params.trans_accel = sim.robot.params.trans_decel = 1e9
    sim.robot.params.rot_accel = sim.robot.params.rot_decel = 1e9
    drive(sim, 0.4, 0.3, 5.0)
    sim.robot.command(0.0, 0.0, 0)
    sim.step(0, 0.01)  # Chipmunk moves the body one tick after its velocity is set
    x, y, yaw = sim.robot.pose()
    expected = _integrate_arc(Pose2D(-3.0, -1.0, 0.0), 0.4 * 5.0, 0.3 * 5.0)
    assert math.hypot(x - expected.x, y - expected.y) < 0.005
    assert abs(yaw - expected.yaw) < 1e-3


def test_no_wall_penetration_head_on_at_full_speed():
    sim = make_sim(start=(-1.0, 0.0, 0.0))  # facing the box, whose face is at x = 2.0
    sim.robot.params.trans_accel = 10.0  # reach 1.2 m/s before the impact
    drive(sim, 1.2, 0.0, 4.0)
    x, _, _ = sim.robot.pose()
    front = x + 0.21
    assert front <= 2.0 + 0.005, f"robot front at {front:.4f} m sank into the box face at 2.0 m"
    assert front > 1.95  # it did reach the box
    assert sim.collisions.with_world >= 1


def test_lidar_ranges_match_analytic_distances():
    polygons = _walls()
    segments = _segments(polygons)
    preset = LIDAR_PRESETS["hokuyo_utm30lx"]
    angles = beam_angles(preset)
    x, y, yaw = 1.0, 0.5, 0.3
    ranges = cast_rays(segments, x, y, yaw, angles, preset.range_max)
    for a, r in zip(angles, ranges):
        c, s = math.cos(a + yaw), math.sin(a + yaw)
        candidates = [d for d in ((5 - x) / c if c > 1e-12 else None,
                                  (-5 - x) / c if c < -1e-12 else None,
                                  (3 - y) / s if s > 1e-12 else None,
                                  (-3 - y) / s if s < -1e-12 else None) if d is not None]
        assert r == pytest.approx(min(candidates), abs=1e-9)


def test_lidar_full_circle_wraps_and_respects_range():
    segments = np.array([[2.0, -1.0, 2.0, 1.0]])  # a wall behind (robot faces -x)
    preset = LIDAR_PRESETS["rplidar_a2"]
    angles = beam_angles(preset)
    ranges = cast_rays(segments, 0.0, 0.0, math.pi, angles, 12.0)
    hit = np.isfinite(ranges)
    # The wall spans ±26.6° around the beam at ±180°, split across both ends of the scan.
    assert hit[0] and hit[-1] and not hit[len(hit) // 2]
    assert ranges[0] == pytest.approx(2.0, abs=1e-9)
    far = cast_rays(np.array([[20.0, -1.0, 20.0, 1.0]]), 0.0, 0.0, 0.0, angles, 12.0)
    assert not np.isfinite(far).any()


def test_lidar_noise_and_dropouts_follow_preset():
    preset = LidarPreset("test", -math.pi, math.pi, 1000, 0.1, 12.0, 10.0, 0.02, 0.1)
    lidar = Lidar(preset, np.random.default_rng(1))
    segments = _segments(_walls())
    clean = cast_rays(segments, 0.0, 0.0, 0.0, lidar.angles, 12.0)
    noisy = lidar.scan(segments, 0.0, 0.0, 0.0)
    dropped = ~np.isfinite(noisy)
    assert 0.06 < dropped.mean() < 0.14
    error = noisy[~dropped] - clean[~dropped]
    assert abs(error.std() - 0.02) < 0.003
    assert abs(error.mean()) < 0.003


def test_lidar_sees_people_and_not_the_robot():
    person = PersonSpec("p", [(1.5, 0.0), (1.5, 0.1)], 0.01)
    sim = make_sim(people=[person])
    ranges = sim.scan_from(0.0, 0.0, 0.0)
    ahead = ranges[len(ranges) // 2]  # beam at angle 0
    assert ahead == pytest.approx(1.5 - 0.25, abs=0.05)
    assert np.nanmin(ranges[np.isfinite(ranges)]) > 0.3  # no return from the robot's own body


def test_ideal_encoders_dead_reckoning_matches_ground_truth():
    sim = make_sim(start=(-3.0, -1.5, 0.2))
    start = Pose2D(*sim.robot.pose())
    now = 0
    estimate = start
    last = sim.encoders.ticks()
    m = sim.encoders.metres_per_tick
    track = sim.robot.params.wheel_separation
    for v, w, t in ((0.5, 0.0, 3.0), (0.3, 0.6, 4.0), (0.4, -0.4, 3.0), (0.0, 1.0, 2.0)):
        for _ in range(int(t * 10)):  # 10 Hz odometry
            now = drive(sim, v, w, 0.1, now)
            ticks = sim.encoders.ticks()
            dl, dr = (ticks[0] - last[0]) * m, (ticks[1] - last[1]) * m
            last = ticks
            estimate = _integrate_arc(estimate, (dl + dr) / 2, (dr - dl) / track)
    x, y, yaw = sim.robot.pose()
    assert math.hypot(x - estimate.x, y - estimate.y) < 0.01
    assert abs(math.atan2(math.sin(yaw - estimate.yaw), math.cos(yaw - estimate.yaw))) < 0.005


@pytest.mark.parametrize("preset", ["low", "medium", "high"])
def test_noisy_encoders_drift_grows_with_preset(preset):
    def drift(name: str) -> float:
        enc = WheelEncoders(0.0975, ENCODER_NOISE_PRESETS[name], np.random.default_rng(3))
        for _ in range(1000):
            enc.advance(0.005, 0.005)
        left, right = enc.ticks()
        return abs(right - left) * enc.metres_per_tick
    assert drift("ideal") == 0.0
    assert drift(preset) > 0.0
    assert drift("high") > drift("low")


def test_same_seed_same_run_bit_for_bit():
    def run(seed: int):
        sim = make_sim(noise="medium", seed=seed, people=[PersonSpec("p", [(0, 2), (3, 2)], 0.8)])
        scans, poses, now = [], [], 0
        for i in range(20):
            now = drive(sim, 0.5, 0.3 * math.sin(i), 0.1, now)
            poses.append(sim.robot.pose())
            scans.append(sim.scan_from(*sim.robot.pose()))
        return poses, np.array(scans), sim.encoders.ticks()
    a, b, c = run(7), run(7), run(8)
    assert a[0] == b[0]
    assert np.array_equal(a[1], b[1])
    assert a[2] == b[2]
    assert not np.array_equal(a[1], c[1])


def test_people_yield_to_the_robot_and_turn_round_when_it_blocks_them():
    # A person walking east along y = 0 towards a robot parked on the walkway.
    person = PersonSpec("p", [(-3.0, 0.0), (3.5, 0.0)], 1.0)
    sim = make_sim(start=(1.0, 0.0, math.pi / 2), people=[person])
    walker = sim.people[0]
    now = 0
    closest = math.inf
    for _ in range(1200):  # 12 s
        sim.step(now, 0.01)
        now += 10_000_000
        x, y = walker.body.position
        closest = min(closest, math.hypot(x - 1.0, y))
    assert sim.collisions.with_people == 0
    assert closest > 0.25 + 0.36  # never closer than touching distance
    assert walker.direction == -1  # gave up waiting and went the other way round


def test_walker_bookkeeping_matches_pymunk_position():
    sim = make_sim(start=(-4.0, -2.5, 0.0), people=[PersonSpec("p", [(0, 0), (2, 0), (2, 2)], 0.9)])
    walker, now = sim.people[0], 0
    for _ in range(700):
        sim.step(now, 0.01)
        now += 10_000_000
        assert walker._position() == pytest.approx(tuple(walker.body.position), abs=1e-9)


def test_caster_trails_the_motion():
    sim = make_sim()
    p = sim.robot.params
    p.trans_accel = p.trans_decel = p.rot_accel = p.rot_decel = 100.0
    drive(sim, 0.3, 0.0, 0.5)
    assert sim.robot.caster_swivel_angle == pytest.approx(0.0)
    drive(sim, 0.0, 1.0, 0.5)  # turning on the spot: the swivel axis moves sideways
    assert sim.robot.caster_swivel_angle == pytest.approx(-math.pi / 2)
    drive(sim, -0.3, 0.0, 0.5)  # reversing: the caster swings round
    assert abs(sim.robot.caster_swivel_angle) == pytest.approx(math.pi)
    assert sim.robot.caster_wheel_angle > 0.0


def test_an_obstacle_is_not_dropped_onto_the_robot_or_a_person():
    sim = make_sim(start=(0.0, 0.0, 0.0), people=[PersonSpec("ann", [(-3.0, 2.0), (-2.0, 2.0)], 0.5)])
    box = np.array([(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)])
    with pytest.raises(ValueError, match="land on the robot"):
        sim.add_obstacle(box)
    with pytest.raises(ValueError, match="land on ann"):
        sim.add_obstacle(box + np.array([-3.0, 2.0]))
    assert sim.add_obstacle(box + np.array([1.0, 1.0])) == 0
    assert len(sim.static_segments) == len(polygon_edges(sim.config.polygons)) + 4
