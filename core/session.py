"""The Session: the one object that owns a running navlab system.

It owns the simulated clock, the topics, the TF buffer, the simulator and the components, and
runs the one loop: each ``step`` advances physics by one 10 ms tick and calls every component
whose period has elapsed. Headless scripts, the CLI, graders, tests and the GUI all drive it
through the same methods. Commands from other threads (the GUI) are queued with ``post`` and
applied between steps, so nothing races with the loop.

    >>> from core.session import Session
    >>> s = Session()                # the lab, the P3DX, seed 0
    >>> s.send_cmd_vel(0.5, 0.0)
    >>> s.run(2.0)
    >>> s.ground_truth_pose()
"""

from __future__ import annotations

import collections
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from core import validate
from core.clock import SimClock
from core.component import Scheduler, hz_to_period_ns
from core.estimation.ground_truth_localization import GroundTruthLocalization
from core.estimation.odometry_stack import OdometryStack, odometry_sets, wheel_block
from core.estimation.wheel_odometry import WheelOdometry
from core.geometry import Pose2D
from core.estimation.amcl import AmclNode
from core.estimation.slam import SlamToolboxNode
from core.io.map_saver import SavedMap, save_map as save_map_file
from core.io.map_server import load_map
from core.laser_geometry import project_laser
from core.messages import (NANOS_PER_SEC, Header, PoseWithCovarianceStamped, TFMessage, Time,
                           Twist, Vector3)
from core.nav.actions import GoalHandle
from core.nav.behavior_tree import NavContext
from core.nav.behavior_tree.teaching import TopicRobot
from core.nav.bt_navigator import BtNavigator
from core.nav.explore import ExploreGoal, ExploreServer
from core.nav.simple_commander import SimpleCommander
from core.nav.stack import Nav2Stack
from core.nav.wander import Wanderer, WanderNode
from core.parameter_sources import ParameterSources, ScenarioNav2Stack
from core.parameters import (LoadResult, NodeParameters, ParameterDescriptor, ParameterError,
                             ParameterNotDeclaredError, ParameterRegistry, SetParametersResult)
from core.parameters.rcl_interfaces import ParameterValue
from core.robot_description import load_robot_description
from core.scenario import (Scenario, ScenarioError, load_scenario, scenario_from_dict,
                           start_pose_warnings)
from core.sim.battery import Battery
from core.sim.encoders import ENCODER_NOISE_PRESETS
from core.sim.imu import IMU_NOISE_PRESETS, ImuPublisher
from core.sim.lidar import LIDAR_PRESETS
from core.sim.p3dx import P3DXParams
from core.sim.ros_interface import (BumperPublisher, CmdVelSubscriber, GroundTruthPublisher,
                                    JointStatePublisher, LaserScanPublisher)
from core.sim.ros_interface import COLLISION_COUNT_TOPIC, PEOPLE_TOPIC, people_poses
from core.sim.simulator import PersonSpec, SimConfig, Simulator
from core.sim.world import load_world
from core.tf import Buffer
from core.tf.robot_state_publisher import RobotStatePublisher, RobotStatePublisherNode
from core.topics import MessageInfo, TopicBus
from core.validate import CommandError

PHYSICS_RATE_HZ = 100
PHYSICS_DT_NS = NANOS_PER_SEC // PHYSICS_RATE_HZ


@dataclass
class SessionSnapshot:
    """What a viewer needs each frame, copied out of the loop (safe to read from another thread)."""

    time_sec: float
    robot_pose: Pose2D  # ground truth in map
    cmd_vel: tuple[float, float]
    wheel_angles: tuple[float, float]
    people: list[tuple[float, float, float]]  # (x, y, yaw) in map, from /people_markers
    scan_points: np.ndarray | None  # (N, 2) in the laser frame: /scan through project_laser
    collisions: int  # /sim/collision_count
    paused: bool


class Session(SimpleCommander):
    """A running system built from a scenario (default: the lab, the P3DX, seed 0)."""

    def __init__(self, scenario: Scenario | dict | str | Path | None = None, *,
                 seed: int | None = None) -> None:
        if scenario is None:
            scenario = Scenario()
        elif isinstance(scenario, dict):  # laid out as a scenario file, paths from the cwd
            scenario = scenario_from_dict(scenario)
        elif not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        if seed is not None:
            if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
                raise CommandError(f"Session: seed must be a non-negative integer, "
                                   f"got {validate.shown(seed)}")
            scenario.seed = seed
        self.scenario = scenario
        self.file_warnings = list(scenario.warnings)  # file:line, from every file read
        self.world = load_world(scenario.world, self.file_warnings)
        self.map = (load_map(scenario.map, warnings=self.file_warnings)
                    if scenario.map is not None else None)
        self.file_warnings += start_pose_warnings(scenario, self.world, self.map)
        self.robot_description = load_robot_description(scenario.robot)
        self._urdf_text = Path(scenario.robot).read_text(encoding="utf-8", errors="replace")
        self.parameter_sources = ParameterSources(scenario, self.file_warnings)
        self.odometry_sets = odometry_sets(scenario, self.file_warnings)  # the ekf file
        self._commands: collections.deque[tuple[Callable[..., Any], tuple]] = collections.deque()
        self.paused = False
        self._build()

    # --- construction ---------------------------------------------------------------------

    def _build(self) -> None:
        """Everything that runs: clock, topics, TF, the simulated robot and the Nav2 stack."""
        self.rng = np.random.default_rng(self.scenario.seed)  # the session's one RNG
        self.clock = SimClock()
        self.topics = TopicBus()
        self.tf = Buffer()
        self.topics.subscribe_with_info("/tf", self._on_tf)
        self.topics.subscribe_with_info("/tf_static", self._on_tf_static)
        self.scheduler = Scheduler()
        self.node_warnings: list[str] = []  # the nodes' own, rebuilt with them
        self._build_robot()
        self._build_navigation()
        self._build_parameters()
        self._task: GoalHandle | None = None
        if self.map is not None:
            self.topics.publish("/map", self.map, "map_server")
        if getattr(self, "recorder", None) is not None:
            self.recorder.attach()  # a reset: the recording goes on over the new topics
        self.scheduler.run_due(self.clock.now_ns)

    def _build_robot(self) -> None:
        """The simulator and the drivers a real P3DX would run (RosAria, lidar, odometry)."""
        scenario, desc = self.scenario, self.robot_description
        sp = self.world.start_pose
        start = scenario.start if scenario.start is not None else (sp.x, sp.y, sp.yaw)
        drive = P3DXParams(wheel_radius=desc.wheel_radius, wheel_separation=desc.wheel_separation)
        people = [PersonSpec(p.name, [tuple(w) for w in p.waypoints], p.speed, p.radius)
                  for p in self.world.people] if scenario.people else []
        self.sim = Simulator(SimConfig(
            polygons=self.world.collision_polygons(),
            footprint=[tuple(v) for v in desc.footprint], drive=drive,
            lidar=LIDAR_PRESETS[scenario.lidar],
            encoder_noise=ENCODER_NOISE_PRESETS[scenario.encoder_noise],
            start=start, people=people), self.rng)
        sources = self.parameter_sources
        self.robot_state_publisher = rsp = RobotStatePublisherNode(
            self.topics, RobotStatePublisher(desc), sources.block_for("/robot_state_publisher"),
            urdf_text=self._urdf_text, clock=self.clock.now)
        rsp.publish_static(self.clock.now())
        laser = self.tf.lookup_transform("base_footprint", "laser", Time())
        laser_offset = Pose2D.from_transform(laser.transform)
        self.laser_frame_offset = laser_offset
        CmdVelSubscriber(self.topics, self.sim, self.clock)
        self.wheel_odometry = WheelOdometry(
            self.topics, wheel_block(self.odometry_sets, sources, scenario.odometry),
            defaults={"wheel_radius": desc.wheel_radius, "wheel_separation": desc.wheel_separation})
        self.odometry = OdometryStack(scenario, sources, self.odometry_sets, self.topics, self.tf,
                                      self.now_ns)  # odom → base_footprint (scenario.odometry)
        self.node_warnings += self.odometry.warnings
        self._build_localization()
        self.imu: ImuPublisher | None = None  # /imu/data, when the scenario's ``imu`` is not off
        if scenario.imu != "off":
            self.imu = ImuPublisher(self.topics, self.sim.robot, IMU_NOISE_PRESETS[scenario.imu],
                                    self.rng)
            self.scheduler.add(self.imu)
        for component in (
            GroundTruthPublisher(self.topics, self.sim),
            JointStatePublisher(self.topics, self.sim),
            LaserScanPublisher(self.topics, self.sim,
                               (laser_offset.x, laser_offset.y, laser_offset.yaw)),
            BumperPublisher(self.topics, self.sim),
            Battery(self.topics),
        ):
            self.scheduler.add(component)
        for component in self.odometry.components():  # after the sensors it fuses
            self.scheduler.add(component)

    def _build_localization(self) -> None:
        """map → odom: the simulator's truth, or nav2_amcl (``self.amcl``) on the scenario's
        map, its parameters from the amcl block of every parameter source (file:line errors)."""
        scenario = self.scenario
        self.amcl: AmclNode | None = None
        self.slam: SlamToolboxNode | None = None
        if scenario.localization == "ground_truth":
            GroundTruthLocalization(self.topics, odom_topic=self.odometry.odom_topic)
        elif scenario.localization == "amcl":
            if scenario.map is None:
                raise ScenarioError(f"{scenario.where('localization')}: localization 'amcl' needs "
                                    f"a map (field 'map' is null); use ground_truth without one")
            self.amcl = AmclNode(self.topics, self.tf, self.rng,
                                 self.parameter_sources.block_for("/amcl"))
        elif scenario.localization == "slam":  # slam_toolbox; its map frame is the world's
            sp = self.world.start_pose
            start = scenario.start if scenario.start is not None else (sp.x, sp.y, sp.yaw)
            self.slam = SlamToolboxNode(self.topics, self.tf,
                                        self.parameter_sources.block_for("/slam_toolbox"),
                                        start_pose=start)
            self.scheduler.add(self.slam)

    def _build_navigation(self) -> None:
        """The Nav2 servers (if the scenario navigates) and the bt_navigator."""
        scenario, desc = self.scenario, self.robot_description
        self.nav: Nav2Stack | None = None
        context = None
        if scenario.navigation:
            self.nav = ScenarioNav2Stack(self.parameter_sources, self.topics, self.tf,
                                         np.asarray(desc.footprint))
            for component in self.nav.components():
                self.scheduler.add(component)
            context = NavContext(self.topics, self.tf, self.now_ns, self.nav)
        sources = self.parameter_sources  # the frames etc. come from /bt_navigator
        self.bt_navigator = BtNavigator(
            context, sources.block_for("/bt_navigator"),
            robot=TopicRobot(self.topics, self.now_ns), clock=self.now_ns,
            waypoint_follower_params=sources.block_for("/waypoint_follower"))
        self.node_warnings += self.bt_navigator.warnings
        for component in self.bt_navigator.components():
            self.scheduler.add(component)
        self.explorer: ExploreServer | None = None  # explore_lite as the 'explore' action
        if context is not None:
            self.explorer = ExploreServer(self.topics, self.tf, self.now_ns,
                                          self.bt_navigator.navigate_to_pose,
                                          sources.block_for("/explore"))
            self.node_warnings += self.explorer.warnings
            context.extra_servers["explore"] = self.explorer  # the Explore BT node's server
            self.scheduler.add(self.explorer)

    def _build_parameters(self) -> None:
        """``self.parameters``: every node's parameters, as ``ros2 param`` reaches them. Each
        node took its values from every parameter source when it was built (see
        core.parameter_sources); the scenario's overrides must name nodes and parameters
        that exist."""
        self.parameters = ParameterRegistry()
        for node in (self.robot_state_publisher, self.wheel_odometry):
            self.node_warnings += node.warnings
        if self.amcl is not None:
            self.node_warnings += self.amcl.warnings
            self.parameters.add(self.amcl.parameters)
        if self.slam is not None:
            self.node_warnings += self.slam.warnings
            self.parameters.add(self.slam.parameters)
        nav2 = self.nav.parameter_nodes() if self.nav is not None else []
        for interface in (self.robot_state_publisher.parameters, self.wheel_odometry.parameters,
                          *self.odometry.parameter_nodes(), *nav2, self.bt_navigator.parameters,
                          self.bt_navigator.waypoint_follower.parameters):
            self.parameters.add(interface)
        if self.explorer is not None:
            self.parameters.add(self.explorer.parameters)
        self.parameter_sources.check_overrides(self.parameters)

    def _on_tf(self, msg: TFMessage, info: MessageInfo) -> None:
        for transform in msg.transforms:
            self.tf.set_transform(transform, info.publisher or "unknown", False)

    def _on_tf_static(self, msg: TFMessage, info: MessageInfo) -> None:
        for transform in msg.transforms:
            self.tf.set_transform(transform, info.publisher or "unknown", True)

    # --- the loop -------------------------------------------------------------------------

    def step(self, dt: float | None = None) -> None:
        """Advance simulated time by ``dt`` seconds (default: one 10 ms physics tick; at
        least one tick, at most validate.MAX_DURATION_S)."""
        if dt is not None:
            dt = validate.duration("step", "dt", dt)
        ticks = 1 if dt is None else max(1, int(round(dt * PHYSICS_RATE_HZ)))
        for _ in range(ticks):
            self._apply_commands()
            self.sim.step(self.clock.now_ns, PHYSICS_DT_NS / NANOS_PER_SEC)
            self.clock.advance(PHYSICS_DT_NS)
            self.scheduler.run_due(self.clock.now_ns)

    def run(self, seconds: float) -> None:
        """Run for ``seconds`` of simulated time, as fast as the CPU allows."""
        self.step(validate.duration("run", "seconds", seconds))

    def post(self, command: Callable[..., Any], *args: Any) -> None:
        """Queue ``command(*args)`` to run between two steps (thread-safe; for the GUI)."""
        if not callable(command):
            raise CommandError(f"post: command must be callable, got {validate.shown(command)}")
        self._commands.append((command, args))

    def _apply_commands(self) -> None:
        while self._commands:
            command, args = self._commands.popleft()
            command(*args)

    def apply_pending(self) -> None:
        """Apply queued commands now (the GUI calls this while paused)."""
        self._apply_commands()

    # --- commands -------------------------------------------------------------------------

    def send_cmd_vel(self, linear_x: float, angular_z: float) -> None:
        """Publish a geometry_msgs/Twist on /cmd_vel (the robot clamps it to its limits)."""
        linear_x = validate.speed("send_cmd_vel", "linear_x", linear_x, "m/s")
        angular_z = validate.speed("send_cmd_vel", "angular_z", angular_z, "rad/s")
        self.topics.publish("/cmd_vel", Twist(linear=Vector3(linear_x, 0.0, 0.0),
                                              angular=Vector3(0.0, 0.0, angular_z)), "teleop")

    def drive(self, linear_x: float, angular_z: float, seconds: float) -> None:
        """Drive with (linear_x, angular_z) for ``seconds`` of simulated time, then stop.

        RosAria stops the robot 0.6 s after the last /cmd_vel (its watchdog), so a single
        ``send_cmd_vel`` moves it only briefly; like a teleop node this re-sends the Twist every
        0.1 s (10 Hz), runs the session meanwhile, and ends with one zero Twist. The robot's
        acceleration limits still apply: it ramps up, and it is still braking when this returns."""
        linear_x = validate.speed("drive", "linear_x", linear_x, "m/s")
        angular_z = validate.speed("drive", "angular_z", angular_z, "rad/s")
        seconds = validate.duration("drive", "seconds", seconds)
        period_ticks = PHYSICS_RATE_HZ // 10
        ticks = int(round(seconds * PHYSICS_RATE_HZ))
        for start in range(0, ticks, period_ticks):
            self.send_cmd_vel(linear_x, angular_z)
            self.step(min(period_ticks, ticks - start) / PHYSICS_RATE_HZ)
        self.send_cmd_vel(0.0, 0.0)

    def emergency_stop(self) -> None:
        """Stop the motors at once (the drive panel's red button)."""
        self.sim.robot.stop()

    def wander(self, enabled: bool = True, speed: float = 0.5, react_at: float = 1.3,
               stop_at: float = 0.8) -> None:
        """Roam the lab with core.nav.wander's scan-reactive wanderer, run as a node of the loop
        (``/cmd_vel`` every 0.1 s of simulated time, its steering from a child of ``rng``), so
        the drive is the same headless and on the page; ``enabled`` False removes it and sends
        one zero Twist. A reset removes it too."""
        if not isinstance(enabled, bool):
            raise CommandError(f"wander: enabled must be true or false, got {validate.shown(enabled)}")
        options = dict(speed=validate.number("wander", "speed", speed, 0.0, 2.0, "m/s"),
                       react_at=validate.number("wander", "react_at", react_at, 0.1, 10.0, "m"),
                       stop_at=validate.number("wander", "stop_at", stop_at, 0.0, 10.0, "m"))
        self.scheduler.remove(WanderNode.name)
        if not enabled:
            self.send_cmd_vel(0.0, 0.0)
            return
        driver = Wanderer(self.rng.spawn(1)[0], **options)
        period = hz_to_period_ns(WanderNode.rate_hz)
        self.scheduler.add(WanderNode(self.topics, driver),
                           (self.clock.now_ns // period + 1) * period)

    def set_robot_pose(self, x: float, y: float, yaw: float) -> None:
        """Pick the robot up and put it down at (x, y, yaw) in map (odometry does not notice).
        Refused outside the world's bounds and where the robot would overlap something."""
        x, y, yaw = validate.pose("set_robot_pose", x, y, yaw)
        polygons = self.world.collision_polygons()
        if polygons:
            x0, y0, x1, y1 = self.world.bounds
            validate.number("set_robot_pose", "x", x, x0, x1, "m", "(the world's bounds)")
            validate.number("set_robot_pose", "y", y, y0, y1, "m", "(the world's bounds)")
        blocker = self.sim.robot_blocked_at(x, y, yaw)
        if blocker is not None:
            raise CommandError(f"set_robot_pose: the robot at ({x:.2f}, {y:.2f}, {yaw:.2f}) would "
                               f"overlap {blocker}; pick a free pose")
        self.sim.robot.teleport(x, y, yaw)

    def add_obstacle(self, x: float, y: float, size_x: float = 0.6, size_y: float = 0.6,
                     yaw: float = 0.0) -> int:
        """Drop a box (centre, size in metres) into the world, e.g. to block a corridor.
        The lidar and the robot meet it; the map does not know it. Refused on the robot or a
        person, and beyond validate.MAX_OBSTACLES boxes."""
        x, y, yaw = validate.pose("add_obstacle", x, y, yaw)
        lo, hi = validate.MIN_OBSTACLE_SIZE_M, validate.MAX_OBSTACLE_SIZE_M
        size_x = validate.number("add_obstacle", "size_x", size_x, lo, hi, "m")
        size_y = validate.number("add_obstacle", "size_y", size_y, lo, hi, "m")
        if len(self.sim.obstacles) >= validate.MAX_OBSTACLES:
            raise CommandError(f"add_obstacle: the world holds {len(self.sim.obstacles)} obstacles "
                               f"already, the most there may be (clear_obstacles to start over)")
        c, s = math.cos(yaw), math.sin(yaw)
        corners = [(sx * size_x / 2, sy * size_y / 2) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        polygon = np.array([(x + c * u - s * v, y + s * u + c * v) for u, v in corners])
        try:
            return self.sim.add_obstacle(polygon)
        except ValueError as exc:  # on the robot or a person
            raise CommandError(f"add_obstacle: {exc}") from exc

    def obstacles(self) -> list[np.ndarray]:
        """The polygons of the boxes dropped with ``add_obstacle``."""
        return [p for _, p in self.sim.obstacles]

    def clear_obstacles(self) -> None:
        self.sim.clear_obstacles()

    def reset(self) -> None:
        """Start again from the scenario: time zero, same seed, same start."""
        self._commands.clear()
        self._build()

    # --- recording (ros2 bag record) ----------------------------------------------------------

    def record(self, path: str | Path, **options: Any):
        """Record the session's topics into the MCAP file ``path`` in ROS 2 types (CDR), as
        ``ros2 bag record``, until ``stop_recording`` (core.recording.Recorder; ``options``:
        topics, chunk_size, compression, flush_period_s). Refused while one is running."""
        from core.recording import Recorder

        if getattr(self, "recorder", None) is not None:
            raise CommandError(f"record: already recording to {self.recorder.path} "
                               f"(stop_recording first)")
        self.recorder = Recorder(self, path, **options)
        return self.recorder

    def stop_recording(self):
        """Close the running recording (its summary written); returns its RecordingStats,
        None when nothing was being recorded."""
        recorder, self.recorder = getattr(self, "recorder", None), None
        return recorder.stop() if recorder is not None else None

    # --- behavior trees (the BT panel and scripts) -------------------------------------------

    def load_tree(self, xml: str, file_name: str = "<editor>") -> None:
        """Validate ``xml`` in full and make it the running tree (a transaction).

        Raises core.bt.BTError (every diagnostic: file, line, column, node) and keeps the
        running tree if anything is wrong. Otherwise the bt_navigator decides where the tree
        belongs, from the blackboard keys its ports read (``BtNavigator.navigator_for``): a
        NavigateThroughPoses tree (``goals``) or a NavigateToPose tree (``goal``) becomes its
        navigator's tree, taking over a running task of that navigator between two ticks;
        a tree that reads neither starts running on its own (teaching trees), which is refused
        (CommandError) while a navigation task runs.
        """
        xml = validate.text("load_tree", "xml", xml)
        file_name = validate.text("load_tree", "file_name", file_name)
        loaded = self.bt_navigator.host.load(xml, file_name)
        self._install(loaded)

    def load_tree_file(self, path: str | Path) -> None:
        """``load_tree`` from a file (errors name the file)."""
        if not isinstance(path, (str, os.PathLike)):
            raise CommandError(f"load_tree_file: path must be a str or a path, "
                               f"got {validate.shown(path)}")
        self._install(self.bt_navigator.host.load_file(path))

    def _install(self, loaded) -> None:
        self.bt_navigator.install(loaded)

    @property
    def behavior_tree(self):
        """The core.bt Tree being shown: the navigating one, the free-running one, or the
        default navigation tree (None before any is loaded)."""
        loaded = self.bt_navigator.shown_tree()
        return loaded.tree if loaded is not None else None

    @property
    def behavior_tree_xml(self) -> str:
        loaded = self.bt_navigator.shown_tree()
        return loaded.xml if loaded is not None else ""

    @property
    def behavior_tree_source(self) -> str:
        loaded = self.bt_navigator.shown_tree()
        return loaded.source if loaded is not None else ""

    @property
    def behavior_tree_log(self):
        """The core.bt.monitor.StatusChangeLog of the shown tree (None if no tree)."""
        loaded = self.bt_navigator.shown_tree()
        return loaded.log if loaded is not None else None

    @property
    def behavior_tree_error(self) -> str:
        """The last tick-time error of the shown tree ("" if none): the tree was halted."""
        loaded = self.bt_navigator.shown_tree()
        return loaded.error if loaded is not None else ""

    def run_tree(self) -> None:
        """Start (or restart) the shown tree as a free run, without a navigation goal."""
        loaded = self.bt_navigator.shown_tree()
        if loaded is not None and self.bt_navigator.active_navigator() is None:
            self.bt_navigator.runner.start(loaded)

    def halt_tree(self) -> None:
        """Halt the free-running tree, or cancel the navigation task running one."""
        if self.bt_navigator.active_navigator() is not None:
            self.cancel_task()
        self.bt_navigator.runner.halt()

    def tick_tree_once(self) -> None:
        """One tick of the free-running tree (the panel's "step one tick" while paused)."""
        runner = self.bt_navigator.runner
        if runner.loaded is not None:
            if not runner.running:
                runner.start(runner.loaded)
            runner.tick()

    # --- parameters (ros2 param) ------------------------------------------------------------
    # From Python these run at once, which is between two steps; the page posts them.

    def list_nodes(self) -> list[str]:
        """The fully qualified names of the nodes with parameters (``ros2 node list``)."""
        return self.parameters.list_nodes()

    def list_parameters(self, node: str, prefixes: Iterable[str] = ()) -> list[str]:
        """The node's declared parameter names, sorted; with ``prefixes`` only those under
        one of them (``ros2 param list /controller_server --param-prefixes FollowPath``)."""
        prefixes = [validate.text("list_parameters", "prefix", p) for p in _names(prefixes)]
        return self._node("list_parameters", node).list_parameters(prefixes)

    def get_parameters(self, node: str, names: Iterable[str]) -> list[ParameterValue]:
        """The values of ``names`` (``ros2 param get``); an undeclared name is refused."""
        interface = self._node("get_parameters", node)
        return [self._declared("get_parameters", interface, n).get_parameter(n)
                for n in _names(names)]

    def describe_parameters(self, node: str, names: Iterable[str]) -> list[ParameterDescriptor]:
        """The rcl_interfaces descriptors of ``names`` (``ros2 param describe``)."""
        interface = self._node("describe_parameters", node)
        return [self._declared("describe_parameters", interface, n).describe_parameter(n)
                for n in _names(names)]

    def set_parameters(self, node: str, values: Mapping[str, Any]) -> list[SetParametersResult]:
        """Set each of ``values`` on its own (``ros2 param set``): one result per name, with
        ``successful`` and ``reason``; a refused one changes nothing."""
        return self._node("set_parameters", node).set_parameters(
            _values("set_parameters", values))

    def set_parameters_atomically(self, node: str, values: Mapping[str, Any]) -> SetParametersResult:
        """Set all of ``values`` or none: types and ranges, then the node's own checks, then
        the node applies them (re-plans, re-inflates, ... only what the change needs)."""
        return self._node("set_parameters_atomically", node).set_parameters_atomically(
            _values("set_parameters_atomically", values))

    def dump_parameters(self, node: str) -> str:
        """The node's parameters as a ROS 2 parameter file (``ros2 param dump``), which
        ``load_parameters`` and Nav2 read back."""
        return self.parameters.dump_yaml(self._node("dump_parameters", node).node_name)

    def load_parameters(self, path: str | Path) -> list[LoadResult]:
        """Apply a ROS 2 parameter file (``ros2 param load``): one atomic set per node the
        file names (wildcards apply), each a LoadResult with its result and the file's
        undeclared names (``file:line: node '/x' has no parameter 'y' (did you mean 'z'?)``).
        A node that refuses keeps all its values. Raises ParamsError for an unreadable file."""
        if not isinstance(path, (str, os.PathLike)):
            raise CommandError(f"load_parameters: path must be a str or a path, "
                               f"got {validate.shown(path)}")
        return self.parameters.load_file(path)

    def _node(self, command: str, node: Any) -> NodeParameters:
        node = validate.text(command, "node", node)
        try:
            return self.parameters.node(node)
        except ParameterNotDeclaredError as exc:
            raise CommandError(f"{command}: {exc}") from None

    @staticmethod
    def _declared(command: str, interface: NodeParameters, name: Any) -> NodeParameters:
        name = validate.text(command, "name", name)
        try:
            interface.describe_parameter(name)
        except ParameterNotDeclaredError as exc:
            raise CommandError(f"{command}: {exc}") from None
        return interface

    # --- the odometry filter (robot_localization's services) -----------------------------------

    def set_filter_pose(self, x: float, y: float, yaw: float,
                        variance: float = 1e-6) -> None:
        """robot_localization's ``set_pose`` service: the filter's pose becomes (x, y, yaw) in
        its world frame (odom), with ``variance`` on x, y and yaw; velocities are kept.
        Refused when the scenario's ``odometry`` runs no filter."""
        x, y, yaw = validate.pose("set_filter_pose", x, y, yaw)
        variance = validate.number("set_filter_pose", "variance", variance, 0.0, 1e6, "m², rad²")
        node = self._filter_node("set_filter_pose")
        msg = PoseWithCovarianceStamped(header=Header(stamp=self.clock.now(),
                                                      frame_id=node.config.world_frame))
        msg.pose.pose = Pose2D(x, y, yaw).to_pose()
        for i in (0, 7, 35):
            msg.pose.covariance[i] = variance
        node.set_pose(msg)

    def reset_filter(self) -> None:
        """robot_localization's ``reset`` service: the filter forgets its estimate and starts
        again from the next measurement."""
        self._filter_node("reset_filter").reset()

    def set_ab_filter(self, enabled: bool, overrides: Mapping[str, Any] | None = None,
                      kind: str | None = None):
        """A/B: run a second filter on the same inputs, with the running filter's parameters
        and ``overrides`` laid over them, publishing ``/odometry/filtered_b`` and no TF
        (core.estimation.odometry_stack). ``kind``: "ekf" (``ekf_filter_node_b``) or "ukf"
        (``ukf_filter_node_b``), fixed once built; None: the running filter's kind.
        ``enabled`` False stops it. Its parameters join the registry when it is first built
        (``set_parameters("/ekf_filter_node_b", ...)`` then works as for any node). A bad value
        or name raises CommandError with the parameter's reason and changes nothing. Returns
        the B node (None when disabled)."""
        if not isinstance(enabled, bool):
            raise CommandError(f"set_ab_filter: enabled must be true or false, "
                               f"got {validate.shown(enabled)}")
        self._filter_node("set_ab_filter")
        stack = self.odometry
        if not enabled:
            stack.disable_ab()
            if stack.filter_b is not None:
                self.scheduler.remove(stack.filter_b.name)
            return None
        values = _values("set_ab_filter", overrides if overrides is not None else {})
        was_running = stack.ab_enabled
        try:
            node, built = stack.enable_ab(values, kind)
        except ParameterError as exc:
            raise CommandError(f"set_ab_filter: {exc}") from None
        if built:
            self.parameters.add(node.parameters)
        if not was_running:  # on the first filter's beat: both fuse the same queue each tick
            period = hz_to_period_ns(node.rate_hz)
            self.scheduler.add(node, (self.clock.now_ns // period + 1) * period)
        return node

    def set_encoder_noise(self, preset: str) -> None:
        """Switch the wheel encoders' error model live (core.sim.encoders presets: ideal, low,
        medium, high); the odometry keeps its pose, the new errors apply from now on."""
        if preset not in ENCODER_NOISE_PRESETS:
            raise CommandError(f"set_encoder_noise: preset must be one of "
                               f"{', '.join(ENCODER_NOISE_PRESETS)}, got {validate.shown(preset)}")
        self.sim.encoders.noise = ENCODER_NOISE_PRESETS[preset]

    @property
    def encoder_noise(self) -> str:
        """The name of the encoders' running error model."""
        return self.sim.encoders.noise.name

    def _filter_node(self, command: str):
        node = self.odometry.filter
        if node is None:
            raise CommandError(f"{command}: odometry '{self.scenario.odometry}' runs no filter "
                               f"(scenario field 'odometry': ekf or ukf)")
        return node

    # --- localization: nav2_amcl's services, map_server's LoadMap, map_saver ------------------

    def reinitialize_global_localization(self) -> None:
        """nav2_amcl's ``reinitialize_global_localization`` (std_srvs/Empty): the particles
        spread uniformly over the map's free space, the filter then finds the robot as it
        drives. Refused unless the scenario's ``localization`` is amcl."""
        self._require_amcl("reinitialize_global_localization").reinitialize_global_localization()

    def request_nomotion_update(self) -> None:
        """nav2_amcl's ``request_nomotion_update`` (std_srvs/Empty): the next scan updates the
        filter although the robot has not moved ``update_min_d`` / ``update_min_a``."""
        self._require_amcl("request_nomotion_update").request_nomotion_update()

    def localization_status(self):
        """The amcl node's AmclStatus (particle count, effective sample size, converged, ...),
        None when the scenario localizes with ground truth."""
        return self.amcl.status() if self.amcl is not None else None

    def teleport_robot(self, x: float, y: float, yaw: float) -> None:
        """The kidnapped robot: put it down at (x, y, yaw) in map without telling odometry or
        AMCL (``set_robot_pose``'s checks: inside the world, not overlapping anything)."""
        try:
            self.set_robot_pose(x, y, yaw)
        except CommandError as exc:
            raise CommandError(str(exc).replace("set_robot_pose", "teleport_robot", 1)) from None

    def load_map(self, path: str | Path):
        """nav2_msgs/LoadMap on map_server: read ``path`` (a map YAML, map_server's rules) and
        serve it on /map at once; AMCL starts again from its last pose on it (as nav2_amcl's
        handleMapMessage) and the costmaps' static layers take it. A bad file raises MapError
        naming file and line, and the served map stays. The world the lidar sees is not
        changed. Returns the OccupancyGrid."""
        if not isinstance(path, (str, os.PathLike)):
            raise CommandError(f"load_map: path must be a str or a path, got {validate.shown(path)}")
        warnings: list[str] = []
        grid = load_map(path, warnings=warnings)
        self.file_warnings += warnings
        grid.header.stamp = self.clock.now()
        self.map = grid
        self.topics.publish("/map", grid, "map_server")
        return grid

    def save_map(self, path: str | Path, mode: str = "trinary", free_thresh: float = 0.25,
                 occupied_thresh: float = 0.65, image_format: str | None = None) -> SavedMap:
        """``map_saver_cli -f path``: write the map on /map as ``path.yaml`` + ``path.pgm``
        (``mode`` trinary, scale or raw; thresholds as map_saver, 0 = its default). Raises
        MapSaveError (a MapError) and writes nothing when the arguments are wrong."""
        if not isinstance(path, (str, os.PathLike)):
            raise CommandError(f"save_map: path must be a str or a path, got {validate.shown(path)}")
        grid = self.topics.latest("/map")
        if grid is None:
            raise CommandError("save_map: no map on /map (the scenario has none)")
        return save_map_file(grid, path, mode, free_thresh, occupied_thresh, image_format)

    def explore(self) -> GoalHandle:
        """Frontier exploration, as explore_lite (core.nav.explore): NavigateToPose to the
        best frontier of /map, again and again, until none is left; a task like go_to_pose
        (``is_task_complete``, ``run_until_complete``, ``cancel_task``, ``get_feedback`` gives
        an ExploreFeedback). Parameters: node ``/explore``."""
        if self.explorer is None:
            raise RuntimeError("navigation is off in this scenario (navigation: false)")
        self._task = self.explorer.send_goal(ExploreGoal())
        return self._task

    # --- slam_toolbox's services --------------------------------------------------------------

    def serialize_map(self, path: str | Path) -> Path:
        """slam_toolbox's ``serialize_map``: write the pose graph (navlab's .npz format, see
        core.estimation.slam.serialization); returns the path written."""
        if not isinstance(path, (str, os.PathLike)):
            raise CommandError(f"serialize_map: path must be a str or a path, got {validate.shown(path)}")
        return self._require_slam("serialize_map").serialize_map(path)

    def deserialize_map(self, path: str | Path,
                        initial_pose: tuple[float, float, float] | None = None) -> None:
        """slam_toolbox's ``deserialize_map``: replace the pose graph by a file's; the robot is
        at ``initial_pose`` (map) or where map → odom says. A bad file raises
        PoseGraphFileError naming file and key, and changes nothing."""
        if not isinstance(path, (str, os.PathLike)):
            raise CommandError(f"deserialize_map: path must be a str or a path, got {validate.shown(path)}")
        if initial_pose is not None:
            initial_pose = validate.pose("deserialize_map", *initial_pose)
        self._require_slam("deserialize_map").deserialize_map(path, initial_pose)

    def pause_new_measurements(self, paused: bool) -> None:
        """slam_toolbox's ``pause_new_measurements``: stop / resume processing scans."""
        if not isinstance(paused, bool):
            raise CommandError(f"pause_new_measurements: paused must be a bool, got {validate.shown(paused)}")
        self._require_slam("pause_new_measurements").pause_new_measurements(paused)

    def clear_changes(self) -> None:
        """slam_toolbox's ``clear_changes``: drop the pending interactive edits of the graph."""
        self._require_slam("clear_changes").clear_changes()

    def _require_slam(self, command: str) -> SlamToolboxNode:
        if self.slam is None:
            raise CommandError(f"{command}: the scenario's localization is "
                               f"'{self.scenario.localization}', not 'slam' (scenario field "
                               f"'localization')")
        return self.slam

    def _require_amcl(self, command: str) -> AmclNode:
        if self.amcl is None:
            raise CommandError(f"{command}: the scenario's localization is "
                               f"'{self.scenario.localization}', not 'amcl' (scenario field "
                               f"'localization')")
        return self.amcl

    # --- reading --------------------------------------------------------------------------

    @property
    def warnings(self) -> list[str]:
        """What the session could not do as the user's files asked (and did instead)."""
        return (self.file_warnings + (list(self.nav.warnings) if self.nav is not None else [])
                + self.node_warnings)

    @property
    def time(self) -> float:
        return self.clock.seconds()

    def subscribe(self, topic: str, callback: Callable[[Any], None]) -> None:
        """Call ``callback(msg)`` for each message on ``topic`` from now on (a latched topic
        replays its last one), as rclpy's create_subscription; ``reset`` forgets it."""
        topic = validate.text("subscribe", "topic", topic)
        if not callable(callback):
            raise CommandError(f"subscribe: callback must be callable, got {validate.shown(callback)}")
        self.topics.subscribe(topic, callback)

    def run_scenario(self, progress: Callable[[Any], None] | None = None):
        """Carry out the scenario's task, events and end condition (core.run_scenario) from
        now, and return its RunResults; ``progress(state)`` is called about every simulated
        half second."""
        from core.run_scenario import ScenarioRun

        return ScenarioRun(self).run(progress)

    def latest(self, topic: str) -> Any:
        """The last message published on ``topic`` (None if none yet)."""
        topic = validate.text("latest", "topic", topic)
        return self.topics.latest(topic)

    def now_ns(self) -> int:
        return self.clock.now_ns

    def ground_truth_pose(self) -> Pose2D:
        """The robot's true pose (base_footprint in map), from the simulator."""
        return Pose2D(*self.sim.robot.pose())

    def snapshot(self) -> SessionSnapshot:
        """What a viewer needs now. The people, the scan and the collision count come from the
        topics a viewer subscribes to (/people_markers, /scan, /sim/collision_count); the
        robot's pose, speed and wheel angles are the simulator's truth, as ground_truth_pose."""
        scan = self.topics.latest("/scan")
        count = self.topics.latest(COLLISION_COUNT_TOPIC)
        robot = self.sim.robot
        return SessionSnapshot(
            time_sec=self.clock.seconds(), robot_pose=self.ground_truth_pose(),
            cmd_vel=(robot.linear, robot.angular),
            wheel_angles=(robot.left_wheel_angle, robot.right_wheel_angle),
            people=people_poses(self.topics.latest(PEOPLE_TOPIC)),
            scan_points=project_laser(scan) if scan is not None else None,
            collisions=count.data if count is not None else 0, paused=self.paused)


def _names(names: Any) -> list[Any]:
    """A name or an iterable of names, as a list (a lone string is one name)."""
    if isinstance(names, str):
        return [names]
    if not isinstance(names, Iterable):
        raise CommandError(f"expected a parameter name or a list of names, got {validate.shown(names)}")
    return list(names)


def _values(command: str, values: Any) -> dict[str, Any]:
    if not isinstance(values, Mapping):
        raise CommandError(f"{command}: values must be a mapping of parameter names to values, "
                           f"got {validate.shown(values)}")
    for name in values:
        validate.text(command, "parameter name", name)
    return dict(values)
