"""The BT panel's markup: diagram layout and colours from real tree snapshots, escaping of
everything that comes from a user's file, blackboard table, status log, error display."""

from __future__ import annotations

import math
import re

import lxml.html
import pytest

from app import bt_diagram as markup
from core.bt import ActionNodeBase, BehaviorTreeFactory, BTError, NodeStatus
from core.bt.monitor import StatusChangeLog, TreeStatistics

XML = """<root BTCPP_format="4">
  <BehaviorTree ID="Demo">
    <Sequence name="main">
      <Fallback>
        <Fail name="fails"/>
        <Succeed name="succeeds"/>
      </Fallback>
      <SetBlackboard output_key="goal" value="kitchen"/>
      <Busy name="busy"/>
      <Succeed name="never_reached"/>
    </Sequence>
  </BehaviorTree>
</root>"""

EVIL = '<script>alert(1)</script>'
EVIL_XML = """<root BTCPP_format="4">
  <BehaviorTree ID="&lt;b&gt;tree&lt;/b&gt;">
    <Sequence name="&lt;script&gt;alert(1)&lt;/script&gt;">
      <SetBlackboard output_key="k&lt;i&gt;" value="&lt;img src=x onerror=alert(2)&gt;"/>
      <Succeed name="&quot; onmouseover=&quot;alert(3)"/>
    </Sequence>
  </BehaviorTree>
</root>"""


class Busy(ActionNodeBase):
    """Runs for ever."""

    def tick(self) -> NodeStatus:
        return NodeStatus.RUNNING

    def halt(self) -> None:
        pass


def factory() -> BehaviorTreeFactory:
    f = BehaviorTreeFactory()
    f.register_simple_action("Fail", lambda node: NodeStatus.FAILURE)
    f.register_simple_action("Succeed", lambda node: NodeStatus.SUCCESS)
    f.register_node_type("Busy", Busy)
    return f


def ticked(xml: str = XML, ticks: int = 3):
    tree = factory().create_tree_from_text(xml)
    stats, log = TreeStatistics(tree), StatusChangeLog(tree)
    for _ in range(ticks):
        tree.tick_once()
    return tree, stats, log


def boxes_by_name(svg: str) -> dict[str, lxml.html.HtmlElement]:
    doc = lxml.html.fromstring(svg)
    return {g.get("data-name"): g for g in doc.iter("g") if "bt-node" in (g.get("class") or "")}


def test_statuses_colour_the_boxes():
    tree, stats, _ = ticked()
    svg = markup.diagram_svg(tree.snapshot(statistics=stats))
    g = boxes_by_name(svg)
    assert set(g) == {n.name for n in tree.nodes}
    assert g["main"].get("data-status") == "RUNNING"
    assert g["busy"].get("data-status") == "RUNNING"
    # a finished child of a running Sequence keeps its result ...
    assert g["Fallback"].get("data-status") == "SUCCESS"
    # ... the Fallback resets its children when it succeeds: IDLE, last result faded
    fails, succeeds = g["fails"], g["succeeds"]
    assert fails.get("data-status") == "IDLE" and fails.get("data-last") == "FAILURE"
    assert succeeds.get("data-status") == "IDLE" and succeeds.get("data-last") == "SUCCESS"
    rect = fails.find("rect")
    assert rect.get("fill") == markup.STATUS_COLOURS["FAILURE"][1]
    assert float(rect.get("fill-opacity")) == markup.FADED_OPACITY
    assert rect.get("stroke") == markup.STATUS_COLOURS["IDLE"][0]
    assert g["busy"].find("rect").get("fill") == markup.STATUS_COLOURS["RUNNING"][1]
    assert g["Fallback"].find("rect").get("fill") == markup.STATUS_COLOURS["SUCCESS"][1]
    never = g["never_reached"]
    assert never.get("data-status") == "IDLE" and never.get("data-last") == ""
    assert never.find("rect").get("fill") == markup.STATUS_COLOURS["IDLE"][1]


def test_tick_counts_are_shown():
    tree, stats, _ = ticked(ticks=3)
    g = boxes_by_name(markup.diagram_svg(tree.snapshot(statistics=stats)))
    # the Fallback succeeded on the first tick and the Sequence (memory-less in v4) re-ticks it
    assert "3×" in g["busy"].text_content()
    assert "3×" in g["main"].text_content()
    assert "0×" in g["never_reached"].text_content()
    assert "3 ticks" in g["busy"].find("title").text


@pytest.mark.parametrize("layout", markup.LAYOUTS)
def test_layout_places_every_node_once_without_overlap(layout):
    tree, stats, _ = ticked()
    snap = tree.snapshot(statistics=stats)
    boxes = (markup.layout_outline(snap) if layout == "outline" else markup.layout_top_down(snap))
    assert set(boxes) == {n.uid for n in tree.nodes}
    items = list(boxes.values())
    for i, a in enumerate(items):
        for b in items[i + 1:]:
            apart = (a.x + a.w <= b.x or b.x + b.w <= a.x or
                     a.y + a.h <= b.y or b.y + b.h <= a.y)
            assert apart, (a, b)
    svg = markup.diagram_svg(snap, layout)
    assert svg.count("<path ") == len(tree.nodes) - 1  # one edge per child


def test_outline_layout_indents_children_below_parents():
    tree, stats, _ = ticked()
    snap = tree.snapshot(statistics=stats)
    boxes = markup.layout_outline(snap)
    for n in tree.nodes:
        for c in n.children:
            assert boxes[c.uid].y > boxes[n.uid].y
            assert boxes[c.uid].x == pytest.approx(boxes[n.uid].x + markup.INDENT)
    right = {round(b.x + b.w, 3) for b in boxes.values()}
    assert right == {markup.OUTLINE_WIDTH - markup.MARGIN}  # tick counts line up


def test_top_down_layout_centres_parents_over_children():
    tree, stats, _ = ticked()
    boxes = markup.layout_top_down(tree.snapshot(statistics=stats))
    leaves = [n for n in tree.nodes if not n.children]
    xs = [boxes[n.uid].x for n in leaves]
    assert xs == sorted(xs) and len(set(xs)) == len(xs)  # leaves left to right, in order
    for n in tree.nodes:
        if n.children:
            first, last = boxes[n.children[0].uid], boxes[n.children[-1].uid]
            assert boxes[n.uid].x == pytest.approx((first.x + last.x) / 2)
            assert all(boxes[c.uid].y > boxes[n.uid].y for c in n.children)


def test_unknown_layout_is_refused():
    tree, stats, _ = ticked()
    with pytest.raises(ValueError, match="layout must be one of"):
        markup.diagram_svg(tree.snapshot(), "sideways")


def assert_inert(fragment: str) -> None:
    """No script element and no event-handler attribute anywhere in ``fragment``."""
    doc = lxml.html.fromstring(f"<div>{fragment}</div>")
    for el in doc.iter():
        assert el.tag != "script", fragment
        for attr in el.attrib:
            assert not attr.lower().startswith("on"), (el.tag, attr, fragment)
    assert "<script" not in fragment.lower()
    assert not re.search(r"<img", fragment, re.I)


@pytest.mark.parametrize("layout", markup.LAYOUTS)
def test_names_from_the_file_are_escaped(layout):
    tree, stats, log = ticked(EVIL_XML, ticks=1)
    snap = tree.snapshot(statistics=stats)
    svg = markup.diagram_svg(snap, layout)
    assert_inert(svg)
    assert "&lt;script&gt;" in svg
    g = boxes_by_name(svg)
    assert EVIL in g  # the name survives as text, whole
    assert '" onmouseover="alert(3)' in g  # a quote in a name stays inside the attribute
    for fragment in (markup.blackboard_html(snap), markup.status_log_html(log.events),
                     markup.header_html(snap, '<img src=x onerror="alert(4)">.xml')):
        assert_inert(fragment)
    bb = markup.blackboard_html(snap)
    assert "k&lt;i&gt;" in bb and "&lt;img src=x onerror=alert(2)&gt;" in bb
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in markup.status_log_html(log.events)


def test_blackboard_table_lists_entries():
    tree, stats, _ = ticked()
    html = markup.blackboard_html(tree.snapshot(statistics=stats))
    doc = lxml.html.fromstring(html)
    rows = [[td.text_content() for td in tr.findall("td")] for tr in doc.iter("tr")][1:]
    assert ["goal", "kitchen", "str"] in rows
    assert "no blackboard" in markup.blackboard_html(None)


def test_format_value_shortens_and_serialises():
    assert markup.format_value({"x": 1.5, "y": [1, 2]}) == '{"x":1.5,"y":[1,2]}'
    assert markup.format_value("a" * 100, 10) == "a" * 9 + "…"
    assert markup.format_value(None) == "null"


def test_status_log_is_newest_first():
    tree, stats, log = ticked(ticks=1)
    html = markup.status_log_html(log.events)
    doc = lxml.html.fromstring(html)
    lines = [d.text_content() for d in doc.findall("div")]
    events = list(log.events)
    assert len(lines) == len(events) > 3
    assert events[-1].path in lines[0] and events[0].path in lines[-1]
    assert "IDLE" in lines[-1] and "RUNNING" in lines[-1]  # the root started first
    assert len(lxml.html.fromstring(markup.status_log_html(events, limit=2)).findall("div")) == 2
    assert "no status changes" in markup.status_log_html([])


def test_diagnostics_show_line_column_and_caret():
    bad = XML.replace("<Succeed name=\"succeeds\"/>", "<Sucseed name=\"succeeds\"/>")
    with pytest.raises(BTError) as info:
        factory().create_tree_from_text(bad, file_name="<editor>")
    (d,) = info.value.diagnostics
    html = markup.diagnostics_html(info.value.diagnostics, bad)
    assert f"line {d.line}" in html and d.line == 6
    if d.column:
        assert f"column {d.column}" in html
    text = lxml.html.fromstring(html).text_content()
    assert "Sucseed" in text and "Not applied" in text
    pre = lxml.html.fromstring(html).find(".//pre").text_content().splitlines()
    assert pre[0].startswith("   6 | ")
    source_line = bad.splitlines()[5]
    caret_at = pre[1].index("^") - len("     | ")
    assert caret_at == d.column - 1
    assert source_line[caret_at] == "<"  # the caret points at the element
    assert_inert(html)


def test_diagnostics_escape_messages():
    from core.bt import Diagnostic
    html = markup.diagnostics_html([Diagnostic(EVIL, "<f>.xml", 1, 2, "<n>")], "<x/>")
    assert_inert(html)
    assert "&lt;f&gt;.xml" in html and "&lt;n&gt;" in html
    assert markup.diagnostics_html([]) == ""


def test_status_log_can_hide_resets_to_idle():
    tree, stats, log = ticked(ticks=2)
    events = list(log.events)
    kept = [e for e in events if e.current is not NodeStatus.IDLE]
    assert 0 < len(kept) < len(events)
    html = markup.status_log_html(events, hide_resets=True)
    lines = [d.text_content() for d in lxml.html.fromstring(html).findall("div")]
    assert len(lines) == len(kept)
    assert not any(line.rstrip().endswith("IDLE") for line in lines)


def test_diagnostics_count_the_problems_the_loader_did_not_list():
    """20 000 unknown nodes: the loader lists 20 and counts the rest; the page says 20000."""
    from core.bt import BehaviorTreeFactory

    bad = '<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>' + "<Foo/>" * 20_000 + "</Sequence></BehaviorTree></root>"
    with pytest.raises(BTError) as info:
        BehaviorTreeFactory().create_tree_from_text(bad)
    exc = info.value
    html = markup.diagnostics_html(exc.diagnostics, bad, unlisted=exc.more)
    assert f"{exc.total} problems" in html and exc.total >= 20_000
    assert f"… and {exc.total - markup.MAX_DIAGNOSTICS_SHOWN} more problems" in html
    assert len(html) < 50_000


def test_poses_and_paths_are_shown_as_x_y_yaw():
    q = {"x": 0.0, "y": 0.0, "z": math.sin(math.pi / 4), "w": math.cos(math.pi / 4)}  # yaw 90°
    stamped = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "map"},
               "pose": {"position": {"x": 4.6, "y": 3.9, "z": 0.0}, "orientation": q}}
    assert markup.format_value(stamped) == "x 4.60, y 3.90, yaw 90.0° (map)"
    path = {"header": {"frame_id": "map"}, "poses": [
        {"header": {}, "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": q}},
        {"header": {}, "pose": {"position": {"x": 3.0, "y": 4.0, "z": 0.0}, "orientation": q}}]}
    assert markup.format_value(path, 160) == \
        "2 poses (map), 5.00 m: from x 0.00, y 0.00 to x 3.00, y 4.00"
    assert markup.format_value(0.123456) == "0.1235"


def test_the_header_shows_a_project_file_relative_to_the_project():
    from app.bt_panel import shown_source
    from core.paths import TREES

    assert shown_source(str(TREES / "a.xml")) == "trees/a.xml"
    assert shown_source("/somewhere/else/b.xml") == "b.xml"
    assert shown_source("<editor>") == "<editor>"
