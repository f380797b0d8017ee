"""The scheduler's heap gives the calls of a plain scan of its entries: same entries, order, stamps."""

from __future__ import annotations

import random

from core.clock import hz_to_period_ns
from core.component import Component, Scheduler


class ScanScheduler:
    """The reference: scan every entry in the order added, call each one due (the old loop)."""

    def __init__(self) -> None:
        self.entries: list[list] = []  # [component, period_ns, next_due_ns, rate_hz]

    def add(self, component: Component, start_ns: int = 0) -> None:
        self.entries.append([component, hz_to_period_ns(component.rate_hz), start_ns,
                             component.rate_hz])

    def remove(self, name: str) -> None:
        self.entries = [e for e in self.entries if e[0].name != name]

    def set_rate(self, name: str, hz: float) -> None:
        for e in self.entries:
            if e[0].name == name:
                e[0].rate_hz = hz
                e[3], e[1] = hz, hz_to_period_ns(hz)

    def components(self) -> list[Component]:
        return [e[0] for e in self.entries]

    def run_due(self, now_ns: int) -> None:
        for e in self.entries:
            if now_ns >= e[2]:
                c = e[0]
                if not c.idle:
                    c.update(now_ns)
                if c.rate_hz != e[3]:
                    e[3], e[1] = c.rate_hz, hz_to_period_ns(c.rate_hz)
                e[2] += e[1]
                if e[2] <= now_ns:
                    e[2] = now_ns + e[1]


class Probe(Component):
    """Logs its calls; with ``rng`` it also toggles idle, changes its rate and edits the
    scheduler from inside its update (adds and removes entries mid-tick)."""

    def __init__(self, name: str, rate_hz: float, log: list, sched, rng: random.Random | None,
                 made: list) -> None:
        self.name, self.rate_hz, self.log, self.sched, self.rng, self.made = (
            name, rate_hz, log, sched, rng, made)

    def update(self, now_ns: int) -> None:
        self.log.append((now_ns, self.name))
        rng = self.rng
        if rng is None:
            return
        r = rng.random()
        if r < 0.03:
            self.rate_hz = rng.choice([1.0, 7.0, 30.0, 100.0, 1000.0])
        elif r < 0.05:
            self.idle = not self.idle
        elif r < 0.07:
            self.made[0] += 1
            child = Probe(f"c{self.made[0]}", rng.choice([5.0, 50.0, 100.0]), self.log,
                          self.sched, None, self.made)
            self.sched.add(child, now_ns - rng.choice([0, 10_000_000, -5_000_000]))
        elif r < 0.09:
            names = [c.name for c in self.sched.components()]
            self.sched.remove(rng.choice(names))


def run_pair(seed: int, ticks: int = 3000) -> tuple[list, list]:
    logs = []
    for cls in (Scheduler, ScanScheduler):
        rng, outer = random.Random(seed), random.Random(seed + 1)
        sched, log, made = cls(), [], [0]
        for i in range(12):
            sched.add(Probe(f"p{i}", rng.choice([1.0, 5.0, 10.0, 20.0, 30.0, 100.0, 1000.0]),
                            log, sched, rng if i % 3 == 0 else None, made),
                      rng.choice([0, 10_000_000, 25_000_000]))
        now = 0
        for _ in range(ticks):
            now += 10_000_000
            sched.run_due(now)
            r = outer.random()  # between ticks, as Session commands do
            if r < 0.01:
                names = [c.name for c in sched.components()]
                if names:
                    sched.set_rate(outer.choice(names), outer.choice([2.0, 20.0, 100.0]))
            elif r < 0.015:
                made[0] += 1
                sched.add(Probe(f"o{made[0]}", 10.0, log, sched, None, made), now)
            elif r < 0.02:
                names = [c.name for c in sched.components()]
                if names:
                    sched.remove(outer.choice(names))
        log.append(tuple(c.name for c in sched.components()))
        logs.append(log)
    return logs[0], logs[1]


def test_same_calls_as_a_scan_over_random_schedules() -> None:
    for seed in range(8):
        heap_log, scan_log = run_pair(seed)
        assert len(heap_log) > 1000
        assert heap_log == scan_log, f"seed {seed}"


def test_order_within_a_tick_is_the_order_added() -> None:
    log: list = []
    sched = Scheduler()
    for name, hz, start in [("a", 10.0, 50_000_000), ("b", 100.0, 0), ("c", 1000.0, 0),
                            ("d", 10.0, 0)]:
        sched.add(Probe(name, hz, log, sched, None, [0]), start)
    for now in range(10_000_000, 110_000_001, 10_000_000):
        sched.run_due(now)
    assert [n for t, n in log if t == 10_000_000] == ["b", "c", "d"]
    assert [n for t, n in log if t == 50_000_000] == ["a", "b", "c"]
    assert [n for t, n in log if t == 100_000_000] == ["b", "c", "d"]
    assert [n for t, n in log if t == 110_000_000] == ["b", "c"]


def test_removed_entry_is_not_called_again_and_readded_one_is() -> None:
    log: list = []
    sched = Scheduler()
    sched.add(Probe("a", 100.0, log, sched, None, [0]))
    sched.run_due(10_000_000)
    sched.remove("a")
    sched.run_due(20_000_000)
    assert log == [(10_000_000, "a")] and sched.get("a") is None
    sched.add(Probe("a", 100.0, log, sched, None, [0]), 30_000_000)
    sched.run_due(30_000_000)
    assert log[-1] == (30_000_000, "a") and len(log) == 2


class AddThenRemove(Component):
    """Adds ``child`` (due now) and removes it again inside one update, then one more."""

    name, rate_hz = "parent", 100.0

    def __init__(self, sched, child: Component, extra: Component) -> None:
        self.sched, self.child, self.extra = sched, child, extra

    def update(self, now_ns: int) -> None:
        if now_ns == 10_000_000:
            self.sched.add(self.child, now_ns)
            self.sched.remove(self.child.name)
            self.sched.add(self.extra, now_ns)


def test_entries_edited_mid_tick_behave_as_in_a_scan() -> None:
    for cls in (Scheduler, ScanScheduler):
        log: list = []
        sched = cls()
        child = Probe("child", 100.0, log, sched, None, [0])
        extra = Probe("extra", 100.0, log, sched, None, [0])
        sched.add(AddThenRemove(sched, child, extra))
        sched.run_due(10_000_000)
        sched.run_due(20_000_000)
        # the scan still visits the child it appended before the remove; "extra" was added to
        # the list the remove made, so it waits for the next tick
        assert log == [(10_000_000, "child"), (20_000_000, "extra")], cls.__name__
