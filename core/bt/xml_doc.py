"""Reading BehaviorTree.CPP XML documents: syntax, ``<root>`` structure, includes, format
version, ``<BehaviorTree>`` definitions and ``<TreeNodesModel>`` subtree models.

Parsed with lxml, which keeps line numbers (``sourceline``); columns are recovered from the
source text. Node-level checks (IDs, ports, children) happen when a tree is built
(core.bt.factory).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from core.bt.errors import BTError, Diagnostic, shorten
from core.bt.limits import MAX_DIAGNOSTICS, MAX_XML_CHARS
from core.bt.ports import PortDirection, PortInfo

# Never fetch or expand external entities: a tree file must not make us read other files.
_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)


def safe_parser() -> etree.XMLParser:
    """The XML parser for every file navlab reads (no entities, no network)."""
    return _PARSER


def _too_big(size: int, what: str) -> str:
    return (f"{what} is {size} characters long; the limit is {MAX_XML_CHARS} "
            f"(core.bt.limits.MAX_XML_CHARS)")


def read_tree_text(path: str | Path, file: str | None = None) -> str:
    """The text of a tree file, refused with a BTError naming ``file`` (default: the path)
    when it cannot be read, is not UTF-8 or is over :data:`~core.bt.limits.MAX_XML_CHARS`
    (checked on the file's size before reading it)."""
    file = str(path) if file is None else file
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > 4 * MAX_XML_CHARS:  # a UTF-8 character takes at most 4 bytes
            raise BTError(Diagnostic(f"the file is {size} bytes long; the limit is "
                                     f"{MAX_XML_CHARS} characters (core.bt.limits.MAX_XML_CHARS)",
                                     file))
        data = p.read_bytes()
    except OSError as exc:
        raise BTError(Diagnostic(f"cannot read the file: {exc.strerror or exc}", file)) from exc
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise BTError(Diagnostic(f"the file is not UTF-8 text ({exc.reason} at byte "
                                 f"{exc.start})", file, line)) from None
    if len(text) > MAX_XML_CHARS:
        raise BTError(Diagnostic(_too_big(len(text), "the file"), file))
    return text


@dataclass
class SourceDoc:
    """One XML document with its text (for columns) and format version (3 or 4)."""

    file: str
    text: str
    root: etree._Element
    version: int = 4
    path: Path | None = None
    _line_starts: list[int] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        starts = [0]
        for m in re.finditer("\n", self.text):
            starts.append(m.end())
        self._line_starts = starts

    def _offset_to_line_col(self, off: int) -> tuple[int, int]:
        lo, hi = 0, len(self._line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if self._line_starts[mid] <= off:
                lo = mid
            else:
                hi = mid - 1
        return lo + 1, off - self._line_starts[lo] + 1

    def _element_offset(self, el: etree._Element) -> int | None:
        line = el.sourceline or 0
        if line <= 0 or line > len(self._line_starts):
            return None
        tag = el.tag
        # which occurrence of <tag on that line is this element?
        k = 0
        for other in self.root.iter(tag):
            if other is el or other == el:
                break
            if other.sourceline == line:
                k += 1
        start = self._line_starts[line - 1]
        end = self._line_starts[line] if line < len(self._line_starts) else len(self.text)
        pattern = re.compile(r"<\s*" + re.escape(tag) + r"(?=[\s/>])")
        matches = list(pattern.finditer(self.text, start, end))
        if not matches:
            return start
        return matches[min(k, len(matches) - 1)].start()

    def locate(self, el: etree._Element, attr: str | None = None,
               value_offset: int | None = None) -> tuple[int, int]:
        """(line, column) of an element's ``<``, of one of its attributes, or of character
        ``value_offset`` inside that attribute's value."""
        off = self._element_offset(el)
        if off is None:
            return (el.sourceline or 0, 0)
        if attr is not None:
            close = self.text.find(">", off)
            close = len(self.text) if close < 0 else close
            m = re.compile(r"(?<![\w:.-])" + re.escape(attr) + r"\s*=\s*(['\"])").search(
                self.text, off, close + 1)
            if m is not None:
                off = m.end() if value_offset is not None else m.start()
                if value_offset is not None:
                    off += value_offset
        return self._offset_to_line_col(off)

    def diag(self, message: str, el: etree._Element | None = None, attr: str | None = None,
             node: str = "", value_offset: int | None = None) -> Diagnostic:
        """A Diagnostic at ``el`` (its attribute ``attr``, or a character of its value)."""
        line, col = self.locate(el, attr, value_offset) if el is not None else (0, 0)
        return Diagnostic(message, self.file, line, col, node)


@dataclass
class TreeDef:
    """A ``<BehaviorTree ID=...>`` element and the document it came from."""

    id: str
    element: etree._Element
    doc: SourceDoc

    @property
    def root_element(self) -> etree._Element:
        return next(c for c in self.element if isinstance(c.tag, str))


@dataclass
class SubtreeModel:
    """Ports declared for a subtree in ``<TreeNodesModel><SubTree ID=...>``."""

    id: str
    ports: dict[str, PortInfo]
    doc: SourceDoc
    element: etree._Element


@dataclass
class DocumentSet:
    """Everything read from one text or file, with its includes. ``diagnostics`` holds the
    first :data:`~core.bt.limits.MAX_DIAGNOSTICS` problems, ``more`` counts the others."""

    docs: list[SourceDoc] = field(default_factory=list)
    trees: dict[str, TreeDef] = field(default_factory=dict)
    models: dict[str, SubtreeModel] = field(default_factory=dict)
    main_tree_to_execute: str | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    more: int = 0

    @property
    def full(self) -> bool:
        """Whether further problems are only counted (their location is not worked out)."""
        return len(self.diagnostics) >= MAX_DIAGNOSTICS

    def report(self, doc: SourceDoc | None, message: str, el=None, attr: str | None = None,
               node: str = "", file: str = "<string>", line: int = 0, column: int = 0) -> None:
        """Record a problem (at ``el`` of ``doc``, or at file/line/column without a doc)."""
        if self.full:
            self.more += 1
        elif doc is not None:
            self.diagnostics.append(doc.diag(message, el, attr, node))
        else:
            self.diagnostics.append(Diagnostic(message, file, line, column, node))

    def error(self) -> BTError:
        return BTError(self.diagnostics, more=self.more)


_PORT_TAGS = {"input_port": PortDirection.INPUT, "output_port": PortDirection.OUTPUT,
              "inout_port": PortDirection.INOUT}
_ROOT_CHILDREN = {"include", "BehaviorTree", "TreeNodesModel"}


def _within(path: Path, roots: list[Path]) -> bool:
    for r in roots:
        try:
            path.relative_to(r)
            return True
        except ValueError:
            continue
    return False


class DocumentReader:
    """Reads a document and its includes into a :class:`DocumentSet`.

    Includes are resolved relative to the including file (or ``base_dir`` for text) and
    must stay inside ``base_dir`` or one of ``search_paths``. A text over
    :data:`~core.bt.limits.MAX_XML_CHARS` characters is refused unread.
    """

    def __init__(self, base_dir: str | Path | None = None,
                 search_paths: list[str | Path] = ()):
        self.roots = [Path(p).resolve() for p in ([base_dir] if base_dir else [])]
        self.roots += [Path(p).resolve() for p in search_paths]
        self.out = DocumentSet()
        self._seen: set[Path] = set()
        self._tree_counter = 0

    def _parse(self, text: str, file: str) -> etree._Element | None:
        if len(text) > MAX_XML_CHARS:
            self.out.report(None, _too_big(len(text), "the tree XML"), file=file)
            return None
        try:
            data = text.encode("utf-8")
        except UnicodeEncodeError as exc:  # a lone surrogate, e.g. from a browser's JSON
            line = text.count("\n", 0, exc.start) + 1
            col = exc.start - (text.rfind("\n", 0, exc.start) + 1) + 1
            self.out.report(None, f"the text holds a character that is not valid Unicode "
                                  f"({exc.reason})", file=file, line=line, column=col)
            return None
        try:
            return etree.fromstring(data, _PARSER)
        except etree.XMLSyntaxError as exc:
            line, col = exc.position if exc.position else (exc.lineno or 0, exc.offset or 0)
            msg = exc.msg or str(exc)
            msg = re.sub(r", line \d+, column \d+$", "", msg)
            self.out.report(None, f"XML syntax error: {msg}", file=file, line=line, column=col)
            return None

    def read_text(self, text: str, file: str = "<string>", path: Path | None = None) -> None:
        """Read one document (and its includes)."""
        root = self._parse(text, file)
        if root is None:
            return
        doc = SourceDoc(file, text, root, 4, path)
        if root.tag != "root":
            self.out.report(doc, f"the XML must have a root element called <root>, found "
                                 f"<{shorten(str(root.tag))}>", root)
            return
        fmt = root.get("BTCPP_format")
        if fmt is None:
            doc.version = 3  # Nav2 Humble files carry no BTCPP_format
        elif fmt.strip() in ("3", "4"):
            doc.version = int(fmt.strip())
        else:
            self.out.report(doc, f"BTCPP_format must be \"3\" or \"4\", not "
                                 f"\"{shorten(fmt)}\"", root, "BTCPP_format")
        self.out.docs.append(doc)
        if self.out.main_tree_to_execute is None and len(self.out.docs) == 1:
            self.out.main_tree_to_execute = root.get("main_tree_to_execute")
        self._read_root(doc)

    def read_file(self, path: str | Path) -> None:
        """Read a file (and its includes); its directory becomes the include root if none."""
        p = Path(path).resolve()
        if not self.roots:
            self.roots = [p.parent]
        self._seen.add(p)
        try:
            text = read_tree_text(p, str(path))
        except BTError as exc:
            self.out.diagnostics.extend(exc.diagnostics)
            return
        self.read_text(text, str(path), p)

    def _read_root(self, doc: SourceDoc) -> None:
        elements = [c for c in doc.root if isinstance(c.tag, str)]
        n_models = 0
        for el in elements:
            if el.tag == "include":
                self._include(doc, el)
            elif el.tag == "BehaviorTree":
                self._tree(doc, el, len(elements))
            elif el.tag == "TreeNodesModel":
                n_models += 1
                if n_models > 1:
                    self.out.report(doc, "only one <TreeNodesModel> is allowed per file", el)
                self._models(doc, el)
            else:
                self.out.report(doc, f"unexpected element <{shorten(el.tag)}> under <root>; "
                                     f"expected <BehaviorTree>, <include> or <TreeNodesModel>",
                                el)

    def _tree(self, doc: SourceDoc, el, n_root_children: int) -> None:
        tree_id = el.get("ID")
        if tree_id is None:
            if n_root_children != 1:
                self.out.report(doc, "<BehaviorTree> needs an ID attribute when the file has "
                                     "more than one element under <root>", el)
                return
            tree_id = f"BehaviorTree_{self._tree_counter}"
            self._tree_counter += 1
        kids = [c for c in el if isinstance(c.tag, str)]
        if len(kids) != 1:
            self.out.report(doc, f"<BehaviorTree ID=\"{shorten(tree_id)}\"> must have exactly "
                                 f"1 child element, found {len(kids)}", el, node=tree_id)
            return
        prev = self.out.trees.get(tree_id)
        if prev is not None:
            self.out.report(doc, f"duplicate BehaviorTree ID \"{shorten(tree_id)}\" (first "
                                 f"defined in {prev.doc.file} line {prev.element.sourceline})",
                            el, "ID", tree_id)
            return
        self.out.trees[tree_id] = TreeDef(tree_id, el, doc)

    def _models(self, doc: SourceDoc, el) -> None:
        for m in el:
            if not isinstance(m.tag, str) or m.tag != "SubTree":
                continue  # other entries are metadata for editors (as in BT.CPP)
            ports = {}
            for p in m:
                if isinstance(p.tag, str) and p.tag in _PORT_TAGS and p.get("name"):
                    ports[p.get("name")] = PortInfo(p.get("name"), _PORT_TAGS[p.tag], None,
                                                    p.get("default"), (p.text or "").strip())
            self.out.models[m.get("ID", "")] = SubtreeModel(m.get("ID", ""), ports, doc, m)

    def _include(self, doc: SourceDoc, el) -> None:
        if el.get("ros_pkg") is not None:
            self.out.report(doc, "<include ros_pkg=...> is not supported: give a path relative "
                                 "to the file", el, "ros_pkg")
            return
        rel = el.get("path")
        if not rel:
            self.out.report(doc, "<include> needs a path attribute", el)
            return
        base = doc.path.parent if doc.path is not None else (self.roots[0] if self.roots
                                                              else None)
        shown = shorten(rel)
        if base is None:
            self.out.report(doc, f"cannot resolve include \"{shown}\": the XML was given as "
                                 f"text without a base directory", el, "path")
            return
        try:
            target = (base / rel).resolve()
        except (OSError, ValueError) as exc:  # a NUL byte, a loop of links
            self.out.report(doc, f"bad include path \"{shown}\": {exc}", el, "path")
            return
        if not _within(target, self.roots):
            self.out.report(doc, f"include \"{shown}\" points outside the allowed directories "
                                 f"({', '.join(str(r) for r in self.roots)})", el, "path")
            return
        if target in self._seen:
            return
        if not target.is_file():
            self.out.report(doc, f"included file \"{shown}\" not found ({target})", el, "path")
            return
        self._seen.add(target)
        try:
            text = read_tree_text(target)
        except BTError as exc:
            self.out.report(doc, f"cannot include \"{shown}\": {exc.first.message}", el, "path")
            return
        self.read_text(text, str(target), target)
