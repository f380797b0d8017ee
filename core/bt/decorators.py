"""Built-in decorators with BehaviorTree.CPP v4 semantics (v3.8 differences where noted).

Timers (Timeout, Delay) read the tree's simulated clock; a timer "fires" when a tick finds
that its time has passed. References: bt_semantics.md §1.4.
"""

from __future__ import annotations

from collections import deque

from core.bt.errors import LogicError
from core.bt.node import DecoratorNode, NodeConfig, compile_script
from core.bt.ports import blackboard_key, entry_key, input_port, output_port
from core.bt.ports import parse_bool, parse_float, parse_int
from core.bt.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, NodeStatus, NodeType
from core.bt.blackboard import BlackboardEnv

_MS = 1_000_000


class InverterNode(DecoratorNode):
    __slots__ = ()

    def tick(self) -> NodeStatus:
        self.set_status(RUNNING)
        s = self.tick_child()
        if s is SUCCESS:
            self.reset_child()
            return FAILURE
        if s is FAILURE:
            self.reset_child()
            return SUCCESS
        return s


class ForceSuccessNode(DecoratorNode):
    __slots__ = ()
    forced = SUCCESS

    def tick(self) -> NodeStatus:
        self.set_status(RUNNING)
        s = self.tick_child()
        if s is SUCCESS or s is FAILURE:
            self.reset_child()
            return self.forced
        return s


class ForceFailureNode(ForceSuccessNode):
    __slots__ = ()
    forced = FAILURE


class _LoopNode(DecoratorNode):
    """Repeat and RetryUntilSuccessful: tick the child again each time it returns
    ``again_on``, up to the ``port`` count (-1 = forever); the other result ends the node with
    it, and running out of tries returns ``again_on``. v4 yields (RUNNING + wake-up) after each
    synchronous pass."""

    __slots__ = ("_count", "_limit")
    port = ""
    again_on = SUCCESS
    reread_v4 = False  # RetryUntilSuccessful re-reads its port after each failure in v4
    child_does = "always succeeds"

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._count = 0
        self._limit = 0

    def loops_forever(self) -> bool:
        return self._limit == -1

    def budget_explanation(self) -> str:
        """Why this loop used up a tick's budget (core.bt.budget)."""
        head = f"{self.port}={self._limit} over a child that {self.child_does}"
        if self._limit == -1:
            return head + " never yields"
        return head + f" does not yield for {self._limit} cycles"

    def tick(self) -> NodeStatus:
        v4 = self.config.version >= 4
        limit = self._limit = self.get_input(self.port)
        again = self.again_on
        do_loop = self._count < limit or limit == -1
        self.set_status(RUNNING)
        child = self.children[0]
        while do_loop:
            prev = child.status
            s = child.execute_tick()
            if s is again:
                self._count += 1
                if v4 and self.reread_v4:
                    limit = self._limit = self.get_input(self.port)
                do_loop = self._count < limit or limit == -1
                self.reset_child()
                if v4 and prev is IDLE and do_loop:
                    self.emit_wake_up_signal()
                    return RUNNING
            elif s is SUCCESS or s is FAILURE:
                self._count = 0
                self.reset_child()
                return s
            elif s is RUNNING:
                return RUNNING
            elif s is SKIPPED:
                return SKIPPED
            else:
                raise LogicError("the child returned IDLE", self.full_path)
        self._count = 0
        return again

    def halt(self) -> None:
        self._count = 0
        DecoratorNode.halt(self)


class RepeatNode(_LoopNode):
    """Repeat the child ``num_cycles`` times (-1 = forever) while it succeeds."""

    __slots__ = ()
    port = "num_cycles"

    @staticmethod
    def provided_ports():
        return [input_port("num_cycles", None, "repeat this many times (-1 = forever)",
                           type=int, required=True)]


class RetryNode(_LoopNode):
    """RetryUntilSuccessful: retry a failing child up to ``num_attempts`` (-1 = forever)."""

    __slots__ = ()
    port = "num_attempts"
    again_on = FAILURE
    reread_v4 = True
    child_does = "always fails"

    @staticmethod
    def provided_ports():
        return [input_port("num_attempts", None, "attempts before giving up (-1 = forever)",
                           type=int, required=True)]


class KeepRunningUntilFailureNode(DecoratorNode):
    __slots__ = ()

    def tick(self) -> NodeStatus:
        self.set_status(RUNNING)
        s = self.tick_child()
        if s is FAILURE:
            self.reset_child()
            return FAILURE
        if s is SUCCESS:
            self.reset_child()
            return RUNNING
        return s


class _TimedNode(DecoratorNode):
    """Timeout and Delay: a clock started on activation from the ``port`` milliseconds; the
    child's SUCCESS or FAILURE ends the node and resets the clock."""

    __slots__ = ("_started", "_start_ns", "_msec")
    port = ""

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._started = False
        self._start_ns = 0
        self._msec = 0

    def _begin(self) -> None:
        if not self._started:
            self._started = True
            self._msec = self.get_input(self.port)
            self._start_ns = self.now_ns()
            self.set_status(RUNNING)

    def _elapsed(self) -> bool:
        return self.now_ns() - self._start_ns >= self._msec * _MS

    def _tick_to_end(self) -> NodeStatus:
        s = self.tick_child()
        if s is SUCCESS or s is FAILURE:
            self._started = False
            self.reset_child()
        return s

    def halt(self) -> None:
        self._started = False
        DecoratorNode.halt(self)


class TimeoutNode(_TimedNode):
    """Halt the child and return FAILURE once ``msec`` of simulated time have passed since
    activation (0 = no timeout)."""

    __slots__ = ()
    port = "msec"

    @staticmethod
    def provided_ports():
        return [input_port("msec", None, "timeout in milliseconds", type=int, required=True)]

    def tick(self) -> NodeStatus:
        self._begin()
        if self._msec > 0 and self._elapsed():
            self.halt_child()
            self._started = False
            return FAILURE
        return self._tick_to_end()


class DelayNode(_TimedNode):
    """Wait ``delay_msec`` of simulated time after activation, then tick the child."""

    __slots__ = ()
    port = "delay_msec"

    @staticmethod
    def provided_ports():
        return [input_port("delay_msec", None, "delay in milliseconds", type=int,
                           required=True)]

    def tick(self) -> NodeStatus:
        self._begin()
        if not self._elapsed():
            return RUNNING
        return self._tick_to_end()


class RunOnceNode(DecoratorNode):
    """Tick the child until it completes once; afterwards SKIPPED (``then_skip``) or the
    stored result, without ticking. Never reset, not even by halt."""

    __slots__ = ("_done", "_result")

    @staticmethod
    def provided_ports():
        return [input_port("then_skip", True, "after the first run return SKIPPED")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._done = False
        self._result = IDLE

    def tick(self) -> NodeStatus:
        if self._done:
            return SKIPPED if self.get_input("then_skip") else self._result
        self.set_status(RUNNING)
        s = self.tick_child()
        if s is SUCCESS or s is FAILURE:
            self._done = True
            self._result = s
            self.reset_child()
        return s


class PreconditionNode(DecoratorNode):
    """Tick the child if the script ``if`` is true, else return ``else``."""

    __slots__ = ("_program", "_penv")

    @staticmethod
    def provided_ports():
        return [input_port("if", None, "condition (script)", type=str, required=True),
                input_port("else", NodeStatus.FAILURE, "status when the condition is false")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._program = compile_script(config.input_ports.get("if", ""))
        self._penv = BlackboardEnv(config.blackboard, self._ctx.enums)

    def tick(self) -> NodeStatus:
        else_status = self.get_input("else")
        if self._program.evaluate_bool(self._penv):
            s = self.tick_child()
            if s is SUCCESS or s is FAILURE:
                self.reset_child()
            return s
        return else_status


def _parse_queue_text(text: str, conv) -> list:
    return [conv(p.strip()) for p in text.split(";") if p.strip()]


class _LoopNode(DecoratorNode):
    """LoopInt/LoopDouble/LoopString/LoopBool: pop one value of ``queue`` per activation of
    the child, write it to ``value``, tick the child; ``if_empty`` when nothing is left."""

    __slots__ = ("_queue", "_child_running", "_static")
    conv = staticmethod(str)
    value_type: type = str

    @classmethod
    def provided_ports(cls):
        return [input_port("queue", None, "values separated by ';' or a blackboard deque/list",
                           type=None, required=True),
                input_port("if_empty", NodeStatus.SUCCESS, "status when the queue is empty"),
                output_port("value", None, "the popped value", type=cls.value_type)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        text = config.input_ports.get("queue", "")
        self._static = None if blackboard_key(text) is not None else \
            _parse_queue_text(text, self.conv)
        self._queue = None
        self._child_running = False

    def tick(self) -> NodeStatus:
        popped = False
        if self.status is IDLE:
            self._child_running = False
            if self._static is not None:
                self._queue = deque(self._static)
        if not self._child_running:
            if self._static is None:
                q = self.get_input("queue", None)
                if isinstance(q, str):
                    q = deque(_parse_queue_text(q, self.conv))
                    self.config.blackboard.set(blackboard_key(
                        self.config.input_ports["queue"]), q)
                elif isinstance(q, list):
                    q = deque(q)
                    self.config.blackboard.set(blackboard_key(
                        self.config.input_ports["queue"]), q)
                self._queue = q
            if self._queue:
                self.set_output("value", self._queue.popleft())
                popped = True
        if not popped and not self._child_running:
            return self.get_input("if_empty")
        if self.status is IDLE:
            self.set_status(RUNNING)
        s = self.tick_child()
        self._child_running = s is RUNNING
        if s is SUCCESS or s is FAILURE:
            self.reset_child()
        if s is FAILURE:
            return FAILURE
        return RUNNING


class LoopIntNode(_LoopNode):
    __slots__ = ()
    conv = staticmethod(parse_int)
    value_type = int


class LoopDoubleNode(_LoopNode):
    __slots__ = ()
    conv = staticmethod(parse_float)
    value_type = float


class LoopStringNode(_LoopNode):
    __slots__ = ()


class LoopBoolNode(_LoopNode):
    __slots__ = ()
    conv = staticmethod(parse_bool)
    value_type = bool


class _EntryUpdatedDecorator(DecoratorNode):
    """Tick the child only if blackboard ``entry`` was written since the last check;
    otherwise return ``if_not_updated`` (SKIPPED / RUNNING)."""

    __slots__ = ("_key", "_seq", "_still_running")
    if_not_updated = SKIPPED

    @staticmethod
    def provided_ports():
        return [input_port("entry", None, "blackboard entry to check", type=None,
                           required=True)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._key = entry_key(config)
        self._seq = 0
        self._still_running = False

    def tick(self) -> NodeStatus:
        if self._still_running:
            s = self.tick_child()
            self._still_running = s is RUNNING
            return s
        e = self.config.blackboard.get_entry(self._key)
        if e is None:
            return self.if_not_updated
        prev, self._seq = self._seq, e.sequence_id
        if prev == e.sequence_id:
            return self.if_not_updated
        s = self.tick_child()
        self._still_running = s is RUNNING
        return s

    def halt(self) -> None:
        self._still_running = False
        DecoratorNode.halt(self)


class SkipUnlessUpdatedNode(_EntryUpdatedDecorator):
    __slots__ = ()
    if_not_updated = SKIPPED


class WaitValueUpdateNode(_EntryUpdatedDecorator):
    __slots__ = ()
    if_not_updated = RUNNING


class SubTreeNode(DecoratorNode):
    """The root of a SubTree instance; its child is the subtree's root node."""

    __slots__ = ("subtree_id",)
    kind = NodeType.SUBTREE

    def __init__(self, name: str, config: NodeConfig, subtree_id: str = ""):
        super().__init__(name, config)
        self.subtree_id = subtree_id

    def tick(self) -> NodeStatus:
        if self.status is IDLE:
            self.set_status(RUNNING)
        s = self.tick_child()
        if s is SUCCESS or s is FAILURE:
            self.reset_child()
        return s


class _BlackboardCheckNode(DecoratorNode):
    """v3 BlackboardCheckInt/Double/String/Bool: tick the child if value_A == value_B, else
    return ``return_on_mismatch``."""

    __slots__ = ()
    value_type: type = str

    @classmethod
    def provided_ports(cls):
        return [input_port("value_A", None, "first value", type=cls.value_type, required=True),
                input_port("value_B", None, "second value", type=cls.value_type, required=True),
                input_port("return_on_mismatch", NodeStatus.FAILURE, "status on mismatch")]

    def tick(self) -> NodeStatus:
        a, b = self.get_input("value_A"), self.get_input("value_B")
        if a != b:
            if self.children[0].status is RUNNING:
                self.halt_child()
            return self.get_input("return_on_mismatch")
        return self.tick_child()


def make_blackboard_check(typ: type) -> type:
    return type(f"BlackboardCheck{typ.__name__.title()}", (_BlackboardCheckNode,),
                {"__slots__": (), "value_type": typ})
