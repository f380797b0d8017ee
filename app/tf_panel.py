"""The TF tab: the tree of frames drawn as ``ros2 run tf2_tools view_frames`` draws it (parent
above child, each edge labelled with its broadcaster and rate, static edges dashed), a sentence
on who decides map → odom in this scenario, the frames table, and a live
``lookup_transform(target, source, Time())`` between two frames the user picks.

Picking a frame in either dropdown highlights its axes in the 3D view."""

from __future__ import annotations

import html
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


NODE_W, NODE_H, SLOT_W, LEVEL_H = 100, 24, 108, 78  # px of the tree diagram
STATIC_COLOUR, DYNAMIC_COLOUR = "#8e44ad", "#1f5f99"


def tree_layout(frames: dict[str, FrameInfo], names: list[str]) -> dict[str, tuple[float, int]]:
    """Frame → (x slot, depth): leaves take consecutive slots left to right (children sorted
    by name, as in :func:`frame_tree_order`), a parent sits above the middle of its children."""
    order = frame_tree_order(frames, names)
    children: dict[str, list[str]] = {}
    depth = dict(order)
    for frame, _ in order:
        info = frames.get(frame)
        if info is not None and info.parent in depth and depth[info.parent] < depth[frame]:
            children.setdefault(info.parent, []).append(frame)
    out: dict[str, tuple[float, int]] = {}
    next_slot = 0.0

    def place(frame: str) -> float:
        nonlocal next_slot
        kids = children.get(frame, [])
        if kids:
            xs = [place(k) for k in kids]
            x = (xs[0] + xs[-1]) / 2
        else:
            x, next_slot = next_slot, next_slot + 1
        out[frame] = (x, depth[frame])
        return x

    for frame, d in order:
        if frame not in out and (frame not in frames or frames[frame].parent not in depth
                                 or d == 0):
            place(frame)
    return out


def _rate_text(info: FrameInfo) -> str:
    return "static" if info.is_static else f"{info.rate:.1f} Hz"


def tf_tree_svg(frames: dict[str, FrameInfo], names: list[str]) -> str:
    """The frames as a top-down tree in SVG (the diagram view_frames writes to frames.pdf)."""
    layout = tree_layout(frames, names)
    if not layout:
        return "<p><i>no frames yet</i></p>"
    slots = max(x for x, _ in layout.values()) + 1
    levels = max(d for _, d in layout.values()) + 1
    width, height = int(slots * SLOT_W + 8), int(levels * LEVEL_H - LEVEL_H + NODE_H + 8)

    def centre(frame: str) -> tuple[float, float]:
        x, d = layout[frame]
        return 4 + x * SLOT_W + SLOT_W / 2, 4 + d * LEVEL_H + NODE_H / 2

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" font-family="sans-serif" class="tf-tree" '
             f'style="display:block;max-width:none">']
    for frame, info in frames.items():
        if frame not in layout or info.parent not in layout:
            continue
        (x1, y1), (x2, y2) = centre(info.parent), centre(frame)
        colour = STATIC_COLOUR if info.is_static else DYNAMIC_COLOUR
        dash = ' stroke-dasharray="4 3"' if info.is_static else ""
        parts.append(f'<line x1="{x1:.0f}" y1="{y1 + NODE_H / 2:.0f}" x2="{x2:.0f}" '
                     f'y2="{y2 - NODE_H / 2:.0f}" stroke="{colour}" stroke-width="1.5"{dash}>'
                     f'<title>{html.escape(info.parent)} → {html.escape(frame)}: '
                     f'{html.escape(info.broadcaster)}, {_rate_text(info)}</title></line>')
        lx, ly = x2 if abs(x2 - x1) > 1 else x2 + 3, y2 - NODE_H / 2 - 22
        anchor = "middle" if abs(x2 - x1) > 1 else "start"
        parts.append(f'<text class="tf-edge" x="{lx:.0f}" y="{ly:.0f}" font-size="8.5" '
                     f'text-anchor="{anchor}" fill="{colour}">'
                     f'<tspan x="{lx:.0f}" dy="0">{html.escape(info.broadcaster)}</tspan>'
                     f'<tspan x="{lx:.0f}" dy="10">{_rate_text(info)}</tspan></text>')
    for frame in layout:
        cx, cy = centre(frame)
        root = frame not in frames
        parts.append(f'<g class="tf-node" data-frame="{html.escape(frame)}">'
                     f'<rect x="{cx - NODE_W / 2:.0f}" y="{cy - NODE_H / 2:.0f}" width="{NODE_W}" '
                     f'height="{NODE_H}" rx="11" fill="{"#fdf2d0" if root else "#eef4fb"}" '
                     f'stroke="#555" stroke-width="1"/>'
                     f'<text x="{cx:.0f}" y="{cy + 4:.0f}" font-size="11" text-anchor="middle">'
                     f'{html.escape(frame)}</text></g>')
    parts.append("</svg>")
    legend = (f'<div style="font-size:0.72em;color:#555">edges: parent → child, broadcaster '
              f'and rate; <span style="color:{DYNAMIC_COLOUR}">solid: /tf</span>, '
              f'<span style="color:{STATIC_COLOUR}">dashed: /tf_static</span></div>')
    box = "overflow-x:auto;max-width:100%;text-align:left;display:block"
    return f'<div style="{box}">{"".join(parts)}</div>{legend}'


AUTHORITY_TEXT = {
    "ground_truth_localization": (
        "the simulator's truth: ground_truth_localization publishes the map → odom that "
        "cancels odometry's drift exactly, so the robot is where the map says (no "
        "localization error). Switch the scenario's localization to amcl to estimate it."),
    "amcl": (
        "amcl's estimate: a particle filter matches /scan against /map and publishes the "
        "map → odom that puts its best pose under the robot; its error is the "
        "localization error (compare the truth on the Localization tab)."),
    "ekf_filter_node": (
        "a robot_localization EKF in world_frame: map fuses absolute poses into map → odom."),
}


def authority_text(frames: dict[str, FrameInfo], fixed: str = "map", odom: str = "odom") -> str:
    """One sentence: who publishes map → odom in the running scenario, and what that means."""
    info = frames.get(odom)
    if info is None or info.parent != fixed:
        return (f"**{fixed} → {odom}**: nobody publishes it (yet); TF cannot place the robot "
                "on the map.")
    what = AUTHORITY_TEXT.get(info.broadcaster,
                              f"published by {info.broadcaster} ({_rate_text(info)}).")
    return f"**Who decides {fixed} → {odom}?** {what}"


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
        gui.add_markdown("**Tree** (as `view_frames` draws it)")
        self.authority = gui.add_markdown("…")
        self.tree = gui.add_html("…")
        self.label_all = gui.add_checkbox(
            "Label every frame in 3D", initial_value=False,
            hint="off: the robot's frames share one label and one set of axes")
        self.label_all.on_update(lambda _: scene.set_label_all_frames(self.label_all.value))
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
            frames = session.tf.frames()
            for handle, content in ((self.table, frames_table(frames, names)),
                                    (self.tree, tf_tree_svg(frames, names)),
                                    (self.authority, authority_text(frames))):
                if handle.content != content:  # only what changed goes to the page
                    handle.content = content
        self._count += 1
