"""Ports: declarations (``input_port`` ...), string → type conversion, blackboard pointers.

A port's ``type`` is a Python type (``int``, ``float``, ``bool``, ``str``, ``NodeStatus``, a
user type) or ``None`` for "any" (values pass unconverted, literals stay strings). A user type
converts from XML text through a ``from_string(text)`` classmethod or a converter registered
with :func:`register_converter`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable

from core.bt.status import NodeStatus


class PortDirection(Enum):
    INPUT = "input"
    OUTPUT = "output"
    INOUT = "inout"


_NO_DEFAULT = object()


@dataclass(frozen=True)
class PortInfo:
    """One port in a node's manifest. ``default`` is the XML text used when the port is
    omitted (it may be a blackboard pointer such as ``"{=}"``); ``None`` means no default."""

    name: str
    direction: PortDirection = PortDirection.INPUT
    type: type | None = None
    default: str | None = None
    description: str = ""
    required: bool = False

    @property
    def is_input(self) -> bool:
        return self.direction is not PortDirection.OUTPUT

    @property
    def is_output(self) -> bool:
        return self.direction is not PortDirection.INPUT

    @property
    def type_name(self) -> str:
        return "any" if self.type is None else self.type.__name__


def _default_text(default: Any) -> str | None:
    if default is None:
        return None
    if isinstance(default, bool):
        return "true" if default else "false"
    if isinstance(default, NodeStatus):
        return default.name
    return str(default)


def input_port(name: str, default: Any = None, description: str = "", type: type | None = None,
               required: bool = False) -> PortInfo:
    """Declare an input port. A non-string ``default`` is stored as its text form."""
    if type is None and default is not None and not isinstance(default, str):
        type = default.__class__
    return PortInfo(name, PortDirection.INPUT, type, _default_text(default), description, required)


def output_port(name: str, default: str | None = None, description: str = "",
                type: type | None = None) -> PortInfo:
    """Declare an output port; ``default`` must be a blackboard pointer such as ``"{=}"``."""
    return PortInfo(name, PortDirection.OUTPUT, type, default, description)


def bidirectional_port(name: str, default: Any = None, description: str = "",
                       type: type | None = None) -> PortInfo:
    """Declare an in/out port (BT.CPP ``BidirectionalPort``)."""
    if type is None and default is not None and not isinstance(default, str):
        type = default.__class__
    return PortInfo(name, PortDirection.INOUT, type, _default_text(default), description)


# --- blackboard pointers ------------------------------------------------------------------

def blackboard_key(text: str) -> str | None:
    """The key of a blackboard pointer ``"{key}"`` (surrounding spaces allowed), else None.
    ``"{=}"`` gives ``"="``, which callers replace by the port name."""
    t = text.strip()
    if len(t) >= 3 and t[0] == "{" and t[-1] == "}":
        return t[1:-1].strip()
    if t == "=":
        return "="
    return None


_PORT_NAME_BAD = set(" <>&\"'/\\:*?|.\t\n\r")


def entry_key(config) -> str:
    """The blackboard key an ``entry`` port names: ``{key}`` or the bare key."""
    text = config.input_ports.get("entry", "")
    key = blackboard_key(text)
    return key if key is not None else text.strip()


def port_name_problem(name: str) -> str | None:
    """Why ``name`` is not a valid port name (BT.CPP ``IsAllowedPortName``), or None."""
    if not name or not name[0].isalpha():
        return "a port name must start with a letter"
    if any(c in _PORT_NAME_BAD for c in name):
        return "a port name must not contain spaces or any of <>&\"'/\\:*?|."
    return None


# --- conversion ---------------------------------------------------------------------------

_INT_RE = re.compile(r"[+-]?\d+\Z")
_HEX_RE = re.compile(r"[+-]?0[xX][0-9a-fA-F]+\Z")
_FLOAT_RE = re.compile(r"[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|inf|nan|infinity)\Z", re.IGNORECASE)
_TRUE = {"true", "True", "TRUE", "1"}
_FALSE = {"false", "False", "FALSE", "0"}


def parse_int(text: str) -> int:
    """Full-string integer (decimal or 0x hex); raises ValueError."""
    if _INT_RE.match(text):
        return int(text)
    if _HEX_RE.match(text):
        return int(text, 16)
    raise ValueError(f"'{text}' is not an integer")


def parse_float(text: str) -> float:
    """Full-string floating point number; raises ValueError."""
    if _FLOAT_RE.match(text):
        return float(text)
    raise ValueError(f"'{text}' is not a number")


def parse_bool(text: str) -> bool:
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise ValueError(f"'{text}' is not a boolean (true/false)")


def parse_status(text: str) -> NodeStatus:
    try:
        return NodeStatus[text.strip()]
    except KeyError:
        raise ValueError(f"'{text}' is not a NodeStatus (IDLE, RUNNING, SUCCESS, FAILURE, "
                         f"SKIPPED)") from None


def parse_list_of_str(text: str) -> list[str]:
    return [p for p in text.split(";") if p]


_CONVERTERS: dict[type, Callable[[str], Any]] = {
    int: parse_int, float: parse_float, bool: parse_bool, str: str, NodeStatus: parse_status,
}


def register_converter(typ: type, fn: Callable[[str], Any]) -> None:
    """Make ``typ`` convertible from XML/blackboard text (BT.CPP ``convertFromString``)."""
    _CONVERTERS[typ] = fn


def converter_for(typ: type | None) -> Callable[[str], Any] | None:
    """The text → value function for ``typ``; None for "any" and ``str``."""
    if typ is None or typ is str:
        return None
    fn = _CONVERTERS.get(typ)
    if fn is not None:
        return fn
    from_string = getattr(typ, "from_string", None)
    if callable(from_string):
        return from_string
    if isinstance(typ, type) and issubclass(typ, Enum):
        def enum_conv(text: str, _t=typ):
            try:
                return _t[text.strip()]
            except KeyError:
                raise ValueError(f"'{text}' is not one of {[m.name for m in _t]}") from None
        return enum_conv
    raise TypeError(f"no string converter for port type {typ!r}; give it a from_string "
                    f"classmethod or call register_converter()")


def convert(text: str, typ: type | None) -> Any:
    """Convert ``text`` to ``typ`` (raises ValueError with the expected type in the message)."""
    fn = converter_for(typ)
    if fn is None:
        return text
    try:
        return fn(text)
    except ValueError:
        raise
    except Exception as exc:  # a user converter failing in its own way
        raise ValueError(f"'{text}' cannot be converted to {typ.__name__}: {exc}") from exc


def literal_value(text: str) -> Any:
    """A SubTree literal keeps its numeric type (BT.CPP master): int, float or str."""
    try:
        return parse_int(text)
    except ValueError:
        pass
    try:
        return parse_float(text)
    except ValueError:
        return text
