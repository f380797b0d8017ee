"""The one background thread that runs the session for the page.

It steps the session in 10 ms physics ticks, paced to a speed factor (paused, 1×, 2×, 5×, or as
fast as the CPU allows), applies the commands the GUI queued with ``session.post`` between
ticks, republishes the teleop command at 10 Hz of simulated time, and calls the page's refresh
functions at about 20 Hz of wall time. Everything that touches the session runs in this thread
while holding ``lock``; other threads (tests, the CLI) take the lock to read it.

The page's controls never wait for that lock: a speed change or a step request is recorded at
once and taken up by the loop before its next tick (it cuts a running batch of steps short),
and one batch of steps spends at most ``STEP_BUDGET_S`` of wall time, after which the loop
sleeps ``MAX_SPEED_SLEEP_S`` at "max" so the web server's thread gets the interpreter too.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from typing import Any, Callable

from core.messages import NANOS_PER_SEC
from core.session import Session

TICK_S = 0.01                 # one physics tick of Session.step()
REFRESH_PERIOD_S = 0.05       # GUI refresh, ~20 Hz wall
STEP_BUDGET_S = 0.04          # wall time spent stepping before the GUI gets its turn
MAX_SPEED_SLEEP_S = 0.008     # at "max": the web server's share of the interpreter per batch
MAX_LAG_S = 0.25              # sim time we may fall behind before giving up on catching up
TELEOP_PERIOD_NS = NANOS_PER_SEC // 10  # teleop_twist_keyboard-like 10 Hz republish
STEP_BUTTON_S = 0.1           # what one press of "Step" advances while paused

log = logging.getLogger(__name__)

Refresher = Callable[[Session], None]
SessionDone = Callable[["Session | None", "Exception | None"], None]


class Teleop:
    """The drive panel's standing command, republished on /cmd_vel every 0.1 s of sim time.

    RosAria stops the robot 0.6 s after the last cmd_vel, so a command held down in the GUI
    has to be sent again and again, like a ROS teleop node does. Only the loop thread calls
    these methods (the GUI reaches them through ``session.post``)."""

    def __init__(self) -> None:
        self.command: tuple[float, float] | None = None
        self.label = "stopped"
        self._next_ns = 0

    def activate(self, session: Session, linear_x: float, angular_z: float, label: str) -> None:
        self.command, self.label = (linear_x, angular_z), label
        session.send_cmd_vel(linear_x, angular_z)
        self._next_ns = session.now_ns() + TELEOP_PERIOD_NS

    def stop(self, session: Session) -> None:
        """Send one zero twist and stop republishing."""
        self.command, self.label = None, "stopped"
        session.send_cmd_vel(0.0, 0.0)

    def clear(self) -> None:
        self.command, self.label = None, "stopped"

    def tick(self, session: Session) -> None:
        if self.command is not None and session.now_ns() >= self._next_ns:
            session.send_cmd_vel(*self.command)
            self._next_ns = session.now_ns() + TELEOP_PERIOD_NS


def post_reporting(session: Session, command: Callable[[Session], Any],
                   report: Callable[[str], None], what: str) -> None:
    """Run ``command(session)`` between two steps (``Session.post``) and ``report`` its error
    text, or "" when it succeeded, so a panel shows the error instead of the loop stopping."""
    def apply() -> None:
        try:
            command(session)
            report("")
        except Exception as exc:  # noqa: BLE001 - shown to the user, the loop goes on
            message = f"{type(exc).__name__}: {exc}"
            log.warning("%s command failed: %s", what, message)
            report(message)
    session.post(apply)


class SimLoop:
    """Runs ``session`` in one thread at ``speed`` × real time and refreshes the GUI."""

    def __init__(self, session: Session, speed: float = 1.0) -> None:
        self.session = session
        self.lock = threading.RLock()
        self.teleop = Teleop()
        self.refreshers: list[Refresher] = []
        self.after_steps: list[Refresher] = []  # after each batch of steps (app/foxglove_bridge.py)
        self._speed = max(0.0, speed)
        self._anchor: tuple[float, float] | None = None  # (wall, sim) pacing reference
        self._pending_steps = 0
        self._requested_speed: float | None = None  # set by any thread, taken by the loop
        self._requested_steps = 0
        self._requested_session: tuple[Callable[[], Session], SessionDone] | None = None
        self._request_lock = threading.Lock()  # guards only the two fields above (never waits)
        self._poke = threading.Event()  # wakes the loop thread early
        self._history: collections.deque[tuple[float, float]] = collections.deque()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._next_refresh = 0.0
        self.refresh_count = 0
        self.last_error: str | None = None
        session.paused = self._speed == 0.0

    # --- controls (any thread) ------------------------------------------------------------

    @property
    def speed(self) -> float:
        """0 = paused, ``math.inf`` = as fast as possible, else the target real-time factor
        (a change asked for but not yet taken up by the loop counts already)."""
        requested = self._requested_speed
        return self._speed if requested is None else requested

    def set_speed(self, speed: float) -> None:
        """Change the speed factor (0 pauses). Does not wait for the loop: the loop takes it
        up before its next tick, cutting a running batch of steps short."""
        if speed < 0 or math.isnan(speed):
            raise ValueError(f"speed must be >= 0 (0 = pause, inf = max), got {speed}")
        with self._request_lock:
            self._requested_speed = speed
        self._poke.set()
        if self.lock.acquire(blocking=False):  # the loop is idle (or this is its thread)
            try:
                self._take_requests()
            finally:
                self.lock.release()

    def request_step(self, seconds: float = STEP_BUTTON_S) -> None:
        """Advance ``seconds`` of sim time at once (meant for when paused)."""
        with self._request_lock:
            self._requested_steps += max(1, int(round(seconds / TICK_S)))
        self._poke.set()

    def replace_session(self, build: Callable[[], Session], done: SessionDone) -> None:
        """Run ``build()`` on the loop thread between two steps and, if it returns, run the
        new session from then on (the speed stays; teleop stops). ``done(new, None)`` or
        ``done(None, error)`` is called there too, holding ``lock``; on an error the running
        session goes on untouched."""
        with self._request_lock:
            self._requested_session = (build, done)
        self._poke.set()

    def _take_session(self) -> None:
        with self._request_lock:
            request, self._requested_session = self._requested_session, None
        if request is None:
            return
        build, done = request
        try:
            session = build()
        except Exception as exc:  # a bad scenario: keep the running one
            done(None, exc)
            return
        self.session = session
        self.teleop.clear()
        self._anchor = None
        self._pending_steps = 0
        self._history.clear()
        self.last_error = None
        session.paused = self._speed == 0.0
        done(session, None)

    def _take_requests(self) -> None:
        """Apply the speed change and step requests other threads made (holding ``lock``)."""
        self._take_session()
        with self._request_lock:
            speed, self._requested_speed = self._requested_speed, None
            steps, self._requested_steps = self._requested_steps, 0
        if speed is not None:
            self._speed = speed
            self._anchor = None
            self.session.paused = speed == 0.0
        self._pending_steps += steps

    def _interrupted(self) -> bool:
        """Whether another thread asked for something the running batch must not delay."""
        return self._requested_speed is not None or self._requested_session is not None

    def real_time_factor(self) -> float:
        """Sim seconds per wall second over the last second or so (0 when paused)."""
        with self.lock:
            if len(self._history) < 2 or self._speed == 0.0:
                return 0.0
            (w0, s0), (w1, s1) = self._history[0], self._history[-1]
            return (s1 - s0) / (w1 - w0) if w1 > w0 else 0.0

    # --- the thread -----------------------------------------------------------------------

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="navlab-sim-loop", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._poke.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def _run(self) -> None:
        while not self._stop.is_set():
            self.iterate(time.monotonic())
            self._poke.wait(self._sleep_time())
            self._poke.clear()

    def _sleep_time(self) -> float:
        if math.isinf(self._speed):
            return MAX_SPEED_SLEEP_S  # the server threads' turn
        return min(TICK_S / max(self._speed, 1.0), 0.01)

    def iterate(self, now: float) -> None:
        """One pass: step as far as pacing allows, then refresh the GUI if it is due."""
        with self.lock:
            self._take_requests()
            try:
                self._advance(now)
            except Exception as exc:  # keep the page alive: pause and show what broke
                log.exception("the simulation stopped")
                self.last_error = f"simulation paused after an error: {type(exc).__name__}: {exc}"
                self._speed = 0.0
                self._pending_steps = 0
                self.session.paused = True
            self._record(now)
            for hook in self.after_steps:
                try:
                    hook(self.session)
                except Exception:  # noqa: BLE001 - a bridge must not stop the simulation
                    log.exception("after-step hook failed")
            if now >= self._next_refresh:
                self._next_refresh = now + REFRESH_PERIOD_S
                self._refresh()

    def _tick(self) -> None:
        self.session.apply_pending()
        self.teleop.tick(self.session)
        self.session.step()

    def _advance(self, now: float) -> None:
        session = self.session
        if self._speed == 0.0 or self._pending_steps:
            session.apply_pending()
            while self._pending_steps:
                self._pending_steps -= 1
                self._tick()
            self._anchor = None
            if self._speed == 0.0:
                return
        deadline = time.monotonic() + STEP_BUDGET_S
        if math.isinf(self._speed):
            while time.monotonic() < deadline and not self._interrupted():
                self._tick()
            return
        if self._anchor is None:
            self._anchor = (now, session.time)
        wall0, sim0 = self._anchor
        target = sim0 + self._speed * (now - wall0)
        if target - session.time > MAX_LAG_S * self._speed:  # the CPU can't keep up: re-anchor
            self._anchor = (now, session.time)
            target = session.time + TICK_S
        while (session.time + TICK_S / 2 <= target and time.monotonic() < deadline
               and not self._interrupted()):
            self._tick()
        if session.time + TICK_S / 2 > target:
            return
        session.apply_pending()

    def _record(self, now: float) -> None:
        self._history.append((now, self.session.time))
        while len(self._history) > 2 and now - self._history[0][0] > 1.0:
            self._history.popleft()
        if self._history and self.session.time < self._history[0][1]:  # reset went back in time
            self._history.clear()
            self._history.append((now, self.session.time))

    def _refresh(self) -> None:
        for refresher in self.refreshers:
            try:
                refresher(self.session)
            except Exception as exc:  # a broken panel must not kill the simulation
                error = f"{type(exc).__name__}: {exc}"
                if error != self.last_error:
                    log.exception("GUI refresh failed")
                self.last_error = error
        self.refresh_count += 1
