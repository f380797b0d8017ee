"""The BT tab: the running behavior tree as a live diagram coloured by status, its blackboard,
the recent status changes, run / halt / step-one-tick controls, and an XML editor (Apply,
Revert, pick a file of trees/, upload, download).

Every command goes to the session through ``session.post`` and so runs in the sim-loop thread
between two steps; ``refresh`` runs in that thread too (holding the loop lock). The markup is
rebuilt a few times a second and only sent when it changed, so the page does not flicker, and
a paused simulation shows a frozen view."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import viser

from core.bt import BTError, Diagnostic
from core.bt.monitor import StatusChangeLog, TreeStatistics
from core.paths import TREES
from core.session import Session

from app import bt_diagram as markup
from app.sim_loop import SimLoop

REFRESH_EVERY = 5      # GUI refreshes (~20 Hz) per diagram rebuild: ~4 Hz
LOG_LENGTH = 200       # status changes shown in the log view
LOG_KEPT = 2000        # status changes kept (a reactive tree makes several per tick)
PICK_PROMPT = "(pick a file)"
EDITOR_FILE = "<editor>"

log = logging.getLogger(__name__)


def tree_files(folder: Path = TREES) -> list[str]:
    """The behavior-tree files offered by the picker (names of ``*.xml`` in ``folder``)."""
    return sorted(p.name for p in folder.glob("*.xml")) if folder.is_dir() else []


class _Watch:
    """Our own observers on one tree: per-node statistics (for the last result of IDLE nodes)
    and a short status-change log, so the panel needs no cursor on the session's log."""

    def __init__(self, tree: Any) -> None:
        self.tree = tree
        self.stats = TreeStatistics(tree)
        self.log = StatusChangeLog(tree, maxlen=LOG_KEPT)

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
        self.picker = gui.add_dropdown("Tree file", (PICK_PROMPT, *tree_files()),
                                       initial_value=PICK_PROMPT)
        self.picker.on_update(self._on_pick)
        self.editor = gui.add_text("XML", initial_value="", multiline=True)
        self.apply = gui.add_button("Apply", icon=viser.Icon.CHECK,
                                    hint="validate in full, then swap the running tree")
        self.revert = gui.add_button("Revert", icon=viser.Icon.ARROW_BACK_UP,
                                     hint="show the running tree's XML again")
        self.result = gui.add_html("")  # under Apply, where the eye is after clicking it
        self.upload = gui.add_upload_button("Upload XML", icon=viser.Icon.UPLOAD,
                                            mime_type=".xml,text/xml,application/xml")
        self.download = gui.add_button("Download XML", icon=viser.Icon.DOWNLOAD,
                                       hint="the running tree's XML")
        self.apply.on_click(lambda _: self._post(self._load_text, self.editor.value, EDITOR_FILE))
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

    def _load_text(self, xml: str, file_name: str) -> None:
        try:
            self.session.load_tree(xml, file_name=file_name)
        except BTError as exc:
            self._show_result(markup.diagnostics_html(exc.diagnostics, xml))
            return
        self._loaded(file_name)

    def _load_file(self, name: str) -> None:
        path = TREES / name
        try:
            self.session.load_tree_file(path)
        except BTError as exc:
            self._show_result(markup.diagnostics_html(exc.diagnostics, path.read_text()))
            return
        self._loaded(name)

    def _loaded(self, name: str) -> None:
        self._show_result(markup.message_html(f"Applied {name}: now running "
                                              f"{self.session.behavior_tree.tree_id}"))
        self.editor.value = self.session.behavior_tree_xml or ""
        self._invalidate()

    def _revert(self) -> None:
        self.editor.value = self.session.behavior_tree_xml or ""
        self._show_result("")

    def _on_pick(self, event: viser.GuiEvent) -> None:
        if event.client is None or self.picker.value == PICK_PROMPT:
            return  # set by the server, not picked by a user
        self._post(self._load_file, self.picker.value)

    def _on_upload(self, _event: viser.GuiEvent) -> None:
        uploaded = self.upload.value
        try:
            xml = uploaded.content.decode("utf-8")
        except UnicodeDecodeError as exc:
            self._show_result(markup.diagnostics_html(
                [Diagnostic(f"not UTF-8 text ({exc.reason} at byte {exc.start})", uploaded.name)]))
            return
        self.editor.value = xml
        self._post(self._load_text, xml, uploaded.name)

    def _on_download(self, event: viser.GuiEvent) -> None:
        with self.loop.lock:
            xml = self.session.behavior_tree_xml
            source = self.session.behavior_tree_source
        if event.client is None or not xml:
            return
        name = Path(source).name if source and not source.startswith("<") else "tree.xml"
        event.client.send_file_download(name, xml.encode("utf-8"), save_immediately=True)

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
            snapshot, events = watch.tree.snapshot(statistics=watch.stats), watch.log.events
        self._set("header", self.header,
                  markup.header_html(snapshot, session.behavior_tree_source))
        self._set("diagram", self.diagram,
                  markup.diagram_svg(snapshot, self.layout.value) if snapshot else "")
        self._set("blackboard", self.blackboard, markup.blackboard_html(snapshot))
        self._set("changes", self.changes, markup.status_log_html(
            events, LOG_LENGTH, hide_resets=self.hide_resets.value))
