"""The Sim tab (speed, reset, step, what to draw) and the status line above the tabs.

The status line's collision count is the simulator's ``/sim/collision_count``
(std_msgs/UInt32), and "touching" shows while ``/RosAria/bumper_state`` has a bumper pressed."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Callable

from core import paths

import viser

from core.session import Session

from app.scene import SceneView
from app.sim_loop import STEP_BUTTON_S, SimLoop

COLLISION_COUNT_TOPIC = "/sim/collision_count"
BUMPER_TOPIC = "/RosAria/bumper_state"
SPEEDS = {"Pause": 0.0, "1×": 1.0, "2×": 2.0, "5×": 5.0, "max": math.inf}


def shipped_scenarios() -> dict[str, Path]:
    """File name → path of each scenario shipped in scenarios/ (the picker's only options)."""
    return {p.name: p for p in sorted(paths.SCENARIOS.glob("*.yaml"))}


def scenario_label(session: Session) -> str:
    """The running scenario's name and file, as the status line shows them."""
    source = session.scenario.source
    where = Path(source).name if source is not None else "built-in default"
    return f"{session.scenario.name} ({where})"


def speed_label(speed: float) -> str:
    for label, value in SPEEDS.items():
        if value == speed:
            return "paused" if value == 0 else label
    return f"{speed:g}×"


class SimPanel:
    """Simulation controls. Speed changes act on the loop; reset goes through ``post``."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop, scene: SceneView,
                 switch: Callable[[str], None] | None = None) -> None:
        self.loop = loop
        self.speed = gui.add_button_group("Speed", tuple(SPEEDS))
        self.speed.on_click(lambda _: loop.set_speed(SPEEDS[self.speed.value]))
        self.step = gui.add_button(f"Step {STEP_BUTTON_S:g} s", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                   hint="advance the paused simulation")
        self.step.on_click(lambda _: loop.request_step())
        self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH,
                                    hint="start the scenario again: time 0, same seed")
        self.reset.on_click(lambda _: self.request_reset())
        if switch is not None:
            with gui.add_folder("Scenario"):
                options = tuple(shipped_scenarios())
                source = loop.session.scenario.source
                current = Path(source).name if source is not None else ""
                self.scenario = gui.add_dropdown(
                    "Scenario file", options,
                    initial_value=current if current in options else options[0])
                self.load_scenario = gui.add_button(
                    "Restart on this scenario", icon=viser.Icon.FILE_IMPORT,
                    hint="build a new session from the scenario (time 0); the page follows")
                self.load_scenario.on_click(lambda _: switch(self.scenario.value))
                self.scenario_note = gui.add_markdown("")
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
        text = (f"**scenario** {html.escape(scenario_label(session))} · "
                f"**t** {session.time:8.2f} s · **RTF** {rtf:5.2f}× · "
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
