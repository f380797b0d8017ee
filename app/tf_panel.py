"""The TF tab: the tree of frames (as ``ros2 run tf2_tools view_frames`` would describe it) and
a live ``lookup_transform(target, source, Time())`` between two frames the user picks.

Picking a frame in either dropdown highlights its axes in the 3D view."""

from __future__ import annotations

import math

import viser

from core.messages import Time
from core.session import Session
from core.tf import FrameInfo, TransformException

from app.scene import SceneView

TABLE_EVERY = 10   # refreshes between table rebuilds (~2 Hz)
LOOKUP_EVERY = 4   # refreshes between lookups (~5 Hz)
DEFAULT_TARGET, DEFAULT_SOURCE = "map", "base_link"


def frame_tree_order(frames: dict[str, FrameInfo], names: list[str]) -> list[tuple[str, int]]:
    """(frame, depth) in depth-first order from the roots; children sorted by name."""
    children: dict[str, list[str]] = {}
    for info in frames.values():
        children.setdefault(info.parent, []).append(info.frame_id)
    roots = [n for n in names if n not in frames]
    out: list[tuple[str, int]] = []
    seen: set[str] = set()

    def visit(frame: str, depth: int) -> None:
        if frame in seen:  # a loop in the data: show it once
            return
        seen.add(frame)
        out.append((frame, depth))
        for child in sorted(children.get(frame, [])):
            visit(child, depth + 1)

    for root in roots:
        visit(root, 0)
    for name in names:  # frames only reachable through a loop
        visit(name, 0)
    return out


def frames_table(frames: dict[str, FrameInfo], names: list[str]) -> str:
    """Markdown table: frame (indented as a tree), parent, authority, and rate + latest stamp
    ("static" for static frames)."""
    rows = ["| frame | parent | authority | rate, latest stamp |",
            "|---|---|---|---|"]
    for frame, depth in frame_tree_order(frames, names):
        indent = "&nbsp;" * (2 * depth - 2) + "└&nbsp;" if depth else ""
        info = frames.get(frame)
        if info is None:
            rows.append(f"| {indent}**{frame}** | — | — | root |")
            continue
        if info.is_static:
            timing = "static"
        else:
            timing = (f"{info.rate:.1f}&nbsp;Hz, "
                      f"{info.most_recent_transform.seconds():.2f}&nbsp;s")
        rows.append(f"| {indent}{frame} | {info.parent} | {info.broadcaster} | {timing} |")
    return '<div style="font-size: 0.75em">\n\n' + "\n".join(rows) + "\n\n</div>"


def lookup_text(session: Session, target: str, source: str) -> str:
    """The result of ``tf.lookup_transform(target, source, Time())`` as markdown."""
    try:
        t = session.tf.lookup_transform(target, source, Time())
    except TransformException as exc:
        return f"**{type(exc).__name__}**: {exc}"
    p, q = t.transform.translation, t.transform.rotation
    roll, pitch, yaw = (math.degrees(a) for a in q.rpy())
    return (f"`lookup_transform('{target}', '{source}', Time())` at "
            f"t = {t.header.stamp.seconds():.3f} s\n\n"
            f"| | x | y | z |\n|---|---|---|---|\n"
            f"| translation (m) | {p.x:.3f} | {p.y:.3f} | {p.z:.3f} |\n\n"
            f"| | roll | pitch | yaw |\n|---|---|---|---|\n"
            f"| rotation (°) | {roll:.1f} | {pitch:.1f} | {yaw:.1f} |\n\n"
            f"quaternion (x, y, z, w) = ({q.x:.4f}, {q.y:.4f}, {q.z:.4f}, {q.w:.4f})")


class TfPanel:
    """The TF tab's widgets. ``refresh`` runs in the sim-loop thread."""

    def __init__(self, gui: viser.GuiApi, scene: SceneView, session: Session) -> None:
        self.scene = scene
        names = session.tf.all_frame_names()
        self._names = tuple(names)
        self.show_frames = gui.add_checkbox("Show TF axes in 3D", initial_value=True)
        self.show_frames.on_update(lambda _: scene.set_show_tf(self.show_frames.value))
        gui.add_markdown("**Live lookup** (source frame → target frame)")
        self.target = gui.add_dropdown("Target frame", self._options(),
                                       initial_value=self._default(DEFAULT_TARGET))
        self.source = gui.add_dropdown("Source frame", self._options(),
                                       initial_value=self._default(DEFAULT_SOURCE))
        self.lookup = gui.add_markdown("…")
        gui.add_markdown("**Frames** (`tf2` buffer)")
        self.table = gui.add_markdown("…")
        for dropdown in (self.target, self.source):
            dropdown.on_update(lambda _: self._highlight())
        self._highlight()
        self._count = 0

    def _options(self) -> tuple[str, ...]:
        return self._names or ("(no frames yet)",)

    def _default(self, frame: str) -> str:
        return frame if frame in self._names else self._options()[0]

    def _highlight(self) -> None:
        self.scene.highlighted = {self.target.value, self.source.value}

    def refresh(self, session: Session) -> None:
        names = session.tf.all_frame_names()
        if tuple(names) != self._names:
            self._names = tuple(names)
            for dropdown, default in ((self.target, DEFAULT_TARGET), (self.source, DEFAULT_SOURCE)):
                keep = dropdown.value if dropdown.value in names else self._default(default)
                dropdown.options = self._options()
                dropdown.value = keep
        if self._count % LOOKUP_EVERY == 0:
            self.lookup.content = lookup_text(session, self.target.value, self.source.value)
        if self._count % TABLE_EVERY == 0:
            self.table.content = frames_table(session.tf.frames(), names)
        self._count += 1
