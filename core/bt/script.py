"""The BehaviorTree.CPP v4 script language (``Script``, ``ScriptCondition``, ``_skipIf`` ...).

Semantics follow BehaviorTree.CPP 4.10 (master ``879522c``): ``src/script_tokenizer.cpp``,
``src/script_parser.cpp`` and ``include/behaviortree_cpp/scripting/operators.hpp``, read for
behaviour and re-implemented here. The program is parsed once into a small AST and compiled into
nested closures, so running it on every tick costs a few Python calls per node.

Language
--------
* Statements are expressions, separated by ``;``. As in BT.CPP the separator is optional
  (``a:=1 b:=2`` is two statements) and repeated or trailing ``;`` are fine; a leading one is not.
  The value of a program is the value of its last statement.
* Literals: integers (``42``, ``0x2A``) are ints; reals (``1.5``, ``3e2``) are floats;
  ``'single quoted'`` strings (no escapes); ``true`` / ``false`` are the floats 1.0 / 0.0.
* Names: a bare identifier (``[A-Za-z_@][A-Za-z0-9_]*``) is a scripting enum if ``env.enums``
  has it (value as float), else a blackboard key. ``@key`` is passed to the env as is; the env
  resolves it on the root blackboard.
* Operators, loosest first (binding powers from ``script_parser.cpp``):
  ``:= = += -= *= /=`` (right side is a full expression) < ``? :`` < ``||`` < ``&&`` <
  ``== != < <= > >=`` (chainable: ``1 < x < 3``) < ``| ^`` < ``&`` < ``+ - ..`` < ``* /`` <
  prefix ``- ! ~``. There is no ``%``, ``**``, ``and``/``or`` (those are plain identifiers).

Type rules (BT.CPP's ``Any``; Python ``bool`` and ``int`` play int64, ``float`` plays double)
--------------------------------------------------------------------------------------------
* Arithmetic, logic, bitwise, ``!``, unary minus and comparisons always give floats
  (comparisons and logic 1.0 / 0.0). Division is IEEE: ``1/0`` is inf, ``0/0`` is nan.
* ``+`` joins two strings; ``..`` joins string..string, string..number, number..string, numbers
  written like ``std::to_string`` (ints plainly, floats with ``%f``: ``'a' .. 1.5`` is
  ``'a1.500000'``).
* ``&& ||`` evaluate both sides (no short-circuit); an int operand must be 0 or 1.
  ``& | ^ ~`` need integral values.
* ``==`` / ``!=`` on numbers use an absolute tolerance of float epsilon (1.19e-7). A string
  compared with a number is read as a number: ``'true'``/``'false'`` give 1/0, an enum name its
  value, otherwise the leading number of the string (C++ ``from_chars``: ``'5abc'`` is 5).
* A blackboard entry that exists but holds no value is ``None`` in the env; using it as an
  operand is an error ("... operand of the operator [+] is not initialized").
* ``:=`` creates a key or assigns an existing one; ``=`` and the compound operators need an
  existing key. Assigning to a key that already holds a value keeps that value's type: number
  keys accept numbers (an int key only integral values) and numeric strings; string keys accept
  only strings; other objects only their own type.
* Conditions (:meth:`ScriptProgram.evaluate_bool`) use BT.CPP's ``cast<bool>``: floats are true
  when non-zero, ints must be 0 or 1, a bool is itself, strings and empty values are errors.

Deliberate differences from BT.CPP (all turn its silent misbehaviour into an error): assigning to
something that is not a key is a parse error (BT.CPP throws when it runs); integer literals
outside int64 are a parse error (BT.CPP reads 0); ``number .. number`` is an error (BT.CPP gives
an empty value); a compound assignment with a right side that is neither number nor string is an
error (BT.CPP leaves the key unchanged). A self-referencing ``x := x + 1`` on a new key fails with
"Variable not found" (BT.CPP: "not initialized", it creates the empty key first).

Columns in errors are 1-based character offsets into the script source (a newline counts as one
character).

Bounds (core.bt.limits): a script has at most ``MAX_SCRIPT_CHARS`` characters and its
expressions nest at most ``MAX_SCRIPT_DEPTH`` levels (operators, parentheses, prefix operators),
so parsing, compiling and running never come near Python's recursion limit; a string a
script builds has at most ``MAX_SCRIPT_STRING`` characters.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np

from core.bt.limits import MAX_SCRIPT_CHARS, MAX_SCRIPT_DEPTH, MAX_SCRIPT_STRING

__all__ = [
    "ScriptEnv",
    "ScriptError",
    "ScriptProgram",
    "ScriptRuntimeError",
    "parse_script",
]

# std::numeric_limits<float>::epsilon(), BT.CPP's tolerance for == on numbers (operators.hpp IsSame).
FLOAT_EPSILON = 1.1920928955078125e-07
_INT64_MIN = -(2**63)
_INT64_MAX = 2**63 - 1


class ScriptEnv(Protocol):
    """What a script needs from the blackboard side."""

    enums: dict[str, int]

    def get(self, key: str) -> object:
        """The value of ``key`` (``None`` for an entry without value); KeyError when missing."""

    def set(self, key: str, value: object) -> None:
        """Create or overwrite ``key``."""

    def contains(self, key: str) -> bool:
        """Whether the entry ``key`` exists."""


class ScriptError(Exception):
    """A script that does not parse. ``column`` is 1-based into the script source."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(message, column)
        self.message = message
        self.column = column

    def __str__(self) -> str:
        return f"column {self.column}: {self.message}"


class ScriptRuntimeError(ScriptError):
    """A script that parsed but failed while running; ``column`` points at the failing operator or name."""


Evaluator = Callable[[Any], object]

# ----------------------------------------------------------------------------------------------
# Tokenizer
# ----------------------------------------------------------------------------------------------

_TWO_CHAR_OPS = frozenset(
    ["..", "&&", "||", "==", "!=", "<=", ">=", ":=", "+=", "-=", "*=", "/="]
)
_ONE_CHAR_OPS = frozenset("+-*/&|^~!<>=?:();")
_WHITESPACE = frozenset(" \t\n\r")
_DIGITS = frozenset("0123456789")
_HEX_DIGITS = frozenset("0123456789abcdefABCDEF")
_IDENT_START = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_@")
_IDENT_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789")


@dataclass(frozen=True, slots=True)
class _Token:
    kind: str  # "num", "str", "id", "op", "eof"
    text: str
    col: int  # 1-based
    value: object = None


def _skip_garbage(src: str, i: int) -> int:
    while i < len(src) and (src[i] in _IDENT_CHARS or src[i] == "."):
        i += 1
    return i


def _scan_number(src: str, i: int) -> tuple[int, bool, bool]:
    """Scan a number starting at ``src[i]``; returns (end, is_real, is_hex) or raises ScriptError."""
    start, n = i, len(src)
    if src[i] == "0" and i + 1 < n and src[i + 1] in "xX":
        i += 2
        ok = i < n and src[i] in _HEX_DIGITS
        while i < n and src[i] in _HEX_DIGITS:
            i += 1
        if not ok or (i < n and (src[i] == "." or src[i] in _IDENT_CHARS)):
            end = _skip_garbage(src, i)
            raise ScriptError(f"invalid hexadecimal literal '{src[start:end]}'", start + 1)
        return i, False, True
    while i < n and src[i] in _DIGITS:
        i += 1
    is_real = False
    if i < n and src[i] == "." and not (i + 1 < n and src[i + 1] == "."):
        if i + 1 < n and src[i + 1] in _DIGITS:
            is_real = True
            i += 1
            while i < n and src[i] in _DIGITS:
                i += 1
        else:
            end = _skip_garbage(src, i + 1)
            raise ScriptError(
                f"invalid number '{src[start:end]}': expected digits after '.'", start + 1
            )
    if i < n and src[i] in "eE":
        is_real = True
        i += 1
        if i < n and src[i] in "+-":
            i += 1
        if not (i < n and src[i] in _DIGITS):
            raise ScriptError(
                f"invalid number '{src[start:i]}': expected digits in the exponent", start + 1
            )
        while i < n and src[i] in _DIGITS:
            i += 1
    if i < n and src[i] in _IDENT_START:
        end = i
        while end < n and src[end] in _IDENT_CHARS:
            end += 1
        raise ScriptError(f"invalid number '{src[start:end]}'", start + 1)
    return i, is_real, False


def _tokenize(src: str) -> list[_Token]:
    tokens: list[_Token] = []
    i, n = 0, len(src)
    while i < n:
        c = src[i]
        if c in _WHITESPACE:
            i += 1
            continue
        col = i + 1
        if c == "'":
            end = src.find("'", i + 1)
            if end < 0:
                raise ScriptError("unterminated string literal: missing closing '", col)
            tokens.append(_Token("str", src[i : end + 1], col, src[i + 1 : end]))
            i = end + 1
        elif c in _DIGITS:
            end, is_real, is_hex = _scan_number(src, i)
            text = src[i:end]
            if is_real:
                value: object = float(text)  # text matched the strict number grammar above
            else:
                value = int(text, 16 if is_hex else 10)
                if value > _INT64_MAX:
                    raise ScriptError(f"integer literal '{text}' does not fit in 64 bits", col)
            tokens.append(_Token("num", text, col, value))
            i = end
        elif c in _IDENT_START:
            end = i + 1
            while end < n and src[end] in _IDENT_CHARS:
                end += 1
            text = src[i:end]
            if text == "@":
                raise ScriptError("expected a key name after '@'", col)
            if text == "true" or text == "false":
                tokens.append(_Token("num", text, col, 1.0 if text == "true" else 0.0))
            else:
                tokens.append(_Token("id", text, col, text))
            i = end
        elif src[i : i + 2] in _TWO_CHAR_OPS:
            tokens.append(_Token("op", src[i : i + 2], col))
            i += 2
        elif c in _ONE_CHAR_OPS:
            tokens.append(_Token("op", c, col))
            i += 1
        else:
            raise ScriptError(f"unexpected character {c!r}", col)
    tokens.append(_Token("eof", "", n + 1))
    return tokens


# ----------------------------------------------------------------------------------------------
# AST
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Literal:
    value: object
    col: int


@dataclass(frozen=True, slots=True)
class _Name:
    name: str
    col: int


@dataclass(frozen=True, slots=True)
class _Unary:
    op: str
    operand: object
    col: int


@dataclass(frozen=True, slots=True)
class _Binary:
    op: str
    lhs: object
    rhs: object
    col: int


@dataclass(frozen=True, slots=True)
class _Compare:
    ops: tuple[str, ...]
    operands: tuple[object, ...]
    cols: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class _Ternary:
    cond: object
    then: object
    other: object
    col: int


@dataclass(frozen=True, slots=True)
class _Assign:
    op: str
    key: str
    rhs: object
    col: int


# ----------------------------------------------------------------------------------------------
# Parser (Pratt; binding powers as in BT.CPP script_parser.cpp)
# ----------------------------------------------------------------------------------------------

_ASSIGN_BP = 2
_TERNARY_BP = 4
_COMPARE_BP = 10
_PREFIX_BP = 20
_ASSIGN_OPS = frozenset([":=", "=", "+=", "-=", "*=", "/="])
_COMPARE_OPS = frozenset(["==", "!=", "<", "<=", ">", ">="])
_LEFT_BP = {
    **{op: _ASSIGN_BP for op in _ASSIGN_OPS},
    "?": _TERNARY_BP,
    "||": 6,
    "&&": 8,
    **{op: _COMPARE_BP for op in _COMPARE_OPS},
    "|": 12,
    "^": 12,
    "&": 14,
    "+": 16,
    "-": 16,
    "..": 16,
    "*": 18,
    "/": 18,
}


def _describe(tok: _Token) -> str:
    return "end of script" if tok.kind == "eof" else f"'{tok.text}'"


def _too_deep(col: int) -> ScriptError:
    return ScriptError(f"the expression nests deeper than {MAX_SCRIPT_DEPTH} levels "
                       f"(core.bt.limits.MAX_SCRIPT_DEPTH)", col)


def _operands(node: object) -> tuple[object, ...]:
    if isinstance(node, _Binary):
        return (node.lhs, node.rhs)
    if isinstance(node, _Unary):
        return (node.operand,)
    if isinstance(node, _Compare):
        return node.operands
    if isinstance(node, _Ternary):
        return (node.cond, node.then, node.other)
    if isinstance(node, _Assign):
        return (node.rhs,)
    return ()


def _check_depth(statement: object, col: int) -> None:
    """Refuse a statement whose tree is deeper than MAX_SCRIPT_DEPTH (``1+1+1+...`` nests
    to the left without the parser recursing); walked without recursion."""
    stack = [(statement, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_SCRIPT_DEPTH:
            raise _too_deep(getattr(node, "col", None) or col)
        stack.extend((child, depth + 1) for child in _operands(node))


class _Parser:
    def __init__(self, tokens: list[_Token]) -> None:
        self._tokens = tokens
        self._pos = 0
        self._depth = 0

    def _peek(self) -> _Token:
        return self._tokens[self._pos]

    def _advance(self) -> _Token:
        tok = self._tokens[self._pos]
        if tok.kind != "eof":
            self._pos += 1
        return tok

    def _is_op(self, text: str) -> bool:
        tok = self._tokens[self._pos]
        return tok.kind == "op" and tok.text == text

    def parse_all(self) -> tuple[list[object], list[int]]:
        statements, cols = [], []
        while self._peek().kind != "eof":
            cols.append(self._peek().col)
            statements.append(self.parse_expr(0))
            _check_depth(statements[-1], cols[-1])
            while self._is_op(";"):
                self._advance()
        return statements, cols

    def parse_expr(self, min_bp: int) -> object:
        self._depth += 1
        if self._depth > MAX_SCRIPT_DEPTH:
            raise _too_deep(self._peek().col)
        try:
            return self._parse_expr(min_bp)
        finally:
            self._depth -= 1

    def _parse_expr(self, min_bp: int) -> object:
        left = self._parse_prefix()
        while True:
            tok = self._peek()
            lbp = _LEFT_BP.get(tok.text, -1) if tok.kind == "op" else -1
            if lbp < min_bp:
                return left
            if tok.text in _ASSIGN_OPS:  # non-associative: one assignment, then stop
                return self._parse_assignment(left)
            if tok.text == "?":  # non-associative as well
                return self._parse_ternary(left)
            if tok.text in _COMPARE_OPS:
                left = self._parse_comparison(left)
                continue
            self._advance()
            left = _Binary(tok.text, left, self.parse_expr(lbp + 1), tok.col)

    def _parse_prefix(self) -> object:
        tok = self._advance()
        if tok.kind == "num" or tok.kind == "str":
            return _Literal(tok.value, tok.col)
        if tok.kind == "id":
            return _Name(tok.text, tok.col)
        if tok.kind == "op":
            if tok.text in ("-", "!", "~"):
                return _Unary(tok.text, self.parse_expr(_PREFIX_BP), tok.col)
            if tok.text == "(":
                inner = self.parse_expr(0)
                close = self._peek()
                if not self._is_op(")"):
                    raise ScriptError(
                        f"expected ')' to close '(' at column {tok.col}, got {_describe(close)}",
                        close.col,
                    )
                self._advance()
                return inner
        raise ScriptError(f"expected an operand, got {_describe(tok)}", tok.col)

    def _parse_assignment(self, target: object) -> object:
        tok = self._advance()
        if not isinstance(target, _Name):
            raise ScriptError(
                f"the left side of [{tok.text}] must be a blackboard key", tok.col
            )
        return _Assign(tok.text, target.name, self.parse_expr(0), tok.col)

    def _parse_ternary(self, cond: object) -> object:
        question = self._advance()
        then = self.parse_expr(0)
        colon = self._peek()
        if not self._is_op(":"):
            raise ScriptError(
                f"expected ':' in the ternary started at column {question.col}, "
                f"got {_describe(colon)}",
                colon.col,
            )
        self._advance()
        return _Ternary(cond, then, self.parse_expr(_TERNARY_BP), question.col)

    def _parse_comparison(self, first: object) -> object:
        ops, operands, cols = [], [first], []
        while self._peek().kind == "op" and self._peek().text in _COMPARE_OPS:
            tok = self._advance()
            ops.append(tok.text)
            cols.append(tok.col)
            operands.append(self.parse_expr(_COMPARE_BP + 1))
        return _Compare(tuple(ops), tuple(operands), tuple(cols))


# ----------------------------------------------------------------------------------------------
# Value helpers (BT.CPP Any conversions)
# ----------------------------------------------------------------------------------------------

# Prefix accepted by C++ std::from_chars for double (chars_format::general): no leading spaces or '+'.
_FROM_CHARS_DOUBLE = re.compile(
    r"-?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf(?:inity)?|nan(?:\([0-9A-Za-z_]*\))?)",
    re.IGNORECASE,
)


def _kind(v: object) -> str:
    """'i' int-like, 'f' float-like, 's' string, 'e' empty, 'o' anything else."""
    t = type(v)
    if t is float:
        return "f"
    if t is int or t is bool:
        return "i"
    if t is str:
        return "s"
    if v is None:
        return "e"
    if isinstance(v, (bool, np.bool_, numbers.Integral)):
        return "i"
    if isinstance(v, numbers.Real):
        return "f"
    if isinstance(v, str):
        return "s"
    return "o"


def _type_name(v: object) -> str:
    return "empty" if v is None else type(v).__name__


def _parse_leading_double(text: str) -> float | None:
    match = _FROM_CHARS_DOUBLE.match(text)
    if match is None:
        return None
    number = match.group(0)
    if "(" in number:
        number = number[: number.index("(")]
    return float(number)


def _string_to_double(text: str, env: Any, col: int) -> float:
    """BT.CPP StringToDouble: 'true'/'false', enum names, then the leading number."""
    if text == "true":
        return 1.0
    if text == "false":
        return 0.0
    enums = env.enums
    if enums and text in enums:
        return float(enums[text])
    value = _parse_leading_double(text)
    if value is None:
        raise ScriptRuntimeError(f"cannot convert the string '{text}' to a number", col)
    return value


def _to_int64(v: object) -> int | None:
    """Any::cast<int64_t>: ints as they are, floats only when integral and in range."""
    if _kind(v) == "i":
        return int(v)
    f = float(v)
    if not math.isfinite(f) or f != math.floor(f) or not (_INT64_MIN <= f < 2.0**63):
        return None
    return int(f)


def _to_bool(v: object) -> bool | None:
    """Any::cast<bool> on a number: floats C-style, ints only 0 and 1."""
    if _kind(v) == "f":
        return float(v) != 0.0
    i = int(v)
    return bool(i) if i in (0, 1) else None


def _to_text(v: object) -> str:
    """Any::cast<std::string> (std::to_string for numbers)."""
    k = _kind(v)
    if k == "s":
        return str(v)
    if k == "i":
        return str(int(v))
    return "%f" % float(v)


def _ieee_div(lhs: float, rhs: float) -> float:
    try:
        return lhs / rhs
    except ZeroDivisionError:
        if lhs == 0.0 or math.isnan(lhs):
            return math.nan
        return math.copysign(math.inf, lhs) * math.copysign(1.0, rhs)


def _not_init(side: str, op: str, col: int) -> ScriptRuntimeError:
    return ScriptRuntimeError(f"The {side} operand of the operator [{op}] is not initialized", col)


# ----------------------------------------------------------------------------------------------
# Compiler: AST -> closures
# ----------------------------------------------------------------------------------------------

_ARITH = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": _ieee_div,
}
_BITWISE = {"&": lambda a, b: a & b, "|": lambda a, b: a | b, "^": lambda a, b: a ^ b}


def _joined(lhs: str, rhs: str, col: int) -> str:
    """``lhs + rhs``, refused beyond MAX_SCRIPT_STRING characters (``s := s .. s`` on every
    tick doubles a string: 40 ticks would need a terabyte)."""
    n = len(lhs) + len(rhs)
    if n > MAX_SCRIPT_STRING:
        raise ScriptRuntimeError(f"the string would be {n} characters long; the limit is "
                                 f"{MAX_SCRIPT_STRING} (core.bt.limits.MAX_SCRIPT_STRING)", col)
    return lhs + rhs


def _binary_slow(op: str, lhs: object, rhs: object, col: int) -> object:
    kl, kr = _kind(lhs), _kind(rhs)
    if kl == "e":
        raise _not_init("left", op, col)
    if kr == "e":
        raise _not_init("right", op, col)
    numeric_l, numeric_r = kl in "if", kr in "if"
    if numeric_l and numeric_r:
        if op in _ARITH:
            return _ARITH[op](float(lhs), float(rhs))
        if op in _BITWISE:
            li, ri = _to_int64(lhs), _to_int64(rhs)
            if li is None or ri is None:
                raise ScriptRuntimeError(
                    f"Binary operators are not allowed if one of the operands is not an "
                    f"integer ({lhs!r} {op} {rhs!r})",
                    col,
                )
            return float(_BITWISE[op](li, ri))
        if op in ("&&", "||"):
            lb, rb = _to_bool(lhs), _to_bool(rhs)
            if lb is None or rb is None:
                raise ScriptRuntimeError(
                    f"Logic operators are not allowed if one of the operands is not castable "
                    f"to bool ({lhs!r} {op} {rhs!r}): an int must be 0 or 1",
                    col,
                )
            return 1.0 if (lb and rb if op == "&&" else lb or rb) else 0.0
    elif kl == "s" and kr == "s" and op == "+":
        return _joined(str(lhs), str(rhs), col)
    elif op == ".." and (kl == "s" or kr == "s") and (numeric_l or kl == "s") and (numeric_r or kr == "s"):
        return _joined(_to_text(lhs), _to_text(rhs), col)
    if op == "..":
        raise ScriptRuntimeError(
            f"Operation not permitted: [..] needs a string operand, got [{_type_name(lhs)}] "
            f"and [{_type_name(rhs)}]",
            col,
        )
    raise ScriptRuntimeError(
        f"Operation not permitted: [{_type_name(lhs)}] {op} [{_type_name(rhs)}]", col
    )


def _compile_binary(node: _Binary) -> Evaluator:
    op, col = node.op, node.col
    lf, rf = _compile(node.lhs), _compile(node.rhs)
    if op in _ARITH:
        fn = _ARITH[op]

        def arith(env: Any) -> object:
            lhs = lf(env)
            rhs = rf(env)
            tl, tr = type(lhs), type(rhs)
            if (tl is float or tl is int) and (tr is float or tr is int):
                return fn(float(lhs), float(rhs))
            return _binary_slow(op, lhs, rhs, col)

        return arith
    if op == "&&" or op == "||":
        is_and = op == "&&"

        def logic(env: Any) -> object:
            lhs = lf(env)  # both sides always run, as in BT.CPP
            rhs = rf(env)
            if type(lhs) is float and type(rhs) is float:
                if is_and:
                    return 1.0 if (lhs and rhs) else 0.0
                return 1.0 if (lhs or rhs) else 0.0
            return _binary_slow(op, lhs, rhs, col)

        return logic

    def other(env: Any) -> object:
        lhs = lf(env)
        return _binary_slow(op, lhs, rf(env), col)

    return other


# Each comparison is the negation of its opposite, as in BT.CPP, so nan < x is true.
_NUM_CMP = {
    "==": lambda a, b: abs(a - b) <= FLOAT_EPSILON,
    "!=": lambda a, b: not abs(a - b) <= FLOAT_EPSILON,
    "<": lambda a, b: not a >= b,
    ">": lambda a, b: not a <= b,
    "<=": lambda a, b: not a > b,
    ">=": lambda a, b: not a < b,
}
_STR_CMP = {
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    "<": lambda a, b: not a >= b,
    ">": lambda a, b: not a <= b,
    "<=": lambda a, b: not a > b,
    ">=": lambda a, b: not a < b,
}


def _compare_slow(op: str, lhs: object, rhs: object, env: Any, col: int) -> bool:
    kl, kr = _kind(lhs), _kind(rhs)
    if kl == "e":
        raise _not_init("left", op, col)
    if kr == "e":
        raise _not_init("right", op, col)
    if kl in "if" and kr in "if":
        return _NUM_CMP[op](float(lhs), float(rhs))
    if kl == "s" and kr == "s":
        return _STR_CMP[op](str(lhs), str(rhs))
    if kl == "s" and kr in "if":
        return _NUM_CMP[op](_string_to_double(str(lhs), env, col), float(rhs))
    if kl in "if" and kr == "s":
        return _NUM_CMP[op](float(lhs), _string_to_double(str(rhs), env, col))
    raise ScriptRuntimeError(
        f"Can't mix different types in Comparison. Left operand [{_type_name(lhs)}] "
        f"right operand [{_type_name(rhs)}]",
        col,
    )


def _compile_compare(node: _Compare) -> Evaluator:
    fns = [_compile(operand) for operand in node.operands]
    if len(node.ops) == 1:
        op, col = node.ops[0], node.cols[0]
        cmp = _NUM_CMP[op]
        lf, rf = fns

        def compare(env: Any) -> object:
            lhs = lf(env)
            rhs = rf(env)
            tl, tr = type(lhs), type(rhs)
            if (tl is float or tl is int) and (tr is float or tr is int):
                return 1.0 if cmp(float(lhs), float(rhs)) else 0.0
            return 1.0 if _compare_slow(op, lhs, rhs, env, col) else 0.0

        return compare
    steps = list(zip(node.ops, fns[1:], node.cols))
    first = fns[0]

    def chain(env: Any) -> object:
        lhs = first(env)
        for op, rf, col in steps:  # stops at the first false link, like BT.CPP
            rhs = rf(env)
            if not _compare_slow(op, lhs, rhs, env, col):
                return 0.0
            lhs = rhs
        return 1.0

    return chain


def _compile_unary(node: _Unary) -> Evaluator:
    op, col = node.op, node.col
    if op == "-" and isinstance(node.operand, _Literal) and _kind(node.operand.value) in "if":
        folded = -float(node.operand.value)
        return lambda env: folded
    of = _compile(node.operand)

    def unary(env: Any) -> object:
        v = of(env)
        k = _kind(v)
        if k == "i" or k == "f":
            f = float(v)
            if op == "-":
                return -f
            if op == "!":
                return 0.0 if f != 0.0 else 1.0
            if not (-(2.0**63) <= f < 2.0**63):
                raise ScriptRuntimeError("Number out of range for bitwise operation", col)
            return float(~int(f))
        if k == "s":
            raise ScriptRuntimeError(f"Invalid operator [{op}] for a string", col)
        if k == "e":
            raise _not_init("right", op, col)
        raise ScriptRuntimeError(f"Invalid operator [{op}] for [{_type_name(v)}]", col)

    return unary


def _condition_value(v: object, env: Any, col: int) -> bool:
    """The ternary's test: BT.CPP casts it to double (strings by their leading number)."""
    k = _kind(v)
    if k == "i" or k == "f":
        return float(v) != 0.0
    if k == "s":
        value = _parse_leading_double(str(v))
        if value is None:
            raise ScriptRuntimeError(
                f"the condition of [?] is the string '{v}', which is not a number", col
            )
        return value != 0.0
    if k == "e":
        raise ScriptRuntimeError("the condition of [?] is not initialized", col)
    raise ScriptRuntimeError(f"the condition of [?] has type [{_type_name(v)}]", col)


def _compile_ternary(node: _Ternary) -> Evaluator:
    cf, tf, ef, col = _compile(node.cond), _compile(node.then), _compile(node.other), node.col

    def ternary(env: Any) -> object:
        v = cf(env)
        truth = v != 0.0 if type(v) is float else _condition_value(v, env, col)
        return tf(env) if truth else ef(env)

    return ternary


def _assign_error(key: str, old: object, text: str, col: int) -> ScriptRuntimeError:
    return ScriptRuntimeError(
        f"Error assigning a value to entry [{key}] with type [{_type_name(old)}]. {text}", col
    )


def _converted(key: str, old: object, value: object, env: Any, col: int) -> object:
    """``value`` converted to the type ``old`` holds (BT.CPP Any::copyInto plus string parsing)."""
    ko, kv = _kind(old), _kind(value)
    if ko == "e":
        return value
    if kv == "s" and ko in "if":
        value, kv = _string_to_double(str(value), env, col), "f"
    if ko == "f" and kv in "if":
        return float(value)
    if ko == "i" and kv in "if":
        as_int = _to_int64(value)
        if as_int is None:
            raise _assign_error(key, old, f"The value {value!r} is not an integer.", col)
        if type(old) is bool or isinstance(old, np.bool_):
            if as_int not in (0, 1):
                raise _assign_error(key, old, f"The value {value!r} is not 0 or 1.", col)
            return bool(as_int)
        return as_int
    if ko == "s" and kv == "s":
        return value
    if ko == "o" and type(value) is type(old):
        return value
    if kv == "s":
        text = f"The right operand is a string, can't convert to [{_type_name(old)}]."
    else:
        text = (
            f"The right operand has type [{_type_name(value)}] and can't be converted to "
            f"[{_type_name(old)}]."
        )
    raise _assign_error(key, old, text, col)


def _compound(op: str, key: str, old: object, value: object, env: Any, col: int) -> object:
    ko, kv = _kind(old), _kind(value)
    if ko == "e":
        raise _not_init("left", op, col)
    if kv == "e":
        raise _not_init("right", op, col)
    if kv in "if":
        if ko not in "if":
            raise ScriptRuntimeError(
                f"The operator [{op}] can't be used on the non-numeric entry [{key}] "
                f"of type [{_type_name(old)}]",
                col,
            )
        result = _ARITH[op[0]](float(old), float(value))
        return _converted(key, old, result, env, col)
    if kv == "s":
        if op != "+=":
            raise ScriptRuntimeError(f"The operator [{op}] is not supported for strings", col)
        if ko != "s":
            raise _assign_error(key, old, "Only a string entry can have a string appended.", col)
        return _joined(str(old), str(value), col)
    raise ScriptRuntimeError(
        f"The operator [{op}] is not supported for a right operand of type [{_type_name(value)}]",
        col,
    )


def _compile_assign(node: _Assign) -> Evaluator:
    op, key, col = node.op, node.key, node.col
    rf = _compile(node.rhs)
    missing = (
        f"The blackboard entry [{key}] doesn't exist, yet. If you want to create a new one, "
        f"use the operator [:=] instead of [{op}]"
    )

    if op == ":=" or op == "=":
        creates = op == ":="

        def assign(env: Any) -> object:
            exists = env.contains(key)
            if not exists and not creates:
                raise ScriptRuntimeError(missing, col)
            value = rf(env)
            if value is None:
                raise _not_init("right", op, col)
            if exists:
                old = env.get(key)
                if old is not None and type(old) is not type(value):
                    value = _converted(key, old, value, env, col)
            env.set(key, value)
            return value

        return assign

    def compound(env: Any) -> object:
        if not env.contains(key):
            raise ScriptRuntimeError(missing, col)
        value = rf(env)
        result = _compound(op, key, env.get(key), value, env, col)
        env.set(key, result)
        return result

    return compound


def _compile_name(node: _Name) -> Evaluator:
    name, col = node.name, node.col
    message = f"Variable not found: {name}"

    def lookup(env: Any) -> object:
        enums = env.enums  # enums shadow blackboard keys, as in BT.CPP
        if enums and name in enums:
            return float(enums[name])
        try:
            return env.get(name)
        except KeyError:
            raise ScriptRuntimeError(message, col) from None

    return lookup


def _compile(node: object) -> Evaluator:
    if isinstance(node, _Literal):
        value = node.value
        return lambda env: value
    if isinstance(node, _Name):
        return _compile_name(node)
    if isinstance(node, _Binary):
        return _compile_binary(node)
    if isinstance(node, _Compare):
        return _compile_compare(node)
    if isinstance(node, _Unary):
        return _compile_unary(node)
    if isinstance(node, _Ternary):
        return _compile_ternary(node)
    if isinstance(node, _Assign):
        return _compile_assign(node)
    raise TypeError(f"unknown script node {node!r}")  # a bug in the parser, not user input


# ----------------------------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------------------------


class ScriptProgram:
    """A parsed script; run it any number of times against different envs."""

    __slots__ = ("source", "_statements", "_last", "_last_col")

    def __init__(self, source: str, statements: list[Evaluator], last_col: int) -> None:
        self.source = source
        self._statements = tuple(statements[:-1])
        self._last = statements[-1]
        self._last_col = last_col

    def execute(self, env: Any) -> object:
        """Run every statement; return the value of the last one (may be ``None`` for empty values).

        Raises ScriptRuntimeError (a ScriptError) on a type error, an unknown key, etc.
        """
        for statement in self._statements:
            statement(env)
        return self._last(env)

    def evaluate_bool(self, env: Any) -> bool:
        """Run the script as a condition, converting its value with BT.CPP's ``cast<bool>``."""
        for statement in self._statements:
            statement(env)
        v = self._last(env)
        t = type(v)
        if t is float:
            return v != 0.0
        if t is bool:
            return v
        if t is int and (v == 0 or v == 1):
            return v == 1
        k = _kind(v)
        if k == "f":
            return float(v) != 0.0
        if k == "i":
            as_bool = _to_bool(v)
            if as_bool is None:
                raise ScriptRuntimeError(
                    f"the condition's value {int(v)} is an integer other than 0 or 1, "
                    f"which does not convert to bool",
                    self._last_col,
                )
            return as_bool
        what = "is not initialized" if k == "e" else f"has type [{_type_name(v)}]"
        raise ScriptRuntimeError(
            f"the condition's value {what}; expected a number or bool", self._last_col
        )

    def __repr__(self) -> str:
        return f"ScriptProgram({self.source!r})"


def parse_script(source: str) -> ScriptProgram:
    """Parse a BT.CPP v4 script. Raises ScriptError (1-based column) when it is not valid,
    is longer than MAX_SCRIPT_CHARS or nests deeper than MAX_SCRIPT_DEPTH."""
    if len(source) > MAX_SCRIPT_CHARS:
        raise ScriptError(f"the script is {len(source)} characters long; the limit is "
                          f"{MAX_SCRIPT_CHARS} (core.bt.limits.MAX_SCRIPT_CHARS)", 1)
    statements, cols = _Parser(_tokenize(source)).parse_all()
    if not statements:
        raise ScriptError("empty script: expected at least one statement", 1)
    return ScriptProgram(source, [_compile(s) for s in statements], cols[-1])
