"""A built tree: ticking (BT.CPP ``Tree::tickExactlyOnce / tickOnce / tickWhileRunning``),
halting, status observers, profiling switch."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterator

from core.bt.blackboard import Blackboard
from core.bt.errors import BTRuntimeError, TickBudgetError
from core.bt.limits import tick_budget_for
from core.bt.node import UNBOUNDED_VISITS, TreeContext, TreeNode
from core.bt.ports import blackboard_key
from core.bt.status import FAILURE, IDLE, RUNNING, SUCCESS, NodeStatus

StatusObserver = Callable[[TreeNode, NodeStatus, NodeStatus], None]


class ManualClock:
    """A simulated clock: ``clock()`` returns nanoseconds; ``advance(ns)`` moves it on."""

    __slots__ = ("ns",)

    def __init__(self, start_ns: int = 0):
        self.ns = int(start_ns)

    def __call__(self) -> int:
        return self.ns

    def advance(self, ns: int) -> None:
        self.ns += int(ns)

    def advance_ms(self, ms: float) -> None:
        self.ns += int(round(ms * 1_000_000))

    def set(self, ns: int) -> None:
        self.ns = int(ns)


@dataclass
class SubtreeInfo:
    """One SubTree instance: its ID, instance path, blackboard and nodes."""

    tree_id: str
    instance_name: str
    path: str
    blackboard: Blackboard
    nodes: list[TreeNode] = field(default_factory=list)


class Tree:
    """The running tree. ``nodes`` lists every node in depth-first order.

    Each tick (``tick_exactly_once``, or ``tick_once`` with its immediate re-ticks) may make
    ``tick_budget`` node visits (``core.bt.limits.tick_budget_for``); the visit beyond halts
    the tree and raises :class:`~core.bt.errors.TickBudgetError` naming the looping node.
    ``last_tick_visits`` is what the last tick used.
    """

    def __init__(self, root: TreeNode, nodes: list[TreeNode], subtrees: list[SubtreeInfo],
                 blackboard: Blackboard, context: TreeContext, tree_id: str,
                 sources: list | None = None):
        self.root_node = root
        self.nodes = nodes
        self.subtrees = subtrees
        self._bb = blackboard
        self.context = context
        self.tree_id = tree_id
        self.sources = sources or []
        self.tick_count = 0
        self.last_status = IDLE
        self.max_wakeup_reticks = 100_000
        self.tick_budget = tick_budget_for(len(nodes))
        self.last_tick_visits = 0
        self._observers: list[StatusObserver] = []
        context.tree = self

    # --- ticking --------------------------------------------------------------------------
    @property
    def clock(self) -> Callable[[], int]:
        return self.context.clock

    def _tick_root(self) -> NodeStatus:
        self.context.wake_up = False
        self.tick_count += 1
        s = self.root_node.execute_tick()
        return s

    def _finish(self, s: NodeStatus) -> NodeStatus:
        if s is SUCCESS or s is FAILURE:
            self.root_node.reset_status()
        self.last_status = s
        return s

    def _budgeted(self, tick: Callable[[], NodeStatus]) -> NodeStatus:
        ctx = self.context
        ctx.visits_left = self.tick_budget
        ctx.waker = None
        try:
            s = tick()
        except TickBudgetError:
            self.last_tick_visits = self.tick_budget
            ctx.visits_left = UNBOUNDED_VISITS
            self.halt_tree()
            raise
        finally:
            if ctx.visits_left != UNBOUNDED_VISITS:
                self.last_tick_visits = self.tick_budget - ctx.visits_left
                ctx.visits_left = UNBOUNDED_VISITS
        return self._finish(s)

    def tick_exactly_once(self) -> NodeStatus:
        """One tick of the root; the wake-up signal is ignored."""
        return self._budgeted(self._tick_root)

    def tick_once(self) -> NodeStatus:
        """Tick; tick again at once while the result is RUNNING and a node emitted the
        wake-up signal (as Nav2 Jazzy's engine does)."""
        return self._budgeted(self._tick_with_reticks)

    def _tick_with_reticks(self) -> NodeStatus:
        s = self._tick_root()
        n = 0
        while s is RUNNING and self.context.wake_up and n < self.max_wakeup_reticks:
            s = self._tick_root()
            n += 1
        return s

    def tick_while_running(self, sleep: Callable[[int], None] | None = None,
                           period_ns: int = 10_000_000, max_ticks: int = 1_000_000
                           ) -> NodeStatus:
        """``tick_once`` until the result is not RUNNING. Between ticks ``sleep(period_ns)``
        is called; by default a :class:`ManualClock` is advanced by ``period_ns``."""
        if sleep is None:
            clock = self.context.clock
            sleep = clock.advance if hasattr(clock, "advance") else (lambda ns: None)
        s = self.tick_once()
        n = 1
        while s is RUNNING:
            if n >= max_ticks:
                raise RuntimeError(f"tree still RUNNING after {max_ticks} ticks")
            sleep(period_ns)
            s = self.tick_once()
            n += 1
        return s

    def halt_tree(self) -> list[BTRuntimeError]:
        """Halt the root, then halt every node (idle ones too), then reset the root.

        A halt always completes, so that Halt and Stop work whatever the tree holds: an
        ``_onHalted`` script that fails (after its node was halted) does not stop the
        others. Returns those failures."""
        errors: list[BTRuntimeError] = []
        for node in [self.root_node, *self.nodes]:
            try:
                node.halt_node()
            except BTRuntimeError as exc:
                errors.append(exc)
            if self.context.version < 4 and node is not self.root_node:
                node.reset_status()
        self.root_node.reset_status()
        self.last_status = IDLE
        return errors

    # --- access ---------------------------------------------------------------------------
    def root_blackboard(self) -> Blackboard:
        return self._bb

    def root_keys_read(self) -> set[str]:
        """The root-blackboard keys the tree's input ports read (``goal="{goal}"``, after
        SubTree remapping): what a caller must provide before the tree can run."""
        keys = set()
        for node in self.nodes:
            for pname, text in node.config.input_ports.items():
                key = blackboard_key(text)
                if key is None:
                    continue
                bb, where = node.config.blackboard.resolve(pname if key == "=" else key)
                if bb is self._bb:
                    keys.add(where)
        return keys

    def __iter__(self) -> Iterator[TreeNode]:
        return iter(self.nodes)

    def find_nodes(self, name: str) -> list[TreeNode]:
        """Nodes whose name or full path equals ``name``."""
        return [n for n in self.nodes if n.name == name or n.full_path == name]

    def node(self, name: str) -> TreeNode:
        """The one node named (or with path) ``name``; KeyError if none or several."""
        found = self.find_nodes(name)
        if len(found) != 1:
            raise KeyError(f"{len(found)} nodes named {name!r}")
        return found[0]

    def node_by_uid(self, uid: int) -> TreeNode:
        for n in self.nodes:
            if n.uid == uid:
                return n
        raise KeyError(uid)

    def apply_visitor(self, fn: Callable[[TreeNode], None]) -> None:
        for n in self.nodes:
            fn(n)

    # --- observers and profiling ----------------------------------------------------------
    def add_status_observer(self, fn: StatusObserver) -> None:
        """Call ``fn(node, previous, current)`` on every stored status change."""
        self._observers.append(fn)
        self._install_observers()

    def remove_status_observer(self, fn: StatusObserver) -> None:
        self._observers.remove(fn)
        self._install_observers()

    def _install_observers(self) -> None:
        obs = list(self._observers)
        if not obs:
            dispatch = None
        elif len(obs) == 1:
            dispatch = obs[0]
        else:
            def dispatch(node, prev, cur, _obs=tuple(obs)):
                for o in _obs:
                    o(node, prev, cur)
        for n in self.nodes:
            n._obs = dispatch

    def enable_profiling(self, on: bool = True) -> None:
        """Measure wall time spent in each node's ``tick()`` (``node.tick_time_ns``,
        inclusive of children). For profiling only; it never affects tree logic."""
        for n in self.nodes:
            n._profile = on
            n._slow = (on or n._pre is not None or n._post is not None
                       or "_pre_tick" in n.__dict__ or "_post_tick" in n.__dict__)

    def reset_statistics(self) -> None:
        for n in self.nodes:
            n.tick_count = 0
            n.tick_time_ns = 0

    def snapshot(self, **kwargs) -> dict:
        """JSON-ready structure + statuses + blackboards (see core.bt.snapshot)."""
        from core.bt.snapshot import tree_snapshot
        return tree_snapshot(self, **kwargs)
