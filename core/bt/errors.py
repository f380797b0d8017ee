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

from core.bt.limits import EXCERPT_WIDTH, MAX_DIAGNOSTICS, MAX_MESSAGE_CHARS, MAX_QUOTED_CHARS


def shorten(text: str, limit: int = MAX_QUOTED_CHARS) -> str:
    """``text`` if it has at most ``limit`` characters, else its head and tail around a note
    of the length (for user text quoted inside messages)."""
    if len(text) <= limit:
        return text
    keep = max(limit - 30, 10)
    head, tail = text[:keep * 2 // 3], text[-(keep - keep * 2 // 3):]
    return f"{head}…[{len(text)} characters]…{tail}"


def window(text: str, column: int, width: int = EXCERPT_WIDTH) -> tuple[str, int]:
    """A window of ``text`` of at most ``width`` characters around 1-based ``column``, and the
    column's 1-based position inside it. Cut ends are marked with "…"."""
    if len(text) <= width:
        return text, column
    col = min(max(column, 1), len(text) + 1)
    start = min(max(col - 1 - width // 2, 0), max(len(text) - width, 0))
    end = start + width
    piece = text[start:end]
    if start > 0:
        piece = "…" + piece[1:]
    if end < len(text):
        piece = piece[:-1] + "…"
    return piece, col - start


def _line_bounds(text: str, line: int) -> tuple[int, int] | None:
    """Start and end offsets of 1-based line ``line`` of ``text`` (None if there is none)."""
    if line < 1:
        return None
    start = 0
    for _ in range(line - 1):
        start = text.find("\n", start)
        if start < 0:
            return None
        start += 1
    end = text.find("\n", start)
    end = len(text) if end < 0 else end
    if end > start and text[end - 1] == "\r":
        end -= 1
    return start, end


def source_excerpt(text: str, line: int, column: int = 0,
                   width: int = EXCERPT_WIDTH) -> tuple[str, str]:
    """Line ``line`` (1-based) of ``text`` and a caret line under ``column`` ("" without a
    column), both at most ``width`` characters whatever the length of the line: a long line
    becomes a window around the column, its cut ends marked "…". Tabs count 4 columns.
    ("", "") when the line does not exist."""
    bounds = _line_bounds(text, line)
    if bounds is None:
        return "", ""
    start, end = bounds
    col = min(max(column, 1), end - start + 1)
    lo, hi = max(start, start + col - 1 - width), min(end, start + col - 1 + width)
    raw = text[lo:hi]
    piece, pos = window(raw.expandtabs(4), len(raw[:start + col - 1 - lo].expandtabs(4)) + 1,
                        width)
    if lo > start and not piece.startswith("…"):
        piece = "…" + piece[1:]
    if hi < end and not piece.endswith("…"):
        piece = piece[:-1] + "…"
    return piece, (" " * (pos - 1) + "^" if column else "")


@dataclass(frozen=True)
class Diagnostic:
    """One problem in a tree file. ``line``/``column`` are 1-based; 0 means unknown."""

    message: str
    file: str = "<string>"
    line: int = 0
    column: int = 0
    node: str = ""

    def __post_init__(self) -> None:
        if len(self.message) > MAX_MESSAGE_CHARS:  # a last guard; messages excerpt user text
            object.__setattr__(self, "message", shorten(self.message, MAX_MESSAGE_CHARS))
        if len(self.node) > MAX_QUOTED_CHARS:
            object.__setattr__(self, "node", shorten(self.node))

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
    """A tree could not be loaded or built.

    ``diagnostics`` lists the first :data:`~core.bt.limits.MAX_DIAGNOSTICS` problems found;
    ``more`` counts the others (found but not described), ``total`` is all of them.
    """

    def __init__(self, diagnostics: list[Diagnostic] | Diagnostic | str, more: int = 0):
        if isinstance(diagnostics, str):
            diagnostics = [Diagnostic(diagnostics)]
        elif isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        diagnostics = list(diagnostics)
        self.diagnostics: list[Diagnostic] = diagnostics[:MAX_DIAGNOSTICS]
        self.more = more + len(diagnostics) - len(self.diagnostics)
        super().__init__(self._text())

    @property
    def total(self) -> int:
        return len(self.diagnostics) + self.more

    def _text(self) -> str:
        if self.total == 1:
            return str(self.diagnostics[0])
        lines = [f"{self.total} problems in the behavior tree:"]
        lines += [f"  {d}" for d in self.diagnostics]
        if self.more:
            lines.append(f"  ... and {self.more} more")
        return "\n".join(lines)

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]


TreeValidationError = BTError


class BTRuntimeError(RuntimeError):
    """Raised while ticking. ``node_path`` names the node (its full path) where known."""

    def __init__(self, message: str, node_path: str = ""):
        message = shorten(message, MAX_MESSAGE_CHARS)
        self.node_path = node_path
        self.detail = message
        super().__init__(f"[{node_path}] {message}" if node_path else message)


class LogicError(BTRuntimeError):
    """A programming/structure error found at tick time (BT.CPP ``LogicError``)."""


class PortError(BTRuntimeError):
    """An input could not be read or an output could not be written."""


class NodeExecutionError(BTRuntimeError):
    """A node's ``tick()`` raised; the original exception is ``__cause__``."""


class TickBudgetError(LogicError):
    """One tick visited more nodes than its budget (:data:`~core.bt.limits.TICK_VISIT_BUDGET`):
    a loop that never yields. The tree has been halted. ``visits`` and ``budget`` are the
    figures; ``node_path`` names the node held responsible."""

    def __init__(self, message: str, node_path: str, visits: int, budget: int):
        super().__init__(message, node_path)
        self.visits = visits
        self.budget = budget
