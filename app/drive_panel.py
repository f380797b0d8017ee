"""The Drive tab: hold-to-drive buttons, v / ω sliders, a red emergency stop, and the measured
velocity beside the command.

Hold-to-drive: while a direction button is held, the page sends viser's button-hold message at
10 Hz and the loop's :class:`Teleop` republishes that direction's Twist on /cmd_vel at 10 Hz of
simulated time; releasing the button (viser's click, which comes on pointer-up) sends one zero
Twist. Should the release be lost (a closed tab, a dropped connection), the command lapses
``HOLD_LEASE_S`` of wall time after the last hold message; RosAria's 0.6 s watchdog on the robot
still applies to whatever was sent. Every action is queued with ``session.post``.

Keyboard teleop, as teleop_twist_keyboard: W/↑ forward, S/↓ back, A/← left, D/→ right while
held, space stops. viser 1.1 sends the server no key events, so a small script in the tab's
HTML (see :func:`keyboard_html`) turns a key press into a press of the matching button (the
same hold messages, through the same message gate) and its release into the button's release.
It takes those keys from viser's keyboard camera moves, and leaves them alone while a text
field or slider has the focus."""

from __future__ import annotations

import html
import json
import math
import time

import viser

from core.session import Session

from app.sim_loop import SimLoop

MAX_V = 1.2           # m/s, the P3DX's top speed (p3dx.md)
MAX_W = 5.2           # rad/s, ≈ 300 °/s
DEFAULT_V, DEFAULT_W = 0.4, 1.0
HOLD_HZ = 10.0        # button-hold messages a second while a direction is held (wall time)
HOLD_LEASE_S = 0.5    # wall seconds without a hold message before a held command lapses

KEYS = {"KeyW": "Forward", "ArrowUp": "Forward", "KeyS": "Back", "ArrowDown": "Back",
        "KeyA": "Left", "ArrowLeft": "Left", "KeyD": "Right", "ArrowRight": "Right"}
KEYS_HELP = ("**Keyboard** (outside text fields): hold **W**/↑ forward, **S**/↓ back, "
             "**A**/← left, **D**/→ right; **space** stops.")

# direction → (sign of v, sign of ω)
DIRECTIONS = {"Forward": (1, 0), "Back": (-1, 0), "Left": (0, 1), "Right": (0, -1),
              "Arc (v, ω)": (1, 1)}
ICONS = {"Forward": viser.Icon.ARROW_UP, "Back": viser.Icon.ARROW_DOWN,
         "Left": viser.Icon.ROTATE_2, "Right": viser.Icon.ROTATE_CLOCKWISE_2,
         "Arc (v, ω)": viser.Icon.ARROW_FORWARD_UP}


class DrivePanel:
    """Drive widgets wired to the loop's teleop."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop) -> None:
        self.loop = loop
        self.v = gui.add_slider("v (m/s)", min=0.0, max=MAX_V, step=0.05, initial_value=DEFAULT_V)
        self.w = gui.add_slider("ω (rad/s)", min=0.0, max=MAX_W, step=0.1, initial_value=DEFAULT_W)
        self.buttons: dict[str, viser.GuiButtonHandle] = {}
        self._last_hold = -math.inf     # time.monotonic() of the last hold message
        self._holding: str | None = None  # the button held now, if any
        for label, icon in ICONS.items():
            button = gui.add_button(label, icon=icon, hint="hold to drive; release stops")
            button.on_hold(lambda _, label=label: self.hold(label), callback_hz=HOLD_HZ)
            button.on_click(lambda _, label=label: self.release(label))
            self.buttons[label] = button
        self.stop_button = gui.add_button("Stop", icon=viser.Icon.PLAYER_STOP, color="gray")
        self.stop_button.on_click(lambda _: self.stop())
        self.estop = gui.add_button("EMERGENCY STOP", icon=viser.Icon.HAND_STOP, color="red")
        self.estop.on_click(lambda _: self.emergency_stop())
        self.state = gui.add_markdown("teleop: stopped")
        self.measured = gui.add_markdown("measured: –")
        gui.add_markdown(KEYS_HELP)
        self.keyboard = gui.add_html(keyboard_html(
            {code: self.buttons[label]._impl.uuid for code, label in KEYS.items()},
            self.stop_button._impl.uuid))
        for slider in (self.v, self.w):
            slider.on_update(lambda _: self._retarget())

    def command_for(self, label: str) -> tuple[float, float]:
        sv, sw = DIRECTIONS[label]
        return sv * float(self.v.value), sw * float(self.w.value)

    def drive(self, label: str) -> None:
        """Start sending the command of ``label`` (e.g. "Forward")."""
        v, w = self.command_for(label)
        session = self.loop.session
        session.post(lambda: self.loop.teleop.activate(self.loop.session, v, w, label))

    def hold(self, label: str) -> None:
        """A hold message for ``label``'s button: drive (or keep driving) that way."""
        self._last_hold, self._holding = time.monotonic(), label
        if self.loop.teleop.label != label or self.loop.teleop.command != self.command_for(label):
            self.drive(label)

    def release(self, label: str) -> None:
        """The button was let go (viser's click comes on pointer-up): stop if it was driving."""
        self._last_hold, self._holding = -math.inf, None
        session = self.loop.session
        session.post(lambda: self.loop.teleop.label == label and self.loop.teleop.stop(session))

    def stop(self) -> None:
        self.loop.session.post(lambda: self.loop.teleop.stop(self.loop.session))

    def emergency_stop(self) -> None:
        def apply() -> None:
            self.loop.teleop.stop(self.loop.session)
            self.loop.session.emergency_stop()
        self.loop.session.post(apply)

    def _retarget(self) -> None:
        """Slider moved while driving: keep going in the same direction at the new speed."""
        label = self.loop.teleop.label
        if label in DIRECTIONS:
            self.drive(label)

    def refresh(self, session: Session) -> None:
        teleop = self.loop.teleop
        held = self._holding
        if held is not None and time.monotonic() - self._last_hold > HOLD_LEASE_S:
            self._holding = None     # the release was lost: the held command lapses
            session.post(lambda: self.loop.teleop.label == held and self.loop.teleop.stop(session))
        measured = measured_text(session)
        if measured != self.measured.content:
            self.measured.content = measured
        if teleop.command is None:
            text = "teleop: **stopped**"
        else:
            v, w = teleop.command
            text = f"teleop: **{teleop.label}** — cmd_vel v = {v:.2f} m/s, ω = {w:.2f} rad/s"
        if text != self.state.content:
            self.state.content = text


def measured_text(session: Session) -> str:
    """The velocity the robot reports: the twist of /RosAria/pose (wheel odometry, base_link)
    and, when it runs, of /odometry/filtered (the EKF)."""
    parts = []
    for topic in ("/RosAria/pose", "/odometry/filtered"):
        msg = session.latest(topic)
        if msg is not None:
            twist = msg.twist.twist
            parts.append(f"`{topic}` v = {twist.linear.x:.2f} m/s, ω = {twist.angular.z:.2f} rad/s")
    return "measured: " + ("; ".join(parts) if parts else "no odometry yet")


_KEYBOARD_JS = """(() => {
  if (window.__navlabTeleop) return;
  window.__navlabTeleop = true;
  const keys = KEYS, stop = STOP, held = new Map();
  const typing = (t) => t instanceof Element && (t.closest("input, textarea, select, [contenteditable]") !== null
      || t.getAttribute("role") === "slider");
  const send = (id, type) => {
    const b = document.getElementById(id);
    if (!b) return;
    b.dispatchEvent(new PointerEvent(type, {bubbles: true, button: 0, pointerId: 7, isPrimary: true}));
    if (type === "pointerup") b.click();
  };
  const releaseAll = () => { for (const id of held.values()) send(id, "pointerup"); held.clear(); };
  window.addEventListener("keydown", (e) => {
    if (typing(e.target) || e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.code === "Space") {
      e.preventDefault(); e.stopImmediatePropagation();
      releaseAll(); const b = document.getElementById(stop); if (b) b.click();
      return;
    }
    const id = keys[e.code];
    if (!id) return;
    e.preventDefault(); e.stopImmediatePropagation();
    if (e.repeat || held.has(e.code)) return;
    releaseAll(); held.set(e.code, id); send(id, "pointerdown");
  }, true);
  window.addEventListener("keyup", (e) => {
    const id = held.get(e.code);
    if (!id) return;
    e.preventDefault(); e.stopImmediatePropagation();
    held.delete(e.code); send(id, "pointerup");
  }, true);
  window.addEventListener("blur", releaseAll);
})()"""


def keyboard_html(keys: dict[str, str], stop_uuid: str) -> str:
    """A hidden element whose error handler installs the keyboard teleop (viser's HTML widget
    runs no <script>; an <img> with an empty source fires ``error`` at once, without a request).
    ``keys`` maps KeyboardEvent.code to the uuid of the button it holds."""
    js = _KEYBOARD_JS.replace("KEYS", json.dumps(keys)).replace("STOP", json.dumps(stop_uuid))
    return f'<img src="" alt="" style="display:none" onerror="{html.escape(js, quote=True)}">'
