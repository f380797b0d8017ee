"""core.nav.wander: the scan-reactive wanderer, and Session.wander running it as a node of the
loop on the simulated clock (the page's kidnap test drives with it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.messages import LaserScan
from core.nav.wander import Wanderer, WanderNode
from core.scenario import Scenario
from core.session import CommandError, Session


def scan(ranges) -> LaserScan:
    n = len(ranges)
    return LaserScan(angle_min=-math.pi, angle_increment=2 * math.pi / n, range_min=0.1,
                     range_max=12.0, ranges=list(ranges))


def test_clear_ahead_drives_and_a_wall_ahead_turns_to_the_open_side():
    rng = np.random.default_rng(0)
    open_ = scan([10.0] * 360)
    v, w = Wanderer(rng, turn_noise=0.0).command(open_)
    assert (v, w) == (0.5, 0.0)
    ranges = np.full(360, 10.0)
    a = -math.pi + 2 * math.pi / 360 * np.arange(360)
    ranges[np.abs(a) < 0.3] = 1.0    # a wall 1 m ahead
    ranges[(a < -0.3) & (a > -2.0)] = 1.5  # closer on the right than on the left
    v, w = Wanderer(rng, turn_noise=0.0).command(scan(ranges))
    near = float(np.cos(a[np.abs(a) < 0.3]).min())
    assert v == pytest.approx(0.4 * (near - 0.8)) and w == 1.0  # slower, turning left


def positions(session: Session, chunks) -> list[tuple[float, float]]:
    out = []
    for dt in chunks:
        session.step(dt)
        pose = session.ground_truth_pose()
        out.append((round(session.time, 2), pose.x, pose.y))
    return out


def test_session_wander_is_the_same_however_the_loop_is_stepped():
    """The wanderer is a 10 Hz node of the loop: stepping one tick at a time (as the page's
    loop thread does), 0.1 s at a time or 2 s at a time gives the same drive, bit for bit."""
    runs = []
    for chunk in (0.01, 0.1, 2.0):
        session = Session(Scenario(navigation=False, seed=3, people=False))
        session.wander(speed=0.4, react_at=1.4, stop_at=0.9)
        track = positions(session, [chunk] * int(round(12.0 / chunk)))
        runs.append([p for p in track if abs(p[0] * 2 - round(p[0] * 2)) < 1e-9])  # every 0.5 s
    assert runs[0][-1] == runs[1][-1] == runs[2][-1]
    node = session.scheduler.get("wanderer")
    assert isinstance(node, WanderNode) and node.commands == 120
    start, end = runs[0][0], runs[0][-1]
    assert math.hypot(end[1] - start[1], end[2] - start[2]) > 1.0  # it went somewhere
    assert session.topics.message_count("/cmd_vel") >= 120


def test_wander_off_stops_and_bad_values_change_nothing():
    session = Session(Scenario(navigation=False, seed=1, people=False))
    session.wander()
    session.step(1.0)
    with pytest.raises(CommandError, match="wander: speed must be a finite number in"):
        session.wander(speed=float("nan"))
    with pytest.raises(CommandError, match="wander: enabled must be true or false"):
        session.wander("yes")
    assert session.scheduler.get("wanderer") is not None  # the running one goes on
    session.wander(False)
    assert session.scheduler.get("wanderer") is None
    cmd = session.latest("/cmd_vel")
    assert (cmd.linear.x, cmd.angular.z) == (0.0, 0.0)
    session.step(2.0)  # braked
    was = session.ground_truth_pose()
    session.step(1.0)
    now = session.ground_truth_pose()
    assert math.hypot(now.x - was.x, now.y - was.y) < 1e-3
    session.wander()
    session.reset()  # a reset builds the session again, without it
    assert session.scheduler.get("wanderer") is None


def test_it_keeps_turning_one_way_until_the_way_ahead_is_clear():
    """Blocked ahead, it picks the more open side and holds that turn while the open side
    swaps (as it does between table legs), and chooses again only once the way is clear."""
    a = -math.pi + 2 * math.pi / 360 * np.arange(360)

    def blocked(open_left: bool) -> LaserScan:
        ranges = np.full(360, 3.0)
        ranges[np.abs(a) < 0.3] = 1.0
        ranges[(a < -0.3) & (a > -2.0) if open_left else (a > 0.3) & (a < 2.0)] = 1.2
        return scan(ranges)
    driver = Wanderer(np.random.default_rng(0), turn_noise=0.0)
    turns = [driver.command(blocked(open_left))[1] for open_left in (True, False, True, False)]
    assert turns == [1.0, 1.0, 1.0, 1.0]  # not 1, -1, 1, -1: no dithering on the spot
    assert driver.command(scan([10.0] * 360)) == (0.5, 0.0)  # clear: straight on
    assert driver.command(blocked(False))[1] == -1.0  # blocked again: a fresh choice


def test_the_wanderer_leaves_the_table_legs_at_the_lab_s_east_end():
    """bench/localization.py's kidnap place, with the page test's slower wanderer: choosing
    the side afresh each command it dithered there on the spot (2.9 m driven in 30 s in seeds
    0, 3 and 4 of 0-7); holding the turn, 9.2-10.9 m in all eight."""
    for seed in (0, 3):
        session = Session(Scenario(navigation=False, seed=seed, people=False))
        session.teleport_robot(10.0, 1.2, 2.0)
        session.wander(speed=0.4, react_at=1.4, stop_at=0.9)
        driven, last = 0.0, session.ground_truth_pose()
        for _ in range(300):
            session.step(0.1)
            pose = session.ground_truth_pose()
            driven, last = driven + math.hypot(pose.x - last.x, pose.y - last.y), pose
        assert driven > 6.0, (seed, driven)
