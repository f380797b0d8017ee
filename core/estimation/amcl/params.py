"""The parameters of the ``amcl`` node: nav2_amcl's names and code defaults (reference §2.1).

Declared through core/parameters, so they are typed, ranged, described, listed, dumped and set
live like any navlab node's. Nav2's parameter files load unmodified (humble, jazzy, main).

At start (values from a file) nav2_amcl's semantic checks apply, with a warning naming file and
line, as ``initParameters`` does: a negative ``min_particles`` / ``max_particles`` /
``laser_likelihood_max_dist`` takes the default, ``min_particles > max_particles`` makes
``max_particles := min_particles``, ``resample_interval <= 0`` becomes 1, and an unknown
``laser_model_type`` falls back to likelihood_field. Live sets are validated as nav2's
parameter callback does, and refused instead: negative doubles, ``resample_interval <= 0``,
``max_particles < min_particles``; plus navlab's own checks (NaN, types, ranges, unknown model
names). A refused set changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from core.estimation.amcl.motion_model import MOTION_MODEL_NAMES, DIFFERENTIAL
from core.estimation.amcl.sensor_model import LASER_MODEL_TYPES, LIKELIHOOD_FIELD
from core.parameters import NodeParameters, ParameterError, dataclass_from, declare_dataclass, param

MAX_PARTICLES_LIMIT = 1_000_000  # navlab's bound (memory): nav2 has none
INITIAL_POSE_PREFIX = "initial_pose."
# doubles nav2's callback does not refuse when negative (≤ 0 means "the scan's own limit")
NEGATIVE_OK = ("laser_min_range", "laser_max_range")


@dataclass
class AmclParams:
    """nav2_amcl's parameters (amcl_node.cpp declareParameters), main branch."""

    alpha1: float = param(0.2, "Expected process noise in odometry's rotation estimate from rotation",
                          range=(0.0, 100.0))
    alpha2: float = param(0.2, "Expected process noise in odometry's rotation estimate from translation",
                          range=(0.0, 100.0))
    alpha3: float = param(0.2, "Expected process noise in odometry's translation estimate from translation",
                          range=(0.0, 100.0))
    alpha4: float = param(0.2, "Expected process noise in odometry's translation estimate from rotation",
                          range=(0.0, 100.0))
    alpha5: float = param(0.2, "For Omni models only: translation noise", range=(0.0, 100.0))
    base_frame_id: str = param("base_footprint", "Robot base frame", read_only=True)
    beam_skip_distance: float = param(0.5, "Ignore beams that most particles disagree with in "
                                      "likelihood_field_prob (m)", range=(0.0, 100.0))
    beam_skip_error_threshold: float = param(0.9, "Share of beams skipped after which the filter "
                                             "is deemed wrong and integrates all beams",
                                             range=(0.0, 1.0))
    beam_skip_threshold: float = param(0.3, "Share of particles that must agree with a beam for "
                                       "it to be integrated", range=(0.0, 1.0))
    do_beamskip: bool = param(False, "Beam skipping in likelihood_field_prob")
    global_frame_id: str = param("map", "The name of the coordinate frame published by the "
                                 "localization system", read_only=True)
    lambda_short: float = param(0.1, "Exponential decay parameter for z_short part of model",
                                range=(0.0, 100.0))
    laser_likelihood_max_dist: float = param(2.0, "Maximum distance to do obstacle inflation on "
                                             "map, for use in likelihood_field model (m)")
    laser_max_range: float = param(100.0, "Maximum scan range to be considered, -1.0 will cause "
                                   "the laser's reported maximum range to be used (m)")
    laser_min_range: float = param(-1.0, "Minimum scan range to be considered, -1.0 will cause "
                                   "the laser's reported minimum range to be used (m)")
    laser_model_type: str = param(LIKELIHOOD_FIELD, "Which model to use, either beam, "
                                  "likelihood_field, or likelihood_field_prob")
    set_initial_pose: bool = param(False, "Causes AMCL to set initial pose from the initial_pose* "
                                   "parameters instead of waiting for the initial_pose message")
    max_beams: int = param(60, "How many evenly-spaced beams in each scan to be used when "
                           "updating the filter")
    max_particles: int = param(2000, "Maximum allowed number of particles")
    min_particles: int = param(500, "Minimum allowed number of particles")
    odom_frame_id: str = param("odom", "Which frame to use for odometry", read_only=True)
    pf_err: float = param(0.05, "Particle filter population error (KLD epsilon)",
                          range=(0.0001, 1.0))
    pf_z: float = param(0.99, "Particle filter population density (used directly as the KLD "
                        "z, as nav2 does)", range=(0.0, 10.0))
    recovery_alpha_fast: float = param(0.0, "Exponential decay rate for the fast average weight "
                                       "filter, used in deciding when to recover by adding random "
                                       "poses. A good value might be 0.1", range=(0.0, 1.0))
    recovery_alpha_slow: float = param(0.0, "Exponential decay rate for the slow average weight "
                                       "filter, used in deciding when to recover by adding random "
                                       "poses. A good value might be 0.001", range=(0.0, 1.0))
    resample_interval: int = param(1, "Number of filter updates required before resampling")
    robot_model_type: str = param(DIFFERENTIAL, "nav2_amcl::DifferentialMotionModel or "
                                  "nav2_amcl::OmniMotionModel")
    save_pose_rate: float = param(0.5, "Maximum rate (Hz) at which to store the last estimated "
                                  "pose and covariance (-1.0 to disable)")
    sigma_hit: float = param(0.2, "Standard deviation for Gaussian model used in z_hit part of "
                             "the model (m)", range=(0.001, 100.0))
    tf_broadcast: bool = param(True, "Set this to false to prevent amcl from publishing the "
                               "transform between the global frame and the odometry frame")
    transform_tolerance: float = param(1.0, "Time with which to post-date the transform that is "
                                       "published (s)", range=(0.0, 100.0))
    update_min_a: float = param(0.2, "Rotational movement required before performing a filter "
                                "update (rad)", range=(0.0, 100.0))
    update_min_d: float = param(0.25, "Translational movement required before performing a "
                                "filter update (m)", range=(0.0, 1000.0))
    z_hit: float = param(0.5, "Mixture weight for z_hit part of model", range=(0.0, 1.0))
    z_max: float = param(0.05, "Mixture weight for z_max part of model", range=(0.0, 1.0))
    z_rand: float = param(0.5, "Mixture weight for z_rand part of model", range=(0.0, 1.0))
    z_short: float = param(0.05, "Mixture weight for z_short part of model", range=(0.0, 1.0))
    always_reset_initial_pose: bool = param(False, "Requires that AMCL is provided an initial "
                                            "pose either via topic or initial_pose* parameter "
                                            "when reset. Otherwise, by default AMCL will use the "
                                            "last known pose to initialize")
    scan_topic: str = param("scan", "Topic to subscribe to in order to receive the laser scan",
                            read_only=True)
    map_topic: str = param("map", "Topic to subscribe to in order to receive the map",
                           read_only=True)
    first_map_only: bool = param(False, "Set this to true, when you want to load a new map "
                                 "published from the map_server only once")
    freespace_downsampling: bool = param(False, "Downsample the free space used by the uniform "
                                         "pose generator (every 2nd cell); applies to the next map")
    initialize_at_saved_pose: bool = param(False, "Nav2 main: start from the pose saved in "
                                           "saved_pose_filepath (navlab: not supported, warned)")
    saved_pose_filepath: str = param("/tmp/amcl_saved_pose", "Nav2 main: the pose file "
                                     "(navlab never writes it)", read_only=True)
    random_seed: int = param(-1, "Nav2 main: seed of drand48, -1 = time. navlab always draws "
                             "from the session's seeded generator, so runs are reproducible")
    introspection_mode: str = param("disabled", "Nav2 main: service introspection (no effect)")
    use_sim_time: bool = param(False, "rclcpp's own parameter (navlab always runs on the "
                               "simulated clock)")


@dataclass
class InitialPose:
    """``initial_pose.{x, y, z, yaw}``."""

    x: float = param(0.0, "X coordinate of the initial robot pose in the map frame (m)")
    y: float = param(0.0, "Y coordinate of the initial robot pose in the map frame (m)")
    z: float = param(0.0, "Z coordinate of the initial robot pose in the map frame (m)")
    yaw: float = param(0.0, "Yaw of the initial robot pose in the map frame (rad)")


def declare_amcl_parameters(node: NodeParameters, block: Mapping[str, Any]
                            ) -> tuple[AmclParams, InitialPose, list[str]]:
    """Declare every parameter on ``node`` with ``block``'s values (a ParameterSet names file and
    line in errors); apply nav2's start-up semantic checks. Returns the values and the warnings.
    Raises ParameterError for a value that cannot be used (type, range, unknown motion model)."""
    where = getattr(block, "where", None)
    params = declare_dataclass(node, AmclParams, block, where=where)
    initial = declare_dataclass(node, InitialPose, block, prefix=INITIAL_POSE_PREFIX, where=where)
    place = lambda name: f"{where(name)}: " if callable(where) and where(name) else ""
    if params.robot_model_type not in MOTION_MODEL_NAMES:
        raise ParameterError(f"{place('robot_model_type')}node '{node.node_name}': parameter "
                             f"'robot_model_type': expected one of {', '.join(MOTION_MODEL_NAMES)}, "
                             f"got {params.robot_model_type!r}")
    for name in ("min_particles", "max_particles"):
        if getattr(params, name) > MAX_PARTICLES_LIMIT:
            raise ParameterError(f"{place(name)}node '{node.node_name}': parameter '{name}': "
                                 f"expected at most {MAX_PARTICLES_LIMIT}, got {getattr(params, name)}")
    fixes, warnings = startup_fixes(params)
    if fixes:
        result = node.set_parameters_atomically(fixes)
        assert result.successful, result.reason
        params = dataclass_from(node, AmclParams)
    return params, initial, [f"{place(name)}{text}" for name, text in warnings]


def startup_fixes(p: AmclParams) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """nav2_amcl's initParameters checks: the values to replace, and (parameter, warning)."""
    fixes: dict[str, Any] = {}
    warnings: list[tuple[str, str]] = []
    if p.laser_likelihood_max_dist < 0:
        warnings.append(("laser_likelihood_max_dist", "You've set laser_likelihood_max_dist to be "
                         "negtive, this isn't allowed so it will be set to default value 2.0."))
        fixes["laser_likelihood_max_dist"] = 2.0
    if p.max_particles < 0:
        warnings.append(("max_particles", "You've set max_particles to be negtive, this isn't "
                         "allowed so it will be set to default value 2000."))
        fixes["max_particles"] = 2000
    if p.min_particles < 0:
        warnings.append(("min_particles", "You've set min_particles to be negtive, this isn't "
                         "allowed so it will be set to default value 500."))
        fixes["min_particles"] = 500
    if fixes.get("min_particles", p.min_particles) > fixes.get("max_particles", p.max_particles):
        warnings.append(("min_particles", "You've set min_particles to be greater than max "
                         "particles, this isn't allowed so max_particles will be set to min_particles."))
        fixes["max_particles"] = fixes.get("min_particles", p.min_particles)
    if p.resample_interval <= 0:
        warnings.append(("resample_interval", "You've set resample_interval to be zero or negtive, "
                         "this isn't allowed so it will be set to default value to 1."))
        fixes["resample_interval"] = 1
    if p.max_beams < 0:
        warnings.append(("max_beams", f"max_beams {p.max_beams} < 0: no sensor update will be done"))
        fixes["max_beams"] = 0
    if p.laser_model_type not in LASER_MODEL_TYPES:
        warnings.append(("laser_model_type", f"laser_model_type {p.laser_model_type!r} is not one "
                         f"of {', '.join(LASER_MODEL_TYPES)}: using likelihood_field (as nav2_amcl does)"))
    if p.initialize_at_saved_pose:
        warnings.append(("initialize_at_saved_pose", "initialize_at_saved_pose: navlab does not read "
                         "pose files; set_initial_pose / initial_pose.* start the filter at a known pose"))
    return fixes, warnings


def live_refusal(name: str, value, current: "AmclParams", changes: dict) -> str:
    """Why nav2's parameter callback (plus navlab's checks) refuses ``name = value``, or ""."""
    if "." in name:
        return ""
    if isinstance(value, float) and value < 0.0 and name not in NEGATIVE_OK and name != "save_pose_rate":
        return (f"parameter '{name}': expected a value >= 0, got {value} "
                f"(nav2_amcl refuses negative doubles)")
    if name == "resample_interval" and value <= 0:
        return f"parameter 'resample_interval': expected an integer >= 1, got {value}"
    if name in ("min_particles", "max_particles"):
        if value < 0:
            return f"parameter '{name}': expected an integer >= 0, got {value}"
        if value > MAX_PARTICLES_LIMIT:
            return f"parameter '{name}': expected at most {MAX_PARTICLES_LIMIT}, got {value}"
        lo = changes.get("min_particles", current.min_particles)
        hi = changes.get("max_particles", current.max_particles)
        if hi < lo:
            return (f"parameter 'max_particles' ({hi}) must be >= 'min_particles' ({lo})")
    if name == "max_beams" and value < 0:
        return f"parameter 'max_beams': expected an integer >= 0, got {value}"
    if name == "robot_model_type" and value not in MOTION_MODEL_NAMES:
        return (f"parameter 'robot_model_type': expected one of {', '.join(MOTION_MODEL_NAMES)}, "
                f"got {value!r}")
    if name == "laser_model_type" and value not in LASER_MODEL_TYPES:
        return (f"parameter 'laser_model_type': expected one of {', '.join(LASER_MODEL_TYPES)}, "
                f"got {value!r}")
    return ""


# Overrides of Nav2's defaults for navlab's lab and P3DX (measured in bench/localization.py):
# * alpha2..4 0.005: the simulated encoders drift about 0.2° and 1 mm per 0.25 m, far below what
#   Nav2's 0.2 assumes (one standard deviation of about 45 % of each translation); alpha1 (turn
#   noise from turning) 0.05, so that a wheel slipping while the robot turns against a person or
#   an obstacle does not lose the filter;
# * a filter update every 0.1 m / 0.1 rad instead of 0.25 m / 0.2 rad;
# * (no override) the tracking yaw error is mostly AMCL's own: /amcl_pose at its scans 1.98°
#   RMS against 2.10° for the composed estimate (seeds 0-19). It is about 1° driving straight
#   and 2.5-3.9° while turning, proportional to the turn rate (≈ −0.04 to −0.08 s · ω, seeds
#   0-3 and 17), because odom → base lags the truth by 0.1 s in yaw: ekf.yaml fuses vyaw only,
#   a backward difference over each 10 Hz interval, so each prediction turns with the previous
#   interval's rate (as robot_localization does), and the motion model carries that lag into the
#   particles faster than the laser pulls them back. Tried without gain: z_hit 0.95 / z_rand
#   0.05 (ROS 1 amcl's defaults): 5.0 cm / 2.21° against 4.8 cm / 1.96° on seeds 0-7;
# * max_particles 60000 (was 20000 until 2026-12-24; the measures below were taken with 20000)
#   and resample_interval 2 for global localization (pf_err stays Nav2's
#   0.05, see the end of this item): the lab is
#   nearly symmetric under a 180° turn (its table legs, column and store room are what tell the
#   halves apart), and the cube-sum likelihood field rates the mirrored pose almost as well as
#   the true one. 20000 uniform particles leave few within ~0.2 m / 10° of the truth, and with
#   Nav2's pf_err 0.05 KLD cuts the set to ~500 within 5 s, often before the true cluster has
#   won; pf_err 0.02 keeps 2.5× as many while several hypotheses live. A converged set mostly
#   holds min_particles + 1 still (median 501 while tracking; 2-4 % of the time more, after a
#   random injection spreads it over more bins or it collapses into one bin, k = 1 → max).
#   Measured (bench/localization.py, seeds 0-39, one run each), pf_err 0.05 against 0.02:
#   global localization 33/40 against 34/40 within 60 s (seeds 0-19 18/20 against 19/20, seeds
#   20-39 15/20 both; seeds 6, 20, 27, 30, 39 fail with either), median 8.2 s against 8.3 s;
#   kidnap recovered 36/40 against 35/40, median 5.5 s against 6.0 s; tracking (composed
#   estimate) 5.7 cm / 3.02° against 5.0 cm / 3.00° RMS, /amcl_pose at its scans 4.9 cm / 2.04°
#   against 5.0 cm / 2.09° (the composed figure of 0-39 is carried by seeds where the wanderer
#   wedges the robot: 31 and 36 with 0.05, 24 with 0.02; without those three, 2.17° against
#   2.18°). One seed either way on each count, within one run's noise, while 0.02 keeps KLD's
#   set 2.5× larger after a pose estimate (more CPU, a slower visible shrink), so Nav2's 0.05
#   stays; max_beams 180 15/20 (a sharper
#   likelihood starves the near-truth particles); interval 1 lost 2 of the first 7 seeds;
#   50000 / interval 3 reached 19/20 in the last session, but tracked at 5.2 cm / 2.75° RMS
#   (20 seeds) because of seed 1: there the robot ends wedged at (0.79, 2.10), the truth still,
#   while the fused odometry turns a few degrees, less than update_min_a, so AMCL (rightly, as
#   nav2) does no update and the error grows to 11 cm / 9° — a trajectory that seed's random
#   draws lead to (AMCL draws from the session's generator), not a filter divergence.
#   Those runs drove with a bench wanderer rebuilt on every command, so its held turn was lost
#   and it dithered between table legs; with one wanderer a run (seeds 0-19, pf_err 0.05):
#   tracking 5.3 cm / 1.79° composed, 5.3 cm / 1.77° at AMCL's updates (of which a constant
#   (-3.2, -2.0) cm is nav2's half-cell map lookup), nothing wedged; global 17/20 (median
#   8.2 s); kidnap 16/20 (median 6.2 s);
#   why global localization fails (2026-12-24, bench/localization.py's diagnosis, seeds 0-39:
#   32/40, failing 5, 6, 12, 20, 27, 30, 32, 39): every failure is the lab's 180° alias about
#   (5.9, 3.7), the main-door corner where the robot starts ↔ the store-room corner (its doorway
#   and the shelves' 0.5 m of occupied cells); by 3.4-7 s no particle is left within 0.3 m / 15°
#   of the truth. On the first scans the truth scores 8.6-9.0 (1 + Σpz³) and the alias's best
#   8.5-8.8, but the alias is a plateau (a fifth of the poses in 1.6 m × 1.6 m × 20° score > 7)
#   while the truth's peak is narrow (7.1 at 5 cm / 3°, 6.3 at 20 cm): 20000 uniform particles
#   put ~0.2 into the truth's > 7 region and ~6 into the alias's. Later the truth scores 9 and
#   the alias 6-7, but no particle is left there and the recovery stays silent (the alias is
#   consistently mediocre, w_fast ≈ w_slow). Not a bug (pf.c's init, KLD and resampling are
#   reproduced); tried without gain, same for every seed: nav2's alphas 0.2 (1/5 failing seeds
#   converge), a full turn in place first (0/5), the shut doors drawn into the map (30/40).
#   What does help is more particles, so that the truth's narrow peak is not empty from the
#   start: 60000 (2026-12-24, seeds 0-39, bench/localization.py, the same code and runs
#   otherwise): global localization 19/20 and 20/20 against 17/20 and 15/20 with 20000
#   (median 7.9 / 8.2 s against 8.2 / 8.1 s); kidnap 19/20 against 16/20 (seeds 0-19);
#   /amcl_pose at its scans 5.3 cm / 1.81° against 5.3 cm / 1.77°; the composed estimate
#   6.3 cm / 2.13° against 5.3 cm / 1.79°, all of it seed 16, where the wanderer (AMCL's draws
#   come from the session's generator, so every seed's trajectory changes) now pins the robot
#   for 30 s (16.1 cm there). An update costs 37 ms at 60000 particles (17 ms at 20000, 2.1 ms
#   at 2000), paid only while the cloud is spread: KLD cuts it to about 500 within the first
#   metres; the page draws at most 2000 of them;
# * recovery_alpha_slow / fast 0.05 / 0.5: the literature's 0.001 / 0.1 stay silent after KLD
#   shrinks the set (w_avg carries 1/n, see particle_filter.py), so a kidnapped robot is not found.
# * (no override) min_particles 500, Nav2's: a converged set holds min_particles + 1 = 501.
#   Tried while navigating (bench/localization.py's default tracking driver: the Nav2 stack
#   through seeded goals with localization: amcl, 2026-12-24, one run each), composed estimate
#   / at AMCL's updates: 500 6.2 cm / 1.84° / 6.2 cm / 1.52° (seeds 0-19) and 5.5 cm / 1.90°
#   (20-39); 1000 5.7 cm / 1.84° / 5.8 cm (0-19) and 5.9 cm / 1.90° (20-39); 2000
#   6.6 cm / 1.87° / 6.3 cm (0-19). Paired per seed against 500: 1000 0.0 ± 1.1 cm over 0-39
#   (better in 18/40), 2000 +0.1 ± 2.2 cm (12/20): no gain beyond one run's noise (a few
#   random-injection jumps decide each run). Cost: one update 0.46 / 0.64 / 1.10 ms CPU at
#   500 / 1000 / 2000 particles (bench_timing), 3.8 updates per simulated second in
#   bench/loop.py's round, so +0.7 ms/s (+1.7 %) and +2.4 ms/s (+5.9 %) of its ~41 ms/s; its
#   --repeat 3 (interleaved, twice) read 0.79 / 0.83 and 0.95 / 0.95 of the current's best
#   RTF (22.3×, 24.1×), --repeat 5 0.95 / 0.95 of 25.9× (medians 24.3×, 23.7×, 22.3×): the
#   machine's noise is larger than the difference. 500 stays;
# * tried (2026-12-24, navigating): one parameter at a time from this profile (issue 11's
#   sweep), bench/localization.py --only tracking (navigating driver, EKF odometry, doors open,
#   quirk kept), one run each. Composed / at AMCL's updates (cm, °), jumps (> 30 cm samples after
#   convergence, in seeds), and the per-seed composed RMS paired against the profile
#   (mean ± sd cm, seeds better). Seeds 0-19:
#     the profile           6.2 / 1.84   6.2 / 1.52   14 in 3 seeds (5.8 cm without)
#     update_min_d 0.05     6.9 / 1.76   6.6 / 1.41   19 in 3   +0.40 ± 2.45  12/20
#     update_min_d 0.2      5.8 / 1.92   5.9 / 1.58    8 in 2   -0.40 ± 1.27  12/20
#     update_min_a 0.05     6.2 / 1.87   6.2 / 1.42    8 in 2   +0.04 ± 1.14   7/20
#     update_min_a 0.2      5.8 / 1.81   5.8 / 1.50   24 in 3   -0.37 ± 1.37  11/20
#     sigma_hit 0.1         8.8 / 1.83   7.7 / 1.45   42 in 6   +1.62 ± 4.21   7/20
#     sigma_hit 0.15        5.8 / 1.82   5.8 / 1.47    0        -0.35 ± 1.06  12/20
#     laser_likelihood_max_dist 1.0  6.5 / 1.85  6.6 / 1.53  19 in 4  +0.24 ± 1.22  1/20
#     laser_likelihood_max_dist 0.5  7.2 / 1.85  7.4 / 1.51  17 in 3  +0.41 ± 3.38  11/20
#     alpha1 0.02           6.5 / 1.87   6.3 / 1.64   11 in 2   -0.01 ± 2.30  13/20
#     alpha1 0.1            6.0 / 1.84   6.0 / 1.48    9 in 2   -0.16 ± 0.94   8/20
#     alpha2..4 0.002       6.1 / 1.87   6.2 / 1.55   17 in 3   -0.12 ± 1.33  12/20
#     alpha2..4 0.02        7.9 / 1.80   8.0 / 1.47   38 in 6   +0.98 ± 3.58  12/20
#     recovery_alpha_fast 0.1        5.8 / 1.87  5.8 / 1.54   0   -0.32 ± 1.09   8/20
#     recovery off (slow = fast = 0) 5.8 / 1.86  5.8 / 1.52   0   -0.33 ± 1.10   9/20
#     max_beams 120         6.8 / 1.90   6.5 / 1.55   24 in 4   +0.31 ± 2.33  12/20
#   The jumps (random injection while turning in place) cost 0.4 cm on these seeds (recovery
#   off: 5.8 cm, no jumps); no setting takes the figure without jumps below 5.5 cm (and recovery
#   off or alpha_fast 0.1 trade the jumps for the kidnap recovery: alpha_fast 0.1 recovered
#   2/20 kidnaps, seeds 0-19, against the profile's 19/20, median 5.3 s). The other three at
#   5.8 cm, on seeds 20-39 (the profile 5.5 / 1.90, 5.5 / 1.52, no jumps): sigma_hit 0.15
#   6.0 / 1.86 (+0.47 ± 0.88, 4/20 better), update_min_d 0.2 5.9 / 2.03 (+0.43 ± 0.75, 4/20),
#   update_min_a 0.2 6.8 / 1.94 (+0.64 ± 2.98, 9/20): worse there, so each one's gain on 0-19
#   is which seeds a jump happens to hit, not the setting (sigma_hit 0.15 also localizes
#   globally in 17/20 against the profile's 19/20, kidnap 18/20, seeds 0-19); the profile
#   stays. 5 cm is not reached by any single parameter: the constant half-cell quirk, kept, is
#   a (-2.4, -3.2) cm offset (4.0 cm) of the error (4.3 cm with it undone, bench/localization.py's
#   docstring);
LAB_PROFILE: dict = {
    "alpha1": 0.05, "alpha2": 0.005, "alpha3": 0.005, "alpha4": 0.005,
    "update_min_d": 0.1, "update_min_a": 0.1,
    "max_particles": 60000, "resample_interval": 2,
    "recovery_alpha_slow": 0.05, "recovery_alpha_fast": 0.5,
}
