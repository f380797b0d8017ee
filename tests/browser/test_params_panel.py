"""The Params tab in a real (headless) Chromium, as rqt_reconfigure is used: pick
/controller_server, edit FollowPath.desired_linear_vel, Apply, and the running node has the new
value; a value the node refuses shows the reason under the field and the running value stays;
a value outside the slider's range never reaches the node (the gate says why, under the field
too); a value set from Python shows up in the panel; Dump downloads YAML that loads back."""

from __future__ import annotations

import pytest
from support import poll

from core.io.params import load_params, parameters_for

pytestmark = pytest.mark.browser

NODE = "/controller_server"
PARAM = "FollowPath.desired_linear_vel"


def running_value(workbench, name: str = PARAM) -> float:
    with workbench.loop.lock:
        return workbench.session.get_parameters(NODE, [name])[0]


def row(workbench):
    return workbench.params_panel._rows.get(PARAM)


def value_box(page, workbench):
    """The number box beside the parameter's slider (viser puts the slider's id on its root)."""
    uuid = row(workbench).widget._impl.uuid
    return page.locator(f"[id='{uuid}'] ~ div input")


def note(page, workbench) -> str:
    """The text under the parameter's field (type, range, description, refusal)."""
    return page.locator(f".param-caption[data-param='{PARAM}']").inner_text()


@pytest.fixture(scope="module")
def params_tab(page, workbench):
    """The Params tab showing /controller_server with its FollowPath folder open."""
    page.get_by_role("tab", name="Params").click()
    page.get_by_role("button", name="Apply", exact=True).wait_for()
    dropdown = page.locator(f"[id='{workbench.params_panel.node._impl.uuid}']")
    dropdown.click()
    page.get_by_role("option", name=NODE, exact=True).click()
    poll(lambda: workbench.params_panel.node.value == NODE and row(workbench) is not None)
    folder = page.get_by_text("FollowPath", exact=True)
    folder.click()  # the controller has many parameters: its folders start folded
    value_box(page, workbench).wait_for(timeout=10_000)
    return page


def test_edit_and_apply_changes_the_running_node(params_tab, workbench):
    page = params_tab
    assert running_value(workbench) == 0.5
    assert "Cruise speed (m/s)" in note(page, workbench)  # description, type and range shown
    assert "double" in note(page, workbench) and "0.0 to 10.0" in note(page, workbench)
    box = value_box(page, workbench)
    box.fill("0.3")
    poll(lambda: workbench.params_panel.pending.get(PARAM) == 0.3)  # the edit reached us
    assert running_value(workbench) == 0.5  # nothing changes before Apply
    page.get_by_role("button", name="Apply", exact=True).click()
    poll(lambda: running_value(workbench) == 0.3)
    poll(lambda: "applied 1 parameter to /controller_server" in page.locator(".params-result").inner_text())
    with workbench.loop.lock:  # the controller plugin itself runs on the new value
        assert workbench.session.nav.controller_server.controllers["FollowPath"].params.desired_linear_vel == 0.3
    box.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_params_applied.png")


def test_a_refused_value_shows_its_reason_and_the_old_value_stays(params_tab, workbench):
    page = params_tab
    before = running_value(workbench)
    box = value_box(page, workbench)
    box.fill("3")  # in the slider's range, above the controller's max_linear_vel 1.2
    poll(lambda: workbench.params_panel.pending.get(PARAM) == 3.0)
    page.get_by_role("button", name="Apply", exact=True).click()
    poll(lambda: "refused" in note(page, workbench))
    text = note(page, workbench)
    assert "refused 3.0" in text and "max_linear_vel" in text and PARAM in text
    assert "nothing changed" in page.locator(".params-result").inner_text()
    assert running_value(workbench) == before
    poll(lambda: box.input_value() == f"{before}")  # the field shows the running value again
    box.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_params_refused.png")


def test_out_of_range_never_reaches_the_node(params_tab, workbench):
    page = params_tab
    before = running_value(workbench)
    box = value_box(page, workbench)
    box.fill("50")  # beyond the slider's 0..10: the message gate refuses it
    poll(lambda: "outside the range 0.0 to 10.0" in note(page, workbench))
    assert "not sent; the value stays" in note(page, workbench)
    assert running_value(workbench) == before
    assert PARAM not in workbench.params_panel.pending
    poll(lambda: box.input_value() == f"{before}")
    page.screenshot(path="/tmp/navlab_params_out_of_range.png")


def test_a_value_set_from_python_shows_in_the_panel(params_tab, workbench):
    page = params_tab
    with workbench.loop.lock:
        result = workbench.session.set_parameters(NODE, {PARAM: 0.42})
    assert result[0].successful
    box = value_box(page, workbench)
    poll(lambda: box.input_value() == "0.42")
    assert workbench.params_panel.pending == {}


def test_dump_downloads_yaml_that_loads_back(params_tab, workbench, tmp_path):
    page = params_tab
    page.get_by_text("Dump / Load", exact=True).click()
    with page.expect_download(timeout=10_000) as info:
        page.get_by_role("button", name="Dump", exact=True).click()
    download = info.value
    assert download.suggested_filename == "controller_server.yaml"
    path = tmp_path / download.suggested_filename
    download.save_as(path)
    block = parameters_for(load_params(path), NODE)
    assert block[PARAM] == running_value(workbench)
    with workbench.loop.lock:
        results = workbench.session.load_parameters(path)
    assert [r.node for r in results] == [NODE] and results[0].result.successful


def test_load_applies_an_uploaded_file_and_lists_each_node(params_tab, workbench):
    page = params_tab
    text = ("controller_server:\n  ros__parameters:\n    FollowPath:\n"
            "      desired_linear_vel: 0.35\n      desired_linear_velocity: 0.1\n")
    upload = page.locator(f"[id='file_upload_{workbench.params_panel.load._impl.uuid}']")
    upload.set_input_files(files=[{"name": "slow.yaml", "mimeType": "application/x-yaml",
                                   "buffer": text.encode()}])
    poll(lambda: running_value(workbench) == 0.35)
    result = page.locator(".params-load")
    poll(lambda: "/controller_server: applied" in result.inner_text())
    shown = result.inner_text()
    # the misspelt name is reported with the upload's label (never a path) and its line
    assert "<upload slow.yaml>:5: node '/controller_server' has no parameter" in shown
    assert "did you mean 'FollowPath.desired_linear_vel'" in shown
    poll(lambda: value_box(page, workbench).input_value() == "0.35")
    result.scroll_into_view_if_needed()
    page.screenshot(path="/tmp/navlab_params_loaded.png")
