"""``navlab replay`` in Chromium: a recording of the AMCL lab driving to a goal opens, scrubbing
the time slider moves the robot (in the three.js scene, where the recording's TF puts it), Play
advances the timeline, and the BT statuses follow."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from app.replay import Recording, ReplayPage
from core.session import Session

from conftest import HIDE_SWIFTSHADER_TOAST
from support import poll

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[2]
ROBOT_JS = "() => window.__viserMutable.nodeRefFromName['/robot'].position.toArray()"
SHOTS = Path(os.environ.get("NAVLAB_SHOTS", "/tmp/navlab-shots"))


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    session = Session(ROOT / "scenarios" / "lab_amcl.yaml")
    session.record(path)
    session.go_to_pose(4.6, 3.9, 0.0)
    session.run(16.0)
    session.stop_recording()
    page = ReplayPage(Recording(path), port=0)
    page.start()
    try:
        yield page
    finally:
        page.stop()


@pytest.fixture(scope="module")
def replay_page(replay, browser_context):
    page = browser_context.new_page()
    page.goto(replay.url.replace("localhost", "127.0.0.1"))
    page.add_style_tag(content=HIDE_SWIFTSHADER_TOAST)
    page.wait_for_function("() => !document.body.innerText.includes('Connecting...')",
                           timeout=30_000)
    page.wait_for_function("() => window.__viserMutable?.nodeRefFromName?.['/robot'] !== undefined",
                           timeout=30_000)
    page.wait_for_function("() => document.body.innerText.includes('t = 0.00 s') && "
                           "document.body.innerText.includes('Behavior tree')", timeout=30_000)
    page.wait_for_timeout(500)  # the panel's layout settles before the slider is clicked
    yield page
    page.close()


def _robot(page) -> tuple[float, float]:
    x, y, _ = page.evaluate(ROBOT_JS)
    return x, y


def test_scrubbing_the_timeline_moves_the_robot(replay, replay_page):
    page = replay_page
    start = poll(lambda: _robot(page) if abs(_robot(page)[0] - replay.scene.robot_pose.x) < 1e-3
                 else None)
    assert start == pytest.approx((1.45, 1.0), abs=0.05)  # lab_amcl's start, before any TF
    track = page.locator(f"[id='{replay.time_slider._impl.uuid}'] .mantine-Slider-track")
    box = track.bounding_box()
    assert box is not None
    page.mouse.click(box["x"] + 0.97 * box["width"], box["y"] + box["height"] / 2)  # near the end
    poll(lambda: replay.time_slider.value > 0.8 * replay.duration_s, timeout=30)

    def shown_where_the_scene_says() -> tuple[float, float] | None:
        # the slider's value arrives before its on_update has drawn that instant: wait for both
        xy, pose = _robot(page), replay.scene.robot_pose
        far = math.dist(xy, start) > 0.5
        return xy if far and math.dist(xy, (pose.x, pose.y)) < 1e-3 else None

    moved = poll(shown_where_the_scene_says, timeout=30)
    # the robot is where the recorded TF put it: map -> base_footprint at that instant
    t_ns = replay.recording.start_ns + int(round(replay.time_slider.value * 1e9))
    tf = replay.recording.tf_at(t_ns).lookup_transform("map", "base_footprint")
    assert (tf.transform.translation.x, tf.transform.translation.y) == pytest.approx(moved, abs=1e-3)
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / "replay_end.png"))
    # back to 4 s, before the robot set off (AMCL's recoveries first): it is at its start
    page.mouse.click(box["x"] + 0.25 * box["width"], box["y"] + box["height"] / 2)
    poll(lambda: replay.time_slider.value < 0.4 * replay.duration_s, timeout=30)
    poll(lambda: math.dist(_robot(page), start) < 0.2, timeout=30)


def test_play_advances_and_bt_statuses_follow(replay, replay_page):
    page = replay_page
    replay.time_slider.value = 9.0
    poll(lambda: "RUNNING" in page.locator("body").inner_text(), timeout=30)
    assert "ComputePathToPose" in page.locator("body").inner_text()
    replay.time_slider.value = 1.0  # 15 s to play: Pause comes well before the end
    before = replay.time_slider.value
    page.get_by_role("button", name="Play").click()
    poll(lambda: replay.time_slider.value > before + 0.5, timeout=30)
    page.get_by_role("button", name="Pause").click()
    poll(lambda: not replay.playing, timeout=30)
    paused = replay.time_slider.value
    page.wait_for_timeout(400)
    assert replay.time_slider.value == paused
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / "replay_play.png"))
