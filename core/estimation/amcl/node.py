"""The ``amcl`` node: nav2_amcl's AmclNode on navlab's topics and TF (reference §2.2).

In: ``scan_topic`` (sensor_msgs/LaserScan), ``map_topic`` (nav_msgs/OccupancyGrid),
``/initialpose`` (PoseWithCovarianceStamped), TF ``odom_frame_id → base_frame_id`` and
``base_frame_id → laser``. Out: ``/amcl_pose`` (PoseWithCovarianceStamped with the whole set's
covariance), ``/particle_cloud`` (nav2_msgs/ParticleCloud) and ``global_frame_id →
odom_frame_id`` on /tf, stamped scan stamp + ``transform_tolerance`` (future-dated, as nav2).
Services as methods: :meth:`reinitialize_global_localization`, :meth:`request_nomotion_update`,
:meth:`set_initial_pose` (nav2_msgs/SetInitialPose).

Per scan (``laserReceived``): wait for a map; register the laser on first sight (its pose in the
base frame as (x, y, 0), the beam angles turned into the base frame); read odom → base at the
scan stamp (a scan whose TF has not arrived waits, as in tf2's MessageFilter, for up to
``transform_tolerance``); the first scan after (re)initialisation only stores the odom pose and
forces a publication; afterwards the filter updates when |dx| > update_min_d or |dy| >
update_min_d or |dθ| > update_min_a (per axis, in the odom frame) or a no-motion update was
requested: motion model, laser model, resample every ``resample_interval``-th update. On a
resample (or a forced publication, or before the first pose went out) the heaviest cluster's
mean is published and map → odom recomputed; otherwise the last map → odom is re-sent with a
new stamp. Nothing is published before the initial pose is known (``set_initial_pose``,
``/initialpose`` or global localization).

Event-driven (topic callbacks), like the wheel odometry: it owns no thread and no clock, and
draws every random number from the session's Generator.
"""

from __future__ import annotations

import collections
import copy
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from core.estimation.amcl.amcl_map import AmclMap, AmclMapError
from core.estimation.amcl.messages import ParticleArray, ParticleCloud
from core.estimation.amcl.motion_model import MotionNoise, angle_diff, create_motion_model
from core.estimation.amcl.params import (INITIAL_POSE_PREFIX, AmclParams, InitialPose,
                                         declare_amcl_parameters, live_refusal)
from core.estimation.amcl.particle_filter import ParticleFilter
from core.estimation.amcl.sensor_model import (LaserData, LaserModel, LaserModelParams,
                                               create_laser_model)
from core.geometry import Pose2D
from core.messages import (NANOS_PER_SEC, Header, LaserScan, OccupancyGrid, PoseWithCovarianceStamped,
                           Quaternion, TFMessage, Time)
from core.parameters import NodeParameters, SetParametersResult, dataclass_from
from core.tf import Buffer
from core.tf.exceptions import TransformException
from core.tf.transforms import quat_multiply
from core.topics import TopicBus, absolute_topic

INITIAL_POSE_TOPIC = "/initialpose"
AMCL_POSE_TOPIC = "/amcl_pose"
PARTICLE_CLOUD_TOPIC = "/particle_cloud"
SCAN_QUEUE = 10  # the tf2 MessageFilter queue of nav2_amcl

_LASER_FIELDS = {"z_hit", "z_short", "z_max", "z_rand", "sigma_hit", "lambda_short", "max_beams",
                 "do_beamskip", "beam_skip_distance", "beam_skip_threshold",
                 "beam_skip_error_threshold", "laser_model_type", "laser_likelihood_max_dist"}


@dataclass
class Laser:
    """A registered laser: its pose in the base frame (x, y; yaw 0) and its mounting rotation."""

    x: float
    y: float
    rotation: tuple[float, float, float, float]  # base ← laser quaternion (x, y, z, w)


@dataclass
class AmclStatus:
    """What the page plots: KLD at work, the effective sample size, recovery."""

    particle_count: int
    effective_sample_size: float
    cluster_count: int
    converged: bool
    initial_pose_known: bool
    filter_updates: int
    resamples: int
    w_slow: float
    w_fast: float
    injection_probability: float
    injected_last_resample: int
    scans_dropped: int


class AmclNode:
    """nav2_amcl::AmclNode. ``params`` is the node's block of a parameter file (a
    core.io.params.ParameterSet, whose ``where`` names file and line in errors) or a dict.

    ``tf_topic`` is where map → odom goes (``/tf``; tests publish it elsewhere, beside the
    ground-truth localization). Raises :class:`core.parameters.ParameterError` for a bad
    parameter (file, line, parameter, what was expected); nothing is subscribed then."""

    def __init__(self, topics: TopicBus, tf: Buffer, rng: np.random.Generator,
                 params: Mapping[str, Any] | None = None, *, tf_topic: str = "/tf",
                 node_name: str = "amcl") -> None:
        self.name = node_name
        self.topics, self.tf, self.rng = topics, tf, rng
        self.tf_topic = tf_topic
        self.warnings: list[str] = []
        self.parameters = NodeParameters(node_name)
        self._declare(params if params is not None else {})
        p = self.params
        self.noise = MotionNoise(p.alpha1, p.alpha2, p.alpha3, p.alpha4, p.alpha5)
        self.motion_model = create_motion_model(p.robot_model_type, self.noise)
        self.pf = ParticleFilter(p.min_particles, p.max_particles, p.recovery_alpha_slow,
                                 p.recovery_alpha_fast, self._random_poses, rng, p.pf_err, p.pf_z)
        self.map: AmclMap | None = None
        self.laser_model: LaserModel | None = None
        self._lasers: dict[str, Laser] = {}
        self._pending: collections.deque[LaserScan] = collections.deque()
        self._busy = False
        self._pf_init = False
        self._pf_odom_pose = np.zeros(3)
        self._laser_update = False
        self._force_update = False
        self._resample_count = 0
        self.initial_pose_known = False
        self._first_pose_sent = False
        self.map_to_odom: Pose2D | None = None  # latest_tf_ (inverted), valid once computed
        self.last_published_pose: PoseWithCovarianceStamped | None = None
        self.saved_pose: PoseWithCovarianceStamped | None = None
        self._last_save_ns: int | None = None
        self.effective_sample_size = float(self.pf.sample_count)
        self.filter_updates = self.resamples = self.scans_dropped = 0
        self._init_particle_filter()
        self.parameters.add_on_set_parameters_callback(self._validate_set)
        self.parameters.add_post_set_parameters_callback(self._apply_set)
        self.scan_topic, self.map_topic = absolute_topic(p.scan_topic), absolute_topic(p.map_topic)
        topics.subscribe(self.map_topic, self._on_map)
        topics.subscribe(self.scan_topic, self._on_scan)
        topics.subscribe(INITIAL_POSE_TOPIC, self._on_initial_pose)
        topics.subscribe("/tf", self._on_tf)
        if p.set_initial_pose:
            self._apply_initial_pose_params()

    # --- parameters ----------------------------------------------------------------------------

    def _declare(self, block: Mapping[str, Any]) -> None:
        self.params, self.initial_pose, warnings = declare_amcl_parameters(self.parameters, block)
        self.warnings.extend(warnings)

    def _validate_set(self, changes: dict[str, Any]) -> SetParametersResult:
        for name, value in changes.items():
            reason = live_refusal(name, value, self.params, changes)
            if reason:
                return SetParametersResult(False, reason)
        return SetParametersResult(True)

    def _apply_set(self, changes: dict[str, Any]) -> None:
        old = self.params
        self.params = p = dataclass_from(self.parameters, AmclParams)
        self.initial_pose = dataclass_from(self.parameters, InitialPose, prefix=INITIAL_POSE_PREFIX)
        for i in range(1, 6):
            setattr(self.noise, f"alpha{i}", getattr(p, f"alpha{i}"))
        if p.robot_model_type != old.robot_model_type:
            self.motion_model = create_motion_model(p.robot_model_type, self.noise)
        pf = self.pf
        pf.min_samples, pf.max_samples = p.min_particles, p.max_particles
        pf.pop_err, pf.pop_z = p.pf_err, p.pf_z
        pf.alpha_slow, pf.alpha_fast = p.recovery_alpha_slow, p.recovery_alpha_fast
        if self.map is not None and p.laser_likelihood_max_dist != old.laser_likelihood_max_dist:
            self.map.update_cspace(p.laser_likelihood_max_dist)
        if _LASER_FIELDS & set(changes):
            self._build_laser_model()

    # --- initialisation ------------------------------------------------------------------------

    def _init_particle_filter(self) -> None:
        """initParticleFilter: all particles on initial_pose.* with zero covariance."""
        ip = self.initial_pose
        self.pf.init_gaussian(np.array([ip.x, ip.y, ip.yaw]), np.zeros((3, 3)))
        self._pf_init = False
        self._resample_count = 0

    def _apply_initial_pose_params(self) -> None:
        msg = PoseWithCovarianceStamped(header=Header(frame_id=self.params.global_frame_id))
        ip = self.initial_pose
        msg.pose.pose = Pose2D(ip.x, ip.y, ip.yaw).to_pose()
        msg.pose.pose.position.z = ip.z
        self.handle_initial_pose(msg)

    def _random_poses(self, n: int) -> np.ndarray:
        """uniformPoseGenerator: a random free cell (its corner, no jitter), yaw in [−π, π)."""
        if self.map is None or not len(self.map.free_cells):
            return self.pf.poses[self.rng.integers(0, len(self.pf.poses), n)].copy()
        cells = self.map.free_cells[(self.rng.random(n) * len(self.map.free_cells)).astype(np.int64)]
        x, y = self.map.grid_to_world(cells[:, 0], cells[:, 1])
        return np.stack([x, y, self.rng.random(n) * 2 * math.pi - math.pi], axis=1)

    def _build_laser_model(self) -> None:
        if self.map is None:
            return
        p = self.params
        lp = LaserModelParams(p.z_hit, p.z_short, p.z_max, p.z_rand, p.sigma_hit, p.lambda_short,
                              p.max_beams, p.do_beamskip, p.beam_skip_distance,
                              p.beam_skip_threshold, p.beam_skip_error_threshold)
        pose = (0.0, 0.0)
        if self.laser_model is not None:
            pose = self.laser_model.laser_pose
        self.laser_model = create_laser_model(p.laser_model_type, lp, self.map, pose)

    # --- services ------------------------------------------------------------------------------

    def reinitialize_global_localization(self) -> None:
        """std_srvs/Empty ``reinitialize_global_localization``: particles all over free space."""
        if self.map is None:
            raise RuntimeError("amcl: reinitialize_global_localization needs a map (none received yet)")
        self.pf.init_model()
        self.initial_pose_known = True
        self._pf_init = False

    def request_nomotion_update(self) -> None:
        """std_srvs/Empty ``request_nomotion_update``: update on the next scan without motion."""
        self._force_update = True

    def set_initial_pose(self, msg: PoseWithCovarianceStamped) -> str:
        """nav2_msgs/SetInitialPose: as a message on /initialpose. Returns "" or why refused."""
        return self.handle_initial_pose(msg)

    def reset(self) -> None:
        """A lifecycle deactivate/activate: start again from the last known pose, or forget it
        with ``always_reset_initial_pose`` (then only set_initial_pose or /initialpose tell it)."""
        self._pending.clear()
        if self.params.always_reset_initial_pose or self.saved_pose is None:
            self.initial_pose_known = False
            self._first_pose_sent = False
            self._init_particle_filter()
            if self.params.set_initial_pose:
                self._apply_initial_pose_params()
        else:
            self._init_from(self.saved_pose)

    # --- inputs --------------------------------------------------------------------------------

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        self.handle_initial_pose(msg)

    def handle_initial_pose(self, msg: PoseWithCovarianceStamped) -> str:
        """handleInitialPose; returns "" when the filter was reinitialised, else the reason."""
        reason = self._initial_pose_refusal(msg)
        if reason:
            self.warnings.append(reason)
            return reason
        self.last_published_pose = copy.deepcopy(msg)
        pose = Pose2D.from_pose(msg.pose.pose).compose(self._odom_motion_since(msg.header.stamp))
        self._init_from(msg, pose)
        return ""

    def _initial_pose_refusal(self, msg: PoseWithCovarianceStamped) -> str:
        frame = msg.header.frame_id
        if not frame:
            return "Received initial pose with empty frame_id. You should always supply a frame_id."
        if frame.lstrip("/") != self.params.global_frame_id:
            return (f"Ignoring initial pose in frame \"{frame}\"; initial poses must be in the "
                    f"global frame, \"{self.params.global_frame_id}\"")
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        values = [p.x, p.y, q.x, q.y, q.z, q.w, *msg.pose.covariance]
        if len(msg.pose.covariance) != 36 or not all(math.isfinite(v) for v in values):
            return "Received initial pose with a NaN, an infinite value or a covariance not of 36 values. Rejecting."
        if self.map is not None and (abs(p.x) > self.map.size_x or abs(p.y) > self.map.size_y):
            return ("Received initialpose from message is out of the size of map. Rejecting the "
                    "initialpose.")  # nav2 compares metres with the size in cells (a quirk)
        return ""

    def _odom_motion_since(self, stamp: Time) -> Pose2D:
        """base@stamp ← base@now through odom (identity when TF cannot tell)."""
        p = self.params
        try:
            now = self.tf.get_latest_common_time(p.odom_frame_id, p.base_frame_id)
            t = self.tf.lookup_transform_full(p.base_frame_id, stamp, p.base_frame_id, now,
                                              p.odom_frame_id)
        except TransformException:
            return Pose2D()
        return Pose2D.from_transform(t.transform)

    def _init_from(self, msg: PoseWithCovarianceStamped, pose: Pose2D | None = None) -> None:
        pose = pose if pose is not None else Pose2D.from_pose(msg.pose.pose)
        c = msg.pose.covariance
        cov = np.array([[c[0], c[1], 0.0], [c[6], c[7], 0.0], [0.0, 0.0, c[35]]])
        self.pf.init_gaussian(np.array([pose.x, pose.y, pose.yaw]), cov)
        self._pf_init = False
        self.initial_pose_known = True

    def _on_map(self, grid: OccupancyGrid) -> None:
        p = self.params
        if p.first_map_only and self.map is not None:
            return
        try:
            new_map = AmclMap.from_grid(grid, p.laser_likelihood_max_dist, p.freespace_downsampling)
        except AmclMapError as exc:
            self.warnings.append(f"Received map message is malformed. Rejecting. ({exc})")
            return
        if grid.header.frame_id != p.global_frame_id:
            self.warnings.append(f"Frame_id of map received:'{grid.header.frame_id}' doesn't match "
                                 f"global_frame_id:'{p.global_frame_id}'. This could cause issues "
                                 "with reading published topics")
        had_map = self.map is not None
        self.map = new_map
        self._lasers.clear()
        self.laser_model = None
        self._build_laser_model()
        if had_map:  # a new map: start again from the last known pose (or stay unknown)
            if self.saved_pose is not None or self.last_published_pose is not None:
                self._init_from(self.saved_pose or self.last_published_pose)
            else:
                self._init_particle_filter()

    def _on_tf(self, msg: TFMessage) -> None:
        if self._pending and not self._busy:
            self._drain_pending()

    def _on_scan(self, scan: LaserScan) -> None:
        if self.map is None or self._busy:
            return
        self._pending.append(scan)
        while len(self._pending) > SCAN_QUEUE:
            self._pending.popleft()
            self.scans_dropped += 1
        self._drain_pending()

    def _drain_pending(self) -> None:
        """Process the waiting scans whose odom pose is known, oldest first (MessageFilter)."""
        p = self.params
        while self._pending:
            scan = self._pending[0]
            # The newest common time first: a scan stamped after it cannot be looked up yet (tf2
            # never extrapolates into the future), and most scans arrive just before their
            # odom → base, so the failing lookup (its exception and message) is not made.
            try:
                newest = self.tf.get_latest_common_time(p.odom_frame_id, p.base_frame_id)
            except TransformException:
                return  # the lookup would fail as well (unknown frame, no connection)
            stamp_ns, newest_ns = scan.header.stamp.nanoseconds(), newest.nanoseconds()
            too_new = stamp_ns != 0 and newest_ns != 0 and stamp_ns > newest_ns
            odom = None if too_new else self._odom_pose(scan.header.stamp)
            if odom is None:
                if newest_ns - stamp_ns > p.transform_tolerance * NANOS_PER_SEC:
                    self._pending.popleft()  # its transform will never come
                    self.scans_dropped += 1
                    continue
                return
            self._pending.popleft()
            self._busy = True
            try:
                self.laser_received(scan, odom)
            finally:
                self._busy = False

    def _odom_pose(self, stamp: Time) -> np.ndarray | None:
        """getOdomPose: (x, y, yaw) of the base in odom at ``stamp``, None if TF lacks it."""
        p = self.params
        try:
            t = self.tf.lookup_transform(p.odom_frame_id, p.base_frame_id, stamp)
        except TransformException:
            return None
        pose = Pose2D.from_transform(t.transform)
        return np.array([pose.x, pose.y, pose.yaw])

    # --- the per-scan pipeline -----------------------------------------------------------------

    def laser_received(self, scan: LaserScan, odom_pose: np.ndarray) -> None:
        """laserReceived, with the odom pose of the base at the scan stamp already looked up."""
        laser = self._laser_for(scan)
        if laser is None or not self._scan_usable(scan):
            return
        force_publication = False
        if not self._pf_init:
            self._pf_odom_pose = odom_pose.copy()
            self._pf_init = True
            self._laser_update = True
            force_publication = True
            self._resample_count = 0
        else:
            delta = odom_pose - self._pf_odom_pose
            delta[2] = angle_diff(odom_pose[2], self._pf_odom_pose[2])
            if self.should_update(delta):
                self._laser_update = True
            if self._laser_update:
                self.motion_model.odometry_update(self.pf.poses, odom_pose, delta, self.rng)
            self._force_update = False
        resampled = False
        if self._laser_update:  # the scan becomes LaserData only for an update (as updateFilter)
            self._update_filter(self._laser_data(scan, laser), odom_pose)
            self._resample_count += 1
            if self._resample_count % self.params.resample_interval == 0:
                self.pf.resample()
                self.resamples += 1
                resampled = True
            self._publish_particle_cloud(scan.header.stamp)
        if resampled or force_publication or not self._first_pose_sent:
            hyp = self.pf.best_cluster()
            if hyp is not None:
                self._publish_amcl_pose(scan.header.stamp, hyp.mean)
                mean = Pose2D(*(float(v) for v in hyp.mean))
                self.map_to_odom = mean.compose(Pose2D(*(float(v) for v in odom_pose)).inverse())
                self._send_map_to_odom(scan.header.stamp)
            else:
                self.warnings.append("No pose!")
        elif self.map_to_odom is not None:
            self._send_map_to_odom(scan.header.stamp)
        self._save_pose(scan.header.stamp, odom_pose)

    def should_update(self, delta: np.ndarray) -> bool:
        """shouldUpdateFilter: per axis, |dx| > d or |dy| > d or |dθ| > a, or a forced update."""
        p = self.params
        return bool(abs(delta[0]) > p.update_min_d or abs(delta[1]) > p.update_min_d
                    or abs(delta[2]) > p.update_min_a or self._force_update)

    def _update_filter(self, data: LaserData, odom_pose: np.ndarray) -> None:
        """updateFilter: the laser model on every particle, then pf_odom_pose := pose."""
        if self.params.max_beams >= 2 and len(data.ranges) >= 2:
            factors = self.laser_model.weights(self.pf.poses, data, self.pf.converged)
            self.pf.update_sensor(factors)
        self.effective_sample_size = self.pf.effective_sample_size()
        self.filter_updates += 1
        self._laser_update = False
        self._pf_odom_pose = odom_pose.copy()

    def _laser_for(self, scan: LaserScan) -> Laser | None:
        """addNewScanner on first sight of a laser frame: its pose in the base frame."""
        frame = scan.header.frame_id.lstrip("/")
        laser = self._lasers.get(frame)
        if laser is None:
            try:
                t = self.tf.lookup_transform(self.params.base_frame_id, frame, scan.header.stamp)
            except TransformException as exc:
                self.warnings.append(f"Couldn't transform from {frame} to "
                                     f"{self.params.base_frame_id}, even though the message "
                                     f"notifier is in use: {exc}")
                return None
            tr, q = t.transform.translation, t.transform.rotation
            laser = self._lasers[frame] = Laser(tr.x, tr.y, (q.x, q.y, q.z, q.w))
            self.laser_model.laser_pose = (tr.x, tr.y)
        return laser

    def _scan_usable(self, scan: LaserScan) -> bool:
        """A scan with a finite positive range_max, finite angles and ranges; else warned and
        discarded (before it can move the filter)."""
        if not (math.isfinite(scan.range_max) and scan.range_max > 0.0):
            self.warnings.append(f"wrong range_max of laser scan data: {scan.range_max}. The scan "
                                 "will be discarded")
            return False
        if not (math.isfinite(scan.angle_min) and math.isfinite(scan.angle_increment)) or len(scan.ranges) == 0:
            self.warnings.append("laser scan with non-finite angles or no ranges: discarded")
            return False
        return True

    def _laser_data(self, scan: LaserScan, laser: Laser) -> LaserData:
        """The ranges as nav2 prepares them (a usable scan): limits applied, short readings →
        range_max, beam angles in the base frame (handles lasers mounted upside-down)."""
        p = self.params
        range_max = min(scan.range_max, p.laser_max_range) if p.laser_max_range > 0 else scan.range_max
        range_min = max(scan.range_min, p.laser_min_range) if p.laser_min_range > 0 else scan.range_min
        ranges = np.asarray(scan.ranges, dtype=float)
        ranges = np.where(ranges <= range_min, range_max, ranges)  # NaN stays NaN
        yaw_of = lambda a: Quaternion(*quat_multiply(laser.rotation, (0.0, 0.0, math.sin(a / 2),
                                                                      math.cos(a / 2)))).yaw()
        angle_min = yaw_of(scan.angle_min)
        increment = yaw_of(scan.angle_min + scan.angle_increment) - angle_min
        increment = math.fmod(increment + 5 * math.pi, 2 * math.pi) - math.pi
        bearings = angle_min + increment * np.arange(len(ranges))
        return LaserData(ranges, bearings, float(range_max))

    # --- outputs -------------------------------------------------------------------------------

    def _publish_particle_cloud(self, stamp: Time) -> None:
        self.topics.publish(PARTICLE_CLOUD_TOPIC, ParticleCloud(
            header=Header(stamp=stamp, frame_id=self.params.global_frame_id),
            particles=ParticleArray(self.pf.poses, self.pf.weights)), self.name)

    def _publish_amcl_pose(self, stamp: Time, mean: np.ndarray) -> None:
        if not self.initial_pose_known:
            return  # "AMCL cannot publish a pose or update the transform. Please set the initial pose..."
        msg = PoseWithCovarianceStamped(header=Header(stamp=stamp, frame_id=self.params.global_frame_id))
        msg.pose.pose = Pose2D(float(mean[0]), float(mean[1]), float(mean[2])).to_pose()
        cov = self.pf.stats.cov  # the whole set's covariance, not the cluster's (as nav2)
        for i in range(2):
            for j in range(2):
                msg.pose.covariance[6 * i + j] = float(cov[i, j])
        msg.pose.covariance[35] = float(cov[2, 2])
        if not math.isfinite(sum(msg.pose.covariance) + mean[0] + mean[1]):
            self.warnings.append("AMCL covariance or pose is NaN, likely due to an invalid "
                                 "configuration or faulty sensor measurements! Pose is not available!")
            return
        self.last_published_pose = msg
        self._first_pose_sent = True
        self.topics.publish(AMCL_POSE_TOPIC, msg, self.name)

    def _send_map_to_odom(self, scan_stamp: Time) -> None:
        """sendMapToOdomTransform, future-dated by transform_tolerance; only once the initial
        pose is known."""
        p = self.params
        if not p.tf_broadcast or not self.initial_pose_known or self.map_to_odom is None:
            return
        stamp = Time.from_nanoseconds(scan_stamp.nanoseconds()
                                      + int(round(p.transform_tolerance * NANOS_PER_SEC)))
        ts = self.map_to_odom.to_transform_stamped(p.global_frame_id, p.odom_frame_id, stamp)
        self.topics.publish(self.tf_topic, TFMessage(transforms=[ts]), self.name)

    def _save_pose(self, stamp: Time, odom_pose: np.ndarray) -> None:
        """At most save_pose_rate times a second, keep the estimate (map → odom · odom → base)
        with the last covariance: the pose a new map or a reset starts from."""
        rate, ns = self.params.save_pose_rate, stamp.nanoseconds()
        if rate <= 0 or self.map_to_odom is None or self.last_published_pose is None:
            return
        if self._last_save_ns is not None and ns - self._last_save_ns < NANOS_PER_SEC / rate:
            return
        saved = copy.deepcopy(self.last_published_pose)
        saved.header.stamp = stamp
        saved.pose.pose = self.map_to_odom.compose(Pose2D(*(float(v) for v in odom_pose))).to_pose()
        self.saved_pose, self._last_save_ns = saved, ns

    # --- reading -------------------------------------------------------------------------------

    def estimate(self) -> Pose2D | None:
        """The last published pose (map → base at its scan), None before the first."""
        msg = self.last_published_pose if self._first_pose_sent else None
        return Pose2D.from_pose(msg.pose.pose) if msg is not None else None

    def likelihood_field(self) -> tuple[np.ndarray, float, float, float] | None:
        """The likelihood field for an overlay: (occ_dist [j, i] in metres, capped at
        laser_likelihood_max_dist; origin x, origin y; resolution). Cell (i, j)'s reference point
        is origin + (i, j)·res (AMCL's corner convention). None before a map."""
        m = self.map
        return None if m is None else (m.occ_dist, m.origin_x, m.origin_y, m.resolution)

    def status(self) -> AmclStatus:
        pf = self.pf
        return AmclStatus(pf.sample_count, self.effective_sample_size, pf.cluster_count,
                          pf.converged, self.initial_pose_known, self.filter_updates,
                          self.resamples, pf.w_slow, pf.w_fast, pf.injection_probability(),
                          pf.last_injected, self.scans_dropped)
