"""A component: one piece of the running system, called by the session loop at its own rate."""

from __future__ import annotations

from dataclasses import dataclass

from core.clock import hz_to_period_ns


_NEVER = 1 << 63  # after any stamp (int64 nanoseconds)


class Component:
    """Base class. Subclasses set ``name`` and ``rate_hz`` and implement ``update(now_ns)``.

    A component reads and writes the session's topics and TF buffer; it never reaches into
    another component's attributes. It owns no thread and never sleeps.
    """

    name: str = "component"
    rate_hz: float = 10.0
    idle: bool = False  # True while there is nothing to do: the scheduler does not call it

    def update(self, now_ns: int) -> None:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(slots=True)
class ScheduledComponent:
    component: Component
    period_ns: int
    next_due_ns: int = 0
    rate_hz: float = 0.0  # the rate period_ns was computed from


class Scheduler:
    """Calls each component when its period has elapsed on the simulated clock."""

    def __init__(self) -> None:
        self._entries: list[ScheduledComponent] = []
        self._next_due_ns = 0  # the earliest next_due_ns of all entries

    def add(self, component: Component, start_ns: int = 0) -> None:
        self._entries.append(ScheduledComponent(component, hz_to_period_ns(component.rate_hz),
                                                start_ns, component.rate_hz))
        self._next_due_ns = min(self._next_due_ns, start_ns)

    def set_rate(self, name: str, hz: float) -> None:
        """Run component ``name`` at ``hz`` from its next call on. A component that changes its
        own ``rate_hz`` (a live parameter set) is picked up the same way at its next call."""
        for entry in self._entries:
            if entry.component.name == name:
                entry.component.rate_hz = hz
                entry.rate_hz, entry.period_ns = hz, hz_to_period_ns(hz)

    def remove(self, name: str) -> None:
        self._entries = [e for e in self._entries if e.component.name != name]

    def get(self, name: str) -> Component | None:
        for entry in self._entries:
            if entry.component.name == name:
                return entry.component
        return None

    def components(self) -> list[Component]:
        return [e.component for e in self._entries]

    def run_due(self, now_ns: int) -> None:
        """Update the components that are due; idle ones keep their beat but are not called."""
        if now_ns < self._next_due_ns:
            return
        entries = self._entries
        earliest = _NEVER if entries else now_ns + 1  # the earliest next due, found on the way
        for entry in entries:  # an entry added in an update is appended: visited in this tick
            due = entry.next_due_ns
            if now_ns >= due:
                component = entry.component
                if not component.idle:
                    component.update(now_ns)
                if component.rate_hz != entry.rate_hz:
                    entry.rate_hz, entry.period_ns = component.rate_hz, hz_to_period_ns(component.rate_hz)
                due += entry.period_ns
                if due <= now_ns:  # fell behind (rate above the physics rate)
                    due = now_ns + entry.period_ns
                entry.next_due_ns = due
            if due < earliest:
                earliest = due
        if self._entries is not entries:  # an update removed entries: the list is a new one
            earliest = min((e.next_due_ns for e in self._entries), default=now_ns + 1)
        self._next_due_ns = earliest
