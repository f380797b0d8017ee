"""Built-in control nodes with BehaviorTree.CPP v4 semantics (v3.8 differences where noted).

References: bt_semantics.md §1.3 (BT.CPP ``src/controls/*.cpp``, master 879522c; v3.8 9d624dc).
"""

from __future__ import annotations


from core.bt.errors import LogicError
from core.bt.node import ControlNode, NodeConfig
from core.bt.ports import input_port, parse_float, parse_int
from core.bt.status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, NodeStatus


class _InOrder(ControlNode):
    """Sequence and Fallback: tick children in order, keeping the index while one is RUNNING.
    A child returning ``advance_on`` moves to the next; the other result ends the node with it;
    when every child has advanced the node returns ``advance_on`` (SKIPPED if all skipped)."""

    __slots__ = ("_idx", "_skipped", "_asynch")
    asynch = False
    advance_on = SUCCESS
    ends_on = FAILURE

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._idx = 0
        self._skipped = 0
        self._asynch = self.asynch and config.version >= 4

    def tick(self) -> NodeStatus:
        children = self.children
        n = len(children)
        advance, ends = self.advance_on, self.ends_on
        if self.status is not RUNNING:
            self._skipped = 0
            self.set_status(RUNNING)
        while self._idx < n:
            child = children[self._idx]
            prev = child.status
            s = child.execute_tick()
            if s is advance:
                self._idx += 1
                if self._asynch and prev is IDLE and self._idx < n:
                    self.emit_wake_up_signal()
                    return RUNNING
            elif s is RUNNING:
                return RUNNING
            elif s is ends:
                self.reset_children()
                self._idx = 0
                return ends
            elif s is SKIPPED:
                self._idx += 1
                self._skipped += 1
            else:
                raise self.child_idle_error(child)
        all_skipped = self._skipped == n
        self.reset_children()
        self._idx = 0
        self._skipped = 0
        return SKIPPED if all_skipped else advance

    def halt(self) -> None:
        self._idx = 0
        ControlNode.halt(self)


class SequenceNode(_InOrder):
    """Sequence: ticks children in order, keeps its index while a child is RUNNING."""

    __slots__ = ()


class AsyncSequenceNode(SequenceNode):
    """Sequence that yields (RUNNING + wake-up) after each synchronous success."""

    __slots__ = ()
    asynch = True


class SequenceWithMemoryNode(ControlNode):
    """SequenceWithMemory (v3 SequenceStar): a failed child is resumed on the next tick.
    v4: ``halt()`` keeps the index and it yields after every synchronous success; v3 resets the
    index on halt and never yields."""

    __slots__ = ("_idx", "_skipped", "_v4")

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._idx = 0
        self._skipped = 0
        self._v4 = config.version >= 4

    def tick(self) -> NodeStatus:
        children = self.children
        n = len(children)
        if self.status is not RUNNING:
            self._skipped = 0
            self.set_status(RUNNING)
        while self._idx < n:
            child = children[self._idx]
            prev = child.status
            s = child.execute_tick()
            if s is SUCCESS:
                self._idx += 1
                if self._v4 and prev is IDLE and self._idx < n:
                    self.emit_wake_up_signal()
                    return RUNNING
            elif s is RUNNING:
                return RUNNING
            elif s is FAILURE:
                self.halt_children(self._idx)
                return FAILURE
            elif s is SKIPPED:
                self._idx += 1
                self._skipped += 1
            else:
                raise self.child_idle_error(child)
        all_skipped = self._skipped == n
        self.reset_children()
        self._idx = 0
        return SKIPPED if all_skipped else SUCCESS

    def halt(self) -> None:
        if not self._v4:
            self._idx = 0
        ControlNode.halt(self)


class _Reactive(ControlNode):
    """ReactiveSequence and ReactiveFallback: re-tick from the first child every tick; a
    RUNNING child halts all the others; ``advance_on`` goes on to the next child, the other
    result ends the node with it."""

    __slots__ = ()
    advance_on = SUCCESS
    ends_on = FAILURE

    def tick(self) -> NodeStatus:
        if self.status is not RUNNING:
            self.set_status(RUNNING)
        advance, ends = self.advance_on, self.ends_on
        all_skipped = True
        children = self.children
        for i, child in enumerate(children):
            s = child.execute_tick()
            if s is advance:
                all_skipped = False
            elif s is RUNNING:
                for j in range(len(children)):
                    if j != i:
                        self.halt_child(j)
                return RUNNING
            elif s is ends:
                self.reset_children()
                return ends
            elif s is SKIPPED:
                self.halt_child(i)
            else:
                raise self.child_idle_error(child)
        self.reset_children()
        return SKIPPED if all_skipped else advance


class ReactiveSequence(_Reactive):
    """Re-ticks from the first child every tick; a RUNNING child halts all the others."""

    __slots__ = ()


class FallbackNode(_InOrder):
    """Fallback: tries children in order until one succeeds."""

    __slots__ = ()
    advance_on = FAILURE
    ends_on = SUCCESS


class AsyncFallbackNode(FallbackNode):
    """Fallback that yields after each synchronous failure."""

    __slots__ = ()
    asynch = True


class ReactiveFallback(_Reactive):
    """Re-ticks from the first child every tick; mirror of ReactiveSequence."""

    __slots__ = ()
    advance_on = FAILURE
    ends_on = SUCCESS


def _threshold(t: int, n: int) -> int:
    """Negative thresholds count from the end, Python style: -1 = n."""
    return max(n + t + 1, 0) if t < 0 else t


class ParallelNode(ControlNode):
    """Parallel. v4 ports ``success_count`` (-1 = all) / ``failure_count`` (1); v3 ports
    ``success_threshold`` (required) / ``failure_threshold`` (1)."""

    __slots__ = ("_completed", "_succ", "_fail", "_v4")

    @staticmethod
    def provided_ports():
        return [input_port("success_count", -1, "successes needed for SUCCESS (-1 = all)"),
                input_port("failure_count", 1, "failures that give FAILURE (-1 = all)")]

    @staticmethod
    def provided_ports_v3():
        return [input_port("success_threshold", None, "successes needed for SUCCESS",
                           type=int, required=True),
                input_port("failure_threshold", 1, "failures that give FAILURE")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._completed: set[int] = set()
        self._succ = 0
        self._fail = 0
        self._v4 = config.version >= 4

    def _thresholds(self) -> tuple[int, int, int]:
        n = len(self.children)
        if self._v4:
            st, ft = self.get_input("success_count"), self.get_input("failure_count")
        else:
            st, ft = self.get_input("success_threshold"), self.get_input("failure_threshold")
        req_s, req_f = _threshold(st, n), _threshold(ft, n)
        if n < req_s:
            raise LogicError("Number of children is less than threshold. Can never succeed.",
                             self.full_path)
        if n < req_f:
            raise LogicError("Number of children is less than threshold. Can never fail.",
                             self.full_path)
        return st, req_s, req_f

    def tick(self) -> NodeStatus:
        if not self._v4:
            return self._tick_v3()
        st, req_s, req_f = self._thresholds()
        self.set_status(RUNNING)
        n = len(self.children)
        skipped = 0
        for i, child in enumerate(self.children):
            if i not in self._completed:
                s = child.execute_tick()
                if s is SUCCESS:
                    self._completed.add(i)
                    self._succ += 1
                elif s is FAILURE:
                    self._completed.add(i)
                    self._fail += 1
                elif s is SKIPPED:
                    skipped += 1
                elif s is not RUNNING:
                    raise self.child_idle_error(child)
            if self._succ >= req_s or (st < 0 and self._succ + skipped >= req_s):
                self._clear()
                self.reset_children()
                return SUCCESS
            if n - self._fail < req_s or self._fail == req_f:
                self._clear()
                self.reset_children()
                return FAILURE
        return SKIPPED if skipped == n else RUNNING

    def _tick_v3(self) -> NodeStatus:
        _, req_s, req_f = self._thresholds()
        n = len(self.children)
        succ = fail = 0
        for i, child in enumerate(self.children):
            s = child.status if i in self._completed else child.execute_tick()
            if s is SUCCESS:
                self._completed.add(i)
                succ += 1
                if succ == req_s:
                    self._clear()
                    self.halt_children()
                    return SUCCESS
            elif s is FAILURE:
                self._completed.add(i)
                fail += 1
                if fail > n - req_s or fail == req_f:
                    self._clear()
                    self.halt_children()
                    return FAILURE
            elif s is not RUNNING:
                raise self.child_idle_error(child)
        return RUNNING

    def _clear(self) -> None:
        self._completed.clear()
        self._succ = self._fail = 0

    def halt(self) -> None:
        self._clear()
        ControlNode.halt(self)


class ParallelAllNode(ControlNode):
    """ParallelAll (v4): ticks every child to completion; FAILURE if failures ≥ max_failures."""

    __slots__ = ("_completed", "_fail")

    @staticmethod
    def provided_ports():
        return [input_port("max_failures", 1, "FAILURE when this many children failed "
                                              "(negative counts from the end)")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._completed: set[int] = set()
        self._fail = 0

    def tick(self) -> NodeStatus:
        n = len(self.children)
        req_f = _threshold(self.get_input("max_failures"), n)
        if n < req_f:
            raise LogicError("Number of children is less than threshold. Can never fail.",
                             self.full_path)
        self.set_status(RUNNING)
        skipped = 0
        for i, child in enumerate(self.children):
            if i in self._completed:
                continue
            s = child.execute_tick()
            if s is SUCCESS:
                self._completed.add(i)
            elif s is FAILURE:
                self._completed.add(i)
                self._fail += 1
            elif s is SKIPPED:
                skipped += 1
            elif s is not RUNNING:
                raise self.child_idle_error(child)
        if skipped == n:
            return SKIPPED
        if skipped + len(self._completed) >= n:
            self.halt_children()
            self._completed.clear()
            result = FAILURE if self._fail >= req_f else SUCCESS
            self._fail = 0
            return result
        return RUNNING

    def halt(self) -> None:
        self._completed.clear()
        self._fail = 0
        ControlNode.halt(self)


class IfThenElseNode(ControlNode):
    """IfThenElse: child 0 is the condition (evaluated once per activation), then child 1,
    else child 2 (or FAILURE with two children). The child count is checked at tick time."""

    __slots__ = ("_branch",)

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._branch = 0

    def tick(self) -> NodeStatus:
        n = len(self.children)
        if n != 2 and n != 3:
            raise LogicError("IfThenElseNode must have either 2 or 3 children", self.full_path)
        self.set_status(RUNNING)
        if self._branch == 0:
            c = self.children[0].execute_tick()
            if c is RUNNING or c is SKIPPED:
                return c
            if c is SUCCESS:
                self._branch = 1
            elif c is FAILURE:
                if n == 3:
                    self._branch = 2
                else:
                    return FAILURE
            else:
                raise self.child_idle_error(self.children[0])
        s = self.children[self._branch].execute_tick()
        if s is RUNNING:
            return RUNNING
        self.reset_children()
        self._branch = 0
        return s

    def halt(self) -> None:
        self._branch = 0
        ControlNode.halt(self)


class WhileDoElseNode(ControlNode):
    """WhileDoElse: the condition is re-evaluated every tick; the other branch is halted.
    v4 accepts 2 or 3 children, v3.8 exactly 3 (checked at tick time)."""

    __slots__ = ()

    def tick(self) -> NodeStatus:
        n = len(self.children)
        if self.config.version < 4 and n != 3:
            raise LogicError("WhileDoElseNode must have 3 children", self.full_path)
        if n != 2 and n != 3:
            raise LogicError("WhileDoElseNode must have either 2 or 3 children", self.full_path)
        self.set_status(RUNNING)
        c = self.children[0].execute_tick()
        if c is RUNNING or c is SKIPPED:
            return c
        if c is SUCCESS:
            if n == 3:
                self.halt_child(2)
            s = self.children[1].execute_tick()
        elif c is FAILURE:
            if n == 3:
                self.halt_child(1)
                s = self.children[2].execute_tick()
            else:
                s = FAILURE
        else:
            raise self.child_idle_error(self.children[0])
        if s is RUNNING:
            return RUNNING
        self.reset_children()
        return s


_FLOAT_EPS = 1.1920929e-07  # FLT_EPSILON, as BT.CPP CheckStringEquality


def check_string_equality(a: str, b: str, enums: dict[str, int] | None = None) -> bool:
    """BT.CPP ``CheckStringEquality``: exact text, else equal as int (or scripting enum),
    else equal as double within float epsilon. Partial numbers never match."""
    if a == b:
        return True
    enums = enums or {}

    def as_int(t: str):
        if t in enums:
            return enums[t]
        try:
            return parse_int(t)
        except ValueError:
            return None

    ia, ib = as_int(a), as_int(b)
    if ia is not None and ib is not None:
        return ia == ib
    try:
        return abs(parse_float(a) - parse_float(b)) <= _FLOAT_EPS
    except ValueError:
        return False


class SwitchNode(ControlNode):
    """SwitchN: ``variable`` is compared with ``case_1..case_N``; the last child is the
    default. A different running branch is halted first."""

    __slots__ = ("_running",)
    num_cases = 2

    @classmethod
    def provided_ports(cls):
        return [input_port("variable", None, "value to switch on", type=str)] + [
            input_port(f"case_{i}", None, f"value of case {i}", type=str)
            for i in range(1, cls.num_cases + 1)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._running = -1

    def tick(self) -> NodeStatus:
        n_cases = self.num_cases
        if len(self.children) != n_cases + 1:
            raise LogicError("Wrong number of children in SwitchNode; must be (num_cases + "
                             "default)", self.full_path)
        match = n_cases
        var = self.get_input("variable", None)
        if var is not None:
            var = str(var)
            enums = self._ctx.enums
            for i in range(n_cases):
                case = self.get_input(f"case_{i + 1}", None)
                if case is not None and check_string_equality(var, str(case), enums):
                    match = i
                    break
        if self._running != -1 and self._running != match:
            self.halt_child(self._running)
        s = self.children[match].execute_tick()
        if s is SKIPPED:
            self._running = -1
            return SKIPPED
        if s is RUNNING:
            self._running = match
        else:
            self.reset_children()
            self._running = -1
        return s

    def halt(self) -> None:
        self._running = -1
        ControlNode.halt(self)


def make_switch(n: int) -> type[SwitchNode]:
    return type(f"Switch{n}", (SwitchNode,), {"__slots__": (), "num_cases": n})


class TryCatchNode(ControlNode):
    """TryCatch (v4): children 0..n-2 run as a Sequence (the try block); if one fails, the
    last child (the catch block) runs to completion and the node returns FAILURE. With
    ``catch_on_halt`` the catch block is also ticked when the node is halted while trying."""

    __slots__ = ("_idx", "_in_catch", "_skipped")

    @staticmethod
    def provided_ports():
        return [input_port("catch_on_halt", False, "run the catch block when halted")]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._idx = 0
        self._in_catch = False
        self._skipped = 0

    def tick(self) -> NodeStatus:
        if self.status is not RUNNING:
            self._idx, self._in_catch, self._skipped = 0, False, 0
            self.set_status(RUNNING)
        n_try = len(self.children) - 1
        if not self._in_catch:
            while self._idx < n_try:
                child = self.children[self._idx]
                s = child.execute_tick()
                if s is RUNNING:
                    return RUNNING
                if s is SUCCESS:
                    self._idx += 1
                elif s is SKIPPED:
                    self._idx += 1
                    self._skipped += 1
                elif s is FAILURE:
                    self.halt_children(0)
                    self._in_catch = True
                    break
                else:
                    raise self.child_idle_error(child)
            else:
                all_skipped = self._skipped == n_try
                self.reset_children()
                self._idx = 0
                return SKIPPED if all_skipped else SUCCESS
        s = self.children[-1].execute_tick()
        if s is RUNNING:
            return RUNNING
        self.reset_children()
        self._idx, self._in_catch = 0, False
        return FAILURE

    def halt(self) -> None:
        if (self.status is RUNNING and not self._in_catch
                and self.get_input("catch_on_halt")):
            self.halt_children(0)
            catch = self.children[-1]
            if catch.execute_tick() is RUNNING:
                self.halt_child(len(self.children) - 1)
        self._idx, self._in_catch = 0, False
        ControlNode.halt(self)
