"""The Sim tab (speed, reset, step, what to draw) and the status line above the tabs.

The status line's collision count is the simulator's ``/sim/collision_count``
(std_msgs/UInt32), and "touching" shows while ``/RosAria/bumper_state`` has a bumper pressed."""

from __future__ import annotations

import html
import math

import viser

from core.session import Session

from app.scene import SceneView
from app.sim_loop import STEP_BUTTON_S, SimLoop

COLLISION_COUNT_TOPIC = "/sim/collision_count"
BUMPER_TOPIC = "/RosAria/bumper_state"
SPEEDS = {"Pause": 0.0, "1×": 1.0, "2×": 2.0, "5×": 5.0, "max": math.inf}


def speed_label(speed: float) -> str:
    for label, value in SPEEDS.items():
        if value == speed:
            return "paused" if value == 0 else label
    return f"{speed:g}×"


class SimPanel:
    """Simulation controls. Speed changes act on the loop; reset goes through ``post``."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop, scene: SceneView) -> None:
        self.loop = loop
        self.speed = gui.add_button_group("Speed", tuple(SPEEDS))
        self.speed.on_click(lambda _: loop.set_speed(SPEEDS[self.speed.value]))
        self.step = gui.add_button(f"Step {STEP_BUTTON_S:g} s", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                   hint="advance the paused simulation")
        self.step.on_click(lambda _: loop.request_step())
        self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH,
                                    hint="start the scenario again: time 0, same seed")
        self.reset.on_click(lambda _: self.request_reset())
        with gui.add_folder("Display"):
            self.show_map = gui.add_checkbox("Occupancy map on the floor", initial_value=True)
            self.show_map.on_update(lambda _: loop.session.post(scene.set_show_map,
                                                                self.show_map.value))

    def request_reset(self) -> None:
        def apply() -> None:
            self.loop.teleop.clear()
            self.loop.session.reset()
        self.loop.session.post(apply)


def touching(bumpers: object | None) -> bool:
    """Whether a rosaria/BumperState has any front or rear bumper pressed."""
    return bumpers is not None and any([*bumpers.front_bumpers, *bumpers.rear_bumpers])


class StatusLine:
    """One markdown line: sim time, real-time factor, speed, collisions (from the topics)."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop) -> None:
        self.loop = loop
        self.markdown = gui.add_markdown("starting…")

    def text(self, session: Session) -> str:
        rtf = self.loop.real_time_factor()
        count = session.latest(COLLISION_COUNT_TOPIC)
        collisions = count.data if count is not None else 0
        colour = "#c0392b" if collisions else "#2e7d32"
        text = (f"**t** {session.time:8.2f} s · **RTF** {rtf:5.2f}× · "
                f"**speed** {speed_label(self.loop.speed)} · "
                f"**collisions** <span style=\"color:{colour}\">{collisions}</span>")
        if touching(session.latest(BUMPER_TOPIC)):
            text += " <span style=\"color:#c0392b\">(touching)</span>"
        problems = [self.loop.last_error] if self.loop.last_error else []
        problems += [f"warning: {w}" for w in session.warnings]
        for problem in problems:  # the loop's last error, the scenario's warnings
            text += f"<br/><span style=\"color:#c0392b\">{html.escape(problem)}</span>"
        return text

    def refresh(self, session: Session) -> None:
        self.markdown.content = self.text(session)
