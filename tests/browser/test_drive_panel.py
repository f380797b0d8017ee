"""The Drive tab in a real Chromium: hold-to-drive (held → moving past RosAria's 0.6 s
watchdog, released → stopped) and the measured velocity beside the command."""

from __future__ import annotations

import math

import pytest
from support import poll

pytestmark = pytest.mark.browser

SHOTS = "/tmp/m2shots"


def robot(workbench):
    with workbench.loop.lock:
        return workbench.session.ground_truth_pose(), workbench.session.sim.robot.linear


def test_held_button_drives_and_release_stops(page, workbench):
    page.get_by_role("tab", name="Drive").click()
    button = page.get_by_role("button", name="Forward", exact=True)
    box = button.bounding_box()
    start, _ = robot(workbench)
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    try:
        poll(lambda: workbench.loop.teleop.label == "Forward", timeout=5.0)
        page.wait_for_timeout(2000)      # held well past the 0.6 s watchdog
        pose, v = robot(workbench)
        assert v > 0.3                   # still accelerating or at 0.4 m/s: not timed out
        assert math.hypot(pose.x - start.x, pose.y - start.y) > 0.3
        assert workbench.loop.teleop.label == "Forward"
        text = poll(lambda: (t := page.get_by_text("measured:").inner_text())
                    and "/RosAria/pose` v = 0.0" not in t and "v = 0." in t and t)
        page.screenshot(path=f"{SHOTS}/drive_held.png")
        assert "RosAria/pose" in text
    finally:
        page.mouse.up()
    poll(lambda: workbench.loop.teleop.command is None, timeout=3.0)
    poll(lambda: robot(workbench)[1] == 0.0, timeout=5.0)   # ramps down at 0.3 m/s², rests
    stopped, _ = robot(workbench)
    page.wait_for_timeout(800)
    after, _ = robot(workbench)
    assert math.hypot(after.x - stopped.x, after.y - stopped.y) < 1e-3
    page.screenshot(path=f"{SHOTS}/drive_released.png")


def test_a_click_is_a_short_press_not_a_latch(page, workbench):
    page.get_by_role("tab", name="Drive").click()
    page.get_by_role("button", name="Left", exact=True).click()
    page.wait_for_timeout(1500)
    assert workbench.loop.teleop.command is None
    poll(lambda: workbench.session.sim.robot.angular == 0.0, timeout=5.0)


def test_a_lost_release_lapses_after_the_hold_lease(workbench):
    """Hold messages that stop without a release (tab closed mid-press): the command lapses."""
    from app.drive_panel import HOLD_LEASE_S

    workbench.drive_panel.hold("Back")
    poll(lambda: workbench.loop.teleop.label == "Back", timeout=3.0)
    poll(lambda: workbench.loop.teleop.command is None, timeout=HOLD_LEASE_S + 1.0)


def test_the_gate_passes_holds_only_for_offered_buttons_and_rates(workbench):
    import msgspec
    from viser import _messages as vm

    from app.message_gate import Peer, Refused

    gate, forward = workbench.gate, workbench.drive_panel.buttons["Forward"]

    def hold(uuid: str, hz: float) -> bytes:
        return msgspec.msgpack.encode(vm.GuiButtonHoldMessage(uuid, hz).as_serializable_dict())

    gate.screen(Peer(gate.limits), hold(forward._impl.uuid, 10.0))  # what the page sends
    with pytest.raises(Refused, match="a rate it does not offer"):
        gate.screen(Peer(gate.limits), hold(forward._impl.uuid, 1000.0))
    with pytest.raises(Refused, match="a button this page does not show"):
        gate.screen(Peer(gate.limits), hold(workbench.drive_panel.v._impl.uuid, 10.0))


def test_keyboard_teleop_drives_while_a_key_is_held(page, workbench):
    page.get_by_role("tab", name="Drive").click()
    page.mouse.move(300, 450)                     # over the 3D view
    start, _ = robot(workbench)
    page.keyboard.down("ArrowUp")
    try:
        poll(lambda: workbench.loop.teleop.label == "Forward", timeout=5.0)
        page.wait_for_timeout(2000)                   # held past the 0.6 s watchdog
        pose, v = robot(workbench)
        assert v > 0.3 and workbench.loop.teleop.label == "Forward"
        assert math.hypot(pose.x - start.x, pose.y - start.y) > 0.2
    finally:
        page.keyboard.up("ArrowUp")
    poll(lambda: workbench.loop.teleop.command is None, timeout=3.0)
    page.keyboard.down("KeyA")                    # turn left in place, then space stops
    poll(lambda: workbench.loop.teleop.label == "Left", timeout=3.0)
    page.keyboard.press("Space")
    page.keyboard.up("KeyA")
    poll(lambda: workbench.loop.teleop.command is None, timeout=3.0)
    poll(lambda: workbench.session.sim.robot.angular == 0.0, timeout=5.0)
