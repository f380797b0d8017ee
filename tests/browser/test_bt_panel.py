"""The BT tab in a real (headless) Chromium: a good tree applied from the editor is drawn and
coloured as it ticks; a bad one shows its error with the line and leaves the running tree (and
its colours) alone; pause freezes the view and "Step one tick" ticks once; Revert, the file
picker, upload and download work."""

from __future__ import annotations

import time

import pytest
from support import poll

from app.bt_diagram import STATUS_COLOURS
from core.paths import TREES

pytestmark = pytest.mark.browser

SQUARE_XML = """<root BTCPP_format="4">
  <BehaviorTree ID="Square">
    <Repeat num_cycles="-1">
      <Sequence name="Side">
        <DriveFor name="Ahead" speed="0.2" duration="0.6"/>
        <Turn name="Left" angle="0.8" angular_speed="1.0"/>
        <WaitFor name="Rest" seconds="0.3"/>
      </Sequence>
    </Repeat>
  </BehaviorTree>
</root>
"""
BAD_LINE = 5  # the line of the misspelt node below
BAD_XML = SQUARE_XML.replace('<DriveFor name="Ahead"', '<DriveFar name="Ahead"').replace(
    "Square", "Broken")

BOX_JS = """(sel) => Array.from(document.querySelectorAll(sel)).map(g => ({
    name: g.dataset.name, status: g.dataset.status, last: g.dataset.last,
    fill: g.querySelector('rect').getAttribute('fill'),
    computed: getComputedStyle(g.querySelector('rect')).fill}))"""


def boxes(page) -> list[dict]:
    return page.evaluate(BOX_JS, ".bt-diagram g.bt-node")


def shown_tree(page) -> str | None:
    return page.evaluate("() => document.querySelector('.bt-diagram')?.dataset.tree ?? null")


def rgb(hex_colour: str) -> str:
    r, g, b = (int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
    return f"rgb({r}, {g}, {b})"


def current_tree(workbench):
    with workbench.loop.lock:
        return workbench.session.behavior_tree


def open_bt_tab(page) -> None:
    page.get_by_role("tab", name="BT").click()
    page.get_by_role("button", name="Apply", exact=True).wait_for()


def apply_xml(page, workbench, xml: str) -> None:
    editor = page.locator("textarea.mantine-Textarea-input")  # its label is not linked
    editor.fill(xml)
    poll(lambda: workbench.bt_panel.editor.value == xml)  # the text reached the server
    page.get_by_role("button", name="Apply", exact=True).click()


@pytest.fixture(scope="module")
def square(page, workbench):
    """The Square tree applied from the editor, running at 1×."""
    workbench.set_speed(1.0)
    open_bt_tab(page)
    apply_xml(page, workbench, SQUARE_XML)
    poll(lambda: (t := current_tree(workbench)) is not None and t.tree_id == "Square")
    poll(lambda: shown_tree(page) == "Square")
    return current_tree(workbench)


def test_good_tree_is_drawn_and_coloured_as_it_ticks(page, workbench, square):
    names = {b["name"] for b in boxes(page)}
    assert names == {"Repeat", "Side", "Ahead", "Left", "Rest"}
    assert "Applied" in page.locator(".bt-message").inner_text()
    seen: dict[str, set[str]] = {}

    def statuses_cycled():
        """Ahead, Left and Rest each to be seen RUNNING and later faded to SUCCESS"""
        for b in boxes(page):
            seen.setdefault(b["name"], set()).add(b["status"] + ":" + b["last"])
            if b["status"] == "RUNNING":  # the browser really paints it orange
                assert b["computed"] == rgb(STATUS_COLOURS["RUNNING"][1]), b
        return all({"RUNNING:", "RUNNING:SUCCESS"} & seen.get(n, set()) for n in
                   ("Ahead", "Left", "Rest")) and any(
            "IDLE:SUCCESS" in seen.get(n, set()) or "SUCCESS:SUCCESS" in seen.get(n, set())
            for n in ("Ahead", "Left"))

    poll(statuses_cycled, timeout=20.0, interval=0.15)
    assert {"RUNNING:", "RUNNING:SUCCESS"} & seen["Side"]
    page.screenshot(path="/tmp/navlab_bt_running.png")
    # the log lists the changes of this tree, and the header counts its ticks
    assert "Ahead" in page.locator(".bt-log").inner_text()
    assert "Square" in page.locator(".bt-header").inner_text()
    with workbench.loop.lock:
        assert square.tick_count > 10


def test_bad_tree_shows_its_line_and_the_old_tree_keeps_running(page, workbench, square):
    ticks_before = square.tick_count
    apply_xml(page, workbench, BAD_XML)
    error = page.locator(".bt-errors")
    error.wait_for(timeout=10_000)
    text = error.inner_text()
    assert f"line {BAD_LINE}" in text and "DriveFar" in text and "Not applied" in text
    assert f"{BAD_LINE:4d} |" in text  # the offending line is quoted under the message
    error.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_bt_error.png")
    # the running tree is untouched and goes on ticking; the diagram keeps its colours
    assert current_tree(workbench) is square
    poll(lambda: square.tick_count > ticks_before + 20)
    assert shown_tree(page) == "Square"
    poll(lambda: any(b["status"] == "RUNNING" and b["computed"] ==
                     rgb(STATUS_COLOURS["RUNNING"][1]) for b in boxes(page)))
    # Revert puts the running tree's XML back into the editor and clears the error
    page.get_by_role("button", name="Revert", exact=True).click()
    poll(lambda: workbench.bt_panel.editor.value == SQUARE_XML)
    poll(lambda: page.locator(".bt-errors").count() == 0)


def test_pause_freezes_the_view_and_step_ticks_once(page, workbench, square):
    step = page.get_by_role("button", name="Step one tick", exact=True)
    assert step.is_disabled()
    workbench.set_speed(0.0)
    try:
        poll(lambda: step.is_enabled())
        time.sleep(0.5)  # the last refresh before the pause lands
        frozen = page.inner_html(".bt-diagram")
        with workbench.loop.lock:
            ticks = square.tick_count
        time.sleep(1.0)
        assert page.inner_html(".bt-diagram") == frozen
        step.click()
        poll(lambda: square.tick_count == ticks + 1)
        poll(lambda: f"tick {ticks + 1}" in page.locator(".bt-header").inner_text())
        time.sleep(0.5)
        assert square.tick_count == ticks + 1
    finally:
        workbench.set_speed(1.0)
    poll(lambda: not step.is_enabled())


def test_upload_then_download_round_trip(page, workbench, square):
    xml = SQUARE_XML.replace("Square", "Uploaded").replace('seconds="0.3"', 'seconds="0.4"')
    page.locator("input[type=file]").set_input_files(
        files=[{"name": "my_tree.xml", "mimeType": "text/xml", "buffer": xml.encode()}])
    poll(lambda: (t := current_tree(workbench)) is not None and t.tree_id == "Uploaded")
    poll(lambda: shown_tree(page) == "Uploaded")
    assert workbench.session.behavior_tree_source == "<upload my_tree.xml>"  # a label, not a path
    with page.expect_download(timeout=10_000) as info:
        page.get_by_role("button", name="Download XML", exact=True).click()
    download = info.value
    assert download.suggested_filename == "my_tree.xml"
    assert open(download.path(), encoding="utf-8").read() == xml


def test_picker_loads_a_file_of_trees(page, workbench, square):
    page.get_by_label("Tree file").click()
    page.get_by_role("option", name="teach_sequence_vs_reactive.xml", exact=True).click()
    poll(lambda: (t := current_tree(workbench)) is not None and t.tree_id == "ReactiveDrive")
    poll(lambda: shown_tree(page) == "ReactiveDrive")
    expected = (TREES / "teach_sequence_vs_reactive.xml").read_text()
    poll(lambda: workbench.bt_panel.editor.value == expected)
    poll(lambda: any(b["name"] == "DriveWhileClear" and b["status"] == "RUNNING"
                     for b in boxes(page)))
    page.screenshot(path="/tmp/navlab_bt_picker.png")


def test_top_down_layout_is_readable_and_the_editor_monospaced(page, workbench, square):
    """Nav2's default tree top-down: boxes at their own size (not shrunk to the panel), in a box
    that scrolls; the header names the file relative to the project; the editor is monospaced
    and tall; a refused text is listed with numbers and its error line highlighted."""
    open_bt_tab(page)
    workbench.bt_panel.pick("navigate_w_replanning_and_recovery.xml")
    poll(lambda: shown_tree(page) == "NavigateWReplanningAndRecovery")
    layout = workbench.bt_panel.layout
    layout.value = "top-down"
    workbench.bt_panel._invalidate()
    try:
        poll(lambda: page.locator(".bt-diagram-scroll svg[height]").count() == 1)
        sizes = page.evaluate("""() => Array.from(document.querySelectorAll('.bt-diagram g.bt-node rect'))
            .map(r => { const b = r.getBoundingClientRect(); return [b.width, b.height]; })""")
        assert len(sizes) > 20
        assert min(w for w, _ in sizes) >= 100 and min(h for _, h in sizes) >= 28
        scroll = page.evaluate("""() => { const d = document.querySelector('.bt-diagram-scroll');
            return [d.scrollWidth, d.clientWidth]; }""")
        assert scroll[0] > scroll[1] > 200          # wider than the panel: it scrolls
        header = page.locator(".bt-header").inner_text()
        assert "trees/navigate_w_replanning_and_recovery.xml" in header and "/work" not in header
        font = page.evaluate("() => getComputedStyle(document.querySelector("
                             "'textarea.mantine-Textarea-input')).fontFamily")
        height = page.locator("textarea.mantine-Textarea-input").bounding_box()["height"]
        assert "mono" in font.lower() and height > 300
        page.locator(".bt-diagram-scroll").scroll_into_view_if_needed()
        page.screenshot(path="/tmp/m2shots/bt_top_down.png")
        apply_xml(page, workbench, BAD_XML)
        marked = page.locator(".bt-errors .bt-err-line")
        marked.wait_for(timeout=10_000)
        assert marked.inner_text().strip().startswith(f"{BAD_LINE} ")
        # ... and the editor's own line numbers mark that line in red
        gutter = page.locator(".bt-gutter-mark")
        gutter.wait_for(timeout=10_000)
        assert gutter.inner_text().strip() == str(BAD_LINE)
        numbers = page.locator(".bt-gutter div div").all_inner_texts()
        assert [n.strip() for n in numbers[:3]] == ["1", "2", "3"]
        assert len(numbers) == len(BAD_XML.split("\n"))
        page.locator(".bt-errors").scroll_into_view_if_needed()
        page.screenshot(path="/tmp/m2shots/bt_error.png")
        page.get_by_role("button", name="Revert", exact=True).click()
        poll(lambda: page.locator(".bt-gutter-mark").count() == 0)   # Revert clears the mark
    finally:
        layout.value = "outline"
        workbench.bt_panel._invalidate()
