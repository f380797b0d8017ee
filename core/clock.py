"""The simulated clock: the one source of time for every component (integer nanoseconds)."""

from __future__ import annotations

from dataclasses import dataclass

from core.messages import NANOS_PER_SEC, Time


@dataclass
class SimClock:
    """Simulated time, advanced only by the session loop. Like ROS's /clock with use_sim_time."""

    now_ns: int = 0

    def now(self) -> Time:
        return Time.from_nanoseconds(self.now_ns)

    def seconds(self) -> float:
        return self.now_ns / NANOS_PER_SEC

    def advance(self, dt_ns: int) -> None:
        if dt_ns < 0:
            raise ValueError(f"the clock cannot go backwards (dt_ns={dt_ns})")
        self.now_ns += dt_ns

    def reset(self) -> None:
        self.now_ns = 0


def hz_to_period_ns(rate_hz: float) -> int:
    """The period of a component running at ``rate_hz``, in whole nanoseconds."""
    if rate_hz <= 0:
        raise ValueError(f"rate must be > 0 Hz, got {rate_hz}")
    return int(round(NANOS_PER_SEC / rate_hz))
