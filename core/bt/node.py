"""Tree nodes: the base class and the BehaviorTree.CPP base classes in snake_case.

Subclass one of :class:`SyncActionNode`, :class:`StatefulActionNode`, :class:`ActionNodeBase`,
:class:`ConditionNode`, :class:`ControlNode`, :class:`DecoratorNode`; declare ports in a
``provided_ports()`` staticmethod/classmethod returning a list of ``input_port(...)`` etc., and
register the class with ``BehaviorTreeFactory.register_node_type(id, cls, *extra_args)``.
The constructor signature is ``(name, config, *extra_args)``.

The tick path is written for speed: ``execute_tick`` has a fast path (no pre/post conditions,
no profiler) that costs one method call plus the node's own ``tick``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from time import perf_counter_ns
from typing import Any, Callable

from core.bt.blackboard import Blackboard, BlackboardEnv
from core.bt.errors import BTRuntimeError, LogicError, NodeExecutionError, PortError
from core.bt.ports import PortInfo, blackboard_key, converter_for
from core.bt.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, NodeStatus, NodeType

_MISSING = object()


#: ``TreeContext.visits_left`` outside a tree's tick: nodes ticked directly are not budgeted.
UNBOUNDED_VISITS = 1 << 62


class TreeContext:
    """State shared by all nodes of one tree: clock, wake-up flag (and the node that last
    emitted it), format version, enums, and the node visits left in the current tick."""

    __slots__ = ("clock", "wake_up", "waker", "version", "enums", "tree", "visits_left")

    def __init__(self, clock: Callable[[], int], version: int = 4,
                 enums: dict[str, int] | None = None):
        self.clock = clock
        self.wake_up = False
        self.waker: TreeNode | None = None
        self.visits_left = UNBOUNDED_VISITS
        self.version = version
        self.enums = enums if enums is not None else {}
        self.tree = None


@dataclass
class NodeConfig:
    """What the factory hands to a node's constructor (BT.CPP ``NodeConfig``)."""

    blackboard: Blackboard
    input_ports: dict[str, str] = field(default_factory=dict)
    output_ports: dict[str, str] = field(default_factory=dict)
    ports: dict[str, PortInfo] = field(default_factory=dict)
    uid: int = 0
    path: str = ""
    registration_id: str = ""
    context: TreeContext | None = None
    version: int = 4
    pre_conditions: dict[str, Any] = field(default_factory=dict)
    post_conditions: dict[str, Any] = field(default_factory=dict)
    source_file: str = ""
    source_line: int = 0
    other_attributes: dict[str, str] = field(default_factory=dict)
    kind: NodeType = NodeType.ACTION


def _over_budget(node: "TreeNode") -> None:
    """Raise the TickBudgetError for the visit of ``node`` that overran its tree's budget."""
    from core.bt.budget import tick_budget_error
    raise tick_budget_error(node)


def compile_script(source: str):
    """Parse a script with core.bt.script (imported lazily: it is optional until used)."""
    from core.bt.script import parse_script
    return parse_script(source)


class TreeNode:
    """Base of every node. ``status`` is the stored status; ``tick_count`` counts ticks."""

    __slots__ = ("name", "config", "status", "uid", "full_path", "registration_id", "tick_count",
                 "tick_time_ns", "children", "parent", "_slow", "_obs", "_ctx", "_in", "_out",
                 "_out_key", "_pre", "_post", "_env", "_profile", "__dict__", "__weakref__")

    kind: NodeType = NodeType.ACTION

    def __init__(self, name: str, config: NodeConfig | None = None):
        if config is None:
            config = NodeConfig(Blackboard(), context=TreeContext(lambda: 0))
        self.name = name
        self.config = config
        self.status = IDLE
        self.uid = config.uid
        self.full_path = config.path or name
        self.registration_id = config.registration_id or type(self).__name__
        self.tick_count = 0
        self.tick_time_ns = 0
        self.children: list[TreeNode] = []
        self.parent: TreeNode | None = None
        self._obs = None
        self._ctx = config.context if config.context is not None else TreeContext(lambda: 0)
        self._profile = False
        self._in: dict[str, tuple[bool, Any, Any]] = {}
        self._out: dict[str, str] = {}
        self._out_key: dict[str, str | None] = {}  # the key each output port writes, once
        self._build_port_specs()
        pre, post = config.pre_conditions, config.post_conditions
        self._pre = (pre.get("_failureIf"), pre.get("_successIf"), pre.get("_skipIf"),
                     pre.get("_while")) if pre else None
        self._post = (post.get("_onSuccess"), post.get("_onFailure"), post.get("_post"),
                      post.get("_onHalted")) if post else None
        self._env = None
        if pre or post:
            self._env = BlackboardEnv(config.blackboard, self._ctx.enums if self._ctx else {})
        self._slow = bool(pre or post)

    # --- manifest -------------------------------------------------------------------------
    @staticmethod
    def provided_ports() -> list[PortInfo]:
        """The node's ports; override in subclasses."""
        return []

    def _build_port_specs(self) -> None:
        cfg = self.config
        for pname, text in cfg.input_ports.items():
            info = cfg.ports.get(pname)
            typ = info.type if info is not None else None
            key = blackboard_key(text)
            if key is not None:
                self._in[pname] = (True, pname if key == "=" else key, converter_for(typ))
            else:
                conv = converter_for(typ)
                self._in[pname] = (False, conv(text) if conv is not None else text, None)
        for pname, text in cfg.output_ports.items():
            self._out[pname] = text
            key = blackboard_key(text)
            self._out_key[pname] = pname if key == "=" else key

    # --- ports ----------------------------------------------------------------------------
    def get_input(self, name: str, default: Any = _MISSING) -> Any:
        """Read input port ``name``: a literal (converted to the port type) or a blackboard
        value (strings converted to the port type). If the port is not set, or its blackboard
        key is missing, return ``default`` when given, else raise :class:`PortError`."""
        spec = self._in.get(name)
        if spec is None:
            if default is not _MISSING:
                return default
            if name not in self.config.ports:
                raise PortError(f"get_input('{name}'): the node has no such port (declare it in "
                                f"provided_ports())", self.full_path)
            raise PortError(f"input port '{name}' is not set and has no default",
                            self.full_path)
        is_ptr, v, conv = spec
        if not is_ptr:
            return v
        e = self.config.blackboard.get_entry(v)
        if e is None or (e.sequence_id == 0 and e.value is None):
            if default is not _MISSING:
                return default
            raise PortError(f"input port '{name}': blackboard key '{v}' not found",
                            self.full_path)
        val = e.value
        if conv is not None and val.__class__ is str:
            try:
                val = conv(val)
            except ValueError as exc:
                raise PortError(f"input port '{name}' (key '{v}'): {exc}", self.full_path) from exc
        return val

    def has_input(self, name: str) -> bool:
        return name in self._in

    def set_output(self, name: str, value: Any) -> bool:
        """Write output port ``name`` to its blackboard key. Returns False when the port is
        not connected in the XML; raises :class:`PortError` when it is connected to something
        that is not a blackboard pointer (including an empty string)."""
        key = self._out_key.get(name)
        if key is None:
            text = self._out.get(name)
            if text is None:
                if name not in self.config.ports:
                    raise PortError(f"set_output('{name}'): the node has no such port",
                                    self.full_path)
                return False
            raise PortError(f"output port '{name}' is '{text}', not a blackboard pointer "
                            f"like {{key}}", self.full_path)
        self.config.blackboard.set(key, value)
        return True

    def blackboard(self) -> Blackboard:
        return self.config.blackboard

    # --- time and signals -----------------------------------------------------------------
    def now_ns(self) -> int:
        """Simulated time of the tree's clock, in nanoseconds."""
        return self._ctx.clock()

    def emit_wake_up_signal(self) -> None:
        """Ask ``Tree.tick_once()`` to tick again at once (BT.CPP ``emitWakeUpSignal``)."""
        ctx = self._ctx
        ctx.wake_up = True
        ctx.waker = self

    # --- status ---------------------------------------------------------------------------
    def set_status(self, status: NodeStatus) -> None:
        prev = self.status
        if prev is not status:
            self.status = status
            if self._obs is not None:
                self._obs(self, prev, status)

    def reset_status(self) -> None:
        if self.status is not IDLE:
            self.set_status(IDLE)

    # --- ticking --------------------------------------------------------------------------
    def tick(self) -> NodeStatus:  # pragma: no cover - abstract
        raise NotImplementedError(f"{type(self).__name__}.tick()")

    def halt(self) -> None:
        """Stop a RUNNING node. Must be idempotent (haltTree halts every node)."""

    def execute_tick(self) -> NodeStatus:
        """Tick with pre/post conditions and status bookkeeping (BT.CPP ``executeTick``)."""
        if self._slow:
            return self._execute_tick_slow()
        ctx = self._ctx
        left = ctx.visits_left - 1
        ctx.visits_left = left
        if left < 0:
            _over_budget(self)
        self.tick_count += 1
        try:
            s = self.tick()
        except BTRuntimeError:
            raise
        except Exception as exc:
            raise NodeExecutionError(f"{type(exc).__name__}: {exc}", self.full_path) from exc
        if s is not self.status and s is not SKIPPED:
            if self._obs is None:
                self.status = s
            else:
                self._set_checked(s)
        return s

    def _set_checked(self, s: NodeStatus) -> None:
        if not isinstance(s, NodeStatus):
            raise LogicError(f"tick() returned {s!r}, not a NodeStatus", self.full_path)
        self.set_status(s)

    def set_pre_tick_function(self, fn: Callable[["TreeNode"], NodeStatus] | None) -> None:
        """BT.CPP ``setPreTickFunction``: ``fn(node)`` runs before each tick; a status other
        than IDLE is used instead of ticking the node (for tests, mocks and tools)."""
        self.__dict__["_pre_tick"] = fn
        self._slow = True

    def set_post_tick_function(self, fn: Callable[["TreeNode", NodeStatus], NodeStatus] | None) -> None:
        """BT.CPP ``setPostTickFunction``: ``fn(node, status)`` runs after each tick; a status
        other than IDLE replaces the one the node returned."""
        self.__dict__["_post_tick"] = fn
        self._slow = True

    def _execute_tick_slow(self) -> NodeStatus:
        ctx = self._ctx
        ctx.visits_left -= 1
        if ctx.visits_left < 0:
            _over_budget(self)
        self.tick_count += 1
        s = None
        pre = self._pre
        if pre is not None:
            s = self._check_pre(pre)
        hook = self.__dict__.get("_pre_tick")
        if s is None and hook is not None:
            hooked = self._call("the pre-tick function", hook, self)
            if hooked is not None and hooked is not IDLE:
                s = hooked
        if s is None:
            try:
                if self._profile:
                    t0 = perf_counter_ns()
                    s = self.tick()
                    self.tick_time_ns += perf_counter_ns() - t0
                else:
                    s = self.tick()
            except BTRuntimeError:
                raise
            except Exception as exc:
                raise NodeExecutionError(f"{type(exc).__name__}: {exc}", self.full_path) from exc
        hook = self.__dict__.get("_post_tick")
        if hook is not None:
            hooked = self._call("the post-tick function", hook, self, s)
            if hooked is not None and hooked is not IDLE:
                s = hooked
        post = self._post
        if post is not None and (s is SUCCESS or s is FAILURE):
            script = post[0] if s is SUCCESS else post[1]
            if script is not None:
                self._script("_onSuccess" if s is SUCCESS else "_onFailure", script.execute)
            if post[2] is not None:
                self._script("_post", post[2].execute)
        if s is not SKIPPED:
            self._set_checked(s)
        return s

    def _call(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``; any error but the BTRuntimeError family becomes a
        NodeExecutionError naming ``what`` and this node."""
        try:
            return fn(*args)
        except BTRuntimeError:
            raise
        except Exception as exc:
            raise NodeExecutionError(f"{what} failed: {type(exc).__name__}: {exc}",
                                     self.full_path) from exc

    def _script(self, attr: str, run: Callable[[Any], Any]) -> Any:
        """Run a pre/post-condition script (``program.execute`` or ``.evaluate_bool``)."""
        return self._call(f"the {attr} script", run, self._env)

    def _check_pre(self, pre) -> NodeStatus | None:
        failure_if, success_if, skip_if, while_ = pre
        st = self.status
        if st is IDLE:
            if failure_if is not None and self._script("_failureIf", failure_if.evaluate_bool):
                return FAILURE
            if success_if is not None and self._script("_successIf", success_if.evaluate_bool):
                return SUCCESS
            if skip_if is not None and self._script("_skipIf", skip_if.evaluate_bool):
                return SKIPPED
            if while_ is not None and not self._script("_while", while_.evaluate_bool):
                return SKIPPED
        elif (st is RUNNING and while_ is not None
              and not self._script("_while", while_.evaluate_bool)):
            self.halt_node()
            self.reset_status()
            return SKIPPED
        return None

    def halt_node(self) -> None:
        """``halt()`` followed by the ``_onHalted`` script (whose failure raises a
        NodeExecutionError after the node is halted)."""
        self.halt()
        post = self._post
        if post is not None and post[3] is not None:
            self._script("_onHalted", post[3].execute)

    # --- misc -----------------------------------------------------------------------------
    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.full_path!r} {self.status.name}>"


class ActionNodeBase(TreeNode):
    """A leaf whose ``tick()`` may return RUNNING; override ``halt()`` if it does."""

    __slots__ = ()
    kind = NodeType.ACTION


class SyncActionNode(ActionNodeBase):
    """A leaf that completes in one tick: returning RUNNING is an error."""

    __slots__ = ()

    def execute_tick(self) -> NodeStatus:
        if self._slow:
            s = self._execute_tick_slow()
        else:
            ctx = self._ctx
            left = ctx.visits_left - 1
            ctx.visits_left = left
            if left < 0:
                _over_budget(self)
            self.tick_count += 1
            try:
                s = self.tick()
            except BTRuntimeError:
                raise
            except Exception as exc:
                raise NodeExecutionError(f"{type(exc).__name__}: {exc}", self.full_path) from exc
            if s is not self.status and s is not SKIPPED:
                if self._obs is None and (s is SUCCESS or s is FAILURE):
                    self.status = s
                else:
                    self._set_checked(s)
        if s is RUNNING:
            raise LogicError("a SyncActionNode must not return RUNNING", self.full_path)
        return s


class ConditionNode(TreeNode):
    """A leaf that checks something: SUCCESS or FAILURE, and, as in BT.CPP (whose
    ``ConditionNode`` is a plain ``LeafNode``), RUNNING is allowed too; only
    :class:`SyncActionNode` forbids it. Halting a condition just resets it to IDLE."""

    __slots__ = ()
    kind = NodeType.CONDITION

    def halt(self) -> None:
        self.reset_status()


class StatefulActionNode(ActionNodeBase):
    """An asynchronous action: ``on_start`` on the first tick, ``on_running`` while RUNNING,
    ``on_halted`` when halted while RUNNING."""

    __slots__ = ()

    def on_start(self) -> NodeStatus:
        raise NotImplementedError

    def on_running(self) -> NodeStatus:
        raise NotImplementedError

    def on_halted(self) -> None:
        pass

    def tick(self) -> NodeStatus:
        prev = self.status
        if prev is IDLE:
            s = self.on_start()
        elif prev is RUNNING:
            s = self.on_running()
        else:
            return prev
        if s is IDLE:
            raise LogicError("on_start()/on_running() must not return IDLE", self.full_path)
        return s

    def halt(self) -> None:
        if self.status is RUNNING:
            self.on_halted()
        self.reset_status()


class ControlNode(TreeNode):
    """A node with one or more children."""

    __slots__ = ()
    kind = NodeType.CONTROL

    def add_child(self, child: TreeNode) -> None:
        child.parent = self
        self.children.append(child)

    def halt_child(self, i: int) -> None:
        """Halt child ``i`` if RUNNING, then reset it to IDLE (BT.CPP ``haltChild``)."""
        c = self.children[i]
        if c.status is RUNNING:
            c.halt_node()
        if c.status is not IDLE:
            c.set_status(IDLE)

    def halt_children(self, first: int = 0) -> None:
        for i in range(first, len(self.children)):
            self.halt_child(i)

    def reset_children(self) -> None:
        for c in self.children:
            if c.status is not IDLE:
                if c.status is RUNNING:
                    c.halt_node()
                if c.status is not IDLE:
                    c.set_status(IDLE)

    def halt(self) -> None:
        self.reset_children()
        self.reset_status()

    def child_idle_error(self, child: TreeNode) -> LogicError:
        return LogicError(f"child '{child.full_path}' returned IDLE", self.full_path)


class DecoratorNode(TreeNode):
    """A node with exactly one child; the child is reset to IDLE after it completes."""

    __slots__ = ()
    kind = NodeType.DECORATOR

    def add_child(self, child: TreeNode) -> None:
        if self.children:
            raise LogicError("a decorator has exactly one child", self.full_path)
        child.parent = self
        self.children.append(child)

    @property
    def child(self) -> TreeNode:
        return self.children[0]

    def execute_tick(self) -> NodeStatus:
        s = TreeNode.execute_tick(self)
        c = self.children[0]
        cs = c.status
        if cs is SUCCESS or cs is FAILURE:
            c.set_status(IDLE)
        return s

    def halt_child(self) -> None:
        c = self.children[0]
        if c.status is RUNNING:
            c.halt_node()
        if c.status is not IDLE:
            c.set_status(IDLE)

    reset_child = halt_child

    def halt(self) -> None:
        self.halt_child()
        self.reset_status()

    def tick_child(self) -> NodeStatus:
        s = self.children[0].execute_tick()
        if s is IDLE:
            raise LogicError("the child returned IDLE", self.full_path)
        return s


class SimpleActionNode(SyncActionNode):
    """Wraps a function ``fn(node) -> NodeStatus`` (``register_simple_action``)."""

    __slots__ = ("_fn",)

    def __init__(self, name: str, config: NodeConfig, fn: Callable[["TreeNode"], NodeStatus]):
        super().__init__(name, config)
        self._fn = fn

    def tick(self) -> NodeStatus:
        return self._fn(self)


class SimpleConditionNode(ConditionNode):
    """Wraps a function ``fn(node) -> NodeStatus | bool`` (``register_simple_condition``)."""

    __slots__ = ("_fn",)

    def __init__(self, name: str, config: NodeConfig, fn: Callable[["TreeNode"], Any]):
        super().__init__(name, config)
        self._fn = fn

    def tick(self) -> NodeStatus:
        r = self._fn(self)
        if r is True:
            return SUCCESS
        if r is False:
            return FAILURE
        return r
