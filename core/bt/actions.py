"""Built-in leaves: AlwaysSuccess, AlwaysFailure, SetBlackboard, UnsetBlackboard, Sleep,
Script, ScriptCondition, WasEntryUpdated (BehaviorTree.CPP v4 ``src/actions``)."""

from __future__ import annotations

from core.bt.blackboard import BlackboardEnv
from core.bt.errors import BTRuntimeError
from core.bt.node import (ConditionNode, NodeConfig, StatefulActionNode, SyncActionNode,
                          compile_script)
from core.bt.ports import bidirectional_port, blackboard_key, convert, entry_key, input_port
from core.bt.status import FAILURE, RUNNING, SUCCESS, NodeStatus

_MS = 1_000_000


class AlwaysSuccessNode(SyncActionNode):
    __slots__ = ()

    def tick(self) -> NodeStatus:
        return SUCCESS


class AlwaysFailureNode(SyncActionNode):
    __slots__ = ()

    def tick(self) -> NodeStatus:
        return FAILURE


class SetBlackboardNode(SyncActionNode):
    """Write ``value`` into the key named by ``output_key``. A ``{key}`` value copies that
    entry's (typed) value; text is converted when the destination already holds a typed
    value."""

    __slots__ = ()

    @staticmethod
    def provided_ports():
        return [input_port("value", None, "value to write (text or {key} to copy)", type=str,
                           required=True),
                bidirectional_port("output_key", None, "name of the blackboard entry",
                                   type=str)]

    def tick(self) -> NodeStatus:
        key = self.get_input("output_key")
        bb = self.config.blackboard
        text = self.config.input_ports["value"]
        src_key = blackboard_key(text)
        if src_key is not None:
            src = bb.get_entry(src_key)
            if src is None:
                raise BTRuntimeError(f"can't find the entry '{src_key}' referred by [value]",
                                     self.full_path)
            value = src.value
        else:
            value = text
            dst = bb.get_entry(key)
            if dst is not None and dst.value is not None and not isinstance(dst.value, str):
                try:
                    value = convert(text, type(dst.value))
                except (ValueError, TypeError):
                    value = text
        if value is None:
            return FAILURE
        bb.set(key, value)
        return SUCCESS


class UnsetBlackboardNode(SyncActionNode):
    __slots__ = ()

    @staticmethod
    def provided_ports():
        return [input_port("key", None, "key of the entry to remove", type=str, required=True)]

    def tick(self) -> NodeStatus:
        self.config.blackboard.unset(self.get_input("key"))
        return SUCCESS


class SleepNode(StatefulActionNode):
    """RUNNING until ``msec`` of simulated time have passed since it started."""

    __slots__ = ("_deadline",)

    @staticmethod
    def provided_ports():
        return [input_port("msec", None, "sleep time in milliseconds", type=int, required=True)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._deadline = 0

    def on_start(self) -> NodeStatus:
        msec = self.get_input("msec")
        if msec <= 0:
            return SUCCESS
        self._deadline = self.now_ns() + msec * _MS
        return RUNNING

    def on_running(self) -> NodeStatus:
        return SUCCESS if self.now_ns() >= self._deadline else RUNNING


class ScriptNode(SyncActionNode):
    """Run the script in ``code``; always SUCCESS."""

    __slots__ = ("_program", "_senv")

    @staticmethod
    def provided_ports():
        return [input_port("code", None, "script to run", type=str, required=True)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._program = compile_script(config.input_ports.get("code", ""))
        self._senv = BlackboardEnv(config.blackboard, self._ctx.enums)

    def tick(self) -> NodeStatus:
        self._program.execute(self._senv)
        return SUCCESS


class ScriptConditionNode(ConditionNode):
    """SUCCESS if the script in ``code`` evaluates to true, else FAILURE."""

    __slots__ = ("_program", "_senv")

    @staticmethod
    def provided_ports():
        return [input_port("code", None, "boolean expression", type=str, required=True)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._program = compile_script(config.input_ports.get("code", ""))
        self._senv = BlackboardEnv(config.blackboard, self._ctx.enums)

    def tick(self) -> NodeStatus:
        return SUCCESS if self._program.evaluate_bool(self._senv) else FAILURE


class WasEntryUpdatedNode(ConditionNode):
    """SUCCESS if blackboard ``entry`` was written since this node last checked it."""

    __slots__ = ("_key", "_seq")

    @staticmethod
    def provided_ports():
        return [input_port("entry", None, "blackboard entry to check", type=None,
                           required=True)]

    def __init__(self, name: str, config: NodeConfig):
        super().__init__(name, config)
        self._key = entry_key(config)
        self._seq = 0

    def tick(self) -> NodeStatus:
        e = self.config.blackboard.get_entry(self._key)
        if e is None:
            return FAILURE
        prev, self._seq = self._seq, e.sequence_id
        return SUCCESS if prev != e.sequence_id else FAILURE
