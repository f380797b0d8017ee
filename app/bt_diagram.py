"""Markup for the BT panel: a tree snapshot (``core.bt.snapshot``, schema navlab.bt.snapshot/1)
drawn as an SVG diagram of boxes and edges, the blackboard as a table, the status-change log
and load errors.

Everything here is a pure function from data to an HTML string for viser's ``gui.add_html``.
Node names, IDs, ports, blackboard values and error messages come from user files, so every
piece of text goes through :func:`esc` (HTML-escaped, quotes included) and no element carries
an event handler. Boxes carry ``data-uid``, ``data-status`` and ``data-last`` attributes so
tests (and users' devtools) can read the state without parsing colours.

Every piece is bounded, whatever the tree: a tree of more than ``MAX_DIAGRAM_NODES`` nodes is
drawn as its outline (the levels nearest the root; a box whose children are left out says
how many nodes it hides, and a note says "N nodes: showing the outline"), texts and tooltips
are clipped, and the blackboard table shows at most ``MAX_BLACKBOARD_ROWS`` entries. So the
markup sent to every page stays under about a megabyte even for a 100 000-node tree.
"""

from __future__ import annotations

import collections
import html
import json
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

# (stroke, fill) per status; IDLE boxes take the fill of their last result, faded.
STATUS_COLOURS: dict[str, tuple[str, str]] = {
    "SUCCESS": ("#2e7d32", "#a5d6a7"),
    "RUNNING": ("#e65100", "#ffb74d"),
    "FAILURE": ("#c62828", "#ef9a9a"),
    "IDLE": ("#9e9e9e", "#f0f0f0"),
    "SKIPPED": ("#bdbdbd", "#fafafa"),
}
FADED_OPACITY = 0.35  # fill opacity of an IDLE box's last result

LAYOUTS = ("outline", "top-down")
TD_MAX_HEIGHT_VH = 60  # the top-down diagram's scrolling box, in viewport heights

# outline layout (one row per node, indented by depth): fits the narrow side panel
OUTLINE_WIDTH = 440
ROW_H, ROW_GAP, INDENT, MARGIN = 24, 5, 16, 6
# top-down layout (Groot's default): layers by depth, leaves side by side
TD_BOX_W, TD_BOX_H, TD_GAP_X, TD_GAP_Y = 128, 40, 10, 26
CHAR_W = 6.6  # average glyph width of 11 px sans-serif, for truncating text

MAX_DIAGRAM_NODES = 300     # boxes drawn; a larger tree shows its outline
MAX_BLACKBOARD_ROWS = 200   # blackboard entries shown, over all blackboards
MAX_TEXT_CHARS = 200        # any one name, path or value in the markup
MAX_TOOLTIP_PORTS = 8
MAX_TOOLTIP_CHARS = 120   # one tooltip line
MAX_DIAGNOSTICS_SHOWN = 20  # load errors listed; the rest are counted
MAX_MESSAGE_CHARS = 500     # one error message
EXCERPT_CHARS = 200         # the quoted source line (a window around the column)


def esc(text: Any) -> str:
    """``text`` as HTML text or attribute content (``<>&"'`` escaped)."""
    return html.escape(str(text), quote=True)


def megabytes(n: float) -> str:
    """A byte count for people: ``1.0 MB``."""
    return f"{n / 1e6:.1f} MB"


def clip(text: str, max_chars: int) -> str:
    """``text`` shortened to ``max_chars`` characters with an ellipsis."""
    if max_chars < 2:
        return "…" if text else ""
    return text if len(text) <= max_chars else text[:max_chars - 1] + "…"


@dataclass(frozen=True)
class Box:
    """Where one node's box is drawn (SVG user units)."""

    uid: int
    x: float
    y: float
    w: float
    h: float


def _depths(snapshot: dict) -> list[tuple[dict, int]]:
    """(node, depth) in depth-first order from the root (the snapshot's own order is
    depth-first already, but we walk ``children`` so a reordered snapshot still draws)."""
    by_uid = {n["uid"]: n for n in snapshot["nodes"]}
    out: list[tuple[dict, int]] = []
    seen: set[int] = set()
    stack = [(snapshot["root_uid"], 0)]
    while stack:
        uid, depth = stack.pop()
        if uid in seen or uid not in by_uid:
            continue
        seen.add(uid)
        node = by_uid[uid]
        out.append((node, depth))
        stack.extend((c, depth + 1) for c in reversed(node["children"]))
    return out


def layout_outline(snapshot: dict, width: float = OUTLINE_WIDTH) -> dict[int, Box]:
    """One row per node in depth-first order, indented by depth; all boxes end at the right
    margin so tick counts line up."""
    boxes = {}
    for row, (node, depth) in enumerate(_depths(snapshot)):
        x = MARGIN + depth * INDENT
        boxes[node["uid"]] = Box(node["uid"], x, MARGIN + row * (ROW_H + ROW_GAP),
                                 max(width - MARGIN - x, 40.0), ROW_H)
    return boxes


def layout_top_down(snapshot: dict) -> dict[int, Box]:
    """Layers by depth; leaves take consecutive slots left to right and every parent is
    centred over its first and last child (a simple tidy-tree layout)."""
    by_uid = {n["uid"]: n for n in snapshot["nodes"]}
    centre: dict[int, float] = {}
    depth_of: dict[int, int] = {}
    next_slot = [0]

    def place(uid: int, depth: int) -> None:
        depth_of[uid] = depth
        kids = [c for c in by_uid[uid]["children"] if c in by_uid and c not in depth_of]
        if not kids:
            centre[uid] = next_slot[0] * (TD_BOX_W + TD_GAP_X)
            next_slot[0] += 1
            return
        for c in kids:
            place(c, depth + 1)
        centre[uid] = (centre[kids[0]] + centre[kids[-1]]) / 2

    if snapshot["root_uid"] in by_uid:
        place(snapshot["root_uid"], 0)
    return {uid: Box(uid, MARGIN + cx, MARGIN + depth_of[uid] * (TD_BOX_H + TD_GAP_Y),
                     TD_BOX_W, TD_BOX_H)
            for uid, cx in centre.items()}


def _box_style(node: dict) -> tuple[str, str, float, str]:
    """(stroke, fill, fill opacity, text colour) for a node's status."""
    status = node["status"]
    stroke, fill = STATUS_COLOURS.get(status, STATUS_COLOURS["IDLE"])
    if status == "IDLE":
        last = node.get("last_result")
        if last in STATUS_COLOURS:
            return stroke, STATUS_COLOURS[last][1], FADED_OPACITY, "#616161"
        return stroke, fill, 1.0, "#616161"
    return stroke, fill, 1.0, "#212121"


def _subtitle(node: dict) -> str:
    """The node's type when its name differs from it, else its kind (Action, Control, …)."""
    return node["registration_id"] if node["name"] != node["registration_id"] else node["kind"]


def _tooltip(node: dict) -> str:
    lines = [f"{node['path']}  ({node['registration_id']}, {node['kind']})",
             f"status {node['status']}, last result {node.get('last_result') or '—'}, "
             f"{node['tick_count']} ticks"]
    ports = list(node.get("ports", {}).items())
    lines += [f"{k} = {v}" for k, v in ports[:MAX_TOOLTIP_PORTS]]
    if len(ports) > MAX_TOOLTIP_PORTS:
        lines.append(f"… and {len(ports) - MAX_TOOLTIP_PORTS} more ports")
    src = node.get("source") or {}
    if src.get("line"):
        lines.append(f"{src.get('file', '')}:{src['line']}")
    return "\n".join(clip(str(line), MAX_TOOLTIP_CHARS) for line in lines)


def _node_svg(node: dict, box: Box, compact: bool, hidden: int = 0) -> str:
    stroke, fill, opacity, ink = _box_style(node)
    last = node.get("last_result") or ""
    dash = ' stroke-dasharray="4 3"' if node["status"] in ("IDLE", "SKIPPED") else ""
    width = 2.2 if node["status"] == "RUNNING" else 1.4
    ticks = f"{node['tick_count']}×" + (f" +{hidden}" if hidden else "")
    collapsed = f' data-hidden="{hidden}"' if hidden else ""
    parts = [
        f'<g class="bt-node" data-uid="{int(node["uid"])}" data-status="{esc(node["status"])}"'
        f' data-last="{esc(last)}" data-name="{esc(clip(str(node["name"]), MAX_TEXT_CHARS))}"'
        f'{collapsed}>',
        f"<title>{esc(_tooltip(node))}</title>",
        f'<rect x="{box.x:.1f}" y="{box.y:.1f}" width="{box.w:.1f}" height="{box.h:.1f}" '
        f'rx="5" fill="{fill}" fill-opacity="{opacity}" stroke="{stroke}" '
        f'stroke-width="{width}"{dash}/>',
    ]
    if compact:  # one line: name, type in grey, tick count right-aligned
        ty = box.y + box.h / 2 + 4
        room = int((box.w - 12 - CHAR_W * (len(ticks) + 1)) / CHAR_W)
        name = clip(node["name"], max(room, 3))
        sub_room = room - len(name) - 1
        sub = clip(_subtitle(node), sub_room) if sub_room >= 4 else ""
        parts.append(f'<text x="{box.x + 6:.1f}" y="{ty:.1f}" fill="{ink}">'
                     f'<tspan font-weight="600">{esc(name)}</tspan>'
                     + (f'<tspan fill="#757575" font-size="10"> {esc(sub)}</tspan>' if sub else "")
                     + "</text>")
        parts.append(f'<text x="{box.x + box.w - 6:.1f}" y="{ty:.1f}" fill="{ink}" '
                     f'text-anchor="end" font-size="10">{esc(ticks)}</text>')
    else:  # two lines, centred: name; type and tick count
        cx, room = box.x + box.w / 2, int((box.w - 8) / CHAR_W)
        name = esc(clip(node["name"], room))
        parts.append(f'<text x="{cx:.1f}" y="{box.y + 16:.1f}" fill="{ink}" '
                     f'text-anchor="middle" font-weight="600">{name}</text>')
        parts.append(f'<text x="{cx:.1f}" y="{box.y + 31:.1f}" fill="#757575" '
                     f'text-anchor="middle" font-size="10">'
                     f'{esc(clip(_subtitle(node), room - len(ticks) - 3))} · {esc(ticks)}</text>')
    parts.append("</g>")
    return "".join(parts)


def _edge_svg(parent: Box, child: Box, compact: bool) -> str:
    if compact:  # elbow from the parent's left edge down to the child's middle
        x0, y0 = parent.x + INDENT / 2, parent.y + parent.h
        y1 = child.y + child.h / 2
        d = f"M{x0:.1f},{y0:.1f} V{y1:.1f} H{child.x:.1f}"
    else:  # from the bottom centre of the parent to the top centre of the child
        x0, y0 = parent.x + parent.w / 2, parent.y + parent.h
        x1, y1 = child.x + child.w / 2, child.y
        ym = (y0 + y1) / 2
        d = f"M{x0:.1f},{y0:.1f} V{ym:.1f} H{x1:.1f} V{y1:.1f}"
    return f'<path d="{d}" fill="none" stroke="#9e9e9e" stroke-width="1.2"/>'


def outline_cut(root: int, children: Mapping[int, Sequence[int]], limit: int = MAX_DIAGRAM_NODES
                ) -> tuple[dict[int, list[int]], dict[int, int]]:
    """The outline of a tree of more than ``limit`` nodes: at most ``limit`` nodes nearest
    the root (opened breadth-first), each with the children it keeps, and for each node that
    keeps fewer children than it has, how many nodes it hides. ``children`` maps every uid to
    its children's uids."""
    order, seen, stack = [], {root}, [root]
    while stack:  # pre-order walk, for the subtree sizes
        uid = stack.pop()
        order.append(uid)
        kids = [c for c in children.get(uid, ()) if c not in seen]
        seen.update(kids)
        stack.extend(reversed(kids))
    sizes: dict[int, int] = {}
    for uid in reversed(order):
        sizes[uid] = 1 + sum(sizes.get(c, 0) for c in children.get(uid, ()))
    kept: dict[int, list[int]] = {root: []}
    hidden: dict[int, int] = {}
    queue = collections.deque([root])
    while queue:
        uid = queue.popleft()
        kids = [c for c in children.get(uid, ()) if c in sizes and c not in kept]
        shown = kids[:max(0, limit - len(kept))]
        left = sum(sizes[c] for c in kids[len(shown):])
        if left:
            hidden[uid] = left
        kept[uid] = shown
        for c in shown:
            kept[c] = []
            queue.append(c)
    return kept, hidden


def outline_view(snapshot: dict, limit: int = MAX_DIAGRAM_NODES) -> tuple[dict, dict[int, int]]:
    """``snapshot`` cut to its outline (:func:`outline_cut`) and the hidden counts."""
    by_uid = {n["uid"]: n for n in snapshot["nodes"]}
    children = {uid: [c for c in n["children"] if c in by_uid] for uid, n in by_uid.items()}
    if snapshot["root_uid"] not in by_uid:
        return dict(snapshot, nodes=[]), {}
    kept, hidden = outline_cut(snapshot["root_uid"], children, limit)
    return dict(snapshot, nodes=[dict(by_uid[u], children=k) for u, k in kept.items()]), hidden


def _outline_note(total: int, shown: int) -> str:
    return (f'<div class="bt-diagram-note" style="font-size:0.8em;color:#616161">'
            f"{total} nodes: showing the outline ({shown} nearest the root; a box marked "
            f"+N hides N nodes)</div>")


def diagram_svg(snapshot: dict, layout: str = "outline", limit: int = MAX_DIAGRAM_NODES, *,
                hidden: Mapping[int, int] | None = None, total: int | None = None) -> str:
    """The tree of ``snapshot`` as an inline SVG, coloured by status, with tick counts.

    ``layout`` is ``"outline"`` (indented rows, for the narrow side panel) or ``"top-down"``
    (layered, Groot's look; drawn at its own size in a box that scrolls both ways). Over ``limit`` nodes, only the
    outline nearest the root is drawn (:func:`outline_view`). A caller that cut the tree
    itself passes the snapshot of the outline, ``hidden`` (nodes hidden under each box) and
    ``total`` (the whole tree's node count)."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    hidden = dict(hidden or {})
    total = len(snapshot["nodes"]) if total is None else total
    if len(snapshot["nodes"]) > limit:
        snapshot, hidden = outline_view(snapshot, limit)
    compact = layout == "outline"
    boxes = layout_outline(snapshot) if compact else layout_top_down(snapshot)
    if not boxes:
        return '<div class="bt-diagram"><em>empty tree</em></div>'
    width = max(b.x + b.w for b in boxes.values()) + MARGIN
    height = max(b.y + b.h for b in boxes.values()) + MARGIN
    by_uid = {n["uid"]: n for n in snapshot["nodes"]}
    edges = [_edge_svg(boxes[uid], boxes[c], compact)
             for uid in boxes for c in by_uid[uid]["children"] if c in boxes]
    nodes = [_node_svg(by_uid[uid], box, compact, hidden.get(uid, 0))
             for uid, box in boxes.items()]
    note = _outline_note(total, len(boxes)) if total > len(boxes) else ""
    tree_id = esc(clip(str(snapshot["tree_id"]), MAX_TEXT_CHARS))
    if compact:  # the outline fits the panel's width
        size, box = f'width="100%" style="max-width:{width:.0f}px;', ""
    else:  # top-down at its own size, scrolled in both directions (never shrunk to the panel)
        size = f'width="{width:.0f}" height="{height:.0f}" style="'
        box = (f' style="overflow:auto;max-height:{TD_MAX_HEIGHT_VH}vh;'
               'border:1px solid #e0e0e0;border-radius:4px"')
    return (f'<div class="bt-diagram" data-tree="{tree_id}" data-nodes="{total}">{note}'
            f'<div class="bt-diagram-scroll"{box}>'
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width:.0f} {height:.0f}" '
            f'{size}font-family:sans-serif;font-size:11px;display:block">'
            + "".join(edges) + "".join(nodes) + "</svg></div></div>")


def status_badge(status: str) -> str:
    """A coloured status word (HTML)."""
    stroke, fill = STATUS_COLOURS.get(status, STATUS_COLOURS["IDLE"])
    return (f'<span style="background:{fill};border:1px solid {stroke};border-radius:3px;'
            f'padding:0 3px">{esc(status)}</span>')


def header_html(snapshot: dict | None, source: str | None) -> str:
    """One line: tree ID, file, root status and tick count."""
    if snapshot is None:
        return '<div class="bt-header"><em>no behavior tree loaded</em></div>'
    return (f'<div class="bt-header" style="font-size:0.85em;overflow-wrap:anywhere">'
            f'<b>{esc(clip(str(snapshot["tree_id"]), MAX_TEXT_CHARS))}</b> from '
            f'<code>{esc(clip(source or "?", MAX_TEXT_CHARS))}</code> · '
            f'root {status_badge(snapshot["root_status"])} · '
            f'tick {int(snapshot["tick_count"])} · '
            f't {snapshot["stamp_ns"] / 1e9:.2f} s</div>')


def _pose_text(pose: Any) -> str | None:
    """"x 1.20, y 3.40, yaw 90.0°" for a geometry_msgs Pose (or PoseStamped) as a dict."""
    frame = ""
    if isinstance(pose, dict) and isinstance(pose.get("pose"), dict) and "header" in pose:
        frame = f" ({pose['header'].get('frame_id', '')})" if isinstance(pose["header"], dict) else ""
        pose = pose["pose"]
    try:
        p, q = pose["position"], pose["orientation"]
        x, y = float(p["x"]), float(p["y"])
        qx, qy, qz, qw = (float(q[k]) for k in "xyzw")
    except (TypeError, KeyError, ValueError):
        return None
    yaw = math.degrees(math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))
    return f"x {x:.2f}, y {y:.2f}, yaw {yaw:.1f}°{frame}"


def _readable(value: Any) -> str | None:
    """Poses as x, y, yaw; a Path as its length and ends; a list of poses as its count and
    ends; floats rounded. None when ``value`` is none of these."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        if (text := _pose_text(value)) is not None:
            return text
        poses = value.get("poses")
        if isinstance(poses, list) and "header" in value:
            return _poses_text(poses, " (" + str(value["header"].get("frame_id", "")) + ")"
                               if isinstance(value["header"], dict) else "")
    if isinstance(value, list) and value and _pose_text(value[0]) is not None:
        return _poses_text(value, "")
    return None


def _poses_text(poses: list, frame: str) -> str:
    if not poses:
        return f"0 poses{frame}"
    first, last = _pose_text(poses[0]), _pose_text(poses[-1])
    if first is None or last is None:
        return f"{len(poses)} poses{frame}"
    ends = first.split(", yaw")[0], last.split(", yaw")[0]
    length = 0.0
    points = []
    for pose in poses:
        inner = pose.get("pose", pose) if isinstance(pose, dict) else pose
        try:
            points.append((float(inner["position"]["x"]), float(inner["position"]["y"])))
        except (TypeError, KeyError, ValueError):
            break
    for (ax, ay), (bx, by) in zip(points, points[1:]):
        length += math.hypot(bx - ax, by - ay)
    return f"{len(poses)} poses{frame}, {length:.2f} m: from {ends[0]} to {ends[1]}"


def format_value(value: Any, max_chars: int = 80) -> str:
    """A blackboard value (already JSON-ready) as short text: poses as x, y, yaw, paths as
    their length and ends, floats to 4 significant digits, anything else as compact JSON."""
    readable = _readable(value)
    if readable is not None:
        return clip(readable, max_chars)
    if isinstance(value, str):
        text = value
    else:
        try:
            text = json.dumps(value, separators=(",", ":"), ensure_ascii=False)
        except (TypeError, ValueError):
            text = repr(value)
    return clip(text, max_chars)


def blackboard_html(snapshot: dict | None) -> str:
    """Every blackboard of the snapshot as a table: key, value, type."""
    if snapshot is None or not snapshot["blackboards"]:
        return '<div class="bt-blackboard"><em>no blackboard</em></div>'
    out = ['<div class="bt-blackboard" style="font-size:0.75em">']
    rows = 0
    blackboards = snapshot["blackboards"]
    for shown, bb in enumerate(blackboards):
        if rows >= MAX_BLACKBOARD_ROWS:
            left = len(blackboards) - shown
            out.append(f"<div><em>… and {left} more blackboard{'s' if left > 1 else ''}</em></div>")
            break
        out.append(_blackboard_title(bb))
        entries = sorted(bb["entries"].items())
        if not entries:
            out.append("<div><em>empty</em></div>")
            continue
        room = MAX_BLACKBOARD_ROWS - rows
        out.append(_blackboard_table(entries[:room]))
        rows += min(room, len(entries))
        if len(entries) > room:
            out.append(f"<div><em>… and {len(entries) - room} more entries</em></div>")
    out.append("</div>")
    return "".join(out)


def _blackboard_title(bb: dict) -> str:
    title = esc(clip(str(bb["tree_id"]), MAX_TEXT_CHARS))
    if bb["path"]:
        title += f" — {esc(clip(str(bb['path']), MAX_TEXT_CHARS))}"
    remaps = clip(", ".join(f"{k}→{v}" for k, v in list(bb["remappings"].items())[:20]),
                  MAX_TEXT_CHARS)
    return f"<div><b>{title}</b>{' (' + esc(remaps) + ')' if remaps else ''}</div>"


def _blackboard_table(entries: list[tuple[str, dict]]) -> str:
    rows = [f'<tr style="border-top:1px solid #e0e0e0">'
            f"<td><code>{esc(clip(str(key), MAX_TEXT_CHARS))}</code></td>"
            f'<td style="overflow-wrap:anywhere">{esc(format_value(entry["value"], 160))}</td>'
            f"<td>{esc(clip(str(entry['type']), 80))}</td></tr>" for key, entry in entries]
    return ('<table style="width:100%;border-collapse:collapse">'
            "<tr><th align=left>key</th><th align=left>value</th><th align=left>type</th></tr>"
            + "".join(rows) + "</table>")


def status_log_html(events: Sequence[Any], limit: int = 200, height_px: int = 160,
                    hide_resets: bool = False) -> str:
    """The most recent ``limit`` status changes, newest first, in a scrolling box. ``events``
    are ``core.bt.monitor.StatusChange`` objects (oldest first) or their ``to_dict()``;
    ``hide_resets`` leaves out the changes to IDLE (a parent resetting its children)."""
    dicts = [ev if isinstance(ev, dict) else ev.to_dict() for ev in events]
    if hide_resets:
        dicts = [d for d in dicts if d["current_status"] != "IDLE"]
    rows = []
    for d in dicts[-limit:][::-1]:
        rows.append(f'<div><code>{d["stamp_ns"] / 1e9:9.3f}</code> '
                    f'{esc(clip(str(d["path"]), MAX_TEXT_CHARS))} '
                    f'{status_badge(d["previous_status"])} → {status_badge(d["current_status"])}'
                    "</div>")
    body = "".join(rows) or "<em>no status changes yet</em>"
    return (f'<div class="bt-log" style="font-size:0.75em;max-height:{height_px}px;'
            f'overflow-y:auto;line-height:1.6">{body}</div>')


def _excerpt(lines: Sequence[str], line: int, column: int) -> str:
    """Line ``line`` of the text (a window of ``EXCERPT_CHARS`` around ``column`` when it is
    long) and a caret under the column."""
    if not 1 <= line <= len(lines):
        return ""
    text = lines[line - 1].expandtabs(4)
    col = max(column, 1) - 1 if column else 0
    start = max(0, col - EXCERPT_CHARS // 2) if col >= EXCERPT_CHARS - 1 else 0
    prefix = "…" if start else ""
    shown = prefix + clip(text[start:], EXCERPT_CHARS)
    caret = " " * (len(prefix) + col - start) + "^" if column else ""
    return (f'<pre style="margin:2px 0;font-size:0.9em;overflow-x:auto">'
            f"{line:4d} | {esc(shown)}\n"
            + (f"     | {esc(caret)}" if caret else "") + "</pre>")


def _diagnostic_item(d: Any, lines: Sequence[str], source: str | None) -> str:
    where = esc(clip(str(d.file), MAX_TEXT_CHARS))
    if d.line:
        where += f", line {int(d.line)}" + (f", column {int(d.column)}" if d.column else "")
    node = f" [{esc(clip(str(d.node), MAX_TEXT_CHARS))}]" if d.node else ""
    quote = d.line and (source is None or d.file == source)
    return (f"<li><b>{where}</b>{node}: {esc(clip(str(d.message), MAX_MESSAGE_CHARS))}"
            f"{_excerpt(lines, d.line, d.column) if quote else ''}</li>")


def diagnostics_html(diagnostics: Iterable[Any], xml: str = "", source: str | None = None,
                     limit: int = MAX_DIAGNOSTICS_SHOWN, unlisted: int = 0) -> str:
    """Load errors: one entry per ``core.bt.Diagnostic`` (file, line, column, node, message),
    each with the offending line of ``xml`` and a caret under the column; the first
    ``limit`` of them, then "and K more". With ``source``, only diagnostics of that file
    quote ``xml`` (an included file's line is not in it). ``unlisted`` counts problems the
    loader found but did not list (``BTError.more``)."""
    diagnostics = list(diagnostics)
    if not diagnostics:
        return ""
    lines = xml.splitlines() if any(d.line for d in diagnostics[:limit]) else []
    items = [_diagnostic_item(d, lines, source) for d in diagnostics[:limit]]
    more = len(diagnostics) - len(items) + unlisted
    if more:
        items.append(f"<li><em>… and {more} more problem{'s' if more > 1 else ''}</em></li>")
    n = len(diagnostics) + unlisted
    marked = {int(d.line) for d in diagnostics[:limit]
              if d.line and (source is None or d.file == source)}
    listing = numbered_listing_html(lines, marked) if lines and marked else ""
    return ('<div class="bt-errors" style="color:#b71c1c;background:#ffebee;'
            'border:1px solid #ef9a9a;border-radius:4px;padding:4px 6px;font-size:0.8em;'
            'overflow-wrap:anywhere;box-sizing:border-box;max-width:100%;overflow-x:auto">'
            f"<b>Not applied</b> — the running tree is unchanged. {n} "
            f"problem{'s' if n > 1 else ''}:<ul style=\"margin:2px 0;padding-left:18px\">"
            + "".join(items) + "</ul>" + listing + "</div>")


LISTING_CONTEXT = 12  # lines listed before the first and after the last marked line


def numbered_listing_html(lines: Sequence[str], marked: set[int], height_px: int = 260) -> str:
    """The lines around the ``marked`` ones (1-based), numbered, in a monospaced box that
    scrolls, the marked lines highlighted (plain markup: no script scrolls it)."""
    first = max(1, min(marked) - LISTING_CONTEXT)
    last = min(len(lines), max(marked) + LISTING_CONTEXT)
    rows = [f'<div class="bt-listing-note" style="color:#616161">lines {first}–{last} of '
            f"{len(lines)}</div>"]
    for number in range(first, last + 1):
        style = ' class="bt-err-line" style="background:#ffcdd2;font-weight:bold"' \
            if number in marked else ""
        rows.append(f'<div{style}><span style="color:#9e9e9e;user-select:none">{number:4d} '
                    f"</span>{esc(clip(lines[number - 1].expandtabs(4), EXCERPT_CHARS))}</div>")
    return (f'<div class="bt-listing" style="font-family:monospace;white-space:pre;color:#212121;'
            f'background:#fff;border:1px solid #ef9a9a;margin-top:4px;max-height:{height_px}px;'
            f'overflow:auto;font-size:0.95em;line-height:1.4">' + "".join(rows) + "</div>")


def message_html(text: str, ok: bool = True) -> str:
    """A one-line notice (green when ``ok``, red otherwise)."""
    colour = "#1b5e20" if ok else "#b71c1c"
    return f'<div class="bt-message" style="color:{colour};font-size:0.8em">{esc(text)}</div>'
