"""The one YAML reader every navlab file goes through: scenarios, map YAML, world descriptions,
ROS 2 parameter files and YAML-valued parameters (a costmap ``footprint`` string).

Mappings and sequences come back as :class:`YamlMap` / :class:`YamlList`, which remember their
source lines, so every loader can name ``file:line:field`` in its errors. Floats are read as
yaml-cpp and rcl read them: ``1e-3`` and ``1.0e300`` are doubles (PyYAML alone reads both as
strings, since YAML 1.1 wants a dot and a signed exponent).

Hostile files are refused with ``file:line`` before anything is expanded:

* a file larger than :data:`MAX_YAML_BYTES`;
* bytes that are not UTF-8 text, or characters YAML does not allow (a binary file);
* nesting deeper than :data:`MAX_DEPTH` levels, written out or reached through aliases;
* aliases that would add more than :data:`MAX_ALIAS_NODES` nodes in all (a "billion laughs"
  bomb is a few hundred bytes), and an alias inside the node it names (a recursive structure).

These are checked while the document is composed: PyYAML's composer shares one node per
anchor, so sizes are counted on that shared graph and nothing is copied until the limits hold.

A duplicate key is not an error, as in rcl and PyYAML, where the last one wins; it is
a warning naming both lines, appended to the caller's ``warnings`` list (or, when the caller
passes none, issued as a :class:`YamlWarning` through Python's :mod:`warnings`).
"""

from __future__ import annotations

import re
import warnings as py_warnings
from pathlib import Path
from typing import Any

import yaml

MAX_YAML_BYTES = 1 << 20  # 1 MiB: Nav2's parameter file is 5 KB, the lab world 4 KB
MAX_ALIAS_NODES = 100_000  # nodes that aliases may add to a document, all aliases together
MAX_DEPTH = 64  # nesting levels (Nav2 parameter files nest about 6)

_MERGE_TAG = "tag:yaml.org,2002:merge"


class YamlFileError(ValueError):
    """A YAML file that cannot be read or parsed; the message names the file and line."""


class YamlWarning(UserWarning):
    """Something in a YAML file that loads but is probably a mistake (a duplicate key)."""


class YamlMap(dict):
    """A YAML mapping as a dict, plus ``line`` (1-based) and ``key_lines[key]``."""

    def __init__(self, *args: Any, line: int = 0) -> None:
        super().__init__(*args)
        self.line = line
        self.key_lines: dict[Any, int] = {}

    def line_of(self, key: Any) -> int:
        """The line of ``key`` if present, else the line of the mapping itself."""
        return self.key_lines.get(key, self.line)


class YamlList(list):
    """A YAML sequence as a list, plus ``line`` (1-based) and ``item_lines[i]``."""

    def __init__(self, *args: Any, line: int = 0) -> None:
        super().__init__(*args)
        self.line = line
        self.item_lines: list[int] = []

    def line_of(self, index: int) -> int:
        """The line of item ``index`` if present, else the line of the sequence itself."""
        return self.item_lines[index] if 0 <= index < len(self.item_lines) else self.line


def _line(node_or_event: Any) -> int:
    return node_or_event.start_mark.line + 1


try:  # libyaml's parser gives the events five times faster; the composer stays ours
    from yaml._yaml import CParser as _EventSource
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    class _EventSource(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):
        """PyYAML's own (pure Python) parser, where libyaml is not available."""

        def __init__(self, text: str) -> None:
            yaml.reader.Reader.__init__(self, text)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)


class _Loader(yaml.composer.Composer, _EventSource, yaml.constructor.SafeConstructor,
              yaml.resolver.Resolver):
    """A safe loader with rcl's exponent floats and a composer that enforces the limits.

    Each composed node gets ``_size`` (nodes once every alias below it is expanded) and
    ``_depth``; an alias costs its target's ``_size``. An anchor's node has no ``_size`` until
    it is complete, so an alias without one sits inside the node it names."""

    def __init__(self, text: str, where: str) -> None:
        _EventSource.__init__(self, text)
        yaml.composer.Composer.__init__(self)
        yaml.constructor.SafeConstructor.__init__(self)
        yaml.resolver.Resolver.__init__(self)
        self.where = where
        self.depth = 0
        self.alias_nodes = 0
        self.mappings: list[yaml.MappingNode] = []

    def _fail(self, mark_of: Any, message: str) -> YamlFileError:
        return YamlFileError(f"{self.where}:{_line(mark_of)}: {message}")

    def compose_node(self, parent: Any, index: Any) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            return self._compose_alias(self.peek_event())
        event = self.peek_event()
        if self.depth >= MAX_DEPTH:
            raise self._fail(event, f"YAML nesting deeper than {MAX_DEPTH} levels; nesting is "
                                    f"limited to {MAX_DEPTH}")
        self.depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self.depth -= 1
        if isinstance(node, yaml.ScalarNode):
            node._size = node._depth = 1
            return node
        children = _children(node)
        node._size = 1 + sum(child._size for child in children)
        node._depth = 1 + max((child._depth for child in children), default=0)
        if isinstance(node, yaml.MappingNode):
            self.mappings.append(node)
        return node

    def _compose_alias(self, event: yaml.AliasEvent) -> yaml.Node:
        name = event.anchor
        target = self.anchors.get(name)
        if target is None:
            raise self._fail(event, f"YAML alias '*{name}' names no anchor '&{name}' before it")
        if not hasattr(target, "_size"):
            raise self._fail(event, f"YAML alias '*{name}' sits inside the node it names (a "
                                    f"recursive structure); expected a tree")
        self.get_event()
        self.alias_nodes += target._size
        if target._size > MAX_ALIAS_NODES or self.alias_nodes > MAX_ALIAS_NODES:
            what = f"expands to {target._size} nodes"
            if target._size <= MAX_ALIAS_NODES:
                what += f", {self.alias_nodes} with the aliases before it"
            raise self._fail(event, f"YAML alias '*{name}' {what}; aliases may add at most "
                                    f"{MAX_ALIAS_NODES} nodes to a document")
        if self.depth + target._depth > MAX_DEPTH:
            raise self._fail(event, f"YAML alias '*{name}' nests the document "
                                    f"{self.depth + target._depth} levels deep; nesting is "
                                    f"limited to {MAX_DEPTH}")
        return target


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _scalar_key(key_node: yaml.Node, loader: _Loader) -> Any:
    if not isinstance(key_node, yaml.ScalarNode):
        raise YamlFileError(f"{loader.where}:{_line(key_node)}: a mapping key must be a scalar")
    return _scalar(key_node, loader)


def _scalar(node: yaml.ScalarNode, loader: _Loader) -> Any:
    try:
        return loader.construct_object(node, deep=True)
    except yaml.MarkedYAMLError as exc:
        raise YamlFileError(f"{loader.where}:{_line(node)}: cannot read value "
                            f"{_excerpt(node.value)}: {_marked(exc)}") from None
    except (ValueError, TypeError, IndexError, OverflowError) as exc:
        # PyYAML's constructors raise these for explicitly tagged values they cannot read
        # ("!!int a", "!!float ''")
        raise YamlFileError(f"{loader.where}:{_line(node)}: cannot read value "
                            f"{_excerpt(node.value)} as {node.tag}: {exc}") from None


def _marked(exc: yaml.MarkedYAMLError) -> str:
    """PyYAML's context and problem without its own file positions (ours are ``file:line``)."""
    context = exc.context or ""
    if context and exc.context_mark is not None and exc.problem_mark is not None \
            and exc.context_mark.line != exc.problem_mark.line:
        context += f" (line {exc.context_mark.line + 1})"
    return "; ".join(p for p in (context, exc.problem) if p) or str(exc)


def _excerpt(text: str, limit: int = 60) -> str:
    """``repr`` of ``text``, cut to about ``limit`` characters (error messages stay short)."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} characters)"


def _check_duplicates(loader: _Loader, report: list[str]) -> None:
    """Warn about keys written twice in one mapping (merged ``<<`` keys may be overridden), then
    resolve the merge keys. Each mapping node is visited once, however often it is aliased."""
    for node in loader.mappings:
        first: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE_TAG:
                continue
            key = _scalar_key(key_node, loader)
            try:
                seen = first.get(key)
            except TypeError:  # an unhashable key (a !!set, ...) is refused when constructed
                continue
            if seen is not None:
                report.append(f"{loader.where}:{_line(key_node)}: duplicate key {key!r} (first at "
                              f"line {seen}); the last one wins, as in rcl and PyYAML")
            else:
                first[key] = _line(key_node)
    for node in loader.mappings:
        loader.flatten_mapping(node)


def _to_python(node: yaml.Node, loader: _Loader) -> Any:
    if isinstance(node, yaml.ScalarNode):
        return _scalar(node, loader)
    if isinstance(node, yaml.SequenceNode):
        out = YamlList((_to_python(item, loader) for item in node.value), line=_line(node))
        out.item_lines = [_line(item) for item in node.value]
        return out
    if isinstance(node, yaml.MappingNode):
        mapping = YamlMap(line=_line(node))
        for key_node, value_node in node.value:
            key = _scalar_key(key_node, loader)
            try:
                mapping[key] = _to_python(value_node, loader)
            except TypeError:
                raise YamlFileError(f"{loader.where}:{_line(key_node)}: a mapping key must be "
                                    f"hashable, got {key!r}") from None
            mapping.key_lines[key] = _line(key_node)
        return mapping
    raise YamlFileError(f"{loader.where}:{_line(node)}: unsupported YAML node")


def parse_yaml(text: str, where: str, warnings: list[str] | None = None) -> Any:
    """Parse one YAML document from ``text``, with the limits above; ``where`` names the source
    in errors and warnings (a file name, or ``file: parameter``). ``None`` for an empty text."""
    if len(text) > MAX_YAML_BYTES:
        raise YamlFileError(f"{where}: {len(text)} characters of YAML; at most {MAX_YAML_BYTES} "
                            f"are read")
    report: list[str] = []
    loader = _Loader(text, where)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_duplicates(loader, report)
        return _to_python(node, loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        raise YamlFileError(f"{where}{line}: not valid YAML: {_marked(exc)}") from None
    except yaml.reader.ReaderError as exc:  # libyaml counts the offset in UTF-8 bytes
        line = text.encode("utf-8", "replace").count(b"\n", 0, exc.position) + 1
        char = exc.character if isinstance(exc.character, int) else ord(exc.character[:1] or "?")
        raise YamlFileError(f"{where}:{line}: not YAML text: character U+{char:04X} is not "
                            f"allowed ({exc.reason}; a binary file?)") from None
    except yaml.YAMLError as exc:
        raise YamlFileError(f"{where}: not valid YAML: {exc}") from None
    finally:
        getattr(loader, "dispose", lambda: None)()
        _deliver(report, warnings)


def _deliver(report: list[str], warnings: list[str] | None) -> None:
    if warnings is not None:
        warnings.extend(report)
    else:
        for message in report:
            py_warnings.warn(message, YamlWarning, stacklevel=4)


def read_text_file(path: str | Path, max_bytes: int, what: str = "file") -> str:
    """The UTF-8 text of ``path``, refusing files over ``max_bytes`` (read no further than
    that, so a device or a growing file cannot exhaust memory) and bytes that are not UTF-8,
    with the file name and line."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = f.read(max_bytes + 1)
    except FileNotFoundError:
        raise YamlFileError(f"{path}: file not found (cannot read the {what})") from None
    except OSError as exc:
        raise YamlFileError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise YamlFileError(f"{path}: larger than {max_bytes} bytes; a {what} may be at most "
                            f"{max_bytes} bytes ({max_bytes / (1 << 20):g} MiB)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise YamlFileError(f"{path}:{line}: not UTF-8 text: byte 0x{data[exc.start]:02x} at "
                            f"offset {exc.start} (a binary file?); expected a {what} in "
                            f"UTF-8") from None


def load_yaml_with_lines(path: str | Path, warnings: list[str] | None = None,
                         what: str = "YAML file") -> Any:
    """Read one YAML document; mappings and sequences come back as :class:`YamlMap` /
    :class:`YamlList` that remember their source lines. An empty file gives ``None``.

    Raises :class:`YamlFileError` naming the file (and line) when it is missing, too large, not
    text, not YAML, or over the alias and nesting limits. Duplicate keys are reported into
    ``warnings`` (see the module docstring); ``what`` names the kind of file in messages."""
    text = read_text_file(path, MAX_YAML_BYTES, what)
    return parse_yaml(text, str(path), warnings)
