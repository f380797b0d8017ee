"""The Drive tab: teleop buttons, v / ω sliders and a red emergency stop.

A pressed direction stays active (republished at 10 Hz of sim time by :class:`Teleop`) until
Stop, another direction, or the emergency stop. Every action is queued with ``session.post``."""

from __future__ import annotations

import viser

from core.session import Session

from app.sim_loop import SimLoop

MAX_V = 1.2           # m/s, the P3DX's top speed (p3dx.md)
MAX_W = 5.2           # rad/s, ≈ 300 °/s
DEFAULT_V, DEFAULT_W = 0.4, 1.0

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
        for label, icon in ICONS.items():
            button = gui.add_button(label, icon=icon)
            button.on_click(lambda _, label=label: self.drive(label))
            self.buttons[label] = button
        self.stop_button = gui.add_button("Stop", icon=viser.Icon.PLAYER_STOP, color="gray")
        self.stop_button.on_click(lambda _: self.stop())
        self.estop = gui.add_button("EMERGENCY STOP", icon=viser.Icon.HAND_STOP, color="red")
        self.estop.on_click(lambda _: self.emergency_stop())
        self.state = gui.add_markdown("teleop: stopped")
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
        if teleop.command is None:
            text = "teleop: **stopped**"
        else:
            v, w = teleop.command
            text = f"teleop: **{teleop.label}** — cmd_vel v = {v:.2f} m/s, ω = {w:.2f} rad/s"
        self.state.content = text
