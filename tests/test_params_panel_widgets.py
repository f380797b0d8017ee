"""The Params tab without a browser: which widget a descriptor gets, comma lists, escaped
captions, download names; every widget the panel shows is screened by the message gate (a
value the page never offered is refused); Apply is one atomic set through the loop; values set
from Python and a reset show up; an upload is applied from memory under its label."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest

from app.message_gate import Limits, check_value
from app.params_panel import (caption_html, download_name, list_text, parse_list, slider_step,
                              widget_kind)
from app.server import Workbench
from core.parameters import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from core.scenario import Scenario
from core.session import Session

T = ParameterType
SPEED = "FollowPath.desired_linear_vel"


def descriptor(ptype: ParameterType, lo=None, hi=None, step=0, **kw) -> ParameterDescriptor:
    d = ParameterDescriptor(name="x", type=ptype, **kw)
    if lo is not None and ptype is T.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(lo, hi, step)]
    elif lo is not None:
        d.floating_point_range = [FloatingPointRange(lo, hi, step)]
    return d


@pytest.mark.parametrize("d, value, kind", [
    (descriptor(T.PARAMETER_BOOL), True, "checkbox"),
    (descriptor(T.PARAMETER_DOUBLE, 0.0, 2.0), 0.5, "slider"),
    (descriptor(T.PARAMETER_INTEGER, 1, 100), 5, "slider"),
    (descriptor(T.PARAMETER_DOUBLE, 0.0, 1e6), 3.0, "number"),   # too wide for a slider
    (descriptor(T.PARAMETER_DOUBLE), 20.0, "number"),
    (descriptor(T.PARAMETER_DOUBLE), math.inf, "text"),          # a number box cannot hold inf
    (descriptor(T.PARAMETER_STRING), "map", "text"),
    (descriptor(T.PARAMETER_DOUBLE_ARRAY), [0.0], "list"),
    (descriptor(T.PARAMETER_STRING_ARRAY), ["a"], "list"),
])
def test_the_widget_fits_the_descriptor(d, value, kind):
    assert widget_kind(d, value) == kind


def test_slider_steps():
    assert slider_step(descriptor(T.PARAMETER_DOUBLE, 0.0, 2.0)) == 0.01
    assert slider_step(descriptor(T.PARAMETER_DOUBLE, 0.0, 10.0, 0.5)) == 0.5
    assert slider_step(descriptor(T.PARAMETER_INTEGER, 1, 10000)) == 10
    assert slider_step(descriptor(T.PARAMETER_INTEGER, 1, 100)) == 1


def test_lists_are_comma_text_both_ways():
    doubles = descriptor(T.PARAMETER_DOUBLE_ARRAY)
    assert list_text([0.5, 1.0]) == "0.5, 1.0" and list_text([True, False]) == "true, false"
    assert parse_list(" 1, 2.5 ,3e-3", doubles) == ([1.0, 2.5, 0.003], "")
    assert parse_list("", doubles) == ([], "")
    assert parse_list("1, nan", doubles)[0] is None
    value, reason = parse_list("1, two", doubles)
    assert value is None and reason == ("item 2 of 'x': expected a double, got 'two' (write the "
                                        "doubles separated by commas)")
    assert parse_list("TRUE, false", descriptor(T.PARAMETER_BOOL_ARRAY)) == ([True, False], "")
    assert parse_list("a ,b", descriptor(T.PARAMETER_STRING_ARRAY)) == (["a", "b"], "")
    assert parse_list("1, 2.0", descriptor(T.PARAMETER_INTEGER_ARRAY))[0] is None


def test_captions_escape_what_they_show():
    d = descriptor(T.PARAMETER_DOUBLE, 0.0, 2.0, description="<script>x</script>",
                   additional_constraints="a < b", read_only=True)
    text = caption_html(d, "refused '<b>'")
    assert "<script>" not in text and "&lt;script&gt;" in text and "a &lt; b" in text
    assert "read-only" in text and "0.0 to 2.0" in text and "refused &#x27;&lt;b&gt;&#x27;" in text
    assert download_name("/local_costmap/local_costmap") == "local_costmap_local_costmap.yaml"


@pytest.fixture(scope="module")
def bench():
    wb = Workbench(Session(Scenario(people=False)), port=0)
    try:
        yield wb
    finally:
        wb.stop()


def test_every_widget_is_screened_by_the_gate(bench):
    panel, limits = bench.params_panel, Limits()
    with bench.loop.lock:
        assert check_value(panel.node, "/etc/passwd", limits) is not None  # only listed nodes
        assert check_value(panel.node, "/controller_server", limits) is None
        for node in bench.session.list_nodes():
            panel.show_node(node)
            for name, row in panel._rows.items():
                w, d = row.widget, row.descriptor
                if d.read_only:
                    assert check_value(w, row.widget_value(row.shown), limits) == "the control is disabled"
                    continue
                if row.kind == "slider":
                    (bounds,) = d.floating_point_range or d.integer_range
                    assert check_value(w, bounds.to_value + 1, limits) is not None, name
                    assert check_value(w, math.nan, limits) is not None, name
                elif row.kind == "checkbox":
                    assert check_value(w, "true", limits) is not None, name
                elif row.kind in ("text", "list"):
                    assert check_value(w, "x" * (limits.max_text_bytes + 1), limits) is not None, name
                elif row.kind == "number":
                    assert check_value(w, "1", limits) is not None, name
                assert check_value(w, row.widget_value(row.shown), limits) is None, name


def test_apply_is_one_atomic_set_and_python_changes_show(bench):
    panel, session = bench.params_panel, bench.session
    with bench.loop.lock:
        panel.show_node("/controller_server")
        panel._pending.update({SPEED: 0.3, "FollowPath.max_linear_vel": 0.2})  # 0.3 > 0.2: refused
    panel.request_apply()
    with bench.loop.lock:
        session.apply_pending()
        assert session.get_parameters("/controller_server", [SPEED, "FollowPath.max_linear_vel"]) == [0.5, 1.2]
        assert "refused" in panel._rows[SPEED].note.content and panel.pending == {}
        assert panel._rows[SPEED].widget.value == 0.5  # the running value again
        panel._pending[SPEED] = 0.3
    panel.request_apply()
    with bench.loop.lock:
        session.apply_pending()
        assert session.get_parameters("/controller_server", SPEED) == [0.3]
        session.set_parameters("/controller_server", {SPEED: 0.45})
        panel._count = 0
        panel.refresh(session)
        assert panel._rows[SPEED].widget.value == 0.45
        session.reset()  # a new registry: the panel follows it
        panel.refresh(session)
        assert panel._registry is session.parameters and panel._rows[SPEED].widget.value == 0.5


def test_an_upload_is_applied_from_memory_under_its_label(bench):
    panel, session = bench.params_panel, bench.session
    text = b"wheel_odometry:\n  ros__parameters:\n    publish_tf: false\n    publish_tff: true\n"
    before = set(Path(tempfile.gettempdir()).glob("navlab-params-*"))
    with bench.loop.lock:
        panel.load_text(text, "<upload w.yaml>")
        assert session.get_parameters("/wheel_odometry", "publish_tf") == [False]
        shown = panel.load_result.content
        assert "/wheel_odometry: applied" in shown and "&lt;upload w.yaml&gt;:4:" in shown
        panel.load_text(b"wheel_odometry: [\n", "<upload bad.yaml>")
        assert "&lt;upload bad.yaml&gt;" in panel.load_result.content
        assert "navlab-params" not in panel.load_result.content  # no temporary path shown
    assert set(Path(tempfile.gettempdir()).glob("navlab-params-*")) == before  # and none left behind
