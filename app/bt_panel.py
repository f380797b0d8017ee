"""The BT tab: the running behavior tree as a live diagram coloured by status, its blackboard,
the recent status changes, run / halt / step-one-tick controls, and an XML editor (Apply,
Revert, pick a file of trees/, upload, download).

Nothing the page sends becomes a path: the picker's labels map to the files the server listed
(anything else is refused), an upload is read in memory under a label (``<upload NAME>``) and
its includes resolve inside trees/, and editor texts and uploads over ``MAX_TREE_BYTES`` are
refused. Error excerpts quote only the text that was loaded.

Every command goes to the session through ``session.post`` and so runs in the sim-loop thread
between two steps; ``refresh`` runs in that thread too (holding the loop lock). The markup is
rebuilt a few times a second and only sent when it changed, so the page does not flicker, and
a paused simulation shows a frozen view."""

from __future__ import annotations

import html
import json
import logging
from pathlib import Path
from typing import Any, Iterable

import viser

from core.bt import BTError, Diagnostic
from core.bt.monitor import StatusChangeLog, TreeStatistics
from core.paths import ROOT, TREES
from core.session import Session

from app import bt_diagram as markup
from app.bt_outline import TreeOutline
from app.message_gate import Limits
from app.sim_loop import SimLoop

REFRESH_EVERY = 5      # GUI refreshes (~20 Hz) per diagram rebuild: ~4 Hz
LOG_LENGTH = 200       # status changes shown in the log view
LOG_KEPT = 2000        # status changes kept (a reactive tree makes several per tick)
PICK_PROMPT = "(pick a file)"
EDITOR_FILE = "<editor>"
MAX_TREE_BYTES = Limits().max_text_bytes  # editor text and uploads: 1 MB
MAX_LABEL_CHARS = 60
EDITOR_ROWS = 24       # the XML editor's height in lines

log = logging.getLogger(__name__)


def tree_files(folder: Path = TREES) -> dict[str, Path]:
    """The behavior-tree files offered by the picker: label (file name) → path, for every
    ``*.xml`` in ``folder``."""
    if not folder.is_dir():
        return {}
    return {p.name: p for p in sorted(folder.glob("*.xml"))}


def upload_label(client_name: str) -> str:
    """An uploaded file's name as the tree's source label: never a path (a label in angle
    brackets, so the tree's includes resolve inside trees/), printable, and short."""
    name = client_name.replace("\\", "/").rsplit("/", 1)[-1]
    name = "".join(c if c.isprintable() and c not in "<>" else "_" for c in name)
    return f"<upload {markup.clip(name or 'file', MAX_LABEL_CHARS)}>"


def download_name(source: str | None) -> str:
    """The file name a download of the tree from ``source`` is offered under."""
    if source and source.startswith("<upload ") and source.endswith(">"):
        return source[len("<upload "):-1] or "tree.xml"
    return Path(source).name if source and not source.startswith("<") else "tree.xml"


def shown_source(source: str | None) -> str | None:
    """A tree's source as the header shows it: a file inside the project relative to it
    (``trees/x.xml``), any other path by its name, labels (``<editor>``) as they are."""
    if not source or source.startswith("<"):
        return source
    path = Path(source)
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except (ValueError, OSError):
        return path.name


def editor_style(uuid: str, rows: int = EDITOR_ROWS) -> str:
    """CSS for viser's multiline text input ``uuid`` (found by its label's ``for``): a
    monospaced XML editor ``rows`` lines high that scrolls (viser's own caps it at 6 rows)."""
    return (f'<style>.mantine-Flex-root:has(label[for="{uuid}"]) textarea {{'
            "font-family: ui-monospace, 'DejaVu Sans Mono', Menlo, Consolas, monospace !important;"
            f"font-size: 12px !important; line-height: 1.35 !important; white-space: pre !important;"
            f"min-height: {rows * 1.35:.1f}em !important; overflow: auto !important;"
            "tab-size: 2;}</style>")


_GUTTER_JS = """(() => {
  const label = document.querySelector('label[for="UUID"]');
  const row = label && label.closest('.mantine-Flex-root');
  const ta = row && row.querySelector('textarea');
  if (!ta) return;
  const marks = new Set(MARKS);
  let g = ta.parentElement.querySelector('.bt-gutter');
  if (!g) {
    g = document.createElement('div');
    g.className = 'bt-gutter';
    ta.parentElement.style.position = 'relative';
    ta.style.setProperty('padding-left', '3.6em', 'important');
    Object.assign(g.style, {position: 'absolute', left: '1px', top: '1px', bottom: '1px',
      width: '3.1em', overflow: 'hidden', pointerEvents: 'none', textAlign: 'right',
      color: '#9e9e9e', background: '#f5f5f5', borderRight: '1px solid #e0e0e0',
      font: getComputedStyle(ta).font, whiteSpace: 'pre', zIndex: 1});
    ta.parentElement.appendChild(g);
    ta.addEventListener('scroll', () => { g.scrollTop = ta.scrollTop; });
  }
  const pad = getComputedStyle(ta).paddingTop;
  let shown = -1;
  const draw = () => {
    const n = ta.value.split('\\n').length;
    const key = n * 100003 + marks.size;
    if (key === shown) return;
    shown = key;
    let out = '';
    for (let i = 1; i <= n; i++) out += marks.has(i)
      ? '<div class="bt-gutter-mark" style="background:#ffcdd2;color:#b71c1c;font-weight:bold">' + i + ' </div>'
      : '<div>' + i + ' </div>';
    g.innerHTML = '<div style="padding-top:' + pad + '">' + out + '</div>';
    g.scrollTop = ta.scrollTop;
  };
  if (g.__timer) clearInterval(g.__timer);
  g.__timer = setInterval(draw, 250);
  ta.addEventListener('input', draw);
  draw();
})()"""


def editor_gutter_html(uuid: str, marked: Iterable[int] = ()) -> str:
    """Line numbers beside viser's textarea ``uuid`` (the ``marked`` lines, 1-based, in red):
    viser's HTML widget runs no <script>, so an <img> with an empty source installs them from
    its ``error`` handler; this markup is ours, with no text from the page in it."""
    js = _GUTTER_JS.replace("UUID", uuid).replace("MARKS", json.dumps(sorted(int(m) for m in marked)))
    return f'<img src="" alt="" style="display:none" onerror="{html.escape(js, quote=True)}">'


def too_big(text: str, what: str) -> str | None:
    """The refusal for a tree text over ``MAX_TREE_BYTES``, or None."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size <= MAX_TREE_BYTES:
        return None
    return (f"refused: {what} is {markup.megabytes(size)}; the limit is "
            f"{markup.megabytes(MAX_TREE_BYTES)}")


class _Watch:
    """Our own observers on one tree: per-node statistics (for the last result of IDLE nodes)
    and a short status-change log, so the panel needs no cursor on the session's log."""

    def __init__(self, tree: Any) -> None:
        self.tree = tree
        self.stats = TreeStatistics(tree)
        self.log = StatusChangeLog(tree, maxlen=LOG_KEPT)
        self.outline = TreeOutline(tree) if TreeOutline.needed(tree) else None

    def snapshot(self) -> dict:
        """The tree's snapshot (only its outline's nodes when it is large)."""
        if self.outline is not None:
            return self.outline.snapshot(statistics=self.stats)
        return self.tree.snapshot(statistics=self.stats)

    def diagram(self, snapshot: dict, layout: str) -> str:
        if self.outline is not None:
            return self.outline.diagram(snapshot, layout)
        return markup.diagram_svg(snapshot, layout)

    def detach(self) -> None:
        self.stats.detach()
        self.log.detach()


class BtPanel:
    """The BT tab's widgets. Build it inside a tab while holding the loop lock."""

    def __init__(self, gui: viser.GuiApi, loop: SimLoop) -> None:
        self.loop = loop
        self._watch: _Watch | None = None
        self._count = 0
        self._shown: dict[str, str] = {}
        self._paused: bool | None = None
        self.header = gui.add_html(markup.header_html(None, None))
        self.run = gui.add_button("Run", icon=viser.Icon.PLAYER_PLAY,
                                  hint="start the loaded tree again from the root")
        self.halt = gui.add_button("Halt", icon=viser.Icon.PLAYER_STOP, hint="halt every node")
        self.step = gui.add_button("Step one tick", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                   hint="one BT tick of the paused simulation", disabled=True)
        self.run.on_click(lambda _: self._post(self._session_call, "run_tree"))
        self.halt.on_click(lambda _: self._post(self._session_call, "halt_tree"))
        self.step.on_click(lambda _: self._post(self._session_call, "tick_tree_once"))
        self.layout = gui.add_dropdown("Layout", markup.LAYOUTS, initial_value=markup.LAYOUTS[0])
        self.layout.on_update(lambda _: self._invalidate())
        self.diagram = gui.add_html("")
        with gui.add_folder("Blackboard", expand_by_default=True):
            self.blackboard = gui.add_html("")
        with gui.add_folder("Status changes", expand_by_default=True):
            self.hide_resets = gui.add_checkbox("Hide resets to IDLE", initial_value=True)
            self.hide_resets.on_update(lambda _: self._invalidate())
            self.changes = gui.add_html("")
        with gui.add_folder("XML", expand_by_default=True):
            self._build_editor(gui)

    def _build_editor(self, gui: viser.GuiApi) -> None:
        self.offered = tree_files()  # the only files the picker may open
        self.picker = gui.add_dropdown("Tree file", (PICK_PROMPT, *self.offered),
                                       initial_value=PICK_PROMPT)
        self.picker.on_update(self._on_pick)
        self.editor = gui.add_text("XML", initial_value="", multiline=True)
        self.editor_css = gui.add_html(editor_style(self.editor._impl.uuid))
        self.gutter = gui.add_html(editor_gutter_html(self.editor._impl.uuid))
        self.apply = gui.add_button("Apply", icon=viser.Icon.CHECK,
                                    hint="validate in full, then swap the running tree")
        self.revert = gui.add_button("Revert", icon=viser.Icon.ARROW_BACK_UP,
                                     hint="show the running tree's XML again")
        self.result = gui.add_html("")  # under Apply, where the eye is after clicking it
        self.upload = gui.add_upload_button("Upload XML", icon=viser.Icon.UPLOAD,
                                            mime_type=".xml,text/xml,application/xml")
        self.download = gui.add_button("Download XML", icon=viser.Icon.DOWNLOAD,
                                       hint="the running tree's XML")
        self.apply.on_click(lambda _: self.apply_editor())
        self.revert.on_click(lambda _: self._post(self._revert))
        self.upload.on_upload(self._on_upload)
        self.download.on_click(self._on_download)

    # --- commands (GUI threads post them; they run in the loop thread) ---------------------

    @property
    def session(self) -> Session:
        return self.loop.session  # reset() rebuilds the session's parts, not the object

    def _post(self, command, *args) -> None:
        self.session.post(self._guarded, command, *args)

    def _guarded(self, command, *args) -> None:
        try:
            command(*args)
        except Exception as exc:  # a failed command must not stop the simulation
            log.exception("BT panel command failed")
            self._show_result(markup.message_html(f"{type(exc).__name__}: {exc}", ok=False))

    def _session_call(self, name: str) -> None:
        getattr(self.session, name)()
        self._invalidate()

    def _load_text(self, xml: str, label: str) -> None:
        """Load ``xml`` held in memory; ``label`` starts with "<" (never a path)."""
        assert label.startswith("<"), label
        try:
            self.session.load_tree(xml, file_name=label)
        except BTError as exc:
            self._show_result(markup.diagnostics_html(exc.diagnostics, xml, source=label, unlisted=exc.more))
            self._mark_lines({int(d.line) for d in exc.diagnostics if d.line and d.file == label})
            return
        self._loaded(label)

    def _load_file(self, path: Path) -> None:
        """Load one of the files the picker offered (read once, shown from that text)."""
        try:
            xml = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            self._show_result(markup.message_html(f"cannot read {path.name}: {exc}", ok=False))
            return
        if (refusal := too_big(xml, path.name)) is not None:
            self._show_result(markup.message_html(refusal, ok=False))
            return
        try:
            self.session.load_tree(xml, file_name=str(path))
        except BTError as exc:
            self._show_result(markup.diagnostics_html(exc.diagnostics, xml, source=str(path), unlisted=exc.more))
            return
        self._loaded(path.name)

    def refuse(self, text: str) -> None:
        """Show a refusal under Apply (any thread); the running tree is untouched."""
        self._show_result(markup.message_html(text, ok=False))

    def apply_editor(self) -> None:
        """Validate the editor's text and make it the running tree."""
        xml = self.editor.value
        if (refusal := too_big(xml, "the editor's text")) is not None:
            self.refuse(refusal)
            return
        self._post(self._load_text, xml, EDITOR_FILE)

    def pick(self, label: str) -> None:
        """Load the file the picker offered under ``label``; refuse any other label."""
        path = self.offered.get(label) if isinstance(label, str) else None
        if path is None:
            shown = markup.clip(str(label), 80)
            self.refuse(f"refused: {shown!r} is not one of the tree files offered")
            return
        self._post(self._load_file, path)

    def _loaded(self, name: str) -> None:
        self._mark_lines(set())
        self._show_result(markup.message_html(f"Applied {name}: now running "
                                              f"{self.session.behavior_tree.tree_id}"))
        self.editor.value = self.session.behavior_tree_xml or ""
        self._invalidate()

    def _revert(self) -> None:
        self._mark_lines(set())
        self.editor.value = self.session.behavior_tree_xml or ""
        self._show_result("")

    def _on_pick(self, event: viser.GuiEvent) -> None:
        if event.client is None or self.picker.value == PICK_PROMPT:
            return  # set by the server, not picked by a user
        self.pick(self.picker.value)

    def _on_upload(self, _event: viser.GuiEvent) -> None:
        uploaded = self.upload.value
        label = upload_label(uploaded.name)
        if len(uploaded.content) > MAX_TREE_BYTES:
            self.refuse(f"refused: {label} is {markup.megabytes(len(uploaded.content))}; "
                        f"the limit is {markup.megabytes(MAX_TREE_BYTES)}")
            return
        try:
            xml = uploaded.content.decode("utf-8")
        except UnicodeDecodeError as exc:
            self._show_result(markup.diagnostics_html(
                [Diagnostic(f"not UTF-8 text ({exc.reason} at byte {exc.start})", label)]))
            return
        self.editor.value = xml
        self._post(self._load_text, xml, label)

    def _on_download(self, event: viser.GuiEvent) -> None:
        with self.loop.lock:
            xml = self.session.behavior_tree_xml
            source = self.session.behavior_tree_source
        if event.client is None or not xml:
            return
        event.client.send_file_download(download_name(source), xml.encode("utf-8"),
                                        save_immediately=True)

    def _mark_lines(self, lines: set[int]) -> None:
        """Number the editor's lines with ``lines`` in red (the refused text's errors)."""
        content = editor_gutter_html(self.editor._impl.uuid, lines)
        if self.gutter.content != content:
            self.gutter.content = content

    def _show_result(self, content: str) -> None:
        self.result.content = content

    def _invalidate(self) -> None:
        self._count = 0  # rebuild at the next refresh

    # --- refresh (loop thread) -------------------------------------------------------------

    def _follow(self, session: Session) -> None:
        """Attach our observers to the session's current tree when it changed."""
        tree = session.behavior_tree
        if (self._watch.tree if self._watch is not None else None) is tree:
            return
        if self._watch is not None:
            self._watch.detach()
        self._watch = _Watch(tree) if tree is not None else None
        self.editor.value = session.behavior_tree_xml or ""
        self._count = 0

    def _set(self, key: str, handle: Any, content: str) -> None:
        if self._shown.get(key) != content:  # unchanged markup is not re-sent: no flicker
            self._shown[key] = content
            handle.content = content

    def refresh(self, session: Session) -> None:
        paused = self.loop.speed == 0.0
        if paused != self._paused:
            self._paused = paused
            self.step.disabled = not paused
        self._follow(session)
        due = self._count % REFRESH_EVERY == 0
        self._count += 1
        if not due:
            return
        watch = self._watch
        if watch is None:
            snapshot, events = None, []
        else:
            snapshot, events = watch.snapshot(), watch.log.events
        self._set("header", self.header,
                  markup.header_html(snapshot, shown_source(session.behavior_tree_source)))
        self._set("diagram", self.diagram,
                  watch.diagram(snapshot, self.layout.value) if snapshot and watch else "")
        self._set("blackboard", self.blackboard, markup.blackboard_html(snapshot))
        self._set("changes", self.changes, markup.status_log_html(
            events, LOG_LENGTH, hide_resets=self.hide_resets.value))
