"""The Params tab, like rqt_reconfigure: pick a node, see every parameter with its description,
type, range and current value, edit, and Apply them as ONE atomic set.

Widgets follow the descriptor: a slider for a ranged number (its box takes typed values), a
number box for one without a range, a checkbox for a bool, a text box for a string, and a
comma-separated text for an array. Read-only parameters are shown disabled. Parameters with a
dotted prefix (``FollowPath.desired_linear_vel``) sit in a folder per prefix, folded when the
node has many.

Edits wait until Apply, which posts one ``set_parameters_atomically`` to the loop (applied
between two steps). A refusal shows its reason under the field it names (and under Apply), and
every field goes back to the running value: nothing half-applied. A value the page never
offered (outside a slider's range, say) is refused by the message gate before it reaches us;
the panel shows that reason under the field as well. "Dump" downloads the node's ROS 2 YAML;
"Load" takes a ROS 2 parameter file, held in memory and written to a private temporary file
only for the loader, and lists each node's result. Values set from Python (or by a loaded
file) show up at the next refresh: the panel compares the node's values with what it shows,
a few times a second, and touches only the widgets whose value changed.

Nothing the page sends becomes a path: the node is one of the dropdown's options, the
download name is built from the node name, an upload is a label (``<upload NAME>``).
"""

from __future__ import annotations

import html
import logging
import math
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import viser

from core.parameters import LoadResult, ParameterDescriptor, ParameterType
from core.session import Session

from app.bt_panel import upload_label
from app.message_gate import Limits, MessageGate
from app.sim_loop import SimLoop

REFRESH_EVERY = 5           # GUI refreshes (~20 Hz) per look at the values: ~4 Hz
FOLD_ABOVE = 24             # parameters: above this, prefix folders start folded
MAX_SLIDER_SPAN = 1e5       # a wider range gets a number box (with the range) instead
SLIDER_STEPS = 200          # a range without a step is cut in about this many steps
MAX_UPLOAD_BYTES = Limits().max_upload_bytes
NO_NODE = "(no node)"

log = logging.getLogger(__name__)

_ELEMENT_TYPES = {ParameterType.PARAMETER_BOOL_ARRAY: "bool",
                  ParameterType.PARAMETER_INTEGER_ARRAY: "integer",
                  ParameterType.PARAMETER_DOUBLE_ARRAY: "double",
                  ParameterType.PARAMETER_STRING_ARRAY: "string",
                  ParameterType.PARAMETER_BYTE_ARRAY: "integer"}


# --- what a descriptor looks like in the page (pure functions) -------------------------------


def widget_kind(d: ParameterDescriptor, value: Any = 0.0) -> str:
    """``checkbox``, ``slider``, ``number``, ``text`` or ``list`` for a descriptor (and the
    current value: an infinite double is edited as text)."""
    t = d.type
    if t is ParameterType.PARAMETER_BOOL:
        return "checkbox"
    if t in (ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE):
        if not all(map(math.isfinite, (value,) if isinstance(value, (int, float)) else ())):
            return "text"  # ±inf: a number box cannot show it
        lo_hi = number_range(d)
        return "slider" if lo_hi and lo_hi[1] - lo_hi[0] <= MAX_SLIDER_SPAN else "number"
    return "list" if t.is_array else "text"


def number_range(d: ParameterDescriptor) -> tuple[float, float, float] | None:
    """``(from, to, step)`` of a ranged number (step 0: any), or None."""
    for r in (*d.floating_point_range, *d.integer_range):
        if math.isfinite(r.from_value) and math.isfinite(r.to_value) and r.to_value > r.from_value:
            return r.from_value, r.to_value, r.step
    return None


def slider_step(d: ParameterDescriptor) -> float:
    """The descriptor's step, or a round one cutting the range in about SLIDER_STEPS."""
    lo, hi, step = number_range(d) or (0.0, 1.0, 0.0)
    if d.type is ParameterType.PARAMETER_INTEGER:
        return int(step) if step else max(1, 10 ** max(0, math.floor(math.log10((hi - lo) / SLIDER_STEPS))))
    return step if step else 10.0 ** math.floor(math.log10((hi - lo) / SLIDER_STEPS))


def number_step(value: float) -> float:
    """A step for a double's number box fine enough to type the value and a few digits more
    (the box rounds what is typed to its step's digits)."""
    magnitude = abs(value)
    if magnitude == 0 or magnitude >= 1e-3:
        return 1e-3
    return 10.0 ** (math.floor(math.log10(magnitude)) - 1)


def list_text(value: list) -> str:
    """An array as the comma-separated text the page edits."""
    return ", ".join(_scalar_text(v) for v in value)


def _scalar_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def parse_list(text: str, d: ParameterDescriptor) -> tuple[list | None, str]:
    """``(value, "")`` for the comma-separated ``text`` of an array parameter, or
    ``(None, reason)``."""
    kind = _ELEMENT_TYPES.get(d.type, "string")
    items = [part.strip() for part in text.split(",")] if text.strip() else []
    out: list[Any] = []
    for i, item in enumerate(items):
        value = _parse_item(item, kind)
        if value is None:
            return None, (f"item {i + 1} of '{d.name}': expected a {kind}, got {item[:40]!r} "
                          f"(write the {kind}s separated by commas)")
        out.append(value)
    return out, ""


def _parse_item(item: str, kind: str) -> Any:
    if kind == "string":
        return item
    if kind == "bool":
        return {"true": True, "false": False}.get(item.lower())
    try:
        value = int(item) if kind == "integer" else float(item)
    except ValueError:
        return None
    return value if kind == "integer" or math.isfinite(value) else None


def _parse_float(text: str) -> float | None:
    """A double typed as text, ``inf`` and ``-inf`` included (NaN is refused later)."""
    try:
        return float(text.strip())
    except ValueError:
        return None


def caption_html(d: ParameterDescriptor, refusal: str = "") -> str:
    """The line under a field: type, range, read-only, constraints, description, and the
    reason of its last refusal in red."""
    bits = [f"<code>{d.type.type_name}</code>"]
    if d.range_text():
        bits.append(html.escape(d.range_text()))
    if d.read_only:
        bits.append("<b>read-only</b>")
    if d.additional_constraints:
        bits.append(html.escape(d.additional_constraints))
    text = " · ".join(bits)
    if d.description:
        text += f" — {html.escape(d.description)}"
    out = f'<div class="param-note" style="font-size:0.75em;color:#555">{text}</div>'
    if refusal:
        out += (f'<div class="param-refusal" style="font-size:0.8em;color:#c0392b">'
                f"{html.escape(refusal)}</div>")
    return (f'<div class="param-caption" data-param="{html.escape(d.name, quote=True)}" '
            f'style="margin:-6px 0 6px 8px">{out}</div>')


def folder_of(name: str) -> tuple[str, str]:
    """``("FollowPath", "desired_linear_vel")`` for ``FollowPath.desired_linear_vel``;
    ``("", name)`` for a name without a prefix."""
    head, dot, rest = name.partition(".")
    return (head, rest) if dot else ("", name)


def download_name(node: str) -> str:
    """``local_costmap_local_costmap.yaml`` for ``/local_costmap/local_costmap``."""
    return (node.strip("/").replace("/", "_") or "node") + ".yaml"


def named_in(reason: str, names: list[str]) -> list[str]:
    """The parameters a refusal names (rclcpp writes ``{name}`` or ``'name'``)."""
    return [n for n in names if f"{{{n}}}" in reason or f"'{n}'" in reason]


def load_results_html(results: list[LoadResult], label: str) -> str:
    """What a loaded file did, node by node."""
    if not results:
        return _message(f"{label}: names no node of this session; nothing changed", ok=False,
                        kind="params-load")
    lines = []
    for r in results:
        mark = "✓" if r.result.successful else "✗"
        text = "applied" if r.result.successful else f"refused, nothing changed: {r.result.reason}"
        lines.append(f"{mark} {r.node}: {text}")
        lines += [f"  warning: {w}" for w in r.undeclared]
    ok = all(r.result.successful for r in results)
    return _message(f"Loaded {label}\n" + "\n".join(lines), ok=ok, kind="params-load")


def _message(text: str, ok: bool = True, kind: str = "params-result") -> str:
    colour = "#2e7d32" if ok else "#c0392b"
    cls = kind if ok else f"{kind} params-refused"
    return (f'<div class="{cls}" style="white-space:pre-wrap;font-size:0.8em;color:{colour}">'
            f"{html.escape(text)}</div>")


# --- one parameter's widgets -----------------------------------------------------------------


@dataclass
class _Row:
    name: str
    descriptor: ParameterDescriptor
    widget: Any
    note: Any
    kind: str
    shown: Any = None            # the node's value the widget shows
    refusal: str = ""
    note_html: str = field(default="", repr=False)

    def widget_value(self, value: Any) -> Any:
        """The node's value as the widget holds it."""
        if self.kind == "list":
            return list_text(value)
        if self.kind == "text":
            return _scalar_text(value)
        if self.kind in ("slider", "number") and self.descriptor.type is ParameterType.PARAMETER_DOUBLE:
            return float(value)
        return value

    def parse(self, shown: Any) -> tuple[Any, str]:
        """The widget's content as the parameter's value, or ``(None, reason)``."""
        if self.kind == "list":
            return parse_list(shown, self.descriptor)
        if self.kind == "text" and self.descriptor.type in (ParameterType.PARAMETER_DOUBLE,
                                                             ParameterType.PARAMETER_INTEGER):
            kind = "double" if self.descriptor.type is ParameterType.PARAMETER_DOUBLE else "integer"
            value = _parse_item(shown.strip(), kind) if kind == "integer" else _parse_float(shown)
            return (value, "") if value is not None else (None, f"'{self.name}': expected a {kind}, "
                                                                f"got {shown[:40]!r}")
        return shown, ""

    def show(self, value: Any) -> None:
        self.shown = value
        self.widget.value = self.widget_value(value)

    def set_refusal(self, text: str) -> None:
        self.refusal = text
        content = caption_html(self.descriptor, text)
        if content != self.note_html:
            self.note_html = content
            self.note.content = content

    def remove(self) -> None:
        self.widget.remove()
        self.note.remove()


class ParamsPanel:
    """The Params tab's widgets. Build it inside a tab while holding the loop lock."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop, gate: MessageGate | None = None) -> None:
        self.gui, self.loop, self.gate = gui, loop, gate
        self._lock = threading.Lock()   # rows and pending edits: viser threads and the loop
        self._rows: dict[str, _Row] = {}
        self._by_label: dict[str, _Row] = {}
        self._pending: dict[str, Any] = {}
        self._folders: list[Any] = []
        self._registry: Any = None
        self._nodes: tuple[str, ...] = ()
        self._count = 0
        self._gate_seen = gate.refused_count if gate is not None else 0
        nodes = self.session.list_nodes()
        self.node = gui.add_dropdown("Node", tuple(nodes) or (NO_NODE,),
                                     initial_value=nodes[0] if nodes else NO_NODE,
                                     hint="the node whose parameters are shown (ros2 node list)")
        self.node.on_update(self._on_pick)
        self.header = gui.add_html("")
        self.apply = gui.add_button("Apply", icon=viser.Icon.CHECK,
                                    hint="set every edited parameter at once, or none")
        self.revert = gui.add_button("Revert", icon=viser.Icon.ARROW_BACK_UP,
                                     hint="forget the edits; show the running values")
        self.result = gui.add_html("")  # above the list, where a long node's Apply is
        with gui.add_folder("Dump / Load", expand_by_default=False):
            self.dump = gui.add_button("Dump", icon=viser.Icon.DOWNLOAD,
                                       hint="download the node's parameters as ROS 2 YAML "
                                            "(ros2 param dump)")
            self.load = gui.add_upload_button("Load", icon=viser.Icon.UPLOAD,
                                              mime_type=".yaml,.yml",
                                              hint="apply a ROS 2 parameter file (ros2 param load)")
            self.load_result = gui.add_html("")
        self.box = gui.add_folder("Parameters", expand_by_default=True)
        self.apply.on_click(lambda _: self.request_apply())
        self.revert.on_click(lambda _: self.session.post(self._guarded, self._revert))
        self.dump.on_click(self._on_dump)
        self.load.on_upload(self._on_upload)
        self._follow(self.session)

    @property
    def session(self) -> Session:
        return self.loop.session

    @property
    def pending(self) -> dict[str, Any]:
        """The edits waiting for Apply (a copy)."""
        with self._lock:
            return dict(self._pending)

    def _guarded(self, command, *args) -> None:
        try:
            command(*args)
        except Exception as exc:  # a failed command must not stop the simulation
            log.exception("Params panel command failed")
            self.result.content = _message(f"{type(exc).__name__}: {exc}", ok=False)

    # --- showing a node (loop thread) ---------------------------------------------------------

    def _on_pick(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return  # set by the server
        self.session.post(self._guarded, self.show_node, self.node.value)

    def show_node(self, name: str) -> None:
        """Show node ``name`` (one of the dropdown's options): a widget per parameter."""
        params = self.session.parameters
        if name not in params.list_nodes():
            return
        interface = params.node(name)
        names = interface.list_parameters()
        if self.node.value != name:
            self.node.value = name  # shown by the server: our pick handler ignores it
        with self._lock:
            self._clear()
            self._pending.clear()
            labels = _labels(names)
            folded = len(names) > FOLD_ABOVE
            folders: dict[str, Any] = {}
            for pname in names:
                head, _ = folder_of(pname)
                with self.box:
                    if head and head not in folders:
                        folders[head] = self.gui.add_folder(head, expand_by_default=not folded)
                    if head:
                        with folders[head]:
                            row = self._add_row(interface.describe_parameter(pname), labels[pname],
                                                interface.get_parameter(pname))
                    else:
                        row = self._add_row(interface.describe_parameter(pname), labels[pname],
                                            interface.get_parameter(pname))
                self._rows[pname] = row
                self._by_label[labels[pname]] = row
            self._folders = list(folders.values())
        self.header.content = _message(f"{name}: {len(names)} parameters", kind="params-header")
        self.result.content = ""

    def _clear(self) -> None:
        for row in self._rows.values():
            row.remove()
        for folder in self._folders:
            folder.remove()
        self._rows, self._by_label, self._folders = {}, {}, []

    def _add_row(self, d: ParameterDescriptor, label: str, value: Any) -> _Row:
        kind = widget_kind(d, value)
        hint = d.description or d.name
        common = dict(disabled=d.read_only, hint=hint)
        if kind == "checkbox":
            widget = self.gui.add_checkbox(label, bool(value), **common)
        elif kind == "slider":
            lo, hi, _ = number_range(d)
            step = slider_step(d)
            if d.type is ParameterType.PARAMETER_INTEGER:
                widget = self.gui.add_slider(label, int(lo), int(hi), int(step), int(value), **common)
            else:
                widget = self.gui.add_slider(label, float(lo), float(hi), step, float(value), **common)
        elif kind == "number":
            bounds = number_range(d)
            lo, hi = (bounds[0], bounds[1]) if bounds else (None, None)
            if d.type is ParameterType.PARAMETER_INTEGER:
                widget = self.gui.add_number(label, int(value), min=lo, max=hi, step=1, **common)
            else:
                widget = self.gui.add_number(label, float(value), min=lo, max=hi,
                                             step=number_step(value), **common)
        elif kind == "list":
            widget = self.gui.add_text(label, list_text(value), **common)
        else:
            widget = self.gui.add_text(label, str(value), **common)
        note_html = caption_html(d)
        row = _Row(d.name, d, widget, self.gui.add_html(note_html), kind, value, note_html=note_html)
        widget.on_update(lambda event, row=row: self._on_edit(row, event))
        return row

    # --- editing (viser threads) --------------------------------------------------------------

    def _on_edit(self, row: _Row, event: viser.GuiEvent) -> None:
        if event.client is None:
            return  # the server showing a value
        with self._lock:
            if self._rows.get(row.name) is not row:
                return  # a row of a node no longer shown
            if row.widget.value == row.widget_value(row.shown):
                self._pending.pop(row.name, None)
            else:
                self._pending[row.name] = row.widget.value

    def request_apply(self) -> None:
        """Post one atomic set of the pending edits (any thread)."""
        node = self.node.value
        with self._lock:
            edits = dict(self._pending)
        self.session.post(self._guarded, self._apply, node, edits)

    # --- applying (loop thread) ---------------------------------------------------------------

    def _values_of(self, edits: dict[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
        """The edits as parameter values, and the fields whose text does not parse."""
        values, problems = {}, {}
        for name, shown in edits.items():
            row = self._rows.get(name)
            if row is None:
                continue
            value, problem = row.parse(shown)
            if problem:
                problems[name] = problem
            else:
                values[name] = value
        return values, problems

    def _apply(self, node: str, edits: dict[str, Any]) -> None:
        with self._lock:
            if not edits:
                self.result.content = _message("nothing to apply: no field was edited", ok=False)
                return
            for row in self._rows.values():
                row.set_refusal("")
            values, problems = self._values_of(edits)
            if problems:
                for name, problem in problems.items():
                    self._rows[name].set_refusal(f"not applied: {problem}")
                self.result.content = _message("not applied: " + "; ".join(problems.values()), ok=False)
                return
            result = self.session.set_parameters_atomically(node, values)
            self._pending.clear()
            if result.successful:
                self.result.content = _message(f"applied {len(values)} parameter"
                                               f"{'s' if len(values) != 1 else ''} to {node}")
            else:
                for name in named_in(result.reason, list(values)) or list(values):
                    self._rows[name].set_refusal(f"refused {values[name]!r}: {result.reason}")
                self.result.content = _message(f"refused, nothing changed: {result.reason}", ok=False)
            self._show_values(force=True)

    def _revert(self) -> None:
        with self._lock:
            self._pending.clear()
            for row in self._rows.values():
                row.set_refusal("")
            self._show_values(force=True)
        self.result.content = ""

    # --- dump and load ------------------------------------------------------------------------

    def _on_dump(self, event: viser.GuiEvent) -> None:
        node = self.node.value
        with self.loop.lock:
            if event.client is None or node not in self.session.list_nodes():
                return
            text = self.session.dump_parameters(node)
        event.client.send_file_download(download_name(node), text.encode("utf-8"),
                                        save_immediately=True)

    def _on_upload(self, _event: viser.GuiEvent) -> None:
        uploaded = self.load.value
        label = upload_label(uploaded.name)
        if len(uploaded.content) > MAX_UPLOAD_BYTES:
            self.load_result.content = _message(f"refused: {label} is larger than "
                                                f"{MAX_UPLOAD_BYTES} bytes", ok=False,
                                                kind="params-load")
            return
        self.session.post(self._guarded, self.load_text, bytes(uploaded.content), label)

    def load_text(self, content: bytes, label: str) -> None:
        """Apply a ROS 2 parameter file held in memory (loop thread). The loader reads a path:
        the bytes go to a private temporary file, removed at once; messages name ``label``."""
        with tempfile.TemporaryDirectory(prefix="navlab-params-") as folder:
            path = Path(folder) / "upload.yaml"
            path.write_bytes(content)
            try:
                results = self.session.load_parameters(path)
            except ValueError as exc:  # ParamsError: file:line and what was expected
                self.load_result.content = _message(str(exc).replace(str(path), label), ok=False,
                                                    kind="params-load")
                return
        for r in results:
            r.undeclared = [w.replace(str(path), label) for w in r.undeclared]
        self.load_result.content = load_results_html(results, label)
        self.result.content = ""  # an older Apply's result no longer describes the values
        with self._lock:
            self._show_values(force=False)

    # --- refresh (loop thread) ----------------------------------------------------------------

    def _follow(self, session: Session) -> None:
        """Follow a rebuilt registry (reset) and new nodes: the dropdown's options, the rows."""
        registry = session.parameters
        nodes = tuple(session.list_nodes())
        if registry is self._registry and nodes == self._nodes:
            return
        rebuilt = registry is not self._registry
        self._registry, self._nodes = registry, nodes
        if tuple(self.node.options) != (nodes or (NO_NODE,)):
            self.node.options = nodes or (NO_NODE,)
        if self.node.value not in nodes and nodes:
            self.node.value = nodes[0]
        if rebuilt or self.node.value not in nodes:
            self.show_node(self.node.value)

    def _show_values(self, force: bool) -> None:
        """Widgets whose node value changed (all with ``force``) show the node's value again,
        unless they hold an edit waiting for Apply. Call holding ``_lock``."""
        if not self._rows or self.node.value not in self.session.list_nodes():
            return
        values = self.session.parameters.node(self.node.value).values()
        for name, row in self._rows.items():
            if name in values and name not in self._pending and (force or values[name] != row.shown):
                row.show(values[name])

    def _gate_refusals(self) -> None:
        """A value the message gate refused for one of our fields: its reason under the field."""
        if self.gate is None or self.gate.refused_count == self._gate_seen:
            return
        self._gate_seen = self.gate.refused_count
        latest = self.gate.recent[-1] if self.gate.recent else ""
        for label, row in self._by_label.items():
            if latest.startswith(f"refused: {label}: "):
                row.set_refusal(latest[len("refused: "):] + " (not sent; the value stays)")

    def refresh(self, session: Session) -> None:
        self._follow(session)
        due = self._count % REFRESH_EVERY == 0
        self._count += 1
        if not due:
            return
        with self._lock:
            self._show_values(force=False)
            self._gate_refusals()


def _labels(names: list[str]) -> dict[str, str]:
    """Each parameter's label: its name within its folder, or the full name where two would
    read alike (labels also find a field in the gate's refusals)."""
    short = {n: folder_of(n)[1] for n in names}
    counts: dict[str, int] = {}
    for s in short.values():
        counts[s] = counts.get(s, 0) + 1
    return {n: (s if counts[s] == 1 else n) for n, s in short.items()}
