"""BehaviorTreeFactory: node registry, tree loading and tree building (BT.CPP
``BehaviorTreeFactory`` / ``XMLParser`` in snake_case).

Building validates the whole tree first and collects every problem (unknown node with the
closest names, unknown/missing port, bad literal, child count, unknown or recursive subtree,
script syntax) into one :class:`BTError`; a tree is returned only when there is none.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from core.bt import actions, controls, decorators
from core.bt.blackboard import Blackboard
from core.bt.errors import BTError, Diagnostic, shorten, window
from core.bt.expansion import SUBTREE_TAGS, TreeShapes, big_number
from core.bt.limits import MAX_DIAGNOSTICS, MAX_TREE_DEPTH, MAX_TREE_NODES
from core.bt.node import (ConditionNode, ControlNode, DecoratorNode, NodeConfig,
                          SimpleActionNode, SimpleConditionNode, TreeContext, TreeNode)
from core.bt.ports import (PortDirection, PortInfo, blackboard_key, convert, literal_value,
                           parse_bool, port_name_problem)
from core.bt.status import NodeType
from core.bt.tree import ManualClock, SubtreeInfo, Tree
from core.bt.xml_doc import DocumentReader, DocumentSet, SourceDoc, SubtreeModel

PRE_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while")
POST_CONDITIONS = ("_onSuccess", "_onFailure", "_post", "_onHalted")
_EXPLICIT = {"Action": NodeType.ACTION, "Condition": NodeType.CONDITION,
             "Control": NodeType.CONTROL, "Decorator": NodeType.DECORATOR}
_ASYNC_TAGS = {"ThreadedAction", "StatefulActionNode", "CoroActionNode", "AsyncSequence"}
_HINTS = {
    "SequenceStar": "SequenceStar is the v3 name of SequenceWithMemory (v4 files, with "
                    "BTCPP_format=\"4\", must use SequenceWithMemory)",
    "RetryUntilSuccesful": "did you mean RetryUntilSuccessful?",
    "SubTreePlus": "in v4 SubTreePlus became SubTree",
}


@dataclass
class NodeManifest:
    """A registered node type."""

    registration_id: str
    kind: NodeType
    ports: dict[str, PortInfo]
    builder: Callable[[str, NodeConfig], TreeNode]
    ports_v3: dict[str, PortInfo] | None = None
    description: str = ""
    min_children: int | None = None
    exact_children: int | None = None
    only_version: int | None = None
    builtin: bool = False

    def ports_for(self, version: int) -> dict[str, PortInfo]:
        return self.ports_v3 if version < 4 and self.ports_v3 is not None else self.ports


def _script_excerpt(code: str, column: int | None) -> str:
    """A script quoted in an error: whole when short, else a window around ``column``."""
    if column is None:
        return shorten(code)
    piece, _ = window(code, column, 60)
    return piece


def _kind_of(cls: type) -> NodeType:
    if issubclass(cls, decorators.SubTreeNode):
        return NodeType.SUBTREE
    if issubclass(cls, ConditionNode):
        return NodeType.CONDITION
    if issubclass(cls, ControlNode):
        return NodeType.CONTROL
    if issubclass(cls, DecoratorNode):
        return NodeType.DECORATOR
    if issubclass(cls, TreeNode):
        return getattr(cls, "kind", NodeType.ACTION)
    raise TypeError(f"{cls!r} is not a TreeNode subclass")


def _ports_dict(ports) -> dict[str, PortInfo]:
    out = {}
    for p in ports:
        problem = port_name_problem(p.name)
        if problem:
            raise BTError(Diagnostic(f"invalid port name '{p.name}': {problem}"))
        out[p.name] = p
    return out


class BehaviorTreeFactory:
    """Registry of node types and tree definitions; creates :class:`Tree` objects.

    ``clock`` is a callable returning simulated nanoseconds (default: a :class:`ManualClock`
    at 0, available as ``factory.clock``). A new factory knows BehaviorTree.CPP's built-in
    nodes only; node libraries (Nav2's, a robot's) register theirs on it.
    """

    def __init__(self, clock: Callable[[], int] | None = None):
        self.clock = clock if clock is not None else ManualClock()
        self._manifests: dict[str, NodeManifest] = {}
        self._docs = DocumentSet()
        self.enums: dict[str, int] = {}
        self._register_builtins()
        for m in self._manifests.values():
            m.builtin = True

    # --- registration ---------------------------------------------------------------------
    def _register_builtins(self) -> None:
        c, d, a = controls, decorators, actions
        reg = self.register_node_type
        for node_id, cls in [("Sequence", c.SequenceNode), ("AsyncSequence", c.AsyncSequenceNode),
                             ("SequenceWithMemory", c.SequenceWithMemoryNode),
                             ("ReactiveSequence", c.ReactiveSequence),
                             ("Fallback", c.FallbackNode), ("AsyncFallback", c.AsyncFallbackNode),
                             ("ReactiveFallback", c.ReactiveFallback),
                             ("Parallel", c.ParallelNode), ("IfThenElse", c.IfThenElseNode),
                             ("WhileDoElse", c.WhileDoElseNode),
                             ("Inverter", d.InverterNode), ("ForceSuccess", d.ForceSuccessNode),
                             ("ForceFailure", d.ForceFailureNode), ("Repeat", d.RepeatNode),
                             ("RetryUntilSuccessful", d.RetryNode),
                             ("KeepRunningUntilFailure", d.KeepRunningUntilFailureNode),
                             ("Timeout", d.TimeoutNode), ("Delay", d.DelayNode),
                             ("AlwaysSuccess", a.AlwaysSuccessNode),
                             ("AlwaysFailure", a.AlwaysFailureNode),
                             ("SetBlackboard", a.SetBlackboardNode), ("Sleep", a.SleepNode)]:
            reg(node_id, cls)
        for node_id, cls in [("ParallelAll", c.ParallelAllNode), ("TryCatch", c.TryCatchNode),
                             ("RunOnce", d.RunOnceNode), ("Precondition", d.PreconditionNode),
                             ("LoopInt", d.LoopIntNode), ("LoopDouble", d.LoopDoubleNode),
                             ("LoopString", d.LoopStringNode), ("LoopBool", d.LoopBoolNode),
                             ("SkipUnlessUpdated", d.SkipUnlessUpdatedNode),
                             ("WaitValueUpdate", d.WaitValueUpdateNode),
                             ("UnsetBlackboard", a.UnsetBlackboardNode),
                             ("Script", a.ScriptNode), ("ScriptCondition", a.ScriptConditionNode),
                             ("WasEntryUpdated", a.WasEntryUpdatedNode)]:
            reg(node_id, cls)
            self._manifests[node_id].only_version = 4
        for n in range(2, 7):
            reg(f"Switch{n}", c.make_switch(n))
            self._manifests[f"Switch{n}"].exact_children = n + 1
        self._manifests["TryCatch"].min_children = 2
        # v3.8 names
        reg("SequenceStar", c.SequenceWithMemoryNode)
        self._manifests["SequenceStar"].only_version = 3
        for typ in (int, float, str, bool):
            name = {"float": "Double"}.get(typ.__name__, typ.__name__.title())
            reg(f"BlackboardCheck{name}", d.make_blackboard_check(typ))
            self._manifests[f"BlackboardCheck{name}"].only_version = 3

    def register_node_type(self, node_id: str, cls: type, *args: Any,
                           ports: list[PortInfo] | None = None, description: str = "",
                           **kwargs: Any) -> None:
        """Register ``cls`` under ``node_id``; it is built as ``cls(name, config, *args,
        **kwargs)``. Ports come from ``cls.provided_ports()`` unless ``ports`` is given."""
        kind = _kind_of(cls)
        if ports is None:
            ports = cls.provided_ports()
        v3 = getattr(cls, "provided_ports_v3", None)

        def builder(name: str, config: NodeConfig, _cls=cls, _a=args, _k=kwargs) -> TreeNode:
            return _cls(name, config, *_a, **_k)

        self.register_builder(node_id, kind, builder, ports, description=description)
        if v3 is not None:
            self._manifests[node_id].ports_v3 = _ports_dict(v3())

    def register_builder(self, node_id: str, kind: NodeType,
                         builder: Callable[[str, NodeConfig], TreeNode],
                         ports: list[PortInfo] = (), description: str = "") -> None:
        """Register a node built by ``builder(name, config)``."""
        if not node_id or not node_id[0].isalpha():
            raise BTError(Diagnostic(f"invalid node ID '{node_id}'"))
        if node_id in self._manifests:
            raise BTError(Diagnostic(f"ID '{node_id}' is already registered", node=node_id))
        self._manifests[node_id] = NodeManifest(node_id, kind, _ports_dict(ports), builder,
                                                description=description)

    def register_simple_action(self, node_id: str, fn: Callable[[TreeNode], Any],
                               ports: list[PortInfo] = ()) -> None:
        """Register ``fn(node) -> NodeStatus`` as a synchronous action."""
        self.register_builder(node_id, NodeType.ACTION,
                              lambda name, cfg: SimpleActionNode(name, cfg, fn), list(ports))

    def register_simple_condition(self, node_id: str, fn: Callable[[TreeNode], Any],
                                  ports: list[PortInfo] = ()) -> None:
        """Register ``fn(node) -> NodeStatus | bool`` as a condition."""
        self.register_builder(node_id, NodeType.CONDITION,
                              lambda name, cfg: SimpleConditionNode(name, cfg, fn), list(ports))

    def unregister_builder(self, node_id: str) -> None:
        self._manifests.pop(node_id, None)

    def is_registered(self, node_id: str) -> bool:
        return node_id in self._manifests

    def manifest(self, node_id: str) -> NodeManifest:
        return self._manifests[node_id]

    @property
    def manifests(self) -> dict[str, NodeManifest]:
        return dict(self._manifests)

    def register_scripting_enum(self, name: str, value: int) -> None:
        self.enums[name] = int(value)

    def register_scripting_enums(self, enum_cls) -> None:
        """Register every member of an ``enum.Enum`` class by name."""
        for m in enum_cls:
            self.enums[m.name] = int(m.value)

    # --- tree definitions -----------------------------------------------------------------
    def _read(self, text: str | None, file: str | Path | None, base_dir, search_paths
              ) -> DocumentSet:
        reader = DocumentReader(base_dir, search_paths)
        if text is not None:
            reader.read_text(text, str(file) if file else "<string>")
        else:
            reader.read_file(file)
        docs = reader.out
        for tid, td in docs.trees.items():
            if tid in self._manifests:
                docs.report(td.doc, f"BehaviorTree ID \"{tid}\" is the name of a registered "
                                    f"node; pick another ID", td.element, "ID", tid)
        if docs.diagnostics:
            raise docs.error()
        return docs

    def _merge(self, docs: DocumentSet, into: DocumentSet) -> None:
        clash = DocumentSet()
        for tid, td in docs.trees.items():
            if tid in into.trees:
                prev = into.trees[tid]
                clash.report(td.doc, f"duplicate BehaviorTree ID \"{shorten(tid)}\" (already "
                                     f"registered from {prev.doc.file} line "
                                     f"{prev.element.sourceline})", td.element, "ID", tid)
        if clash.diagnostics:
            raise clash.error()
        into.trees.update(docs.trees)
        into.models.update(docs.models)
        into.docs.extend(docs.docs)
        if into.main_tree_to_execute is None:
            into.main_tree_to_execute = docs.main_tree_to_execute

    def register_behavior_tree_from_text(self, xml: str, file_name: str = "<string>",
                                         base_dir: str | Path | None = None,
                                         search_paths: list[str | Path] = ()) -> None:
        """Load the trees of an XML text (``include`` paths resolve within ``base_dir``)."""
        self._merge(self._read(xml, file_name, base_dir, search_paths), self._docs)

    def register_behavior_tree_from_file(self, path: str | Path,
                                         search_paths: list[str | Path] = ()) -> None:
        """Load the trees of a file; includes resolve within its directory and
        ``search_paths``."""
        self._merge(self._read(None, path, None, search_paths), self._docs)

    def registered_behavior_trees(self) -> list[str]:
        return list(self._docs.trees)

    def clear_registered_behavior_trees(self) -> None:
        self._docs = DocumentSet()

    # --- tree creation --------------------------------------------------------------------
    def create_tree(self, tree_id: str | None = None, blackboard: Blackboard | None = None
                    ) -> Tree:
        """Build the tree ``tree_id`` (default: ``main_tree_to_execute`` of the first loaded
        file, else the only tree)."""
        return self._create(self._docs, tree_id, blackboard)

    def create_tree_from_text(self, xml: str, blackboard: Blackboard | None = None,
                              file_name: str = "<string>", base_dir: str | Path | None = None,
                              tree_id: str | None = None) -> Tree:
        """Build the main tree of ``xml``. The trees of ``xml`` are used for this build only
        (they override registered trees with the same ID and are not kept)."""
        docs = self._read(xml, file_name, base_dir, ())
        return self._create(self._overlay(docs), tree_id or self._main_of(docs), blackboard,
                            validate_all=docs)

    def create_tree_from_file(self, path: str | Path, blackboard: Blackboard | None = None,
                              search_paths: list[str | Path] = (), tree_id: str | None = None
                              ) -> Tree:
        docs = self._read(None, path, None, search_paths)
        return self._create(self._overlay(docs), tree_id or self._main_of(docs), blackboard,
                            validate_all=docs)

    def validate_text(self, xml: str, file_name: str = "<string>",
                      base_dir: str | Path | None = None) -> list[Diagnostic]:
        """Every problem of ``xml`` (empty list if it would build)."""
        try:
            self.create_tree_from_text(xml, file_name=file_name, base_dir=base_dir)
        except BTError as exc:
            return exc.diagnostics
        return []

    def _overlay(self, docs: DocumentSet) -> DocumentSet:
        merged = DocumentSet(list(self._docs.docs) + docs.docs, dict(self._docs.trees),
                             dict(self._docs.models), docs.main_tree_to_execute)
        merged.trees.update(docs.trees)
        merged.models.update(docs.models)
        return merged

    @staticmethod
    def _main_of(docs: DocumentSet) -> str | None:
        if docs.main_tree_to_execute:
            return docs.main_tree_to_execute
        if len(docs.trees) == 1:
            return next(iter(docs.trees))
        return None

    def _create(self, docs: DocumentSet, tree_id: str | None, blackboard: Blackboard | None,
                validate_all: DocumentSet | None = None) -> Tree:
        first = docs.docs[0] if docs.docs else None
        if tree_id is None:
            tree_id = docs.main_tree_to_execute
        if tree_id is None:
            if len(docs.trees) == 1:
                tree_id = next(iter(docs.trees))
            elif not docs.trees:
                raise BTError(Diagnostic("no <BehaviorTree> was loaded",
                                         first.file if first else "<string>"))
            else:
                el = first.root if first else None
                raise BTError(first.diag(
                    f"[main_tree_to_execute] was not specified correctly: the file defines "
                    f"{len(docs.trees)} trees ({', '.join(docs.trees)}); set "
                    f"main_tree_to_execute on <root> or pass the tree ID", el)
                    if first else Diagnostic("ambiguous main tree"))
        if tree_id not in docs.trees:
            close = difflib.get_close_matches(tree_id, list(docs.trees), 3, 0.5)
            hint = f"; did you mean {', '.join(close)}?" if close else \
                f"; known trees: {', '.join(docs.trees) or 'none'}"
            root_el = first.root if first else None
            d = first.diag(f"main tree \"{tree_id}\" not found{hint}", root_el,
                           "main_tree_to_execute" if root_el is not None and
                           root_el.get("main_tree_to_execute") else None) if first else \
                Diagnostic(f"tree \"{tree_id}\" not found{hint}")
            raise BTError(d)
        shapes = TreeShapes(docs)
        unused = []  # trees of the text that the main tree does not use: built to be checked
        if validate_all is not None:
            used = shapes.reachable(tree_id)
            unused = [tid for tid in validate_all.trees if tid not in used]
        _check_sizes(docs, shapes, tree_id, unused)
        builder = _TreeBuilder(self, docs)
        tree = builder.build(tree_id, blackboard)
        for tid in unused:
            if tid not in builder.built_ids:
                _TreeBuilder(self, docs).check_only(tid)
        return tree


def _check_sizes(docs: DocumentSet, shapes: TreeShapes, main: str, unused: list[str]) -> None:
    """Refuse, before building anything, a tree whose SubTree expansion is too big or too
    deep, and a text whose trees together (the unused ones are built to be checked) would
    make more than MAX_TREE_NODES nodes."""
    total = 0
    for tid in [main, *unused]:
        td = docs.trees[tid]
        nodes, depth = shapes.shape(tid)
        if nodes > MAX_TREE_NODES:
            raise BTError(td.doc.diag(
                f"tree would have {big_number(nodes)} nodes after SubTree expansion; the limit "
                f"is {MAX_TREE_NODES} (core.bt.limits.MAX_TREE_NODES)", td.element, node=tid))
        if depth > MAX_TREE_DEPTH:
            raise BTError(td.doc.diag(
                f"tree would be {big_number(depth)} nodes deep after SubTree expansion; the "
                f"limit is {MAX_TREE_DEPTH} (core.bt.limits.MAX_TREE_DEPTH)", td.element,
                node=tid))
        total += nodes
    if total > MAX_TREE_NODES:
        td = docs.trees[main]
        raise BTError(td.doc.diag(
            f"the trees of this text would have {big_number(total)} nodes after SubTree "
            f"expansion ({shapes.shape(main)[0]} in the main tree, the rest in {len(unused)} "
            f"trees it does not use, which are built to be checked); the limit is "
            f"{MAX_TREE_NODES} (core.bt.limits.MAX_TREE_NODES)", td.element, node=main))


@dataclass
class _Frame:
    doc: SourceDoc
    bb: Blackboard
    prefix: str
    stack: tuple[str, ...]
    subtree: SubtreeInfo | None = None


class _TreeBuilder:
    """Builds one tree, collecting diagnostics; raises BTError at the end if any."""

    def __init__(self, factory: BehaviorTreeFactory, docs: DocumentSet):
        self.f = factory
        self.docs = docs
        self.diags: list[Diagnostic] = []
        self.n_problems = 0  # all problems found; only the first MAX_DIAGNOSTICS are described
        self.nodes: list[TreeNode] = []
        self.subtrees: list[SubtreeInfo] = []
        self.uid = 0
        self.paths: set[str] = set()
        self.built_ids: set[str] = set()
        self.ctx: TreeContext | None = None

    def build(self, tree_id: str, blackboard: Blackboard | None) -> Tree:
        td = self.docs.trees[tree_id]
        bb = blackboard if blackboard is not None else Blackboard(name=tree_id)
        if bb.clock is None:
            bb.clock = self.f.clock
        self.ctx = TreeContext(self.f.clock, td.doc.version, self.f.enums)
        self.built_ids.add(tree_id)
        main = SubtreeInfo(tree_id, tree_id, "", bb)
        self.subtrees.append(main)
        root = self._node(td.root_element, _Frame(td.doc, bb, "", (tree_id,), main))
        if self.diags or root is None:
            raise BTError(self.diags or [Diagnostic("empty tree", td.doc.file)],
                          more=self.n_problems - len(self.diags))
        return Tree(root, self.nodes, self.subtrees, bb, self.ctx, tree_id, self.docs.docs)

    def check_only(self, tree_id: str) -> None:
        self.build(tree_id, None)

    # --- helpers --------------------------------------------------------------------------
    @property
    def _full(self) -> bool:
        """Whether further problems are only counted (not located nor described)."""
        return len(self.diags) >= MAX_DIAGNOSTICS

    def _diag(self, fr: _Frame, msg: str, el, attr: str | None = None, node: str = "",
              value_offset: int | None = None) -> None:
        self.n_problems += 1
        if not self._full:
            self.diags.append(fr.doc.diag(msg, el, attr, node, value_offset))

    def _count_only(self) -> bool:
        """Count a problem without describing it when the list is full (skips the costly
        hints: close matches, locations)."""
        if self._full:
            self.n_problems += 1
            return True
        return False

    def _script(self, fr: _Frame, el, attr: str, node: str):
        from core.bt.node import compile_script
        try:
            return compile_script(el.get(attr))
        except ImportError:
            self._diag(fr, "scripts need core.bt.script, which is not available", el, attr,
                       node)
        except Exception as exc:
            col = getattr(exc, "column", None)
            msg = getattr(exc, "message", None) or str(exc)
            col = col if isinstance(col, int) and col > 0 else None
            self._diag(fr, f"script error in {attr}=\"{_script_excerpt(el.get(attr), col)}\": "
                           f"{shorten(msg, 300)}", el, attr, node,
                       value_offset=col - 1 if col else None)
        return None

    def _path(self, fr: _Frame, name: str, node_id: str, uid: int) -> str:
        return fr.prefix + (f"{name}::{uid}" if name == node_id else name)

    # --- nodes ----------------------------------------------------------------------------
    def _node(self, el, fr: _Frame) -> TreeNode | None:
        tag = el.tag
        if tag in SUBTREE_TAGS:
            return self._subtree(el, fr)
        explicit = _EXPLICIT.get(tag)
        if explicit is not None:
            node_id = el.get("ID")
            if not node_id:
                self._diag(fr, f"<{tag}> needs an ID attribute", el)
                return None
        else:
            node_id = tag
            if el.get("ID") is not None:
                self._diag(fr, f"attribute ID is not allowed on <{tag}>; write "
                               f"<Action ID=\"...\"> or the compact <{tag}>", el, "ID", tag)
        name = el.get("name", node_id)
        m = self.f._manifests.get(node_id)
        version = fr.doc.version
        kids = [c for c in el if isinstance(c.tag, str)]
        if m is None or (m.only_version is not None and m.only_version != version):
            self._unknown(fr, el, node_id, name, m, version)
            for k in kids:
                self._node(k, fr)
            return None
        if explicit is not None and explicit is not m.kind:
            self._diag(fr, f"{node_id} is a {m.kind}, not a {explicit}", el, node=name)
        kids_ok = self._check_children(fr, el, m, len(kids), name)
        self.uid += 1
        uid = self.uid
        path = self._path(fr, name, node_id, uid)
        config = self._config(el, fr, m, name, uid, path)
        node = None
        if config is not None:
            try:
                node = m.builder(name, config)
            except Exception as exc:
                self._node_ctor_error(fr, el, name, exc)
        if node is not None:
            node.registration_id = node_id
            self.nodes.append(node)
            fr.subtree.nodes.append(node)
        for k in kids:
            child = self._node(k, fr)
            if child is not None and node is not None and kids_ok:
                node.add_child(child)
        return node

    def _node_ctor_error(self, fr: _Frame, el, name: str, exc: Exception) -> None:
        col = getattr(exc, "column", None)
        attr = "code" if el.get("code") is not None else ("if" if el.get("if") is not None
                                                          else None)
        if col is not None and attr is not None:
            self._diag(fr, f"script error in {attr}=\"{_script_excerpt(el.get(attr), int(col))}\""
                           f": {shorten(str(getattr(exc, 'message', exc)), 300)}", el, attr, name,
                       value_offset=max(int(col) - 1, 0))
        else:
            self._diag(fr, f"cannot create the node: {type(exc).__name__}: "
                           f"{shorten(str(exc), 300)}", el, node=name)

    def _unknown(self, fr, el, node_id, name, m, version) -> None:
        if self._count_only():
            return
        node_id = shorten(node_id)
        if m is not None and m.only_version == 4:
            self._diag(fr, f"{node_id} exists only in BehaviorTree.CPP v4: add "
                           f"BTCPP_format=\"4\" to <root>", el, node=name)
            return
        if node_id in self.docs.trees:
            self._diag(fr, f"\"{node_id}\" is a BehaviorTree, not a node: call it with "
                           f"<SubTree ID=\"{node_id}\"/>", el, node=name)
            return
        known = [k for k, mm in self.f._manifests.items()
                 if mm.only_version is None or mm.only_version == version]
        hint = _HINTS.get(node_id)
        if hint is None:
            close = difflib.get_close_matches(node_id, known, 3, 0.6)
            hint = f"did you mean {', '.join(close)}?" if close else \
                "register it with factory.register_node_type()"
        self._diag(fr, f"unknown node \"{node_id}\": {hint}", el, node=name)

    def _check_children(self, fr, el, m: NodeManifest, n: int, name: str) -> bool:
        before = self.n_problems
        k = m.kind
        if k in (NodeType.ACTION, NodeType.CONDITION) and n:
            self._diag(fr, f"{m.registration_id} is a{'n' if k is NodeType.ACTION else ''} "
                           f"{k} and cannot have children (found {n})", el, node=name)
        elif k is NodeType.DECORATOR and n != 1:
            self._diag(fr, f"{m.registration_id} is a Decorator and must have exactly 1 child "
                           f"(found {n})", el, node=name)
        elif k is NodeType.CONTROL:
            if m.exact_children is not None and n != m.exact_children:
                self._diag(fr, f"{m.registration_id} must have exactly {m.exact_children} "
                               f"children (the cases + a default), found {n}", el, node=name)
            elif n < (m.min_children or 1):
                self._diag(fr, f"{m.registration_id} is a Control node and must have at least "
                               f"{m.min_children or 1} child{'ren' if (m.min_children or 1) > 1 else ''}"
                               f" (found {n})", el, node=name)
        if m.registration_id == "ReactiveSequence":
            asyncs = [c.tag for c in el if isinstance(c.tag, str) and c.tag in _ASYNC_TAGS]
            if len(asyncs) > 1:
                self._diag(fr, "a ReactiveSequence cannot have more than one asynchronous child "
                               f"({', '.join(asyncs)})", el, node=name)
        return self.n_problems == before

    def _config(self, el, fr: _Frame, m: NodeManifest, name: str, uid: int, path: str,
                ports: dict[str, PortInfo] | None = None) -> NodeConfig | None:
        version = fr.doc.version
        ports = ports if ports is not None else m.ports_for(version)
        n_before = self.n_problems
        cfg = NodeConfig(fr.bb, ports=ports, uid=uid, path=path,
                         registration_id=m.registration_id, context=self.ctx, version=version,
                         source_file=fr.doc.file, source_line=el.sourceline or 0, kind=m.kind)
        for attr, value in el.attrib.items():
            if attr in ("ID", "name"):
                continue
            if attr in PRE_CONDITIONS or attr in POST_CONDITIONS:
                if version < 4:
                    self._diag(fr, f"{attr} needs BTCPP_format=\"4\" (pre/post conditions are "
                                   f"v4 only)", el, attr, name)
                    continue
                prog = self._script(fr, el, attr, name)
                target = cfg.pre_conditions if attr in PRE_CONDITIONS else cfg.post_conditions
                if prog is not None:
                    target[attr] = prog
                continue
            if attr.startswith("_"):
                cfg.other_attributes[attr] = value
                continue
            info = ports.get(attr)
            if info is None:
                if self._count_only():
                    continue
                close = difflib.get_close_matches(attr, list(ports), 1, 0.6)
                hint = f"did you mean '{close[0]}'? " if close else ""
                known = ", ".join(ports) if ports else "none"
                self._diag(fr, f"port \"{attr}\" is not a port of {m.registration_id}; "
                               f"{hint}(ports: {known})", el, attr, name)
                continue
            self._port_value(fr, el, cfg, info, value, attr, name)
        for pname, info in ports.items():
            if pname in el.attrib:
                continue
            if info.default is not None:
                if info.is_input:
                    self._port_value(fr, el, cfg, info, info.default, None, name)
                elif blackboard_key(info.default) is not None:
                    cfg.output_ports[pname] = info.default
            elif info.required:
                self._diag(fr, f"missing required port \"{pname}\" of {m.registration_id}"
                               f"{' (' + info.description + ')' if info.description else ''}",
                           el, node=name)
        return cfg if self.n_problems == n_before else None

    def _port_value(self, fr, el, cfg: NodeConfig, info: PortInfo, value: str,
                    attr: str | None, name: str) -> None:
        key = blackboard_key(value)
        if key is not None:  # as BT.CPP, a remapped port creates its (empty) entry at build time
            cfg.blackboard.create_entry(info.name if key == "=" else key, info.type)
        if info.is_input:
            cfg.input_ports[info.name] = value
            if key is None and info.type is not None:
                try:
                    convert(value, info.type)
                except (ValueError, TypeError) as exc:
                    where = "" if attr else " (its default)"
                    self._diag(fr, f"bad value for port \"{info.name}\"{where}: "
                                   f"{shorten(str(exc), 200)} "
                                   f"(expected {info.type_name})", el, attr, name)
        if info.is_output:
            if info.direction is PortDirection.OUTPUT and key is None and value.strip():
                self._diag(fr, f"output port \"{info.name}\" must be a blackboard pointer like "
                               f"\"{{key}}\", not \"{shorten(value)}\"", el, attr, name)
            cfg.output_ports[info.name] = value

    # --- subtrees -------------------------------------------------------------------------
    def _subtree(self, el, fr: _Frame) -> TreeNode | None:
        tag = el.tag
        version = fr.doc.version
        sub_id = el.get("ID")
        if not sub_id:
            self._diag(fr, f"<{tag}> needs an ID attribute", el)
            return None
        name = el.get("name", sub_id)
        if tag == "SubTreePlus" and version >= 4:
            self._diag(fr, "SubTreePlus is the v3 name; in v4 use <SubTree>", el, node=name)
            return None
        td = self.docs.trees.get(sub_id)
        if td is None:
            if self._count_only():
                return None
            sub_id = shorten(sub_id)
            if sub_id in self.f._manifests:
                msg = f"\"{sub_id}\" is a registered node, not a BehaviorTree"
            else:
                close = difflib.get_close_matches(sub_id, list(self.docs.trees), 3, 0.5)
                msg = (f"unknown subtree \"{sub_id}\"" +
                       (f": did you mean {', '.join(close)}?" if close else
                        f" (known trees: {', '.join(self.docs.trees) or 'none'})"))
            self._diag(fr, msg, el, "ID", name)
            return None
        if sub_id in fr.stack:
            chain = " -> ".join(fr.stack[fr.stack.index(sub_id):] + (sub_id,))
            self._diag(fr, f"recursive subtree: {chain}", el, "ID", name)
            return None
        if [c for c in el if isinstance(c.tag, str)]:
            self._diag(fr, f"<{tag}> cannot have children", el, node=name)
        self.uid += 1
        uid = self.uid
        path = self._path(fr, name, sub_id, uid)
        if path in self.paths:
            self._diag(fr, f"Duplicate SubTree path \"{path}\": give each SubTree under the "
                           f"same parent a unique name", el, "name", name)
            return None
        self.paths.add(path)
        model = self.docs.models.get(sub_id)
        new_bb = self._subtree_blackboard(el, fr, tag, version, name, model)
        if new_bb is None:
            return None
        manifest = NodeManifest(sub_id, NodeType.SUBTREE, {}, None)
        cfg = NodeConfig(fr.bb, uid=uid, path=path, registration_id=sub_id, context=self.ctx,
                         version=version, source_file=fr.doc.file,
                         source_line=el.sourceline or 0, kind=NodeType.SUBTREE)
        self._conditions_only(el, fr, cfg, name, version)
        try:
            node = decorators.SubTreeNode(name, cfg, sub_id)
        except Exception as exc:
            self._node_ctor_error(fr, el, name, exc)
            return None
        node.registration_id = sub_id
        del manifest
        self.nodes.append(node)
        fr.subtree.nodes.append(node)
        info = SubtreeInfo(sub_id, name, path, new_bb)
        self.subtrees.append(info)
        self.built_ids.add(sub_id)
        child = self._node(td.root_element,
                           _Frame(td.doc, new_bb, path + "/", fr.stack + (sub_id,), info))
        if child is not None:
            node.add_child(child)
        return node

    def _conditions_only(self, el, fr, cfg: NodeConfig, name: str, version: int) -> None:
        for attr in el.attrib:
            if attr in PRE_CONDITIONS or attr in POST_CONDITIONS:
                if version < 4:
                    self._diag(fr, f"{attr} needs BTCPP_format=\"4\"", el, attr, name)
                    continue
                prog = self._script(fr, el, attr, name)
                if prog is not None:
                    (cfg.pre_conditions if attr in PRE_CONDITIONS
                     else cfg.post_conditions)[attr] = prog

    def _subtree_blackboard(self, el, fr: _Frame, tag: str, version: int, name: str,
                            model: SubtreeModel | None) -> Blackboard | None:
        attrs = {k: v for k, v in el.attrib.items()
                 if k not in ("ID", "name") and k not in PRE_CONDITIONS
                 and k not in POST_CONDITIONS}
        if version < 4 and tag == "SubTree":  # v3: remapping without braces
            shared = attrs.pop("__shared_blackboard", None)
            if shared is not None and parse_bool(shared.strip() or "false"):
                return fr.bb
            bb = Blackboard(fr.bb, name=name)
            for k, v in attrs.items():
                if k.startswith("_"):
                    continue
                key = blackboard_key(v)
                bb.add_subtree_remapping(k, key if key not in (None, "=") else
                                         (k if key == "=" else v.strip()))
            return bb
        auto_text = attrs.pop("_autoremap", None) or attrs.pop("__autoremap", None)
        try:
            autoremap = parse_bool(auto_text.strip()) if auto_text is not None else False
        except ValueError as exc:
            self._diag(fr, f"bad value for _autoremap: {shorten(str(exc), 200)}", el,
                       "_autoremap", name)
            return None
        bb = Blackboard(fr.bb, autoremap=autoremap, name=name)
        values = {k: v for k, v in attrs.items() if not k.startswith("_")}
        if model is not None:
            for pname, info in model.ports.items():
                if pname in values:
                    continue
                if info.default is not None:
                    values[pname] = info.default
                elif not autoremap:
                    self._diag(fr, f"missing port \"{pname}\" of subtree {el.get('ID')} (declared "
                                   f"in its TreeNodesModel without a default)", el, node=name)
        for k, v in values.items():
            key = blackboard_key(v)
            if key is not None:
                bb.add_subtree_remapping(k, k if key == "=" else key)
                fr.bb.create_entry(k if key == "=" else key)
            else:
                bb.set_local(k, v if tag == "SubTreePlus" else literal_value(v))
        return bb
