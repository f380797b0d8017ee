"""``navlab serve --per-client`` in Chromium: two browsers (two contexts, two cookie jars) on
one front server get two independent robots, each in its own worker process (drive one, the
other stays put), and a reload comes back to the same session: the same id, the robot where
it was driven to, not back at the start."""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path

import pytest
from conftest import CHROMIUM, CHROMIUM_ARGS, HIDE_SWIFTSHADER_TOAST
from support import poll

from app.per_client import SESSION_COOKIE, ClassConfig, ClassServerThread

pytestmark = pytest.mark.browser

SHOTS = Path("/tmp/per_client_shots")
VIEWPORT = {"width": 1000, "height": 700}  # two pages render in software: fewer pixels
STILL_M = 0.01   # a robot at rest: its drawn pose moves less than this (estimate noise)


@pytest.fixture(scope="module")
def front():
    with ClassServerThread(ClassConfig(port=0, max_sessions=2, idle_timeout_s=600.0,
                                       start_timeout_s=300.0)) as f:
        yield f


@pytest.fixture(scope="module")
def browsers():
    """Two Chromium processes (two students' machines): each renders its page in software in
    its own GPU process, so the second page is not starved by the first one's drawing."""
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        launched = [p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                      args=CHROMIUM_ARGS) for _ in range(2)]
        try:
            yield launched
        finally:
            for b in launched:
                b.close()


LOGS: dict[str, list[str]] = {}


def open_page(context, url: str, name: str):
    """A page's first visit, up to the worker's answer (the front starts a worker first)."""
    page = context.new_page()
    log = LOGS.setdefault(name, [])
    t0 = time.monotonic()
    page.on("console", lambda m: log.append(f"{time.monotonic() - t0:6.1f} s {m.text[:160]}"))
    page.goto(url, timeout=330_000, wait_until="commit")
    log.append(f"{time.monotonic() - t0:6.1f} s committed")
    return page


def wait_connected(page, name: str) -> None:
    """Wait for the page's WebSocket and its robot node (minutes on a loaded machine)."""
    page.add_style_tag(content=HIDE_SWIFTSHADER_TOAST)
    try:
        page.wait_for_function("() => !document.body.innerText.includes('Connecting...')",
                               timeout=240_000)
        page.wait_for_function("() => window.__viserMutable?.nodeRefFromName?.['/robot'] "
                               "!== undefined", timeout=120_000)
    except Exception:
        SHOTS.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(Exception):
            page.screenshot(path=str(SHOTS / f"{name}_not_connected.png"), timeout=10_000)
        pytest.fail(f"{name} did not connect; its console:\n" + "\n".join(LOGS.get(name, [])))


def drawn_robot(page) -> tuple[float, float]:
    """Where the page's three.js scene draws the robot (x, y in the map frame)."""
    return tuple(page.evaluate(
        "() => { const p = window.__viserMutable.nodeRefFromName['/robot'].position;"
        " return [p.x, p.y]; }"))


def session_id(context) -> str:
    (value,) = [c["value"] for c in context.cookies() if c["name"] == SESSION_COOKIE]
    return value


def test_two_browsers_two_robots_and_a_reload_keeps_its_session(front, browsers):
    SHOTS.mkdir(parents=True, exist_ok=True)
    url = f"http://127.0.0.1:{front.server.port}/"
    one = browsers[0].new_context(viewport=VIEWPORT)
    two = browsers[1].new_context(viewport=VIEWPORT)
    try:
        # both first visits before either page draws (software WebGL starves a spawn)
        page1, page2 = open_page(one, url, "page1"), open_page(two, url, "page2")
        wait_connected(page1, "page1")
        wait_connected(page2, "page2")
        id1, id2 = session_id(one), session_id(two)
        assert id1 != id2 and set(front.server.sessions) == {id1, id2}
        (cookie,) = [c for c in one.cookies() if c["name"] == SESSION_COOKIE]
        assert cookie["httpOnly"] and cookie["sameSite"] == "Strict"
        start1 = poll(lambda: (p := drawn_robot(page1)) != (0.0, 0.0) and p)  # first update
        start2 = poll(lambda: (p := drawn_robot(page2)) != (0.0, 0.0) and p)
        assert math.dist(start1, start2) < STILL_M       # the same scenario and seed

        page1.get_by_role("tab", name="Drive").click()
        button = page1.get_by_role("button", name="Forward", exact=True)
        box = button.bounding_box()
        page1.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page1.mouse.down()
        try:
            moved = poll(lambda: math.dist(drawn_robot(page1), start1) > 0.4 and True,
                         timeout=60.0)
        finally:
            page1.mouse.up()
        assert moved
        page1.screenshot(path=str(SHOTS / "driven.png"))
        page2.screenshot(path=str(SHOTS / "other.png"))
        assert math.dist(drawn_robot(page2), start2) < STILL_M, "the other robot moved"

        # let the first robot stop, then reload: the same session, the robot where it stopped
        def resting():
            """robot 1 at rest"""
            before = drawn_robot(page1)
            page1.wait_for_timeout(700)
            return math.dist(drawn_robot(page1), before) < 1e-3
        poll(resting, timeout=60.0)
        parked = drawn_robot(page1)
        page1.reload(timeout=150_000)
        wait_connected(page1, "page1")
        poll(lambda: math.dist(drawn_robot(page1), start1) > 0.3, timeout=60.0)
        assert math.dist(drawn_robot(page1), parked) < 0.02
        assert session_id(one) == id1 and set(front.server.sessions) == {id1, id2}
        assert math.dist(drawn_robot(page2), start2) < STILL_M
        page1.screenshot(path=str(SHOTS / "reloaded.png"))
    finally:
        one.close()
        two.close()
