"""nav2_amcl in navlab (core/estimation/amcl): the motion and laser models with numbers, pf.c's
KLD sampling and recovery, the map quirk, the node's pipeline on a running lab session against
the simulator's ground truth, and its parameters (Nav2's files, bad values).

Each test that follows a nav2 quirk on purpose names it (reference localization.md §2)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.estimation.amcl import AmclNode, ParticleCloud, ParticleFilter
from core.estimation.amcl.amcl_map import AmclMap
from core.estimation.amcl.motion_model import (DIFFERENTIAL, OMNI, DifferentialMotionModel,
                                               MotionNoise, OmniMotionModel, angle_diff,
                                               create_motion_model)
from core.estimation.amcl.params import AmclParams, LAB_PROFILE
from core.estimation.amcl.particle_filter import cluster_labels, bin_keys, resample_limit
from core.estimation.amcl.sensor_model import (BeamModel, LaserData, LaserModelParams,
                                               LikelihoodFieldModel, LikelihoodFieldProbModel,
                                               create_laser_model, map_calc_range)
from core.geometry import Pose2D, normalize_angle
from core.io.params import load_params, parameters_for
from core.messages import (Header, MapMetaData, OccupancyGrid, Point, Pose, PoseWithCovarianceStamped,
                           Quaternion)
from core.nav.wander import Wanderer
from core.parameters import ParameterError
from core.scenario import Scenario
from core.session import Session

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "ros_params"
NAV2_FILES = [REFERENCE / f"nav2_params__amcl_section__{d}.yaml" for d in ("humble", "jazzy", "main")]
GLOBAL_SEED, KIDNAP_SEED = 1, 3  # deterministic runs; bench/localization.py has the statistics
KIDNAP_TO = (10.0, 1.2, 2.0)


# --- helpers --------------------------------------------------------------------------------


def grid(cells: np.ndarray, resolution: float = 0.1, origin=(0.0, 0.0), yaw: float = 0.0) -> OccupancyGrid:
    """An OccupancyGrid from a (height, width) array, row 0 at the origin."""
    h, w = cells.shape
    info = MapMetaData(resolution=resolution, width=w, height=h,
                       origin=Pose(Point(origin[0], origin[1], 0.0), Quaternion.from_yaw(yaw)))
    return OccupancyGrid(header=Header(frame_id="map"), info=info,
                         data=np.asarray(cells, dtype=np.int8).reshape(-1))


def wall_map() -> AmclMap:
    """40 × 30 cells of 0.1 m at the origin, free, with an occupied column at i = 20 (x = 2.0
    in AMCL's corner convention) and an unknown cell at (5, 15)."""
    cells = np.zeros((30, 40), dtype=np.int8)
    cells[:, 20] = 100
    cells[15, 5] = -1
    return AmclMap.from_grid(grid(cells), max_occ_dist=2.0)


def pz_lf(z: float, range_max: float, p: LaserModelParams) -> float:
    return p.z_hit * math.exp(-z * z / (2 * p.sigma_hit ** 2)) + p.z_rand / range_max


def wanderer(seed: int) -> Wanderer:
    """bench/sim.py's scan-reactive driver: ahead at 0.5 m/s, turning away from walls."""
    return Wanderer(np.random.default_rng(seed))


def lab(seed: int = 0, params: dict | None = None, **kwargs) -> tuple[Session, AmclNode]:
    """The lab session (ground truth still publishes map → odom) and an amcl node beside it,
    publishing its map → odom on /amcl/tf; the outer doors are shut. Odometry is the wheels'
    alone, as these cases were calibrated on (the fused default is tested in test_amcl_session)."""
    session = Session(Scenario(navigation=False, seed=seed, odometry="wheel"))
    session.add_obstacle(1.45, -0.05, 1.0, 0.1)
    session.add_obstacle(-0.05, 6.45, 0.1, 1.0)
    node = AmclNode(session.topics, session.tf, session.rng, params, tf_topic="/amcl/tf", **kwargs)
    return session, node


def initial_pose(session: Session, x: float, y: float, yaw: float,
                 cov=(0.25, 0.25, (math.pi / 12) ** 2), frame: str = "map") -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped(header=Header(frame_id=frame))
    msg.pose.pose = Pose2D(x, y, yaw).to_pose()
    msg.pose.covariance[0], msg.pose.covariance[7], msg.pose.covariance[35] = cov
    session.topics.publish("/initialpose", msg, "test")
    return msg


def estimate_error(session: Session, node: AmclNode) -> tuple[float, float]:
    """Error of map → odom (AMCL) · odom → base (now) against the simulator's truth."""
    odom = Pose2D.from_transform(session.tf.lookup_transform("odom", "base_footprint").transform)
    est = node.map_to_odom.compose(odom)
    gt = session.ground_truth_pose()
    return math.hypot(est.x - gt.x, est.y - gt.y), abs(normalize_angle(est.yaw - gt.yaw))


def drive(session: Session, seconds: float, driver: Wanderer):
    for _ in range(int(round(seconds * 10))):
        driver(session)
        session.step(0.1)
        yield session.time


# --- motion models --------------------------------------------------------------------------


def test_differential_model_decomposes_odometry_as_nav2():
    model = DifferentialMotionModel(MotionNoise(0.1, 0.2, 0.3, 0.4))
    # straight ahead 1 m: rot1 = rot2 = 0; σ = √(α2·1), √(α3·1), √(α2·1)
    assert model.decompose(np.array([1.0, 0, 0]), np.array([1.0, 0, 0])) == (0.0, 1.0, 0.0, 0.0, 0.0)
    assert model.sigmas(np.array([1.0, 0, 0]), np.array([1.0, 0, 0])) == pytest.approx(
        (math.sqrt(0.2), math.sqrt(0.3), math.sqrt(0.2)))
    # (1, 1) while turning left by 90° from heading 0: rot1 = rot2 = π/4, trans = √2
    rot1, trans, rot2, n1, n2 = model.decompose(np.array([1.0, 1.0, math.pi / 2]),
                                                np.array([1.0, 1.0, math.pi / 2]))
    assert (rot1, trans, rot2) == pytest.approx((math.pi / 4, math.sqrt(2), math.pi / 4))
    # backward motion is noised like forward: rot1 = π, but its noise term is 0
    rot1, trans, rot2, n1, n2 = model.decompose(np.array([-0.5, 0, 0]), np.array([-0.5, 0, 0]))
    assert abs(rot1) == pytest.approx(math.pi) and n1 == pytest.approx(0.0) and n2 == pytest.approx(0.0)
    assert model.sigmas(np.array([-0.5, 0, 0]), np.array([-0.5, 0, 0])) == pytest.approx(
        (math.sqrt(0.2) * 0.5, math.sqrt(0.3) * 0.5, math.sqrt(0.2) * 0.5))
    # in place (< 1 cm): no bearing, the whole turn is rot2
    rot1, trans, rot2, _, _ = model.decompose(np.array([0.005, 0, 0.3]), np.array([0.005, 0, 0.3]))
    assert rot1 == 0.0 and rot2 == pytest.approx(0.3) and trans == pytest.approx(0.005)


def test_differential_samples_have_the_model_spread():
    rng = np.random.default_rng(1)
    model = DifferentialMotionModel(MotionNoise(0.01, 0.02, 0.03, 0.04))
    poses = np.zeros((200_000, 3))
    model.odometry_update(poses, np.array([1.0, 0, 0]), np.array([1.0, 0, 0]), rng)
    # alphas scale variances: σ_trans = √0.03, σ_yaw = √(σ_rot1² + σ_rot2²) = √(2·0.02)
    assert poses[:, 0].mean() == pytest.approx(1.0, abs=0.01)
    assert poses[:, 0].std() == pytest.approx(math.sqrt(0.03), rel=0.03)
    assert poses[:, 2].std() == pytest.approx(math.sqrt(0.04), rel=0.02)
    assert poses[:, 1].std() == pytest.approx(math.sqrt(0.02), rel=0.05)  # heading noise × 1 m


def test_noise_free_models_apply_the_odometry_in_each_particle_frame_and_do_not_wrap_yaw():
    rng = np.random.default_rng(0)
    for model in (DifferentialMotionModel(MotionNoise(0, 0, 0, 0, 0)), OmniMotionModel(MotionNoise(0, 0, 0, 0, 0))):
        poses = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, math.pi / 2], [0.0, 0.0, 3.0]])
        # the odom pose went from (0, 0, 0) to (1, 0, 0.5): 1 m ahead, then a 0.5 rad turn
        model.odometry_update(poses, np.array([1.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.5]), rng)
        assert poses[0] == pytest.approx([1.0, 0.0, 0.5])
        assert poses[1] == pytest.approx([1.0, 3.0, math.pi / 2 + 0.5])
        assert poses[2, 2] == pytest.approx(3.5)  # not wrapped to -2.78 (nav2 does not normalise)


def test_omni_model_strafes_and_has_its_own_sigmas():
    rng = np.random.default_rng(2)
    model = OmniMotionModel(MotionNoise(0.1, 0.2, 0.3, 0.4, 0.5))
    assert model.sigmas(np.array([1.0, 0, 0.2]), np.array([1.0, 0, 0.2])) == pytest.approx(
        (math.sqrt(0.3 + 0.4 * 0.04), math.sqrt(0.1 * 0.04 + 0.2), math.sqrt(0.4 * 0.04 + 0.5)))
    exact = OmniMotionModel(MotionNoise(0, 0, 0, 0, 0))
    poses = np.array([[0.0, 0.0, math.pi / 2]])
    exact.odometry_update(poses, np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0]), rng)
    assert poses[0] == pytest.approx([-1.0, 0.0, math.pi / 2])  # a sideways step, turned 90°
    poses = np.zeros((100_000, 3))
    model.odometry_update(poses, np.array([1.0, 0, 0]), np.array([1.0, 0, 0]), rng)
    assert poses[:, 1].std() == pytest.approx(math.sqrt(0.5), rel=0.02)  # strafe noise √(α5·t²)


def test_motion_model_names():
    noise = MotionNoise()
    assert isinstance(create_motion_model(DIFFERENTIAL, noise), DifferentialMotionModel)
    assert isinstance(create_motion_model(OMNI, noise), OmniMotionModel)
    assert isinstance(create_motion_model("differential", noise), DifferentialMotionModel)  # foxy
    assert isinstance(create_motion_model("omnidirectional", noise), OmniMotionModel)
    with pytest.raises(KeyError):
        create_motion_model("nav2_amcl::Tricycle", noise)
    assert angle_diff(math.pi - 0.1, -math.pi + 0.1) == pytest.approx(-0.2)


# --- the map quirk --------------------------------------------------------------------------


def test_map_quirk_only_0_and_100_are_known_and_only_100_seeds_the_field():
    cells = np.array([[0, 100, -1, 50, 1, 99]], dtype=np.int8)
    m = AmclMap.from_grid(grid(cells), max_occ_dist=2.0)
    assert m.occ_state.tolist() == [[-1, 1, 0, 0, 0, 0]]  # 50, 1, 99: unknown (scale maps)
    assert m.occ_dist[0].tolist() == pytest.approx([0.1, 0.0, 0.1, 0.2, 0.3, 0.4])
    assert m.free_cells.tolist() == [[0, 0]]  # uniform samples come from free cells only
    capped = AmclMap.from_grid(grid(np.zeros((1, 50), dtype=np.int8) + np.eye(1, 50, 0, dtype=np.int8) * 100), 0.5)
    assert capped.occ_dist.max() == 0.5


def test_map_quirk_lookup_rounds_so_cell_reference_points_are_corners():
    m = AmclMap.from_grid(grid(np.zeros((10, 10), dtype=np.int8), 0.1, origin=(1.0, 2.0)), 2.0)
    i, j = m.world_to_grid(np.array([1.0 + 0.049, 1.0 + 0.051, 1.0 - 0.049]),
                           np.array([2.0 + 0.049, 2.0 + 0.151, 2.0]))
    assert i.tolist() == [0, 1, 0] and j.tolist() == [0, 2, 0]  # floor(x/res + 0.5)
    assert m.valid(np.array([0]), np.array([0]))[0]  # 4.9 cm left of the origin is still cell 0
    x, y = m.grid_to_world(np.array([3]), np.array([4]))
    assert (x[0], y[0]) == pytest.approx((1.3, 2.4))  # origin + i·res: the cell's corner
    turned = AmclMap.from_grid(grid(np.zeros((10, 10), dtype=np.int8), 0.1, (1.0, 2.0), yaw=1.0), 2.0)
    assert turned.world_to_grid(np.array([1.5]), np.array([2.5])) == m.world_to_grid(
        np.array([1.5]), np.array([2.5]))  # the origin's yaw is ignored


def test_uniform_samples_sit_on_free_cell_corners_without_jitter():
    session, node = lab(0)
    poses = node._random_poses(5000)
    m = node.map
    gi = (poses[:, 0] - m.origin_x) / m.resolution
    gj = (poses[:, 1] - m.origin_y) / m.resolution
    assert np.allclose(gi, np.round(gi), atol=1e-6) and np.allclose(gj, np.round(gj), atol=1e-6)
    assert (m.occ_state[np.round(gj).astype(int), np.round(gi).astype(int)] == -1).all()
    assert poses[:, 2].min() >= -math.pi and poses[:, 2].max() < math.pi


# --- laser models ---------------------------------------------------------------------------


def beams(*pairs: tuple[float, float], range_max: float = 3.0) -> LaserData:
    r, b = zip(*pairs)
    return LaserData(np.array(r, dtype=float), np.array(b, dtype=float), range_max)


def test_likelihood_field_cube_sum_with_numbers():
    p = LaserModelParams()
    model = LikelihoodFieldModel(p, wall_map())
    particle = np.array([[1.0, 1.5, 0.0]])
    data = beams((1.0, 0.0), (0.8, 0.0), (3.0, 0.0), (math.nan, 0.0), (2.5, math.pi), range_max=3.0)
    # end points: x = 2.0 on the wall (z = 0); x = 1.8, 0.2 m off; max range and NaN ignored;
    # x = -1.5 off the map: the cap (2.0)
    expected = 1 + sum(pz_lf(z, 3.0, p) ** 3 for z in (0.0, 0.2, 2.0))
    assert model.weights(particle, data)[0] == pytest.approx(expected)
    assert model.weights(particle, data)[0] < 1 + 3 * 0.55 ** 3  # cube sum, no 1/(√(2π)σ)
    # the laser's offset in the base frame moves the end points: 0.2 m back → 0.2 m short
    shifted = LikelihoodFieldModel(p, wall_map(), laser_pose=(-0.2, 0.0))
    assert shifted.weights(particle, beams((1.0, 0.0)))[0] == pytest.approx(1 + pz_lf(0.2, 3.0, p) ** 3)


def test_compiled_end_point_sums_match_nav2s_cells_on_and_off_the_map():
    """The numba kernel sums the field at exactly the cells nav2's rounding gives (computed here
    in numpy, float64), for random particles all over and beyond a map, the laser off-centre."""
    rng = np.random.default_rng(7)
    m = wall_map()
    model = LikelihoodFieldModel(LaserModelParams(), m, laser_pose=(0.13, -0.04))
    field = rng.random((m.size_y + 2) * (m.size_x + 2))
    poses = np.column_stack([rng.uniform(-1.0, 5.0, 300), rng.uniform(-1.0, 4.0, 300),
                             rng.uniform(-4.0, 4.0, 300)])
    ranges, bearings = rng.uniform(0.05, 3.0, 45), rng.uniform(-math.pi, math.pi, 45)
    i, j = model.end_point_cells(poses, ranges, bearings)
    expected = field.take(m.padded_index(i, j)).sum(axis=1)
    assert ((i < 0) | (i >= m.size_x)).any() and ((j < 0) | (j >= m.size_y)).any()  # off-map too
    np.testing.assert_allclose(model.end_point_sums(poses, ranges, bearings, field), expected,
                               rtol=1e-12)
    # a NaN pose reads the padding, never memory outside the field
    nan_pose = np.array([[math.nan, 1.0, 0.0]])
    assert np.isfinite(model.end_point_sums(nan_pose, ranges, bearings, field)).all()


def test_beam_subsampling_steps():
    p = LaserModelParams(max_beams=60)
    m = wall_map()
    data = LaserData(np.ones(800), np.zeros(800), 12.0)
    assert LikelihoodFieldModel(p, m).used_beams(data).tolist() == list(range(0, 800, 13))  # (n-1)//(max-1)
    assert len(LikelihoodFieldProbModel(p, m).used_beams(data)) == 58  # ceil(n / max_beams) = 14
    assert BeamModel(p, m).beam_step(800) == 13
    assert LikelihoodFieldModel(LaserModelParams(max_beams=1000), m).beam_step(800) == 1


def test_likelihood_field_prob_is_a_product():
    p = LaserModelParams()
    model = LikelihoodFieldProbModel(p, wall_map())
    data = beams((1.0, 0.0), (0.8, 0.0), (3.0, 0.0), (2.5, math.pi), range_max=3.0)
    expected = pz_lf(0.0, 3.0, p) * pz_lf(0.2, 3.0, p) * pz_lf(2.0, 3.0, p)
    assert model.weights(np.array([[1.0, 1.5, 0.0]]), data)[0] == pytest.approx(expected)


def test_beam_skipping_ignores_beams_most_particles_disagree_with_once_converged():
    p = LaserModelParams(max_beams=4, do_beamskip=True, beam_skip_distance=0.5,
                         beam_skip_threshold=0.3, beam_skip_error_threshold=0.9)
    model = LikelihoodFieldProbModel(p, wall_map())
    particles = np.array([[1.0, 1.5 + 0.01 * k, 0.0] for k in range(10)])
    # three beams end on the wall; the fourth meets something the map does not have (1 m short)
    data = beams((1.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 0.0), range_max=3.0)
    data.ranges[3] = 0.1
    fits = pz_lf(0.0, 3.0, p) ** 3
    assert model.weights(particles, data, converged=True) == pytest.approx(np.full(10, fits))
    assert model.last_skipped_beams == 1 and not model.last_skip_error
    # not converged: beam skipping is off, every beam counts
    assert model.weights(particles, data, converged=False)[0] == pytest.approx(fits * pz_lf(0.9, 3.0, p))
    # when ≥ 90 % of the max_beams slots are skipped the filter is deemed wrong: integrate all
    far = beams((0.1, 0.0), (0.1, 0.0), (0.1, 0.0), (0.1, 0.0), range_max=3.0)
    assert model.weights(particles, far, converged=True)[0] == pytest.approx(pz_lf(0.9, 3.0, p) ** 4)
    assert model.last_skip_error


def nav2_map_calc_range(m: AmclMap, ox: float, oy: float, oa: float, max_range: float) -> float:
    """nav2's map_calc_range, line by line (the reference the vectorised one must match)."""
    x0, y0 = (int(v[0]) for v in m.world_to_grid(np.array([ox]), np.array([oy])))
    x1, y1 = (int(v[0]) for v in m.world_to_grid(np.array([ox + max_range * math.cos(oa)]),
                                                 np.array([oy + max_range * math.sin(oa)])))
    steep = abs(y1 - y0) > abs(x1 - x0)
    if steep:
        x0, y0, x1, y1 = y0, x0, y1, x1
    dx, dy, error = abs(x1 - x0), abs(y1 - y0), 0
    x, y = x0, y0
    xstep, ystep = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)

    def blocked(a: int, b: int) -> bool:
        i, j = (b, a) if steep else (a, b)
        return not (0 <= i < m.size_x and 0 <= j < m.size_y) or m.occ_state[j, i] > -1

    if blocked(x, y):
        return math.hypot(x - x0, y - y0) * m.resolution
    while x != x1 + xstep:
        x += xstep
        error += dy
        if 2 * error >= dx:
            y += ystep
            error -= dx
        if blocked(x, y):
            return math.hypot(x - x0, y - y0) * m.resolution
    return max_range


def test_map_calc_range_is_nav2s_bresenham():
    m = wall_map()
    rng = np.random.default_rng(3)
    ox, oy = rng.uniform(-0.5, 3.5, 60), rng.uniform(-0.5, 3.5, 60)
    angles = rng.uniform(-math.pi, math.pi, (60, 7))
    ours = map_calc_range(m, ox, oy, angles, 3.0, chunk=5)
    for k in range(60):
        for b in range(7):
            assert ours[k, b] == pytest.approx(nav2_map_calc_range(m, ox[k], oy[k], angles[k, b], 3.0))
    assert map_calc_range(m, np.array([1.0]), np.array([1.5]), np.array([[0.0]]), 3.0)[0, 0] == pytest.approx(1.0)
    # the unknown cell (5, 15) stops a ray as a wall does (occ_state > -1)
    assert map_calc_range(m, np.array([1.0]), np.array([1.5]), np.array([[math.pi]]), 3.0)[0, 0] == pytest.approx(0.5)


def test_beam_model_mixture_with_numbers():
    p = LaserModelParams()
    model = BeamModel(p, wall_map())
    particle = np.array([[1.0, 1.0, 0.0]])  # the wall (i = 20) is 10 cells = 1.0 m ahead
    lam = p.lambda_short
    hit = p.z_hit + p.z_rand / 3.0  # obs = map = 1.0
    short = (p.z_hit * math.exp(-0.25 / (2 * p.sigma_hit ** 2)) + p.z_short * lam * math.exp(-lam * 0.5)
             + p.z_rand / 3.0)  # obs 0.5 < map 1.0
    at_max = p.z_hit * math.exp(-(3.0 - 1.0) ** 2 / (2 * p.sigma_hit ** 2)) + p.z_max  # obs = max
    data = beams((1.0, 0.0), (0.5, 0.0), (3.0, 0.0), range_max=3.0)
    assert model.weights(particle, data)[0] == pytest.approx(1 + hit ** 3 + short ** 3 + at_max ** 3)
    assert isinstance(create_laser_model("beam", p, wall_map()), BeamModel)
    assert isinstance(create_laser_model("likelihood_field_prob", p, wall_map()), LikelihoodFieldProbModel)
    assert type(create_laser_model("nonsense", p, wall_map())) is LikelihoodFieldModel  # nav2's fallback


# --- the particle filter --------------------------------------------------------------------


def test_kld_limit_uses_pf_z_directly_as_z():
    assert resample_limit(50, 500, 2000, 0.05, 0.99) == 588
    assert resample_limit(100, 500, 2000, 0.05, 0.99) == 1129
    assert resample_limit(200, 500, 2000, 0.05, 0.99) == 2000
    assert resample_limit(50, 500, 2000, 0.05, 2.326) == 750  # what the normal quantile would give
    assert resample_limit(100, 500, 2000, 0.05, 2.326) == 1347
    assert resample_limit(1, 500, 2000, 0.05, 0.99) == 2000  # k ≤ 1 → max
    assert resample_limit(3, 500, 2000, 0.05, 0.99) == 500  # clamped to min


def uniform_poses(rng, lo=(0, 0, -math.pi), hi=(10, 10, math.pi)):
    return lambda n: rng.uniform(lo, hi, (n, 3))


def test_resampling_stops_one_past_the_limit():
    rng = np.random.default_rng(4)
    pf = ParticleFilter(500, 2000, 0.0, 0.0, uniform_poses(rng), rng)
    pf.poses = np.repeat([[0.1, 0.1, 0.01], [0.6, 0.1, 0.01], [1.1, 0.1, 0.01]], [700, 700, 600], axis=0)
    pf.weights = np.full(2000, 1 / 2000)
    pf.resample()
    assert pf.sample_count == 501  # 3 bins: limit 500, and the loop stops once count > limit
    pf.init_model()
    pf.resample()
    assert pf.sample_count == 2000  # spread over hundreds of bins: the max
    assert not pf.converged


def test_recovery_averages_and_injection_probability():
    rng = np.random.default_rng(5)
    pf = ParticleFilter(1, 4, 0.1, 0.5, uniform_poses(rng), rng)
    pf.init_gaussian(np.zeros(3), np.zeros((3, 3)))
    assert pf.weights.tolist() == [0.25] * 4
    pf.update_sensor(np.full(4, 2.0))
    assert pf.w_slow == pf.w_fast == pytest.approx(0.5)  # mean of unnormalised weights (2 · 1/4)
    pf.weights = np.full(4, 0.25)
    pf.update_sensor(np.full(4, 1.0))
    assert pf.w_slow == pytest.approx(0.475) and pf.w_fast == pytest.approx(0.375)
    assert pf.injection_probability() == pytest.approx(1 - 0.375 / 0.475)
    pf.resample()
    assert pf.w_slow == pf.w_fast == 0.0  # reset after an injecting resample
    pf.update_sensor(np.zeros(pf.sample_count))  # a zero total: uniform weights
    assert pf.weights == pytest.approx(np.full(pf.sample_count, 1 / pf.sample_count))


def test_recovery_quirk_w_avg_carries_one_over_n():
    """nav2's w_avg is the mean of the *unnormalised* weights, which carry the resampled 1/n:
    the same scan fit gives a 4× larger w_avg with 500 particles than with 2000, so after KLD
    shrinks the set w_fast ≫ w_slow and recovery stays silent until w_slow catches up."""
    rng = np.random.default_rng(6)
    averages = []
    for n in (2000, 500):
        pf = ParticleFilter(n, n, 0.001, 0.1, uniform_poses(rng), rng)
        pf.update_sensor(np.full(n, 8.0))
        averages.append(pf.w_slow)
    assert averages[1] == pytest.approx(4 * averages[0])


def test_injection_draws_random_free_poses():
    rng = np.random.default_rng(7)
    pf = ParticleFilter(4000, 4000, 0.0, 0.0, lambda n: np.tile([[50.0, 50.0, 0.0]], (n, 1)), rng)
    pf.init_gaussian(np.zeros(3), np.eye(3) * 0.01)
    pf.w_slow, pf.w_fast = 1.0, 0.75  # injection probability 0.25
    pf.resample()
    assert pf.last_injected / pf.sample_count == pytest.approx(0.25, abs=0.03)
    assert (pf.poses[:, 0] == 50.0).sum() == pf.last_injected


def test_clusters_and_statistics():
    rng = np.random.default_rng(8)
    pf = ParticleFilter(10, 1000, 0.0, 0.0, uniform_poses(rng), rng)
    a = np.column_stack([rng.normal(1.0, 0.05, 700), rng.normal(1.0, 0.05, 700), rng.normal(0.0, 0.02, 700)])
    b = np.column_stack([rng.normal(6.0, 0.05, 300), rng.normal(3.0, 0.05, 300),
                         math.pi + rng.normal(0.0, 0.02, 300)])
    pf.poses = np.vstack([a, b])
    pf.weights = np.full(1000, 1e-3)
    pf._set_statistics()
    assert pf.cluster_count >= 2
    best = pf.best_cluster()
    assert best.weight == pytest.approx(0.7, abs=0.02) and best.mean[:2] == pytest.approx([1.0, 1.0], abs=0.02)
    heavy = sorted(pf.clusters, key=lambda c: -c.weight)
    assert heavy[1].mean[:2] == pytest.approx([6.0, 3.0], abs=0.02)
    assert abs(normalize_angle(heavy[1].mean[2] - math.pi)) < 0.01  # circular mean across ±π
    assert heavy[1].cov[2, 2] == pytest.approx(0.02 ** 2, rel=0.3)  # −2 ln R̄ ≈ σ² for small σ
    assert pf.stats.cov[0, 0] == pytest.approx(0.7 * 0.3 * 25, rel=0.05)  # the whole set's spread
    assert not pf.converged
    # θ bins are not wrapped: the same heading written ±π apart is two bins, not neighbours
    keys = bin_keys(np.array([[0.1, 0.1, math.pi - 0.01], [0.1, 0.1, -math.pi + 0.01]]))
    assert cluster_labels(keys).tolist() == [0, 1]


def test_zero_covariance_collapses_the_set_onto_one_pose():
    rng = np.random.default_rng(9)
    pf = ParticleFilter(500, 2000, 0.0, 0.0, uniform_poses(rng), rng)
    pf.init_gaussian(np.array([1.0, 2.0, 0.5]), np.zeros((3, 3)))
    assert pf.sample_count == 2000 and (pf.poses == [1.0, 2.0, 0.5]).all()
    assert pf.cluster_count == 1
    assert not pf.converged  # pf_init clears the flag; only a resample sets it


# --- parameters -----------------------------------------------------------------------------

SECTION_2_1 = ["alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "base_frame_id", "beam_skip_distance",
               "beam_skip_error_threshold", "beam_skip_threshold", "do_beamskip", "global_frame_id",
               "lambda_short", "laser_likelihood_max_dist", "laser_max_range", "laser_min_range",
               "laser_model_type", "set_initial_pose", "max_beams", "max_particles", "min_particles",
               "odom_frame_id", "pf_err", "pf_z", "recovery_alpha_fast", "recovery_alpha_slow",
               "resample_interval", "robot_model_type", "save_pose_rate", "sigma_hit", "tf_broadcast",
               "transform_tolerance", "update_min_a", "update_min_d", "z_hit", "z_max", "z_rand",
               "z_short", "always_reset_initial_pose", "scan_topic", "map_topic", "first_map_only",
               "freespace_downsampling", "initialize_at_saved_pose", "saved_pose_filepath",
               "random_seed", "initial_pose.x", "initial_pose.y", "initial_pose.z", "initial_pose.yaw"]


@pytest.mark.parametrize("path", NAV2_FILES, ids=lambda p: p.stem.rsplit("__", 1)[-1])
def test_nav2_amcl_blocks_load_unmodified(path):
    block = parameters_for(load_params(path), "amcl")
    session, node = lab(0, block)
    assert node.warnings == []
    for name in block.names():
        assert node.parameters.get_parameter(name) == block[name], name
    assert set(SECTION_2_1) <= set(node.parameters.list_parameters())
    assert node.params == AmclParams(**{**AmclParams().__dict__, "scan_topic": "scan",
                                        "use_sim_time": block.get("use_sim_time", False)})
    assert node.scan_topic == "/scan" and node.map_topic == "/map"
    d = node.parameters.describe_parameter("alpha1")
    assert d.floating_point_range and d.description


def write(tmp_path: Path, body: str) -> Path:
    f = tmp_path / "amcl.yaml"
    f.write_text("amcl:\n  ros__parameters:\n" + "".join(f"    {line}\n" for line in body.splitlines()))
    return f


@pytest.mark.parametrize("body, line, words", [
    ("alpha1: 0.2\nalpha2: -0.5", 4, ["'alpha2'", "doesn't comply with floating point range",
                                      "expected 0.0 to 100.0, got -0.5"]),
    ("min_particles: many", 3, ["'min_particles'", "Wrong parameter type", "integer"]),
    ("robot_model_type: differential_drive", 3, ["'robot_model_type'", "expected one of",
                                                 "nav2_amcl::DifferentialMotionModel"]),
    ("sigma_hit: .nan", 3, ["'sigma_hit'", "expected a number, got nan"]),
    ("max_particles: 5000000", 3, ["'max_particles'", "expected at most 1000000"]),
])
def test_bad_parameter_files_name_file_line_parameter_and_expectation(tmp_path, body, line, words):
    f = write(tmp_path, body)
    block = parameters_for(load_params(f), "amcl")
    session = Session(Scenario(navigation=False))
    subscribers = {name: len(session.topics._topic(name).subscribers) for name in ("/scan", "/map")}
    with pytest.raises(ParameterError) as err:
        AmclNode(session.topics, session.tf, session.rng, block)
    text = str(err.value)
    assert f"{f}:{line}" in text
    for w in words:
        assert w in text
    assert {n: len(session.topics._topic(n).subscribers) for n in subscribers} == subscribers


def test_nav2_startup_quirks_fix_values_with_a_warning(tmp_path):
    f = write(tmp_path, "min_particles: -3\nmax_particles: 100\nresample_interval: 0\n"
                        "laser_likelihood_max_dist: -1.0\nlaser_model_type: likelihood_feild")
    session, node = lab(0, parameters_for(load_params(f), "amcl"))
    p = node.parameters
    # negative min → 500, then min > max → max := min; resample_interval 0 → 1; negative cap → 2.0
    assert (p.get_parameter("min_particles"), p.get_parameter("max_particles")) == (500, 500)
    assert p.get_parameter("resample_interval") == 1
    assert p.get_parameter("laser_likelihood_max_dist") == 2.0 and node.map.max_occ_dist == 2.0
    assert type(node.laser_model) is LikelihoodFieldModel  # an unknown model falls back (nav2)
    assert len(node.warnings) == 5 and all(str(f) in w for w in node.warnings)
    assert any(f"{f}:3: You've set min_particles" in w and "default value 500" in w for w in node.warnings)


def test_live_sets_are_validated_and_refusals_change_nothing():
    session, node = lab(0)
    p = node.parameters
    before = p.values()
    for changes, words in [({"alpha1": -1.0}, "expected 0.0 to 100.0"),
                           ({"update_min_d": -0.1}, "doesn't comply"),
                           ({"max_particles": 100}, "must be >= 'min_particles'"),
                           ({"min_particles": 3000}, "must be >= 'min_particles'"),
                           ({"resample_interval": 0}, "expected an integer >= 1"),
                           ({"sigma_hit": float("nan")}, "expected a number, got nan"),
                           ({"laser_model_type": "raycast"}, "expected one of likelihood_field"),
                           ({"robot_model_type": "tricycle"}, "expected one of"),
                           ({"alpha1": 0.1, "pf_z": "high"}, "Wrong parameter type"),
                           ({"base_frame_id": "base_link"}, "read-only")]:
        result = p.set_parameters_atomically(changes)
        assert not result.successful and words in result.reason, (changes, result.reason)
    assert p.values() == before and node.noise.alpha1 == 0.2
    model = node.laser_model
    assert p.set_parameters_atomically({"alpha1": 0.1, "laser_model_type": "beam",
                                        "laser_likelihood_max_dist": 1.0,
                                        "max_particles": 3000, "min_particles": 1000}).successful
    assert node.noise.alpha1 == 0.1 and isinstance(node.laser_model, BeamModel) and node.laser_model is not model
    assert node.map.occ_dist.max() == 1.0 and (node.pf.min_samples, node.pf.max_samples) == (1000, 3000)
    assert p.set_parameters_atomically({"laser_min_range": -1.0}).successful  # ≤ 0: the scan's own
    assert p.set_parameters_atomically({"robot_model_type": OMNI}).successful
    assert isinstance(node.motion_model, OmniMotionModel)


# --- the node's pipeline --------------------------------------------------------------------


def recorder(session: Session, topic: str) -> list:
    out: list = []
    session.topics.subscribe(topic, out.append)
    return out


def test_update_min_d_and_update_min_a_gate_updates_per_axis():
    session, node = lab(0)
    gt = session.ground_truth_pose()
    initial_pose(session, gt.x, gt.y, gt.yaw, (0.01, 0.01, 0.01))
    session.step(0.3)
    tfs = recorder(session, "/amcl/tf")
    scan = session.latest("/scan")
    base = node._pf_odom_pose.copy()
    updates = node.filter_updates

    def at(dx: float, dy: float, dyaw: float) -> int:
        node.laser_received(scan, base + [dx, dy, dyaw])
        return node.filter_updates - updates

    assert at(0.2, 0.0, 0.0) == 0  # 0.2 m < update_min_d 0.25
    assert at(0.2, 0.2, 0.0) == 0  # 0.28 m diagonally: the test is per axis (|dx|, |dy|), a quirk
    assert at(0.0, 0.0, 0.15) == 0  # 0.15 rad < update_min_a 0.2
    assert len(tfs) == 3  # no update, but map → odom is re-sent each scan with a new stamp
    assert at(0.26, 0.0, 0.0) == 1
    base = node._pf_odom_pose.copy()
    updates = node.filter_updates
    assert at(0.0, 0.0, 0.21) == 1
    base, updates = node._pf_odom_pose.copy(), node.filter_updates
    assert at(0.0, 0.0, 0.0) == 0
    node.request_nomotion_update()
    assert at(0.0, 0.0, 0.0) == 1  # the no-motion update: sensor update and resample in place
    assert at(0.0, 0.0, 0.0) == 1  # ... once


def test_outputs_pose_covariance_cloud_and_future_dated_map_to_odom():
    session, node = lab(1)
    poses, clouds, tfs = (recorder(session, t) for t in ("/amcl_pose", "/particle_cloud", "/amcl/tf"))
    session.step(1.0)
    assert poses == [] and tfs == []  # nothing before the initial pose is known
    assert len(clouds) >= 1  # the filter runs all the same
    gt = session.ground_truth_pose()
    initial_pose(session, gt.x, gt.y, gt.yaw, (0.04, 0.04, 0.01))
    driver = wanderer(1)
    for _ in drive(session, 4.0, driver):
        pass
    msg = poses[-1]
    assert msg.header.frame_id == "map"
    cov = node.pf.stats.cov
    c = msg.pose.covariance
    assert (c[0], c[1], c[6], c[7], c[35]) == pytest.approx((cov[0, 0], cov[0, 1], cov[1, 0], cov[1, 1], cov[2, 2]))
    assert c[14] == c[21] == c[28] == 0.0  # z, roll, pitch: zero, as nav2
    ts = tfs[-1].transforms[0]
    assert (ts.header.frame_id, ts.child_frame_id) == ("map", "odom")
    last_scan = session.latest("/scan").header.stamp.nanoseconds()
    assert ts.header.stamp.nanoseconds() == last_scan + 1_000_000_000  # transform_tolerance
    # map → odom · odom → base at the pose's scan = the published pose (REP 105)
    odom = session.tf.lookup_transform("odom", "base_footprint", msg.header.stamp)
    composed = Pose2D.from_transform(ts.transform).compose(Pose2D.from_transform(odom.transform))
    published = Pose2D.from_pose(msg.pose.pose)
    assert (composed.x, composed.y, composed.yaw) == pytest.approx((published.x, published.y, published.yaw), abs=1e-9)
    cloud: ParticleCloud = clouds[-1]
    assert cloud.header.frame_id == "map" and len(cloud.particles) == node.pf.sample_count
    assert sum(p.weight for p in cloud.particles[:]) == pytest.approx(1.0)
    assert cloud.particles[3].pose.position.x == node.pf.poses[3, 0]
    assert estimate_error(session, node)[0] < 0.15


def test_tf_broadcast_false_publishes_no_transform():
    session, node = lab(0, {"tf_broadcast": False})
    tfs, poses = recorder(session, "/amcl/tf"), recorder(session, "/amcl_pose")
    gt = session.ground_truth_pose()
    initial_pose(session, gt.x, gt.y, gt.yaw)
    session.step(0.5)
    assert tfs == [] and len(poses) >= 1


def test_set_initial_pose_collapses_all_particles_with_zero_covariance():
    session, node = lab(0, {"set_initial_pose": True, "initial_pose.x": 1.45, "initial_pose.y": 1.0,
                            "initial_pose.yaw": 1.57})
    assert node.initial_pose_known
    assert (node.pf.poses == [1.45, 1.0, 1.57]).all() and node.pf.sample_count == 2000
    poses = recorder(session, "/amcl_pose")
    session.step(0.3)
    assert len(poses) == 1  # the first scan after initialisation forces a publication
    assert estimate_error(session, node)[0] < 0.1


def test_initial_pose_checks_frame_values_and_the_cells_quirk():
    session, node = lab(0)
    msg = initial_pose(session, 1.0, 1.0, 0.0, frame="odom")
    assert not node.initial_pose_known and "global frame" in node.warnings[-1]
    assert "empty frame_id" in node.handle_initial_pose(PoseWithCovarianceStamped())
    bad = initial_pose(session, 1.0, 1.0, 0.0)
    bad.pose.pose.position.x = math.nan
    assert "NaN" in node.handle_initial_pose(bad)
    # nav2 compares the position in metres with the map size in cells (254 × 174 here)
    assert "out of the size of map" in node.handle_initial_pose(_far(300.0))
    assert node.handle_initial_pose(_far(200.0)) == ""  # 200 m off a 12.7 m map: accepted
    assert node.pf.poses[:, 0].mean() == pytest.approx(200.0, abs=0.1)


def _far(x: float) -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped(header=Header(frame_id="map"))
    msg.pose.pose = Pose2D(x, 1.0, 0.0).to_pose()
    return msg


def test_initial_pose_from_the_past_is_moved_by_the_odometry_since():
    session, node = lab(2)
    session.step(0.3)
    then, stamp = session.ground_truth_pose(), session.clock.now()
    driver = wanderer(2)
    for _ in drive(session, 2.0, driver):
        pass
    msg = PoseWithCovarianceStamped(header=Header(stamp=stamp, frame_id="map"))
    msg.pose.pose = then.to_pose()
    assert node.handle_initial_pose(msg) == ""
    now = session.ground_truth_pose()
    assert math.hypot(now.x - then.x, now.y - then.y) > 0.5
    mean = node.pf.poses.mean(axis=0)
    assert math.hypot(mean[0] - now.x, mean[1] - now.y) < 0.02


def test_a_new_map_reinitialises_the_filter_and_first_map_only_ignores_it():
    session, node = lab(0)
    gt = session.ground_truth_pose()
    initial_pose(session, gt.x, gt.y, gt.yaw, (0.01, 0.01, 0.01))
    session.step(3.0)
    old_map = node.map
    bad = grid(np.zeros((3, 3), dtype=np.int8))
    bad.data = bad.data[:5]
    session.topics.publish("/map", bad, "map_server")
    assert node.map is old_map and "malformed" in node.warnings[-1]
    session.topics.publish("/map", session.map, "map_server")  # the map server swaps the map
    assert node.map is not old_map and node._lasers == {} and not node._pf_init
    spread = node.pf.poses[:, :2].std(axis=0)
    assert node.pf.sample_count == 2000 and (spread > 0.0).all()  # re-drawn round the saved pose
    assert math.hypot(*(node.pf.poses[:, :2].mean(axis=0) - [gt.x, gt.y])) < 0.3
    session.step(0.5)
    assert estimate_error(session, node)[0] < 0.2
    session2, only_first = lab(0, {"first_map_only": True})
    first = only_first.map
    session2.topics.publish("/map", session2.map, "map_server")
    assert only_first.map is first


# --- against the simulator's ground truth ---------------------------------------------------


def test_converges_from_half_a_metre_and_20_degrees_off_while_driving_and_kld_shrinks():
    session, node = lab(3, LAB_PROFILE)
    gt = session.ground_truth_pose()
    initial_pose(session, gt.x + 0.4, gt.y - 0.3, gt.yaw + math.radians(20))  # 0.5 m / 20° off
    session.step(0.15)
    counts = [node.pf.sample_count]  # after the first resample of the wide cloud
    errors = []
    for t in drive(session, 30.0, wanderer(3)):
        counts.append(node.pf.sample_count)
        if t > 15.0:
            errors.append(estimate_error(session, node))
    pos = np.array([e[0] for e in errors])
    yaw = np.degrees([e[1] for e in errors])
    assert counts[0] > 0.9 * node.params.max_particles  # a wide cloud fills many KLD bins
    assert counts[-1] <= 600  # converged: about min_particles + 1
    assert pos.max() < 0.12 and yaw.max() < 5.0
    assert math.sqrt((pos ** 2).mean()) < 0.07 and math.sqrt((yaw ** 2).mean()) < 2.0


def settled(session: Session, node: AmclNode, seconds: float, driver: Wanderer,
            pos: float = 0.3, yaw: float = math.radians(10), hold: float = 5.0) -> float | None:
    """Drive; the time from which the error stayed below (pos, yaw) for ``hold`` seconds."""
    since = None
    for t in drive(session, seconds, driver):
        e = estimate_error(session, node) if node.map_to_odom is not None else (math.inf, math.inf)
        good = e[0] < pos and e[1] < yaw
        since = (since if since is not None else t) if good else None
        if since is not None and t - since >= hold:
            return since
    return None


def test_global_localization_converges_within_a_bounded_drive():
    session, node = lab(GLOBAL_SEED, LAB_PROFILE)
    session.step(0.1)
    node.reinitialize_global_localization()
    assert node.pf.sample_count == node.params.max_particles and node.initial_pose_known
    spread = node.pf.poses[:, :2].std(axis=0)
    assert (spread > 2.0).all()  # all over the lab's free space
    start = session.time
    t = settled(session, node, 40.0, wanderer(GLOBAL_SEED))
    assert t is not None and t - start < 30.0
    assert node.pf.sample_count <= 2 * node.params.min_particles  # KLD: the set shrank


def test_kidnapped_robot_recovers_with_recovery_alphas_and_not_without():
    outcomes = []
    for recovery in (True, False):
        params = dict(LAB_PROFILE) if recovery else {**LAB_PROFILE, "recovery_alpha_slow": 0.0,
                                                      "recovery_alpha_fast": 0.0}
        session, node = lab(KIDNAP_SEED, params)
        gt = session.ground_truth_pose()
        initial_pose(session, gt.x, gt.y, gt.yaw, (0.01, 0.01, 0.01))
        driver = wanderer(KIDNAP_SEED)
        assert settled(session, node, 15.0, driver, 0.1, math.radians(3), 3.0) is not None
        session.set_robot_pose(*KIDNAP_TO)  # odometry does not notice
        assert estimate_error(session, node)[0] > 3.0
        start = session.time
        t = settled(session, node, 40.0, driver)
        outcomes.append(None if t is None else t - start)
        if not recovery:
            assert estimate_error(session, node)[0] > 1.0  # still lost
    assert outcomes[0] is not None and outcomes[0] < 30.0
    assert outcomes[1] is None


@pytest.mark.parametrize("model", ["likelihood_field_prob", "beam"])
def test_other_laser_models_track_in_the_lab(model):
    # a small set, resampled every 2nd update (the profile's; a longer interval degenerates
    # likelihood_field_prob's product between resamples)
    params = {**LAB_PROFILE, "laser_model_type": model, "max_particles": 300, "min_particles": 100,
              "resample_interval": 2}
    if model == "beam":
        params["laser_max_range"] = 6.0  # shorter rays: the ray-cast model is the slow one
    session, node = lab(4, params)
    gt = session.ground_truth_pose()
    initial_pose(session, gt.x + 0.15, gt.y - 0.1, gt.yaw + 0.1, (0.04, 0.04, 0.02))
    errors = [estimate_error(session, node) for t in drive(session, 8.0, wanderer(4)) if t > 4.0]
    assert max(e[0] for e in errors) < 0.15 and max(e[1] for e in errors) < math.radians(4)
