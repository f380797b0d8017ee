"""One typed description for navlab's own YAML files (scenario, world), on pydantic.

A file's layout is a :class:`FileModel` (a pydantic model that refuses unknown fields); each
field's type is ``Annotated`` with a :func:`check`, a function ``(value) -> value`` that raises
:func:`expected` in words (``expected("a number > 0", value)``), so a refusal says what the
field wants, not pydantic's generic text. Objects of several kinds are a :func:`tagged_union`
on one key (``kind: wall``). Cross-field rules stay with the model (pydantic validators that
raise :func:`expected` with ``at=(field,)``) or with the loader.

:func:`validate_document` validates what :mod:`core.io.yaml_files` read (mappings and lists
that remember their lines) and, when anything is wrong, raises :class:`DocumentError` carrying
the first :class:`FieldProblem` in document order (unknown fields of a mapping before its
other problems, as a reader goes through the file): the field's path, the line it is on, what
was expected and what was there. Each loader turns it into its own ``file:line: field ...``
sentence.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, Callable, Iterable, Union

import pydantic
from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, PlainValidator, Tag
from pydantic_core import PydanticCustomError

from core.io.yaml_files import YamlList, YamlMap

NO_VALUE: Any = type("NoValue", (), {"__repr__": lambda self: "<no value>"})()
_EXPECTED = "navlab_expected"
_TAG = "navlab_tag"
_PYDANTIC_WORDS = {"model_type": "a mapping", "model_attributes_type": "a mapping",
                   "dict_type": "a mapping", "list_type": "a list"}


class FileModel(BaseModel):
    """A mapping of a navlab file: known fields only, typed, checked by :func:`check`s."""

    model_config = ConfigDict(extra="forbid")


def expected(what: str, got: Any = NO_VALUE, *, at: tuple[str | int, ...] = ()) -> PydanticCustomError:
    """The error a check raises: ``expected <what>, got <got>``. ``at`` is the path below
    the checked field of the part that is wrong (``(2,)``: its third item, whose line is
    reported), or for a model-level rule the field it refuses (``("leg_size",)``)."""
    context = {"expected": what, "got": got, "at": tuple(at)}
    return PydanticCustomError(_EXPECTED, "expected {expected}", context)


def check(fn: Callable[..., Any], *, plain: bool = False) -> BeforeValidator | PlainValidator:
    """``Annotated[float, check(fn)]``: ``fn(value)`` (or ``fn(value, info)`` for the
    validation context) returns the value to keep or raises :func:`expected`; pydantic then
    checks it against the annotated type, unless ``plain`` (for types pydantic does not
    know, such as numpy arrays)."""
    return PlainValidator(fn) if plain else BeforeValidator(fn)


def tagged_union(key: str, members: dict[str, type], what: str) -> Any:
    """A field holding one of several models, chosen by the value under ``key`` (``kind``):
    ``members`` maps each value to its model (several values may share one). An item that is
    not a mapping, lacks ``key``, or names no member is refused with ``what``."""
    def tag_of(value: Any) -> Any:
        return value.get(key) if isinstance(value, dict) else None

    union = Union[tuple(Annotated[model, Tag(name)] for name, model in members.items())]  # noqa: UP007
    return Annotated[union, Discriminator(tag_of, custom_error_type=_TAG,
                                          custom_error_message=f"expected {what}",
                                          custom_error_context={"key": key, "expected": what})]


@dataclass(frozen=True)
class FieldProblem:
    """What is wrong with one field of a document.

    ``loc`` is the path of the field (``("objects", 2, "size")``); ``kind`` is ``"unknown"``
    (a field the model does not have; ``known`` lists those it has), ``"missing"`` (a
    required field is absent) or ``"invalid"``; ``line`` is where the field (or, when it is
    missing, the mapping that lacks it) starts; ``got`` is :data:`NO_VALUE` when there is no
    value to show."""

    loc: tuple[str | int, ...]
    kind: str
    expected: str
    got: Any
    line: int
    known: tuple[str, ...] = ()

    @property
    def field(self) -> str:
        """The field's path as text: ``objects[2].size``, ``start[0]`` (``""``: the document)."""
        return _field_name(self.loc)

    def container(self, document: Any) -> Any:
        """The mapping or list holding the field in ``document``."""
        node = document
        for part in self.loc[:-1]:
            node = _child(node, part)
        return node


class DocumentError(ValueError):
    """A document that does not fit its model; ``problem`` is the first thing wrong."""

    def __init__(self, problem: FieldProblem) -> None:
        super().__init__(f"line {problem.line}: {'.'.join(map(str, problem.loc))}: "
                         f"{problem.kind}: expected {problem.expected}")
        self.problem = problem


def validate_document(model: type[BaseModel], data: Any, context: dict | None = None) -> Any:
    """``model`` validated from ``data`` (as core.io.yaml_files read it). Raises
    :class:`DocumentError` with the first problem in document order."""
    try:
        return model.model_validate(data, context=context)
    except pydantic.ValidationError as exc:
        errors = exc.errors(include_url=False)
    raise DocumentError(_problem(model, data, _first(errors)))


# --- from pydantic's errors to a problem -----------------------------------------------------


def _first(errors: list[dict]) -> dict:
    """The error a reader meets first: at each level, the fields in the order pydantic met
    them (the model's), and at the level of a mapping, its unknown fields before the rest."""
    first_seen: dict[tuple, int] = {}
    for i, err in enumerate(errors):
        loc = tuple(err["loc"])
        for k in range(1, len(loc) + 1):
            first_seen.setdefault(loc[:k], i)

    def order(err: dict) -> tuple:
        loc = tuple(err["loc"])
        last = len(loc) - 1
        return tuple((0 if k == last and err["type"] == "extra_forbidden" else 1,
                      first_seen[loc[:k + 1]]) for k in range(len(loc)))

    return min(errors, key=order)


def _problem(model: type[BaseModel], data: Any, err: dict) -> FieldProblem:
    raw = tuple(err["loc"])
    ctx = err.get("ctx") or {}
    kind, got, what = "invalid", err.get("input", NO_VALUE), ""
    loc = _strip_tags(data, raw + tuple(ctx.get("at", ())) if err["type"] == _EXPECTED else raw)
    if err["type"] == "extra_forbidden":
        kind, what = "unknown", "a known field"
    elif err["type"] == "missing":
        kind, got, what = "missing", NO_VALUE, f"the required field '{loc[-1]}'"
    elif err["type"] == _EXPECTED:
        what, got = ctx["expected"], ctx["got"]
    elif err["type"] == _TAG:
        loc, what, got = _tag_problem(data, loc, ctx)
    elif err["type"] in _PYDANTIC_WORDS:
        what = _PYDANTIC_WORDS[err["type"]]
    else:  # a pydantic type check without a check() of ours: say it in its words
        what = err["msg"].removeprefix("Input should be ").rstrip(".")
    known = tuple(_model_at(model, raw[:-1]).model_fields) if kind == "unknown" else ()
    return FieldProblem(loc, kind, what, got, _line_of(data, loc), known)


def _tag_problem(data: Any, loc: tuple, ctx: dict) -> tuple[tuple, str, Any]:
    node = _node_at(data, loc)
    key = ctx["key"]
    if not isinstance(node, dict):
        return loc, f"a mapping with a '{key}'", node
    if key not in node:
        return loc, ctx["expected"], NO_VALUE
    return loc + (key,), ctx["expected"], node[key]


def _child(node: Any, part: str | int) -> Any:
    if isinstance(node, dict) and not isinstance(part, int) and part in node:
        return node[part]
    if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
        return node[part]
    return NO_VALUE


def _node_at(data: Any, loc: tuple) -> Any:
    node = data
    for part in loc:
        node = _child(node, part)
    return node


def _strip_tags(data: Any, loc: tuple) -> tuple:
    """``loc`` without the union tags pydantic puts in it (``objects.2.table.size``): a name
    that is not a key of the mapping it would index, before the last part."""
    out, node = [], data
    for k, part in enumerate(loc):
        if (isinstance(part, str) and isinstance(node, dict) and part not in node
                and k < len(loc) - 1):
            continue
        out.append(part)
        node = _child(node, part)
    return tuple(out)


def _line_of(data: Any, loc: tuple) -> int:
    """The line of the field at ``loc``; for a missing field, the line of its mapping."""
    node, line = data, getattr(data, "line", 0) or 1
    for part in loc:
        if not isinstance(node, (YamlMap, YamlList)):
            break
        child = _child(node, part)
        if child is NO_VALUE:
            return node.line or line
        line = node.line_of(part) or line
        node = child
    return line


def _field_name(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _unwrap(tp: Any) -> Any:
    while typing.get_origin(tp) is Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _model_at(model: type[BaseModel], loc: Iterable[Any]) -> type[BaseModel]:
    """The model class describing the mapping at ``loc`` (pydantic's loc, union tags kept)."""
    tp: Any = model
    for part in loc:
        tp = _plain(tp)
        if isinstance(part, int):
            tp = typing.get_args(tp)[0]
        elif isinstance(tp, type) and issubclass(tp, BaseModel):
            tp = tp.model_fields[part].annotation
        else:  # a tagged union: the member under this tag
            tp = next(m for m in typing.get_args(tp)
                      if any(getattr(meta, "tag", None) == part
                             for meta in getattr(m, "__metadata__", ())))
    return _plain(tp)


def _plain(tp: Any) -> Any:
    """``tp`` without ``Annotated`` and ``Optional`` (a tagged union stays a union)."""
    tp = _unwrap(tp)
    while typing.get_origin(tp) in (Union, types.UnionType) and type(None) in typing.get_args(tp):
        tp = _unwrap(next(a for a in typing.get_args(tp) if a is not type(None)))
    return tp
