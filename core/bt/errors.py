"""Errors of the behavior-tree engine.

Two families, as in BehaviorTree.CPP:

* :class:`BTError` is raised while loading or building a tree. It carries every problem found,
  as a list of :class:`Diagnostic` (file, line, column, node, message). A tree is never handed
  out half built.
* :class:`BTRuntimeError` (and its subclasses) is raised while ticking: a child returned IDLE,
  a required input is missing, a wrong child count found at tick time, a node's own exception.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Diagnostic:
    """One problem in a tree file. ``line``/``column`` are 1-based; 0 means unknown."""

    message: str
    file: str = "<string>"
    line: int = 0
    column: int = 0
    node: str = ""

    def __str__(self) -> str:
        where = self.file
        if self.line:
            where += f":{self.line}"
            if self.column:
                where += f":{self.column}"
        node = f" [{self.node}]" if self.node else ""
        return f"{where}:{node} {self.message}"

    def to_dict(self) -> dict:
        return {"file": self.file, "line": self.line, "column": self.column,
                "node": self.node, "message": self.message}


class BTError(Exception):
    """A tree could not be loaded or built. ``diagnostics`` lists every problem found."""

    def __init__(self, diagnostics: list[Diagnostic] | Diagnostic | str):
        if isinstance(diagnostics, str):
            diagnostics = [Diagnostic(diagnostics)]
        elif isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        super().__init__(self._text())

    def _text(self) -> str:
        if len(self.diagnostics) == 1:
            return str(self.diagnostics[0])
        lines = [f"{len(self.diagnostics)} problems in the behavior tree:"]
        lines += [f"  {d}" for d in self.diagnostics]
        return "\n".join(lines)

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]


TreeValidationError = BTError


class BTRuntimeError(RuntimeError):
    """Raised while ticking. ``node_path`` names the node (its full path) where known."""

    def __init__(self, message: str, node_path: str = ""):
        self.node_path = node_path
        self.detail = message
        super().__init__(f"[{node_path}] {message}" if node_path else message)


class LogicError(BTRuntimeError):
    """A programming/structure error found at tick time (BT.CPP ``LogicError``)."""


class PortError(BTRuntimeError):
    """An input could not be read or an output could not be written."""


class NodeExecutionError(BTRuntimeError):
    """A node's ``tick()`` raised; the original exception is ``__cause__``."""
