"""A headless run of a scenario: its task, timed events and end condition, and the results.

    >>> from core import Session
    >>> results = Session("scenarios/seed_report.yaml").run_scenario()
    >>> results.success, results.estimates["/amcl_pose"].ate_rmse_m
    >>> results.write("out/")          # results.json, trajectories.csv and the PNG plots

:class:`ScenarioRun` steps the session tick by tick (10 ms), drops the scenario's obstacles
and kidnaps the robot at their times, starts the task (core.scenario_task) and ends when the
task does (``end: task``) or at ``duration``. Every 0.1 s of simulated time it samples the
true pose and each estimate — wheel odometry ``/RosAria/pose``, lidar odometry
``/laser_odom``, the fused ``/odometry/filtered``, AMCL's ``/amcl_pose``, slam_toolbox's
``/pose`` — and scores them:

Each estimate is compared with the true pose at its message's stamp (AMCL and SLAM publish
only after an update, so the latest message may be a second old).

* ATE (absolute trajectory error): the RMS position error over the run. Odom-frame estimates
  are anchored at the true start pose (as bench/odometry.py does), with no further alignment,
  so the drift counts; map-frame estimates (AMCL) are compared as they are.
* RPE (relative pose error, Sturm et al., "A Benchmark for the Evaluation of RGB-D SLAM
  Systems", IROS 2012): over every pair of samples ``RPE_DELTA_S`` apart, the error of the
  estimated motion against the true motion, ``(T_i⁻¹ T_j)⁻¹ (E_i⁻¹ E_j)``: RMS of its
  translation (m) and of its rotation (degrees).

Results hold no wall-clock time: the same scenario and seed give the same results.json.
"""

from __future__ import annotations

import collections
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from core.geometry import Pose2D
from core.messages import NANOS_PER_SEC
from core.nav.actions import TaskResult
from core.scenario import ScenarioError
from core.scenario_task import KidnapEvent, ObstacleEvent
from core.sim.ros_interface import COLLISION_COUNT_TOPIC
from core.validate import CommandError

if TYPE_CHECKING:
    from core.messages import OccupancyGrid
    from core.session import Session

SAMPLE_PERIOD_TICKS = 10  # 0.1 s at the session's 100 Hz physics
TRUTH_HISTORY_TICKS = 3000  # 30 s of true poses, to score each estimate at its own stamp
PROGRESS_PERIOD_S = 0.5
RPE_DELTA_S = 1.0
# name in results -> topic (nav_msgs/Odometry or PoseWithCovarianceStamped)
ESTIMATES = {"wheel_odometry": "/RosAria/pose", "lidar_odometry": "/laser_odom",
             "filtered": "/odometry/filtered", "amcl": "/amcl_pose", "slam": "/pose"}


class RunError(ScenarioError):
    """The scenario cannot be carried out as written (names the file, line and field)."""


def navlab_version() -> str:
    """The installed navlab's version (pyproject's), ``0+unknown`` when not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("navlab")
    except PackageNotFoundError:
        return "0+unknown"


@dataclass
class EstimateErrors:
    """How far one estimate was from ground truth over the run."""

    topic: str
    frame: str  # the estimate's frame: odom (anchored at the true start) or map
    samples: int
    ate_rmse_m: float
    ate_max_m: float
    final_error_m: float
    rpe_trans_rmse_m: float  # over RPE_DELTA_S
    rpe_rot_rmse_deg: float


@dataclass
class Trajectories:
    """The samples the errors and plots come from: ``times`` (s), ``truth`` (N, 3: x, y, yaw
    in map), ``estimates`` name -> (N, 3) in map (NaN before the first message), and
    ``truth_at_stamp`` name -> (N, 3): the true pose at the stamp of the message sampled
    (absent: ``truth``)."""

    times: np.ndarray
    truth: np.ndarray
    estimates: dict[str, np.ndarray]
    truth_at_stamp: dict[str, np.ndarray] = field(default_factory=dict)

    def reference(self, name: str) -> np.ndarray:
        """The true poses estimate ``name`` is scored against."""
        return self.truth_at_stamp.get(name, self.truth)

    def position_errors(self, name: str) -> np.ndarray:
        e, t = self.estimates[name], self.reference(name)
        return np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])


@dataclass
class RunResults:
    """What a headless run gives back (``results.json``: everything but the trajectories)."""

    scenario: str
    scenario_file: str | None
    seed: int
    navlab_version: str
    task: str  # the task's kind, or "none"
    outcome: str  # succeeded | failed | canceled | timed_out | completed (no task)
    success: bool
    sim_time_s: float
    path_length_m: float
    collisions: int
    recoveries: int
    goals_total: int
    goals_reached: int
    final_goal_error_m: float | None  # true distance from the last goal at the end
    error_codes: list[int]  # one per navigation task that ended (0: none)
    error_messages: list[str]
    estimates: dict[str, EstimateErrors]
    map_iou: float | None  # free-space IoU of /map against the lab's map, when mapping
    events: list[str]  # what was dropped / done when
    trajectories: Trajectories | None = field(default=None, repr=False, compare=False)
    final_map: Any = field(default=None, repr=False, compare=False)  # the last /map
    obstacles: list[list[list[float]]] = field(default_factory=list)  # polygons dropped
    goals: list[list[float]] = field(default_factory=list)  # x, y, yaw of each goal

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("trajectories")
        out.pop("final_map")
        return out

    def to_json(self) -> str:
        """Sorted keys, floats as Python writes them: the same run gives the same text."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True, allow_nan=False,
                          default=_json_default) + "\n"

    def write(self, out_dir: str | Path, plots: bool = True, grid: "OccupancyGrid | None" = None
              ) -> list[Path]:
        """Write ``results.json``, ``trajectories.csv`` and (``plots``) the PNG plots into
        ``out_dir`` (created); ``grid`` is the map drawn under the trajectories."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = [out / "results.json"]
        written[0].write_text(self.to_json(), encoding="utf-8")
        if self.trajectories is not None:
            written.append(_write_csv(self.trajectories, out / "trajectories.csv"))
            if plots:
                from core.io.run_plots import write_plots

                written += write_plots(self, grid if grid is not None else self.final_map, out)
        return written


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON: {type(value).__name__}")


def _write_csv(traj: Trajectories, path: Path) -> Path:
    names = list(traj.estimates)
    cols = [traj.times[:, None], traj.truth] + [traj.estimates[n] for n in names]
    header = ["t", "truth_x", "truth_y", "truth_yaw"] + [f"{n}_{a}" for n in names
                                                          for a in ("x", "y", "yaw")]
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(header), comments="",
               fmt="%.6g")
    return path


@dataclass
class RunState:
    """What a progress display shows."""

    sim_time_s: float
    duration_s: float
    task_state: str  # e.g. "goal 2/4: running", "succeeded"
    recoveries: int
    collisions: int
    done: bool


# --- scoring ----------------------------------------------------------------------------------


def estimate_errors(topic: str, frame: str, traj: Trajectories, name: str,
                    delta_s: float = RPE_DELTA_S) -> EstimateErrors | None:
    """ATE and RPE of ``traj.estimates[name]`` against the truth, over the samples where the
    estimate exists (None when it never did)."""
    est, truth, times = traj.estimates[name], traj.reference(name), traj.times
    ok = np.isfinite(est[:, 0])
    if not ok.any():
        return None
    e, t, ts = est[ok], truth[ok], times[ok]
    d = np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])
    trans, rot = [], []
    j = 0
    for i in range(len(ts)):
        while j < len(ts) and ts[j] < ts[i] + delta_s - 1e-9:
            j += 1
        if j >= len(ts):
            break
        true_motion = Pose2D(*t[i]).inverse().compose(Pose2D(*t[j]))
        est_motion = Pose2D(*e[i]).inverse().compose(Pose2D(*e[j]))
        err = true_motion.inverse().compose(est_motion)
        trans.append(math.hypot(err.x, err.y))
        rot.append(abs(math.degrees(err.yaw)))
    rms = (lambda v: float(np.sqrt(np.mean(np.square(v)))) if len(v) else 0.0)
    return EstimateErrors(topic=topic, frame=frame, samples=int(ok.sum()),
                          ate_rmse_m=rms(d), ate_max_m=float(d.max()), final_error_m=float(d[-1]),
                          rpe_trans_rmse_m=rms(trans), rpe_rot_rmse_deg=rms(rot))


def map_iou(estimate: "OccupancyGrid", truth: "OccupancyGrid", free_below: int = 25) -> float:
    """Intersection over union of the free space (cells < ``free_below``, known) of
    ``estimate`` and ``truth``, on ``truth``'s cells (each looked up in ``estimate`` at its
    centre; both maps axis-aligned)."""
    ti, ei = truth.info, estimate.info
    t = np.asarray(truth.data, dtype=np.int16).reshape(ti.height, ti.width)
    e = np.asarray(estimate.data, dtype=np.int16).reshape(ei.height, ei.width)
    ys, xs = np.mgrid[0:ti.height, 0:ti.width]
    wx = ti.origin.position.x + (xs + 0.5) * ti.resolution
    wy = ti.origin.position.y + (ys + 0.5) * ti.resolution
    ex = np.floor((wx - ei.origin.position.x) / ei.resolution).astype(int)
    ey = np.floor((wy - ei.origin.position.y) / ei.resolution).astype(int)
    inside = (ex >= 0) & (ex < ei.width) & (ey >= 0) & (ey < ei.height)
    looked = np.full(t.shape, -1, dtype=np.int16)
    looked[inside] = e[ey[inside], ex[inside]]
    free_t = (t >= 0) & (t < free_below)
    free_e = (looked >= 0) & (looked < free_below)
    union = np.count_nonzero(free_t | free_e)
    return float(np.count_nonzero(free_t & free_e) / union) if union else 0.0


# --- the run ----------------------------------------------------------------------------------


class ScenarioRun:
    """Carries out ``session.scenario``'s task, events and end condition from the session's
    present state. ``advance(seconds)`` steps part of the way (for a progress bar); ``run``
    goes to the end; ``results()`` scores what happened."""

    def __init__(self, session: "Session") -> None:
        self.session = session
        sc = session.scenario
        self.scenario = sc
        self.task = sc.task
        self.start_ns = session.clock.now_ns
        self.end_ns = self.start_ns + int(round(sc.duration * NANOS_PER_SEC))
        order = sorted(range(len(sc.events)), key=lambda i: sc.events[i].at)
        self._events = [(i, sc.events[i]) for i in order]
        self._event_log: list[str] = []
        self._goals = self._goal_list()
        self._goal_index = 0
        self._handle = None
        self._legs: list[tuple[Any, int]] = []  # (goal handle, most recoveries seen)
        self.error_codes: list[int] = []
        self.error_messages: list[str] = []
        self.goals_reached = 0
        self.outcome = "running"
        self.done = False
        self._ticks = 0
        self._path = 0.0
        self._last = session.ground_truth_pose()
        self._start_pose = self._last
        self._collisions0 = self._collision_count()
        self._times: list[float] = []
        self._truth: list[tuple[float, float, float]] = []
        self._est: dict[str, list[tuple[float, float, float]]] = {n: [] for n in ESTIMATES}
        self._est_truth: dict[str, list[tuple[float, float, float]]] = {n: [] for n in ESTIMATES}
        self._history: dict[int, tuple[float, float, float]] = {}
        self._history_order: collections.deque[int] = collections.deque()
        self._remember(session.clock.now_ns, self._last)
        self._frames: dict[str, str] = {}
        self._started = False
        self._task_ended = False

    # --- the task ---

    def _goal_list(self) -> list[tuple[float, float, float]]:
        task = self.task
        if task is None:
            return []
        if task.kind == "goal":
            return [task.pose]
        return list(getattr(task, "poses", []))

    def _start_task(self) -> None:
        s, task = self.session, self.task
        self._started = True
        if task is None:
            return
        where = self.scenario.where("task")
        try:
            if task.kind in ("goal", "goals"):
                self._send_goal()
            elif task.kind == "waypoints":
                self._handle = s.follow_waypoints(self._goals)
            elif task.kind == "through_poses":
                self._handle = s.go_through_poses(self._goals, _tree(task))
            elif task.kind == "explore":
                explore = getattr(s, "explore", None)
                if explore is None:
                    raise RunError(f"{where}: task 'explore' is not available: this navlab has no "
                                   f"frontier exploration (Session.explore)")
                self._handle = explore()
            elif task.kind == "tree":
                s.load_tree_file(task.tree)
                runner = s.bt_navigator.runner
                if runner.loaded is None or s.behavior_tree_source != str(task.tree):
                    raise RunError(f"{where}: tree {task.tree} is a navigation tree (its ports "
                                   f"read a goal); give it to a goal task as its 'tree'")
                s.run_tree()
        except (RuntimeError, CommandError) as exc:  # navigation: false, a refused goal
            raise RunError(f"{where}: {exc}") from None

    def _send_goal(self) -> None:
        x, y, yaw = self._goals[self._goal_index]
        self._handle = self.session.go_to_pose(x, y, yaw, _tree(self.task))

    def _task_over(self) -> bool:
        """Poll the task; True once it has ended (its outcome recorded)."""
        s, task = self.session, self.task
        if task is None:
            return False
        if task.kind == "tree":
            runner = s.bt_navigator.runner
            if runner.running:
                return False
            status = runner.last_status.name
            self.outcome = "succeeded" if status == "SUCCESS" else "failed"
            if s.behavior_tree_error:
                self.error_messages.append(s.behavior_tree_error)
            return True
        handle = self._handle
        if handle is None or not hasattr(handle, "is_active"):
            return False  # explore without a handle: runs to the end
        self._track_recoveries()
        if handle.is_active:
            return False
        result = TaskResult.of(handle)
        code = int(getattr(handle.result, "error_code", 0) or 0) if handle.result else 0
        self.error_codes.append(code)
        message = getattr(handle.result, "error_msg", "") if handle.result else ""
        if message:
            self.error_messages.append(message)
        if task.kind == "goals":
            if result is TaskResult.SUCCEEDED:
                self.goals_reached += 1
                self._goal_index += 1
                if self._goal_index < len(self._goals):
                    self._send_goal()
                    return False
        elif task.kind == "waypoints":
            missed = list(getattr(handle.feedback, "missed_waypoints", []) or [])
            self.goals_reached = len(self._goals) - len(missed)
            if result is TaskResult.SUCCEEDED and missed:
                self.outcome = "failed"
                self.error_messages.append(f"missed waypoints {missed}")
                return True
        elif result is TaskResult.SUCCEEDED:
            self.goals_reached = len(self._goals)
        self.outcome = {TaskResult.SUCCEEDED: "succeeded",
                        TaskResult.CANCELED: "canceled"}.get(result, "failed")
        return True

    def _track_recoveries(self) -> None:
        fb = self.session.get_navigation_feedback()
        if fb is None:
            return
        nav = self.session.bt_navigator
        leg = (nav.navigate_to_pose.current or nav.navigate_through_poses.current or self._handle)
        for k, (handle, most) in enumerate(self._legs):
            if handle is leg:
                self._legs[k] = (handle, max(most, fb.number_of_recoveries))
                return
        self._legs.append((leg, fb.number_of_recoveries))

    def _task_state(self) -> str:
        task = self.task
        if task is None:
            return "no task" if not self.done else "completed"
        if self.done:
            return self.outcome
        if task.kind == "goals":
            return f"goal {self._goal_index + 1}/{len(self._goals)}: running"
        return f"{task.kind}: running"

    # --- events ---

    def _fire_events(self) -> None:
        s = self.session
        now = (s.clock.now_ns - self.start_ns) / NANOS_PER_SEC
        while self._events and self._events[0][1].at <= now + 1e-9:
            i, ev = self._events.pop(0)
            where = self.scenario.where(f"events[{i}]")
            try:
                if isinstance(ev, ObstacleEvent):
                    s.add_obstacle(ev.center[0], ev.center[1], ev.size[0], ev.size[1], ev.yaw)
                    self._event_log.append(f"{now:.2f} s: obstacle {ev.size[0]:g} x {ev.size[1]:g} m "
                                           f"at ({ev.center[0]:g}, {ev.center[1]:g})")
                elif isinstance(ev, KidnapEvent):
                    s.teleport_robot(*ev.pose)
                    self._last = s.ground_truth_pose()  # a jump, not a path
                    self._event_log.append(f"{now:.2f} s: kidnapped to ({ev.pose[0]:g}, "
                                           f"{ev.pose[1]:g}, {math.degrees(ev.pose[2]):g}°)")
            except CommandError as exc:
                raise RunError(f"{where}: at {ev.at:g} s: {exc}") from None

    # --- sampling ---

    def _collision_count(self) -> int:
        msg = self.session.topics.latest(COLLISION_COUNT_TOPIC)
        return int(msg.data) if msg is not None else 0

    def _remember(self, now_ns: int, pose: Pose2D) -> None:
        self._history[now_ns] = (pose.x, pose.y, pose.yaw)
        self._history_order.append(now_ns)
        if len(self._history_order) > TRUTH_HISTORY_TICKS:
            self._history.pop(self._history_order.popleft(), None)

    def _sample(self) -> None:
        s = self.session
        truth = s.ground_truth_pose()
        now = (truth.x, truth.y, truth.yaw)
        self._times.append((s.clock.now_ns - self.start_ns) / NANOS_PER_SEC)
        self._truth.append(now)
        for name, topic in ESTIMATES.items():
            msg = s.topics.latest(topic)
            if msg is None:
                self._est[name].append((math.nan,) * 3)
                self._est_truth[name].append(now)
                continue
            self._est_truth[name].append(self._history.get(msg.header.stamp.nanoseconds(), now))
            pose = Pose2D.from_pose(msg.pose.pose)
            frame = msg.header.frame_id or "odom"
            self._frames.setdefault(name, frame)
            if frame != "map":  # odom: anchored at the true start pose
                pose = self._start_pose.compose(pose)
            self._est[name].append((pose.x, pose.y, pose.yaw))

    # --- stepping ---

    def advance(self, seconds: float) -> RunState:
        """Step up to ``seconds`` of simulated time (less if the run ends) and return the state."""
        s = self.session
        stop_ns = s.clock.now_ns + int(round(seconds * NANOS_PER_SEC))
        if not self._started:
            self._fire_events()
            self._start_task()
            self._sample()
        while not self.done and s.clock.now_ns < stop_ns:
            s.step()
            self._ticks += 1
            pose = s.ground_truth_pose()
            self._path += math.hypot(pose.x - self._last.x, pose.y - self._last.y)
            self._last = pose
            self._remember(s.clock.now_ns, pose)
            self._fire_events()
            if self._ticks % SAMPLE_PERIOD_TICKS == 0:
                self._sample()
            if not self._task_ended and self._task_over():
                self._task_ended = True
            if self._task_ended and self.scenario.end == "task":
                self.done = True
            if s.clock.now_ns >= self.end_ns:
                self._finish_at_duration()
        return self.state()

    def _finish_at_duration(self) -> None:
        self.done = True
        if self.outcome != "running":
            return
        explore = self.task is not None and self.task.kind == "explore"
        if self.task is None or (explore and not hasattr(self._handle, "is_active")):
            self.outcome = "completed"
            return
        if explore and self.scenario.end == "duration":  # mapping for a while is the plan
            self.outcome = "completed"
            self.session.cancel_task()
            return
        self.outcome = "timed_out"
        if self.task.kind == "tree":
            self.session.halt_tree()
        else:
            self.session.cancel_task()
        self.error_messages.append(f"still running after the duration, {self.scenario.duration:g} s")

    def state(self) -> RunState:
        s = self.session
        return RunState(sim_time_s=(s.clock.now_ns - self.start_ns) / NANOS_PER_SEC,
                        duration_s=self.scenario.duration, task_state=self._task_state(),
                        recoveries=self.recoveries, collisions=self._collision_count() - self._collisions0,
                        done=self.done)

    @property
    def recoveries(self) -> int:
        return sum(most for _, most in self._legs)

    def run(self, progress: Callable[[RunState], None] | None = None) -> RunResults:
        """Run to the end; ``progress(state)`` every PROGRESS_PERIOD_S simulated seconds."""
        while not self.done:
            state = self.advance(PROGRESS_PERIOD_S)
            if progress is not None:
                progress(state)
        return self.results()

    # --- results ---

    def results(self) -> RunResults:
        s, sc = self.session, self.scenario
        if not self._times or self._times[-1] < (s.clock.now_ns - self.start_ns) / NANOS_PER_SEC:
            self._sample()  # the final instant
        traj = Trajectories(np.asarray(self._times), np.asarray(self._truth).reshape(-1, 3),
                            {n: np.asarray(v).reshape(-1, 3) for n, v in self._est.items()},
                            {n: np.asarray(v).reshape(-1, 3) for n, v in self._est_truth.items()})
        estimates = {}
        for name, topic in ESTIMATES.items():
            errors = estimate_errors(topic, self._frames.get(name, "odom"), traj, name)
            if errors is not None:
                estimates[name] = errors
        traj.estimates = {n: traj.estimates[n] for n in estimates}
        traj.truth_at_stamp = {n: traj.truth_at_stamp[n] for n in estimates}
        task = self.task
        no_goal_task = task is None or task.kind in ("explore", "tree")
        return RunResults(
            scenario=sc.name, scenario_file=str(sc.source) if sc.source is not None else None,
            seed=sc.seed, navlab_version=navlab_version(),
            task=task.kind if task is not None else "none", outcome=self.outcome,
            success=self.outcome in ("succeeded", "completed"),
            sim_time_s=round((s.clock.now_ns - self.start_ns) / NANOS_PER_SEC, 3),
            path_length_m=self._path, collisions=self._collision_count() - self._collisions0,
            recoveries=self.recoveries, goals_total=0 if no_goal_task else len(self._goals),
            goals_reached=self.goals_reached, error_codes=self.error_codes,
            final_goal_error_m=(math.hypot(self._goals[-1][0] - traj.truth[-1, 0],
                                           self._goals[-1][1] - traj.truth[-1, 1])
                                if self._goals and not no_goal_task else None),
            error_messages=self.error_messages, estimates=estimates, map_iou=self._map_iou(),
            events=self._event_log, trajectories=traj, final_map=s.topics.latest("/map"),
            obstacles=[np.asarray(p).round(6).tolist() for p in s.obstacles()],
            goals=[[float(v) for v in g] for g in self._goals])

    def _map_iou(self) -> float | None:
        """Free-space IoU of the /map a mapper built against the lab's map_server map (the
        world's own); None unless the scenario maps (``map: null``)."""
        if self.scenario.map is not None:
            return None
        grid = self.session.topics.latest("/map")
        if grid is None:
            return None
        from core import paths
        from core.io.map_server import load_map

        truth_file = paths.MAPS / "lab.yaml"
        if Path(self.scenario.world).resolve() != (paths.MAPS / "lab_world.yaml").resolve():
            return None  # no reference map for another world
        return map_iou(grid, load_map(truth_file))


def _tree(task: Any) -> str | None:
    tree = getattr(task, "tree", None)
    return str(tree) if tree is not None else None
