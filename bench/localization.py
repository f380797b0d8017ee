"""Localization benchmark: nav2_amcl on the lab map, against the simulator's ground truth.

    python bench/localization.py [--seeds 20] [--first-seed 0] [--jobs 1] [--profile lab|nav2]
                                 [--set name=value ...] [--only tracking,global,kidnap,timing,rtf]
                                 [--cprofile] [--odometry ekf|wheel] [--undo-map-quirk]
                                 [--doors-shut-in-map] [--driver navigate|wander]
                                 [--nav-doors open|shut]

For each seed of global, kidnap (and tracking with ``--driver wander``), a session of the lab
(people walking, outer doors shut) with a scan-reactive wanderer at up to 0.5 m/s, and an
``amcl`` node beside it (its map → odom on a side topic, so the ground-truth localization keeps
driving nothing else). Tracking by default drives with the navigation stack instead (see
"Tracking while navigating" below: the issue's target is "while navigating"). AMCL's map is maps/lab.yaml, whose
doorways are open although the bench shuts the doors: the robot starts 1 m from the main door,
and about a tenth of its beams (on the shut door) have no counterpart in the map during the
first seconds of global localization, when the true pose and the lab's 180° alias (about
(5.9, 3.7): the main door corner ↔ the store room corner) are told apart.
``--doors-shut-in-map`` draws the shut doors into AMCL's map (:func:`map_with_boxes`). Measured
2026-12-24 (seeds 0-39, one run each), open against shut in the map: global 32/40 against
30/40 (different seeds fail: 5, 6, 12, 20, 27, 30, 32, 39 against 4, 5, 13, 14, 18, 27, 28, 35,
36, 39, all on that alias), kidnap 35/40 both, tracking (0-19) 5.3 cm / 1.79° against
5.4 cm / 1.83°: no gain, so the default stays the map as it is:

1. tracking: start 0.5 m / 20° off (covariance 0.5², 0.5², (π/12)²), drive 90 s; convergence
   time (error < 0.15 m and < 5° for 3 s) and RMS position / yaw error after convergence of two
   estimates:

   * *composed* — the estimate the robot uses: map → odom (AMCL, from its last update) ·
     odom → base (the EKF, now), every 0.1 s. It adds to AMCL's own error the odometry's
     increment since AMCL's last update (0.1 m / 0.1 rad ago at most), so the EKF's yaw lag while
     turning shows here. The issue's target (≤ 5 cm / 2°) is on this one;
   * *at updates* — each ``/amcl_pose`` (published on every resample) against the truth at its
     scan's stamp: what nav2_amcl itself gets right, without the odometry since;

   and, as a diagnostic beside them, the seconds the wanderer held the robot fast (asked for
   ≥ 25 cm in 1 s, moved < 5 cm: wedged against a table or a person, wheels slipping, the robot
   turned by contact), where AMCL, as nav2, does not update without odometry motion and only
   the composed estimate's error grows, with the composed yaw over the other samples; and the
   error at the updates taken apart (:func:`decomposition`): mean and spread per map axis,
   along / across the heading and yaw, driving straight and turning. Measured 2026-12-24
   (seeds 0-19, 3507 poses, 5.3 cm RMS): constant (-3.0, -2.2) cm in map (the quirk's
   (-2.5, -2.5) and -0.5 / +0.3 cm more), -1.3 cm along the heading (behind) and +1.3 cm
   across (left), and a spread of 2.1 / 2.2 cm along / across driving straight, 2.5 / 2.4 cm
   turning; yaw -0.04 ± 1.10° straight, +1.61 ± 2.50° turning (the EKF's yaw lag). The
   heading-fixed part is not the odometry's: with ``odometry: ground_truth``, the quirk undone
   and the filter started on the truth (seeds 3, 10) AMCL still sits 1.8 cm behind and 1.0 cm
   left while moving (yaw +0.28°; the same with resample_interval 1 or alpha3 0.05), and with
   all alphas 0 and a flat likelihood it tracks exactly (the motion model and the TF timing
   add nothing). A scan cast at the true pose (quirk undone) has its likelihood's mean (f³⁰,
   true yaw) 1.2-1.5 cm left of the truth, whichever side the nearest wall is on and without
   people too, and none along the heading or in yaw. The scan itself is right (at rest at the
   start pose its west, east, south and north ranges are the world's to a few mm), and about
   half of the offset is the likelihood field's: distances run from cell centres, so the free
   cell before a wall face counts one cell (5 cm) off it and an end point scores best inside
   the wall's cells, pulling the pose towards the side where most beams meet walls (the
   wanderer's more frequent right turns keep the outer walls on its left); with the distances
   measured to the cells' faces instead (a diagnostic, not nav2's) the offset is 0.8 cm. nav2's
   distance map is built the same way, so this stays. The lag along the heading is nav2_amcl's
   filter dynamics, not a timing error (measured 2026-12-24, ground-truth odometry, quirk
   undone, started on the truth, seeds 0-19, 6055 updates, lag -1.6 cm, across +1.2 cm). It
   does not grow with speed: -2.3, -2.2, -2.1, -1.5 cm at 0.16, 0.28, 0.40, 0.50 m/s (a time
   offset τ gives v·τ; the decomposition prints the lag by speed and the across part by turn
   side). The timing is right: each /scan is cast from the pose at its stamp (its ranges
   against noise-free casts: 1.0e-4 m² there, 0.11 m² one physics step back or ahead;
   tests/test_amcl_stamps.py), the truth is taken at that instant, AMCL reads odom → base at
   the scan's stamp, the laser sits at (0.12, 0, 0) in base_footprint for the simulator and
   for AMCL, and /amcl_pose is the heaviest cluster of the resampled set scored at its own
   stamp (pf.c recomputes the clusters after the resample: nothing is stale). Per update, the
   cloud's mean about the truth in the truth's frame: the likelihood pulls it forward by
   +0.68 mm, only about 4 % of the lag (the cube sum 1 + Σpz³ is nearly flat: log f changes by
   less than 0.01 over ±4 cm, and more beams do not sharpen a sum: max_beams 240, the same
   lag), while two drifts pull it back. Turning, the left offset seen from the turned heading
   becomes a lag (-0.61 mm per update): 77 % of the wanderer's turns are right turns, and the
   across part follows the turns (a wanderer that always turns left when blocked: across
   -0.6 cm, lag -0.7 cm; always right: +1.4 cm, -1.4 cm). And the motion model's spread: the
   particles' yaws spread 3.7° RMS, so their steps along the true heading fall short by
   trans·σ²/2 (-0.13 mm per update). Both are nav2's; with each particle translated along the
   cloud's mean heading (a diagnostic) the lag is 0.3 cm smaller (seeds 0-9), with the product
   likelihood (likelihood_field_prob, on the 82 % of updates within 15 cm: it loses some
   seeds) -0.5 cm at 0.5 m/s, and the likelihood at the true pose has no lag of its own (its
   peak along the heading within ±0.7 cm, +0.4 cm at 0.5 m/s). So it stays; removing it would
   not reach the target anyway: the half-cell constant alone is 3.8 cm, half of the 5.3 cm's
   square (with the quirk undone the composed RMS is 3.9 cm / 2.17°), and without the 1.3 cm
   lag it would be 5.1 cm;

   **Tracking while navigating** (``--driver navigate``, the default, because the issue asks
   for the error "while navigating"): the ``localization: amcl`` session with navigation, so
   AMCL's map → odom on /tf is what bt_navigator, NavFn, RPP and the costmaps run on, as in
   the seed report and bench/nav.py; AMCL's parameters are the session's amcl block with the
   profile over it (:func:`amcl_block`). The robot starts at the lab's start pose and, from
   1 s, a :class:`Navigator` sends NavigateToPose to each of a seeded sequence of goals
   (:func:`goal_sequence`: bench/nav.py's free-space sampling, ≥ 3 m apart, reachable; a goal
   still running after 60 s is cancelled); the same 0.5 m / 20° initial pose error, 90 s, the
   same two estimates, convergence rule and decomposition. The outer doors are open here, as
   in the map, lab_amcl.yaml and bench/nav.py (the navigating robot stays in by itself;
   ``--nav-doors shut`` shuts them as for the wanderer). A further diagnostic counts the
   composed samples > 30 cm off after convergence (JUMP_M) and gives the RMS without them.
   Measured 2026-12-24 (seeds 0-19, lab profile, EKF odometry; one run each):

   ============================  ==============  ==============  =====================
   driver (min_particles)        composed        at updates      jumps; RMS w/o them
   ============================  ==============  ==============  =====================
   wander (500), doors shut      6.3 cm / 2.13°  5.3 cm / 1.81°  0 (30 s wedged, s. 16)
   navigate (500), doors shut    7.1 cm / 1.88°  6.8 cm / 1.56°  23 in 4 seeds; 5.7 cm
   navigate (500), doors open    6.2 cm / 1.84°  6.2 cm / 1.52°  14 in 3 seeds; 5.8 cm
   navigate (1000), doors open   5.7 cm / 1.84°  5.8 cm / 1.51°  8 in 2 seeds; 5.6 cm
   navigate (2000), doors open   6.6 cm / 1.87°  6.3 cm / 1.52°  24 in 4 seeds; 5.5 cm
   seeds 20-39: navigate (500)   5.5 cm / 1.90°  5.5 cm / 1.52°  0
   seeds 20-39: navigate (1000)  5.9 cm / 1.90°  6.0 cm / 1.52°  8 in 2 seeds; 5.7 cm
   navigate (500), quirk undone  4.3 cm / 1.93°  4.3 cm / 1.52°  7 in 1 seed; 4.2 cm
   navigate (500), wheel odom.   5.0 cm / 0.76°  5.0 cm / 0.72°  0
   ============================  ==============  ==============  =====================

   (the last two: ``--undo-map-quirk``, constant (-0.1, -0.9) cm left; ``--odometry wheel``:
   odom → base from the wheels alone, AMCL converged in a median 2.3 s against 6.6 s and the
   yaw without the EKF's 0.1 s lag while turning, see params.py — the EKF's setup, not AMCL,
   is most of the yaw and of the slow start while navigating)

   Navigating, 72 of 92 goals were reached (none failed or timed out; the last goal of each
   seed is still running at 90 s), the robot was held fast 1 s in all (7 seeds). So the
   ≤ 5 cm target is not met while navigating either; the yaw (≤ 2°) is, by the composed
   estimate too (the wanderer's 2.13° holds seed 16's 30 s pinned, 1.92° without the held
   samples, and it turns at speed: yaw +1.05 ± 2.79° turning at its updates against
   -0.02 ± 1.62° for the stack). At AMCL's updates (500 particles, doors open): constant
   (-2.4, -3.2) cm in map (the quirk's (-2.5, -2.5)), -0.2 cm along the heading and -0.3 cm
   across (the wanderer's -0.9 / +1.0 cm in the same run: 70 % of its turns are right turns,
   the stack's 47 %), spread along / across 2.3 / 2.4 cm straight, 3.5 / 4.3 cm turning
   (the jumps are in there); in place (< 0.2 m/s, 1119 updates: goal headings and the rotations RPP
   starts with) +1.3 cm ahead, -0.9 cm right. What is new: (a) a slow convergence tail —
   the set shrinks to 501 within ~3 s while the robot is still turning in place at the start,
   and the error then sits at 7-10 cm for 10-25 s (seed 2; 14 and 19 with the doors shut)
   before it comes down on the drive across the lab; the 15 cm / 5° / 3 s rule counts that tail, as it
   should (it is the filter's error while navigating); (b) the jumps: a random injection
   (recovery_alpha_slow / fast 0.05 / 0.5 of the lab profile) while the robot turns in place,
   the set goes to max_particles and for an update or two the heaviest cluster is another
   one, about 1 m off (seed 2 at 33 s; seeds 2, 16, 17 at 500 particles, other seeds at 1000
   and 2000: where they fall moves with every draw); with the doors shut seed 19 jumps by
   1.6 m at 12 s, turning in place facing the shut main door, which the map does not have.
   A larger converged set does not help: min_particles 1000 against 500, composed per seed,
   -0.4 ± 1.3 cm on seeds 0-19 (better in 14/20) but +0.4 ± 0.8 cm on 20-39 (4/20), over
   0-39 0.0 ± 1.1 cm (18/40); 2000 +0.1 ± 2.2 cm on 0-19 (12/20). Its cost is in
   core/estimation/amcl/params.py; 500 stays;
2. global: ``reinitialize_global_localization`` at the start, drive 60 s; converged when the
   error stays < 0.3 m and < 10° for 5 s; a seed that does not is diagnosed: since when no
   particle was within 0.3 m / 15° of the truth, and the turn (and its centre) that maps the
   truth onto the final estimate;
3. kidnap: start at the true pose, drive 20 s, teleport the robot (odometry does not notice),
   drive 60 s; recovery time as in 2;
4. timing: one filter update (motion model, likelihood field, KLD resample, clusters, outputs) at
   a fixed 500 and 2000 particles (min = max), median of 200 updates on a real lab scan.

``--odometry`` picks odom → base (the scenario default ekf, or the wheels alone) to compare
AMCL on both. ``--undo-map-quirk`` hands AMCL the map with its origin moved by half a cell
(+res/2 in x and y), so that AMCL's rounding lookup lands on cell centres: the difference to a
normal run is what nav2's half-cell quirk (reproduced on purpose) costs in accuracy.

``--profile lab`` (the default) is nav2's parameters with :data:`LAB_PROFILE` over them
(odometry noise of the P3DX's encoders, filter updates every 0.1 m / 0.1 rad, recovery on,
more particles for global localization); ``--profile nav2`` is Nav2's defaults unmodified.
Targets (issue 11): ≤ 5 cm / 2° RMS, global localization in ≥ 18/20 seeds within 60 s,
update ≤ 5 ms at 2000 particles.

``--jobs N`` runs the seeds of tracking, global and kidnap in N processes (each seed is its own
seeded session, so the figures are those of ``--jobs 1``); ``--first-seed`` starts the seeds
elsewhere than 0 (``--first-seed 20 --seeds 20``: seeds 20-39).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import copy
import cProfile
import functools
import multiprocessing
import json
import math
import pstats
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from core.estimation.amcl import AmclNode  # noqa: E402
from core.estimation.amcl.params import LAB_PROFILE, AmclParams  # noqa: E402
from core.geometry import Pose2D, normalize_angle  # noqa: E402
from core.messages import Header, OccupancyGrid, PoseWithCovarianceStamped  # noqa: E402
from core.nav.actions import TaskResult  # noqa: E402
from core.nav.wander import Wanderer  # noqa: E402
from core import paths  # noqa: E402
from core.scenario import Scenario, load_scenario  # noqa: E402
from core.session import Session  # noqa: E402
from nav import FreeSpace  # noqa: E402
from sim import close_outer_doors  # noqa: E402

KIDNAP_TO = (10.0, 1.2, 2.0)
SCAN_PERIOD_NS = 100_000_000  # the lab's lidar, 10 Hz
TURNING = 0.3  # rad/s: the truth turning faster than this counts as turning in the decomposition
SPEED_BINS = ((0.0, 0.2), (0.2, 0.35), (0.35, 0.45), (0.45, 0.7))  # m/s: the lag against speed
WEDGED_M = 0.05  # less than this in 1 s while asked for >= WEDGED_ASKED_M: the robot is held fast
WEDGED_ASKED_M = 0.25
JUMP_M = 0.3  # a composed sample this far off after convergence: the estimate jumped (a diagnostic)
GOALS_PER_SEED = 12  # the navigating driver's goals (about 5 are reached in 90 s; then it repeats)
GOAL_SPACING_M = 3.0  # at least this far apart in a straight line, as bench/nav.py's pairs
GOAL_TIMEOUT_S = 60.0  # a goal not reached by then is cancelled and the next one sent
FIRST_GOAL_AT_S = 1.0  # simulated s: the first goal after AMCL's first map → odom, as bench/nav.py
GOAL_SEED = 5000  # goal_sequence's generator: default_rng(GOAL_SEED + seed), the bench's own


def wedged(window: list[tuple[float, float, float]]) -> bool:
    """Over 1 s of (x, y, commanded speed) samples at 10 Hz: the commands asked for at least
    WEDGED_ASKED_M of travel and the robot moved less than WEDGED_M (a turn on the spot is not
    wedged: it is asked for no travel)."""
    if len(window) < 11:
        return False
    asked = 0.1 * sum(abs(v) for _, _, v in window[:-1])
    return asked >= WEDGED_ASKED_M and math.dist(window[0][:2], window[-1][:2]) < WEDGED_M


@dataclass
class Run:
    session: Session
    node: AmclNode
    driver: Callable[[Session], None]  # Wanderer (it holds a turn until the way ahead is
    # clear) or Navigator, one for the run
    truth_at: dict[int, Pose2D] = field(default_factory=dict)  # scan stamp (ns) → true pose

    def error(self) -> tuple[float, float] | None:
        """Position (m) and |yaw| (rad) error of map → odom (AMCL) · odom → base (now)."""
        if self.node.map_to_odom is None:
            return None
        odom = self.session.tf.lookup_transform("odom", "base_footprint")
        est = self.node.map_to_odom.compose(Pose2D.from_transform(odom.transform))
        gt = self.session.ground_truth_pose()
        return math.hypot(est.x - gt.x, est.y - gt.y), abs(normalize_angle(est.yaw - gt.yaw))

    def truth_of(self, stamp_ns: int) -> Pose2D | None:
        """The true pose a scan stamped ``stamp_ns`` was cast from: recorded at the scan, or,
        when AMCL handles the scan inside its publication before the recorder (the session's
        own AMCL subscribed to /scan first) and its stamp is now, the truth now."""
        gt = self.truth_at.get(stamp_ns)
        if gt is None and stamp_ns == self.session.clock.now_ns:
            gt = self.session.ground_truth_pose()
        return gt

    def offset(self) -> tuple[float, float]:
        """Signed position error (x, y) of the estimate, in map."""
        odom = self.session.tf.lookup_transform("odom", "base_footprint")
        est = self.node.map_to_odom.compose(Pose2D.from_transform(odom.transform))
        gt = self.session.ground_truth_pose()
        return est.x - gt.x, est.y - gt.y

    def drive(self, seconds: float):
        """Drive for ``seconds``, yielding (time, error) every 0.1 s."""
        for _ in range(int(round(seconds * 10))):
            self.driver(self.session)
            self.session.step(0.1)
            yield self.session.time, self.error()


ODOMETRY = "ekf"
UNDO_MAP_QUIRK = False
DOORS_SHUT_IN_MAP = False
DRIVER = "navigate"  # tracking's driver (--driver): the issue measures tracking "while navigating"
# the navigating driver's outer doors (--nav-doors): open, as the lab map and lab_amcl.yaml have
# them (bench/nav.py too); the wanderer always has them shut, to keep it in the lab
NAV_DOORS = "open"


@functools.lru_cache(maxsize=1)
def free_space() -> FreeSpace:
    """bench/nav.py's free space of the lab map (where the robot fits, shortest paths)."""
    return FreeSpace(Session(Scenario(navigation=False, people=False)))


def goal_sequence(seed: int, start: tuple[float, float],
                  n: int = GOALS_PER_SEED) -> list[tuple[float, float, float]]:
    """``n`` goals (x, y, yaw) across the lab for ``seed``: bench/nav.py's sampling (cells with
    0.45 m of clearance, off the people's walkways, uniform yaw), each at least GOAL_SPACING_M
    from the one before (the first from ``start``) and reachable from it on the static map. Its
    own generator, default_rng(GOAL_SEED + seed): the session's draws do not move the goals."""
    space, rng = free_space(), np.random.default_rng(GOAL_SEED + seed)
    out: list[tuple[float, float, float]] = []
    last = start
    for _ in range(100 * n):
        if len(out) == n:
            break
        g = space.sample(rng)
        if math.dist(g, last) < GOAL_SPACING_M or not math.isfinite(space.shortest(last, g)):
            continue
        out.append((float(g[0]), float(g[1]), float(rng.uniform(-math.pi, math.pi))))
        last = g
    if len(out) < n:
        raise RuntimeError(f"goal_sequence: only {len(out)} of {n} reachable goals from {start}")
    return out


@dataclass
class Navigator:
    """The navigating driver: NavigateToPose (the session's bt_navigator with navlab's default
    tree, NavFn, RPP, the costmaps, recoveries) to each of ``goals`` in turn, from
    FIRST_GOAL_AT_S on; a goal still running after GOAL_TIMEOUT_S is cancelled. Counts the
    goals sent, reached, failed (Nav2's FAILED) and timed out."""

    goals: list[tuple[float, float, float]]
    sent: int = 0
    reached: int = 0
    failed: int = 0
    timed_out: int = 0
    deadline: float = math.inf

    def __call__(self, session: Session) -> None:
        if session.time < FIRST_GOAL_AT_S - 1e-9:
            return
        if self.sent and not session.is_task_complete():
            if session.time >= self.deadline:
                session.cancel_task()
                self.timed_out += 1
                self.deadline = math.inf
            return
        if self.sent:
            result = session.get_result()
            if result == TaskResult.SUCCEEDED:
                self.reached += 1
            elif result != TaskResult.CANCELED:
                self.failed += 1
        session.go_to_pose(*self.goals[self.sent % len(self.goals)])
        self.sent += 1
        self.deadline = session.time + GOAL_TIMEOUT_S


def map_with_boxes(grid: OccupancyGrid, polygons: list[np.ndarray]) -> OccupancyGrid:
    """A copy of ``grid`` with every cell whose centre lies inside one of the convex
    ``polygons`` (corners in map metres, either winding) marked occupied (100): the lab as it
    would be mapped with those boxes standing in it (maps/lab.pgm draws each wall as the cells
    whose centres lie in it, so a box across a doorway gives the wall's own rows)."""
    out = copy.deepcopy(grid)
    info = out.info
    w, h, res = info.width, info.height, info.resolution
    cells = np.array(out.data, dtype=np.int16).reshape(h, w)
    cx = info.origin.position.x + res * (np.arange(w) + 0.5)
    cy = info.origin.position.y + res * (np.arange(h) + 0.5)
    px, py = np.meshgrid(cx, cy)
    for poly in polygons:
        poly = np.asarray(poly, dtype=float)
        side = []
        for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
            side.append((x1 - x0) * (py - y0) - (y1 - y0) * (px - x0))
        side = np.array(side)
        cells[(side >= 0).all(axis=0) | (side <= 0).all(axis=0)] = 100
    out.data = cells.astype(np.int8).reshape(-1)
    return out


def amcl_block(params: dict) -> dict:
    """The session's amcl overrides for ``params``: the lab profile's parameters that
    ``params`` does not set go back to nav2's defaults (scenarios/params/nav2_params.yaml
    carries the lab profile), so ``--profile nav2`` is nav2's defaults in both drivers."""
    defaults = AmclParams()
    return {**{name: getattr(defaults, name) for name in LAB_PROFILE}, **params}


def start(seed: int, params: dict, driver: str = "wander") -> Run:
    """A seeded lab session (its outer doors shut, but for the navigating driver with
    ``NAV_DOORS`` open), and AMCL on the lab map (with ``DOORS_SHUT_IN_MAP``, the map with
    the shut doors drawn in).

    ``driver`` "wander": no navigation, the scan-reactive wanderer drives and an ``amcl`` node
    beside the session (its map → odom on a side topic, the ground-truth localization drives
    nothing else). "navigate": the ``localization: amcl`` session with navigation (AMCL's
    map → odom on /tf drives the Nav2 stack, as in the seed report), ``params`` as its amcl
    overrides, and a :class:`Navigator` through :func:`goal_sequence`'s goals."""
    if driver == "navigate":
        session = Session(Scenario(seed=seed, odometry=ODOMETRY, localization="amcl",
                                   parameters={"amcl": amcl_block(params)}))
    else:
        session = Session(Scenario(navigation=False, seed=seed, odometry=ODOMETRY))
    if driver != "navigate" or NAV_DOORS == "shut":
        close_outer_doors(session)
    truth_at: dict[int, Pose2D] = {}

    def on_scan(msg) -> None:
        truth_at[msg.header.stamp.nanoseconds()] = session.ground_truth_pose()
        while len(truth_at) > 50:  # AMCL waits for a scan's TF up to transform_tolerance (1 s)
            del truth_at[next(iter(truth_at))]

    # subscribed before the side AMCL: when the odometry's TF is there already (wheel
    # odometry), AMCL handles a scan inside its publication, and its /amcl_pose must find the
    # truth (the session's own AMCL subscribed first: Run.truth_of covers that case)
    session.topics.subscribe("/scan", on_scan)
    if driver == "navigate":
        node = session.amcl
        gt = session.ground_truth_pose()
        steer: Callable[[Session], None] = Navigator(goal_sequence(seed, (gt.x, gt.y)))
    else:
        node = AmclNode(session.topics, session.tf, session.rng, params, tf_topic="/amcl/tf")
        steer = Wanderer(np.random.default_rng(1000 + seed))
    grid = map_with_boxes(session.map, session.obstacles()) if DOORS_SHUT_IN_MAP else session.map
    if UNDO_MAP_QUIRK:
        grid = copy.deepcopy(grid)
        grid.info.origin.position.x += grid.info.resolution / 2
        grid.info.origin.position.y += grid.info.resolution / 2
    if grid is not session.map:
        node._on_map(grid)
    return Run(session, node, steer, truth_at)


def initial_pose(run: Run, dx: float, dy: float, dyaw: float, cov: tuple[float, float, float]) -> None:
    gt = run.session.ground_truth_pose()
    msg = PoseWithCovarianceStamped(header=Header(frame_id="map"))
    msg.pose.pose = Pose2D(gt.x + dx, gt.y + dy, gt.yaw + dyaw).to_pose()
    msg.pose.covariance[0], msg.pose.covariance[7], msg.pose.covariance[35] = cov
    run.session.topics.publish("/initialpose", msg, "bench")


def settle_time(samples, pos: float, yaw: float, hold: float) -> float | None:
    """The first time from which the error stayed below (pos, yaw) for ``hold`` seconds."""
    since = None
    for t, e in samples:
        good = e is not None and e[0] < pos and e[1] < yaw
        since = (since if since is not None else t) if good else None
        if since is not None and t - since >= hold:
            return since
    return None


@dataclass
class Tracking:
    """One tracking run: convergence time (None: never), the composed estimate's RMS position
    (m) and yaw (rad) error after convergence with its signed (x, y) offsets, and the RMS
    errors of ``/amcl_pose`` at its scans' stamps after convergence (with their count)."""

    converged: float | None
    pos: float
    yaw: float
    offsets: np.ndarray
    amcl_pos: float = math.nan
    amcl_yaw: float = math.nan
    amcl_count: int = 0
    wedged_s: float = 0.0  # seconds after convergence the robot was held fast (see wedged())
    yaw_moving: float = math.nan  # the composed RMS yaw over the other samples
    # /amcl_pose's signed errors after convergence: x, y in map (m), the truth's heading (rad),
    # the yaw error (rad), the truth's turn rate (rad/s) and speed (m/s) over the scan before
    amcl_errors: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    # the navigating driver's goals: sent, reached, failed, timed out (None: the wanderer)
    goals: tuple[int, int, int, int] | None = None
    jumps: int = 0  # composed samples after convergence more than JUMP_M off
    pos_sq_sum_steady: float = 0.0  # Σ squared position error of the other samples (m²)
    steady_count: int = 0


def bench_tracking(seed: int, params: dict) -> Tracking:
    run = start(seed, params, DRIVER)
    truth_at = run.truth_at  # scan stamp (ns) → the true pose it was cast from
    amcl: list[tuple[float, float, float]] = []  # (stamp s, position error, |yaw error|)
    signed: list[tuple[float, ...]] = []  # (stamp s, x, y, heading, yaw, turn rate, speed)

    def on_amcl_pose(msg: PoseWithCovarianceStamped) -> None:
        gt = run.truth_of(msg.header.stamp.nanoseconds())
        if gt is not None:
            p = Pose2D.from_pose(msg.pose.pose)
            stamp = msg.header.stamp.nanoseconds()
            amcl.append((stamp * 1e-9, math.hypot(p.x - gt.x, p.y - gt.y),
                         abs(normalize_angle(p.yaw - gt.yaw))))
            before = truth_at.get(stamp - SCAN_PERIOD_NS)
            rate = normalize_angle(gt.yaw - before.yaw) * 1e9 / SCAN_PERIOD_NS if before else 0.0
            speed = (math.hypot(gt.x - before.x, gt.y - before.y) * 1e9 / SCAN_PERIOD_NS
                     if before else math.nan)
            signed.append((stamp * 1e-9, p.x - gt.x, p.y - gt.y, gt.yaw,
                           normalize_angle(p.yaw - gt.yaw), rate, speed))

    run.session.topics.subscribe("/amcl_pose", on_amcl_pose)
    initial_pose(run, 0.5 * math.cos(seed), 0.5 * math.sin(seed), math.radians(20),
                 (0.25, 0.25, (math.pi / 12) ** 2))
    t0 = run.session.time
    samples, offsets, truth = [], [], []
    for t, e in run.drive(90.0):
        samples.append((t, e))
        offsets.append(run.offset() if e is not None else (math.nan, math.nan))
        gt, cmd = run.session.ground_truth_pose(), run.session.latest("/cmd_vel")
        truth.append((gt.x, gt.y, cmd.linear.x if cmd is not None else 0.0))
    conv = settle_time(samples, 0.15, math.radians(5), 3.0)
    keep = [k for k, (t, e) in enumerate(samples) if conv is not None and t >= conv]
    nav = run.driver
    goals = ((nav.sent, nav.reached, nav.failed, nav.timed_out)
             if isinstance(nav, Navigator) else None)
    if not keep:
        return Tracking(None, math.nan, math.nan, np.zeros((0, 2)), goals=goals)
    after = [samples[k][1] for k in keep]
    pos = math.sqrt(sum(e[0] ** 2 for e in after) / len(after))
    yaw = math.sqrt(sum(e[1] ** 2 for e in after) / len(after))
    at_updates = [a for a in amcl if a[0] >= conv]
    out = Tracking(conv - t0, pos, yaw, np.array([offsets[k] for k in keep]), goals=goals)
    steady = [e[0] for e in after if e[0] <= JUMP_M]
    out.jumps, out.steady_count = len(after) - len(steady), len(steady)
    out.pos_sq_sum_steady = sum(d * d for d in steady)
    moving = [not wedged(truth[k - 10:k + 1]) for k in keep]
    out.wedged_s = 0.1 * moving.count(False)
    if any(moving):
        out.yaw_moving = math.sqrt(statistics.mean(samples[k][1][1] ** 2
                                                   for k, m in zip(keep, moving) if m))
    if at_updates:
        out.amcl_pos = math.sqrt(sum(a[1] ** 2 for a in at_updates) / len(at_updates))
        out.amcl_yaw = math.sqrt(sum(a[2] ** 2 for a in at_updates) / len(at_updates))
        out.amcl_count = len(at_updates)
        out.amcl_errors = np.array([a[1:] for a in signed if a[0] >= conv])
    return out


@dataclass
class GlobalRun:
    """One global localization run: the convergence time (None: not within the limit) and, for
    the diagnosis of a failure, when the last particle near the truth (within NEAR_TRUTH) left
    the cloud, and the published estimate and the truth at the end."""

    converged: float | None
    truth_lost: float | None = None  # s after the start; None: some particle stayed near it
    estimate: Pose2D | None = None
    truth: Pose2D | None = None

    def alias(self) -> str:
        """How the final estimate relates to the truth: the yaw between them and the centre of
        the turn that maps the truth onto the estimate (a 180° turn about a fixed point is the
        lab's mirror alias)."""
        if self.estimate is None or self.truth is None:
            return "no estimate"
        e, g = self.estimate, self.truth
        turn = math.degrees(normalize_angle(e.yaw - g.yaw))
        return (f"estimate ({e.x:.2f}, {e.y:.2f}, {math.degrees(normalize_angle(e.yaw)):.0f}°), "
                f"truth ({g.x:.2f}, {g.y:.2f}, {math.degrees(normalize_angle(g.yaw)):.0f}°): "
                f"turned {turn:+.0f}° about "
                f"({(e.x + g.x) / 2:.2f}, {(e.y + g.y) / 2:.2f})")


NEAR_TRUTH = (0.3, math.radians(15.0))  # a particle this close to the truth (m, rad) is "near"


def particles_near(poses: np.ndarray, truth: Pose2D) -> int:
    """How many particles lie within NEAR_TRUTH of ``truth`` (position and yaw)."""
    d = np.hypot(poses[:, 0] - truth.x, poses[:, 1] - truth.y)
    dyaw = np.abs(np.angle(np.exp(1j * (poses[:, 2] - truth.yaw))))
    return int(((d < NEAR_TRUTH[0]) & (dyaw < NEAR_TRUTH[1])).sum())


def bench_global(seed: int, params: dict, seconds: float = 60.0) -> GlobalRun:
    run = start(seed, params)
    run.session.step(0.1)
    run.node.reinitialize_global_localization()
    t0 = run.session.time
    samples, lost = [], None
    for t, e in run.drive(seconds + 5.0):
        samples.append((t, e))
        near = particles_near(run.node.pf.poses, run.session.ground_truth_pose())
        lost = (lost if lost is not None else t - t0) if near == 0 else None
    conv = settle_time(samples, 0.3, math.radians(10), 5.0)
    est = run.node.map_to_odom.compose(Pose2D.from_transform(
        run.session.tf.lookup_transform("odom", "base_footprint").transform)) \
        if run.node.map_to_odom is not None else None
    return GlobalRun(None if conv is None or conv - t0 > seconds else conv - t0, lost, est,
                     run.session.ground_truth_pose())


def decomposition(errors: np.ndarray) -> list[str]:
    """The tracking error at AMCL's updates taken apart. Least squares split each error into
    a constant in the map frame (nav2's half-cell lookup gives (-2.5, -2.5) cm) plus a constant
    along and across the robot's heading (along: a lag, negative, or a lead), fitted jointly so
    that a heading the wanderer favours does not move one into the other; then the spread left
    along / across the heading and the yaw error, driving straight and turning (|ω| > TURNING).
    ``errors`` rows: x, y (m), the truth's heading, the yaw error (rad), the turn rate (rad/s)
    and, optionally, the speed (m/s); with it, the error along / across the heading about the
    map-frame constant (the lag included) by speed (:data:`SPEED_BINS`: a lag that a time offset
    τ causes grows as v·τ) and by the side the robot turns to (the across-heading part follows
    the turns, see the module doc)."""
    c, s = np.cos(errors[:, 2]), np.sin(errors[:, 2])
    one, zero = np.ones(len(errors)), np.zeros(len(errors))
    design = np.vstack([np.stack([one, zero, c, -s], axis=1), np.stack([zero, one, s, c], axis=1)])
    fit = np.linalg.lstsq(design, np.concatenate([errors[:, 0], errors[:, 1]]), rcond=None)[0]
    ex = errors[:, 0] - fit[0] - fit[2] * c + fit[3] * s
    ey = errors[:, 1] - fit[1] - fit[2] * s - fit[3] * c
    along, across = c * ex + s * ey, -s * ex + c * ey
    cm = lambda v: f"{100 * v.mean():+.1f} ± {100 * v.std():.1f}"
    lines = [f"{len(errors)} poses: constant ({100 * fit[0]:+.1f}, {100 * fit[1]:+.1f}) cm in map, "
             f"{100 * fit[2]:+.1f} cm along the heading, {100 * fit[3]:+.1f} cm across (left +); "
             f"left about those:"]
    turning = np.abs(errors[:, 4]) > TURNING
    for name, m in (("straight", ~turning), (f"turning (|ω| > {TURNING} rad/s)", turning)):
        if m.any():
            lines.append(f"  {name}, {m.sum()} poses: along {cm(along[m])} cm, across "
                         f"{cm(across[m])} cm, yaw {math.degrees(errors[m, 3].mean()):+.2f} ± "
                         f"{math.degrees(errors[m, 3].std()):.2f}°")
    if errors.shape[1] < 6:
        return lines
    # about the map-frame constant only: the lag and the across-heading part stay in
    bx, by = errors[:, 0] - fit[0], errors[:, 1] - fit[1]
    body_along, body_across = c * bx + s * by, -s * bx + c * by
    mean = lambda v: f"{100 * v.mean():+.1f}"
    speed = errors[:, 5]
    parts = []
    for lo, hi in SPEED_BINS:
        m = (speed >= lo) & (speed < hi)
        if m.any():
            parts.append(f"{lo:.2f}-{hi:.2f} m/s ({m.sum()}): {mean(body_along[m])} / "
                         f"{mean(body_across[m])}")
    if parts:
        lines.append("  by speed, along / across cm: " + "; ".join(parts))
    parts = []
    for name, m in (("left", errors[:, 4] > TURNING), ("right", errors[:, 4] < -TURNING)):
        if m.any():
            parts.append(f"{name} ({m.sum()}): {mean(body_along[m])} / {mean(body_across[m])}")
    if parts:
        lines.append("  turning, along / across cm: " + "; ".join(parts))
    return lines


def bench_kidnap(seed: int, params: dict, seconds: float = 60.0) -> float | None:
    run = start(seed, params)
    initial_pose(run, 0.0, 0.0, 0.0, (0.01, 0.01, 0.01))
    for _ in run.drive(20.0):
        pass
    run.session.set_robot_pose(*KIDNAP_TO)
    t0 = run.session.time
    conv = settle_time(run.drive(seconds + 5.0), 0.3, math.radians(10), 5.0)
    return None if conv is None or conv - t0 > seconds else conv - t0


def bench_timing(particles: int, params: dict, profile: bool = False) -> float:
    """Median CPU time (process_time: the machine is shared) of one filter update with ``particles`` particles (min = max)."""
    run = start(0, {**params, "min_particles": particles, "max_particles": particles})
    run.session.step(0.2)
    initial_pose(run, 0.0, 0.0, 0.0, (0.25, 0.25, 0.07))
    scan = run.session.latest("/scan")
    node = run.node
    odom = node._odom_pose(scan.header.stamp)

    def update() -> None:
        node.request_nomotion_update()
        node.laser_received(scan, odom)

    for _ in range(20):
        update()
    times = []
    for _ in range(200):
        t = time.process_time()
        update()
        times.append(time.process_time() - t)
    if profile:
        prof = cProfile.Profile()
        prof.runcall(lambda: [update() for _ in range(100)])
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)
    return statistics.median(times)


def bench_rtf(localization: str, seconds: float = 15.0) -> tuple[float, float, float]:
    """Real-time factor of scenarios/lab_amcl.yaml navigating to (8.0, 1.5) with
    ``localization`` (amcl or ground_truth), AMCL's share of it and AMCL's CPU seconds per
    simulated second (CPU time, process_time)."""
    scenario = load_scenario(paths.SCENARIOS / "lab_amcl.yaml")
    scenario.localization = localization
    if localization != "amcl":
        scenario.parameters = {}
    session = Session(scenario)
    session.run(1.0)
    spent = [0.0]
    if session.amcl is not None:
        inner = session.amcl.laser_received

        def timed(*args):
            t = time.process_time()
            try:
                return inner(*args)
            finally:
                spent[0] += time.process_time() - t
        session.amcl.laser_received = timed
    session.go_to_pose(8.0, 1.5, 0.0)
    t = time.process_time()
    session.run(seconds)
    wall = time.process_time() - t
    return seconds / wall, spent[0] / wall, spent[0] / seconds


def _configure(odometry: str, undo_map_quirk: bool, doors_shut_in_map: bool = False,
               driver: str = "navigate", nav_doors: str = "open") -> None:
    """A worker's module settings (the command line's --odometry, --undo-map-quirk,
    --doors-shut-in-map, --driver and --nav-doors)."""
    global ODOMETRY, UNDO_MAP_QUIRK, DOORS_SHUT_IN_MAP, DRIVER, NAV_DOORS
    ODOMETRY, UNDO_MAP_QUIRK, DOORS_SHUT_IN_MAP = odometry, undo_map_quirk, doors_shut_in_map
    DRIVER, NAV_DOORS = driver, nav_doors


def per_seed(fn, seeds: range, params: dict, jobs: int) -> list:
    """``[fn(seed, params) for seed in seeds]``, in ``jobs`` worker processes when > 1."""
    if jobs <= 1:
        return [fn(s, params) for s in seeds]
    with concurrent.futures.ProcessPoolExecutor(
            max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
            initializer=_configure,
            initargs=(ODOMETRY, UNDO_MAP_QUIRK, DOORS_SHUT_IN_MAP, DRIVER, NAV_DOORS)) as pool:
        return list(pool.map(functools.partial(fn, params=params), seeds))


def parse_sets(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, _, value = item.partition("=")
        out[name] = json.loads(value) if value not in ("", None) else value
    return out


def fmt(v: float | None, unit: str = "s") -> str:
    return "—" if v is None else f"{v:.1f} {unit}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1, help="worker processes for the seeds")
    parser.add_argument("--profile", choices=("lab", "nav2"), default="lab")
    parser.add_argument("--set", nargs="*", default=[], help="name=value overrides (JSON values)")
    parser.add_argument("--only", default="tracking,global,kidnap,timing,rtf")
    parser.add_argument("--cprofile", action="store_true", help="cProfile the 2000-particle update")
    parser.add_argument("--odometry", choices=("ekf", "wheel"), default="ekf")
    parser.add_argument("--undo-map-quirk", action="store_true",
                        help="AMCL's map origin moved half a cell (measures the quirk's cost)")
    parser.add_argument("--doors-shut-in-map", action="store_true",
                        help="draw the outer doors the bench shuts into AMCL's map (maps/lab.yaml "
                             "has the doorways open)")
    parser.add_argument("--driver", choices=("navigate", "wander"), default="navigate",
                        help="tracking's driver: the Nav2 stack through seeded goals (default: "
                             "the issue's 'while navigating') or the scan-reactive wanderer")
    parser.add_argument("--nav-doors", choices=("open", "shut"), default="open",
                        help="the navigating driver's outer doors: open as in the lab map "
                             "(default), or shut as the wanderer has them (not in AMCL's map)")
    args = parser.parse_args()
    if args.jobs < 1 or args.seeds < 1 or args.first_seed < 0:
        parser.error("--jobs and --seeds must be >= 1, --first-seed >= 0")
    _configure(args.odometry, args.undo_map_quirk, args.doors_shut_in_map, args.driver,
               args.nav_doors)
    params = {**(LAB_PROFILE if args.profile == "lab" else {}), **parse_sets(args.set)}
    parts = set(args.only.split(","))
    print(f"[amcl] profile {args.profile}: {json.dumps(params)}; odometry {args.odometry}"
          + ("; map origin moved half a cell (quirk undone)" if args.undo_map_quirk else "")
          + ("; AMCL's map shows the shut outer doors" if args.doors_shut_in_map else "")
          + f"; tracking driver {args.driver}"
          + (f" (outer doors {args.nav_doors})" if args.driver == "navigate" else ""))
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if "tracking" in parts:
        rows = per_seed(bench_tracking, seeds, params, args.jobs)
        ok = [r for r in rows if r.converged is not None]
        for s, r in zip(seeds, rows):
            print(f"[tracking] seed {s:2d}: converged {fmt(r.converged)}, RMS {r.pos * 100:.1f} cm / "
                  f"{math.degrees(r.yaw):.2f}° composed, {r.amcl_pos * 100:.1f} cm / "
                  f"{math.degrees(r.amcl_yaw):.2f}° /amcl_pose at its scans ({r.amcl_count}); "
                  f"wedged {r.wedged_s:.1f} s" + (f"; {r.jumps} samples > {JUMP_M * 100:.0f} cm"
                                                  if r.jumps else "") + ("" if r.goals is None else
                  f"; goals reached {r.goals[1]} of {r.goals[0]} sent ({r.goals[2]} failed, "
                  f"{r.goals[3]} timed out)"))
        if args.driver == "navigate":
            sent, reached, failed, late = (sum(r.goals[k] for r in rows) for k in range(4))
            print(f"[tracking] navigating: goals reached {reached} of {sent} sent ({failed} failed, "
                  f"{late} timed out after {GOAL_TIMEOUT_S:.0f} s; the last one of each seed is "
                  f"still running at the end)")
        if ok:
            pos = math.sqrt(statistics.mean(r.pos ** 2 for r in ok))
            yaw = math.degrees(math.sqrt(statistics.mean(r.yaw ** 2 for r in ok)))
            upd = [r for r in ok if r.amcl_count]
            n = sum(r.amcl_count for r in upd) or 1
            amcl_pos = math.sqrt(sum(r.amcl_pos ** 2 * r.amcl_count for r in upd) / n)
            amcl_yaw = math.degrees(math.sqrt(sum(r.amcl_yaw ** 2 * r.amcl_count for r in upd) / n))
            offsets = np.vstack([r.offsets for r in ok])
            bias = offsets.mean(axis=0)
            spread = math.sqrt(((offsets - bias) ** 2).sum(axis=1).mean())
            print(f"[tracking] from 0.5 m / 20°: {len(ok)}/{len(rows)} converged, median "
                  f"{statistics.median(r.converged for r in ok):.1f} s, max "
                  f"{max(r.converged for r in ok):.1f} s; RMS after convergence {pos * 100:.1f} cm / "
                  f"{yaw:.2f}° composed (map → odom · odom → base now; target <= 5 cm / 2°), "
                  f"median seed {statistics.median(math.degrees(r.yaw) for r in ok):.2f}°")
            print(f"[tracking] AMCL at its updates (/amcl_pose vs truth at the scan stamp): "
                  f"{amcl_pos * 100:.1f} cm / {amcl_yaw:.2f}° RMS over {n} poses")
            jumped = [r for r in ok if r.jumps]
            if jumped:  # a diagnostic beside the figure, not a replacement
                steady = math.sqrt(sum(r.pos_sq_sum_steady for r in ok)
                                   / max(1, sum(r.steady_count for r in ok)))
                print(f"[tracking] the composed estimate jumped (> {JUMP_M * 100:.0f} cm off after "
                      f"convergence) in {sum(r.jumps for r in jumped)} samples of "
                      f"{sum(r.jumps + r.steady_count for r in ok)} in {len(jumped)} seeds (a "
                      f"random injection taking the estimate for an update or two); composed "
                      f"position RMS without them {steady * 100:.1f} cm")
            held = [r for r in ok if r.wedged_s > 0]
            moving = [r for r in ok if not math.isnan(r.yaw_moving)]
            if held and moving:  # a diagnostic beside the figure, not a replacement
                print(f"[tracking] the {args.driver} driver held the robot fast (< {WEDGED_M * 100:.0f} cm in 1 s) "
                      f"for {sum(r.wedged_s for r in held):.0f} s in {len(held)} seeds, where AMCL "
                      f"(as nav2) does not update without odometry motion; composed yaw over the "
                      f"other samples {math.degrees(math.sqrt(statistics.mean(r.yaw_moving ** 2 for r in moving))):.2f}°")
            elif not held:
                print(f"[tracking] the {args.driver} driver held the robot fast (< "
                      f"{WEDGED_M * 100:.0f} cm in 1 s while asked for >= {WEDGED_ASKED_M * 100:.0f} cm) "
                      f"for 0 s")
            print(f"[tracking] of which a constant offset ({bias[0] * 100:+.1f}, {bias[1] * 100:+.1f}) cm "
                  f"(AMCL's half-cell map lookup: expected (-2.5, -2.5)) and {spread * 100:.1f} cm RMS "
                  f"about it")
            errors = np.vstack([r.amcl_errors for r in upd if len(r.amcl_errors)])
            if len(errors):
                for line in decomposition(errors):
                    print(f"[tracking] /amcl_pose {line}")
    if "global" in parts:
        runs = per_seed(bench_global, seeds, params, args.jobs)
        times = [r.converged for r in runs]
        for s, r in zip(seeds, runs):
            why = "" if r.converged is not None else (
                f" (no particle within {NEAR_TRUTH[0]:.1f} m / {math.degrees(NEAR_TRUTH[1]):.0f}° of "
                f"the truth from {fmt(r.truth_lost)} on; " if r.truth_lost is not None else
                " (particles near the truth to the end; ") + r.alias() + ")"
            print(f"[global] seed {s:2d}: {fmt(r.converged)}{why}")
        ok = [t for t in times if t is not None]
        med = f", median {statistics.median(ok):.1f} s" if ok else ""
        print(f"[global] converged in {len(ok)}/{len(times)} seeds within 60 s of driving{med} "
              f"(target >= {math.ceil(0.9 * len(times))}/{len(times)})")
    if "kidnap" in parts:
        times = per_seed(bench_kidnap, seeds, params, args.jobs)
        for s, t in zip(seeds, times):
            print(f"[kidnap] seed {s:2d}: {fmt(t)}")
        ok = [t for t in times if t is not None]
        med = f", median {statistics.median(ok):.1f} s" if ok else ""
        print(f"[kidnap] recovered in {len(ok)}/{len(times)} seeds within 60 s{med}")
    if "timing" in parts:
        for n in (500, 2000):
            ms = bench_timing(n, params, profile=args.cprofile and n == 2000) * 1e3
            print(f"[timing] {n} particles: {ms:.2f} ms CPU per filter update (median of 200)"
                  + (" (target <= 5 ms)" if n == 2000 else ""))
    if "rtf" in parts:
        for localization in ("ground_truth", "amcl"):
            rtf, share, per_second = bench_rtf(localization)
            print(f"[rtf] lab_amcl.yaml navigating, localization {localization}: real-time factor (CPU) "
                  f"{rtf:.2f}" + (f", AMCL {100 * share:.0f} % of the loop's CPU time "
                                  f"({per_second * 1e3:.1f} ms per simulated second)" if share else ""))


if __name__ == "__main__":
    main()
