"""The page's defences without a browser: the handshake's Origin and token checks, the
screening of every browser message (offered options and ranges, sizes, rates, finite numbers),
the Tree file picker's label → file mapping and in-memory uploads, the bounded BT diagram,
the Nav tools' refusal of non-finite points, and the CLI's exit codes."""

from __future__ import annotations

import asyncio
import math
import sys
import time
import tracemalloc
from types import SimpleNamespace

import msgspec
import pytest
from viser import _messages as vm
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from app import bt_diagram as markup
from app.bt_outline import TreeOutline
from app.bt_panel import MAX_TREE_BYTES, download_name, upload_label
from app.cli import EXIT_BAD_INPUT, EXIT_INTERNAL, build_parser, main
from app.message_gate import Limits, Peer, Refused, TokenBucket, check_value
from app.security import HandshakeGuard, normalize_origin, page_origins
from app.server import Workbench
from core.bt import BehaviorTreeFactory
from core.paths import TREES
from core.session import Session

FAST_S = 3.0  # every refusal arrives within this (generous for a slow CI machine)


# --- helpers ------------------------------------------------------------------------------

class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def encode(message) -> bytes:
    return msgspec.msgpack.encode(message.as_serializable_dict())


def update(handle, value, **extra) -> bytes:
    return encode(vm.GuiUpdateMessage(handle._impl.uuid, {"value": value, **extra}))


def refusal(gate, data: bytes, peer: Peer | None = None) -> str:
    """The text of the gate's refusal of ``data`` (fails if it lets it through)."""
    peer = peer or Peer(gate.limits)
    start = time.monotonic()
    with pytest.raises(Refused) as info:
        gate.screen(peer, data)
    assert time.monotonic() - start < FAST_S
    return str(info.value)


class Opens:
    """Every file the process opens while active (a Python audit hook: it sees ``open``,
    ``Path.read_text`` and ``os.open`` alike)."""

    installed = False
    active: list | None = None

    def __enter__(self) -> list[str]:
        if not Opens.installed:
            sys.addaudithook(Opens._hook)
            Opens.installed = True
        Opens.active = []
        return Opens.active

    def __exit__(self, *exc) -> None:
        Opens.active = None

    @staticmethod
    def _hook(event: str, args: tuple) -> None:
        if event == "open" and Opens.active is not None and isinstance(args[0], (str, bytes)):
            Opens.active.append(str(args[0]))


@pytest.fixture(scope="module")
def wb():
    """A workbench on a free port, its loop not started: tests apply posted commands."""
    bench = Workbench(Session(), port=0)
    try:
        yield bench
    finally:
        bench.stop()


def run_posted(wb: Workbench) -> None:
    with wb.loop.lock:
        wb.session.apply_pending()


def request(path: str = "/", **headers: str) -> Request:
    return Request(path, Headers([(k.replace("_", "-"), v) for k, v in headers.items()]))


class Conn:
    """The one ServerConnection method the guard uses."""

    @staticmethod
    def respond(status, text: str) -> Response:
        return Response(int(status), status.phrase, Headers(), text.encode())


# --- origins and the token ------------------------------------------------------------------

def test_the_page_own_origins_are_accepted_and_others_refused():
    guard = HandshakeGuard("127.0.0.1", (normalize_origin("https://Lab.Example:8443/"),))
    guard.bind(8123)
    for own in ("http://127.0.0.1:8123", "http://localhost:8123", "http://[::1]:8123",
                "HTTP://LOCALHOST:8123", "https://lab.example:8443"):
        assert guard.origin_refusal([own]) is None, own
    for foreign in ("http://evil.example", "http://127.0.0.1:8124", "https://127.0.0.1:8123",
                    "null", "http://localhost.evil.example:8123", "file://"):
        assert guard.origin_refusal([foreign]) == (
            f"navlab: refused a WebSocket from origin {foreign!r}: only the page's own origin "
            f"may connect (start navlab serve with --allow-origin {foreign} to allow it)")
    assert "with no Origin header" in guard.origin_refusal([])
    assert "with 2 Origin headers" in guard.origin_refusal(["http://localhost:8123"] * 2)


def test_before_the_port_is_known_every_websocket_is_refused():
    guard = HandshakeGuard("127.0.0.1")
    upgrade = request(Upgrade="websocket", Origin="http://127.0.0.1:8080")
    assert "refused a WebSocket from origin" in guard.refusal(upgrade)


def test_origins_of_a_named_host_and_the_allow_origin_syntax():
    assert "http://lab.example:9000" in page_origins("lab.example", 9000)
    assert normalize_origin("http://LAB.example:80") == "http://lab.example"
    assert normalize_origin("https://[::1]:8443") == "https://[::1]:8443"
    for bad in ("lab.example:8080", "ftp://lab.example", "http://lab.example/page",
                "http://x:99999", "http://user:pw@lab.example", "*"):
        with pytest.raises(ValueError, match=r"expected an origin like http://lab\.example:8080"
                                             r" \(scheme://host\[:port\], no path\), got "):
            normalize_origin(bad)


def test_the_token_is_required_in_the_query_or_the_cookie():
    guard = HandshakeGuard("0.0.0.0", token="s3cret-token")
    guard.bind(8123)
    origin = "http://localhost:8123"
    cookie = f"{guard.cookie_name}=s3cret-token"
    with_token = request("/?token=s3cret-token", Upgrade="websocket", Origin=origin)
    assert guard.refusal(with_token) is None
    assert guard.refusal(request("/", Upgrade="websocket", Origin=origin, Cookie=cookie)) is None
    assert guard.refusal(request("/", Cookie=f"other=1; {cookie}")) is None
    missing = ("navlab: this page needs its token: open the URL that `navlab serve` printed "
               "(it ends in ?token=...)")
    assert guard.refusal(request("/", Upgrade="websocket", Origin=origin)) == missing
    assert guard.refusal(request("/index.html")) == missing
    assert guard.refusal(request("/", Cookie="navlab-token-9999=s3cret-token")) == missing
    wrong = "navlab: wrong token: open the URL that `navlab serve` printed"
    near_miss = request("/?token=s3cret-tokeN", Upgrade="websocket", Origin=origin)
    assert guard.refusal(near_miss) == wrong
    assert guard.refusal(request("/", Cookie=f"{guard.cookie_name}=guess")) == wrong
    # the right token does not excuse a foreign origin
    assert "refused a WebSocket from origin 'http://evil.example'" in guard.refusal(
        request("/?token=s3cret-token", Upgrade="websocket", Origin="http://evil.example"))


def test_the_guard_answers_403_and_sets_the_cookie_on_the_page():
    guard = HandshakeGuard("0.0.0.0", token="tok")
    guard.bind(8123)
    page = Response(200, "OK", Headers(), b"<html>")
    process = guard.process_request(lambda conn, req: page)
    refused = process(Conn(), request("/"))
    assert refused.status_code == 403 and b"needs its token" in refused.body
    served = process(Conn(), request("/?token=tok"))
    assert served is page
    assert served.headers["Set-Cookie"] == (f"navlab-token-8123=tok; Path=/; HttpOnly; "
                                            "SameSite=Strict")


def test_a_workbench_on_loopback_needs_no_token_and_its_url_says_so(wb):
    assert wb.token is None and wb.url == f"http://localhost:{wb.port}/"
    assert f"http://127.0.0.1:{wb.port}" in wb.guard.origins


# --- what a page may send -------------------------------------------------------------------

def test_an_unlisted_tree_file_is_refused_by_the_gate(wb):
    picker = wb.bt_panel.picker
    assert refusal(wb.gate, update(picker, "../../etc/passwd")) == (
        f"Tree file: '../../etc/passwd' is not one of the {len(picker.options)} options offered")
    assert picker.value == "(pick a file)"
    wb.gate.screen(Peer(wb.gate.limits), update(picker, sorted(wb.bt_panel.offered)[0]))


def test_every_control_takes_only_what_it_offered(wb):
    gate, drive, nav = wb.gate, wb.drive_panel, wb.nav_panel
    cases = [
        (update(drive.v, 5.0), "v (m/s): 5.0 is outside the range 0.0 to 1.2"),
        (update(drive.v, -0.1), "v (m/s): -0.1 is outside the range 0.0 to 1.2"),
        (update(drive.v, "nan"), "v (m/s): expected a number, got str 'nan'"),
        (update(drive.v, True), "v (m/s): expected a number, got bool 'True'"),
        (update(nav.box_size, [0.5, 9.0]), "Box size (m): component 2: 9.0 is outside the "
                                           "range 0.05 to 5.0"),
        (update(nav.box_size, [0.5]), "Box size (m): expected 2 numbers, got '[0.5]'"),
        (update(wb.sim_panel.speed, "10×"), "Speed: '10×' is not one of the 5 options offered"),
        (update(wb.bt_panel.layout, "sideways"), "Layout: 'sideways' is not one of the 2 "
                                                 "options offered"),
        (update(wb.tf_panel.target, "/etc"), "Target frame: '/etc' is not one of the"),
        (update(wb.sim_panel.show_map, "yes"), "Occupancy map on the floor: expected true or "
                                               "false, got 'yes'"),
        (update(wb.bt_panel.step, True), "Step one tick: the control is disabled"),
        (update(wb.bt_panel.run, "click"), "Run: a button sends true, got 'click'"),
        (update(wb.bt_panel.upload, "x"), "Upload XML: navlab takes no values from a "
                                          "GuiUploadButtonHandle from the page"),
        (update(drive.v, 0.5, removed=True), "v (m/s): the page may set only its value, not "
                                             "removed, value"),
        (encode(vm.GuiUpdateMessage("no-such-uuid", {"value": 1})),
         "an update for a control this page does not show"),
    ]
    before = (drive.v.value, nav.box_size.value, wb.sim_panel.speed.value)
    for data, expected in cases:
        assert refusal(gate, data).startswith(expected), expected
    assert (drive.v.value, nav.box_size.value, wb.sim_panel.speed.value) == before
    for data in (update(drive.v, 1.2), update(drive.v, 0), update(nav.box_size, [0.05, 5.0]),
                 update(wb.sim_panel.speed, "5×"), update(wb.bt_panel.run, True)):
        gate.screen(Peer(gate.limits), data)  # the edges of what was offered pass


def test_messages_the_page_never_sends_and_malformed_ones_are_refused(wb):
    gate = wb.gate
    assert refusal(gate, encode(vm.ShareUrlRequest())) == (
        "a ShareUrlRequest message: the navlab page does not use it")
    assert refusal(gate, b"\x93\x01\x02") == (
        "a malformed message: Expected `object`, got `array`")
    bad_camera = camera(position="here")
    assert refusal(gate, bad_camera) == ("a malformed ViewerCameraMessage: Expected `array`, "
                                         "got `str` - at `$.position`")
    assert refusal(gate, "text") == "a text frame (the page sends binary messages)"
    deep = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": "x",
                                   "updates": {"value": 0}})[:-1] + b"\x91" * 50_000 + b"\x00"
    assert refusal(gate, deep) == ("a malformed message: maximum recursion depth exceeded "
                                   "while deserializing an object")


def camera(**override) -> bytes:
    fields = dict(wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, 2.0, 8.0), fov=1.0, near=0.01,
                  far=1000.0, image_height=600, image_width=800, look_at=(2.0, 2.0, 0.0),
                  up_direction=(0.0, 0.0, 1.0))
    mapping = vm.ViewerCameraMessage(**fields).as_serializable_dict()
    mapping.update(override)
    return msgspec.msgpack.encode(mapping)


def test_non_finite_numbers_are_refused_in_any_message(wb):
    gate = wb.gate
    click = vm.ScenePointerMessage("click", (math.nan, 0.0, 5.0), (0.0, 0.0, -1.0),
                                   ((0.5, 0.5),), None)
    assert refusal(gate, encode(click)) == ("a number that is not finite: "
                                            "ScenePointerMessage.ray_origin[0] = nan")
    assert refusal(gate, camera(position=(0.0, math.inf, 1.0))) == (
        "a number that is not finite: ViewerCameraMessage.position[1] = inf")
    node = vm.SceneNodeClickMessage("/nav/tool_surface", None, (0.0, 0.0, 5.0),
                                    (0.0, -math.inf, -1.0), (0.5, 0.5), None)
    assert refusal(gate, encode(node)) == ("a number that is not finite: "
                                           "SceneNodeClickMessage.ray_direction[1] = -inf")
    no_ray = vm.ScenePointerMessage("click", None, None, ((0.5, 0.5),), None)
    assert refusal(gate, encode(no_ray)) == "a click without its ray"
    gate.screen(Peer(gate.limits), camera())


def test_text_and_upload_sizes_are_bounded(wb):
    gate, editor = wb.gate, wb.bt_panel.editor
    assert refusal(gate, update(editor, "x" * 1_000_001)) == (
        "XML: the text is 1.0 MB; the limit is 1.0 MB")
    gate.screen(Peer(gate.limits), update(editor, "é" * 500_000))  # 1 000 000 bytes: the limit
    # a 40 MB editor value: refused unread, with bounded memory
    big = update(editor, "<root/>" * 6_000_000)
    tracemalloc.start()
    text = refusal(gate, big)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert text == "XML: a value of 42.0 MB; the limit is 1.0 MB"
    assert peak < 2_000_000, peak
    assert editor.value == ""

    upload = wb.bt_panel.upload._impl.uuid
    peer = Peer(gate.limits)
    start = vm.FileTransferStartUpload(upload, "t1", "huge.xml", "text/xml", 4, 2_000_000)
    assert refusal(gate, encode(start), peer) == (
        "Upload XML: 'huge.xml' is 2.0 MB; the limit is 1.0 MB")
    part = vm.FileTransferPart(upload, "t1", 0, b"x" * 524_288)
    with pytest.raises(Refused) as info:
        gate.screen(peer, encode(part))
    assert info.value.quiet  # the rest of a refused upload is dropped without more notices
    lying = vm.FileTransferStartUpload(upload, "t2", "small.xml", "text/xml", 2, 10)
    gate.screen(peer, encode(lying))
    gate.screen(peer, encode(vm.FileTransferPart(upload, "t2", 0, b"x" * 10)))
    assert refusal(gate, encode(vm.FileTransferPart(upload, "t2", 1, b"y")), peer) == (
        "a file part for no upload in progress")
    over = vm.FileTransferStartUpload(upload, "t3", "a.xml", "text/xml", 2, 10)
    gate.screen(peer, encode(over))
    assert refusal(gate, encode(vm.FileTransferPart(upload, "t3", 0, b"z" * 11)), peer) == (
        "an upload sent more than the 10 bytes it declared")
    wrong = vm.FileTransferStartUpload(wb.bt_panel.run._impl.uuid, "t4", "a.xml", "x", 1, 1)
    assert refusal(gate, encode(wrong), peer) == "an upload of 'a.xml' to no upload button"


def test_the_message_rate_is_bounded_per_connection(wb):
    clock = FakeClock()
    limits = Limits(messages_per_s=100, message_burst=200)
    peer = Peer(limits, clock=clock)
    data = camera()
    for _ in range(200):
        wb.gate.screen(peer, data)
    assert refusal(wb.gate, data, peer) == ("too many messages from this page "
                                            "(over 100 a second)")
    clock.t += 0.0501  # 5 more tokens
    for _ in range(5):
        wb.gate.screen(peer, data)
    assert refusal(wb.gate, data, peer).startswith("too many messages")
    other = Peer(limits, clock=clock)  # another page is not slowed by this one
    wb.gate.screen(other, data)


def test_the_byte_rate_is_bounded_per_connection(wb):
    clock = FakeClock()
    peer = Peer(Limits(bytes_per_s=1e6, byte_burst=2e6), clock=clock)
    text = update(wb.bt_panel.editor, "a" * 900_000)
    wb.gate.screen(peer, text)
    wb.gate.screen(peer, text)
    assert refusal(wb.gate, text, peer) == "too much data from this page (over 1.0 MB a second)"
    clock.t += 1.0
    wb.gate.screen(peer, text)


def test_token_bucket():
    clock = FakeClock()
    bucket = TokenBucket(rate=2.0, capacity=3.0, clock=clock)
    assert [bucket.take() for _ in range(4)] == [True, True, True, False]
    clock.t += 0.5
    assert bucket.take() and not bucket.take()
    clock.t += 100.0
    assert bucket.tokens <= 3.0 and bucket.take(3.0) and not bucket.take(0.5)


def test_refusals_resync_the_control_and_are_throttled(wb):
    gate, peer = wb.gate, Peer(wb.gate.limits)
    sent = []
    wb.drive_panel.v._queue_update = lambda name, value: sent.append((name, value))
    try:
        count = gate.refused_count
        for _ in range(10):
            try:
                gate.screen(peer, update(wb.drive_panel.v, 9.0))
            except Refused as refused:
                gate._refused(peer, None, refused)
        assert gate.refused_count == count + 10
        assert sent == [("value", wb.drive_panel.v.value)] * 10
        assert peer.suppressed == 7  # three notices at once, then one a second
        assert gate.recent[-1] == "refused: v (m/s): 9.0 is outside the range 0.0 to 1.2"
    finally:
        del wb.drive_panel.v._queue_update


def test_check_value_of_a_hidden_control(wb):
    handle = wb.drive_panel.w
    handle.visible = False
    try:
        assert check_value(handle, 1.0, Limits()) == "the control is hidden"
    finally:
        handle.visible = True


# --- the Tree file picker, uploads and the editor --------------------------------------------

def test_the_picker_maps_labels_to_listed_files_and_refuses_anything_else(wb):
    panel = wb.bt_panel
    assert panel.offered and all(p.parent == TREES for p in panel.offered.values())
    tree = wb.session.behavior_tree
    for hostile in ("../../etc/passwd", "/etc/passwd", "/proc/self/environ",
                    "..\\..\\etc\\passwd", "nav_to_pose.xml/../../../etc/passwd", 7):
        with Opens() as opened:
            start = time.monotonic()
            panel.pick(hostile)
            run_posted(wb)
        assert time.monotonic() - start < FAST_S
        assert panel.result.content == markup.message_html(
            f"refused: {str(hostile)!r} is not one of the tree files offered", ok=False)
        assert not [p for p in opened if "passwd" in p or "environ" in p], opened
        assert wb.session.behavior_tree is tree and not wb.session._commands
    name = "teach_sequence_vs_reactive.xml"
    with Opens() as opened:
        panel.pick(name)
        run_posted(wb)
    assert wb.session.behavior_tree.tree_id == "ReactiveDrive"
    assert [p for p in opened if p.endswith(".xml")] == [str(TREES / name)]
    assert f"Applied {name}" in panel.result.content


def test_an_upload_is_a_label_and_its_includes_stay_inside_trees(wb, tmp_path):
    panel = wb.bt_panel
    assert upload_label("../../etc/passwd") == "<upload passwd>"
    assert upload_label("C:\\Users\\me\\t.xml") == "<upload t.xml>"
    assert upload_label("<b>.xml") == "<upload _b_.xml>"
    assert len(upload_label("a" * 10_000)) < 80
    assert download_name("<upload my_tree.xml>") == "my_tree.xml"
    assert download_name(str(TREES / "x.xml")) == "x.xml"
    assert download_name("<editor>") == "tree.xml"
    secret = tmp_path / "secret.xml"
    secret.write_text('<root BTCPP_format="4"><BehaviorTree ID="Secret"><AlwaysSuccess/>'
                      "</BehaviorTree></root>")
    xml = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><include path="{secret}"/>'
           '<BehaviorTree ID="Main"><SubTree ID="Secret"/></BehaviorTree></root>')
    tree = wb.session.behavior_tree
    outside = f'include &quot;{secret}&quot; points outside the allowed directories ({TREES})'
    relative = f"included file &quot;secret.xml&quot; not found ({TREES / 'secret.xml'})"
    for include, expected in ((str(secret), outside), ("secret.xml", relative)):
        # as the upload button hands it over: the client's name points at the secret's folder
        panel.upload._impl.value = SimpleNamespace(
            name=str(tmp_path / "evil.xml"), content=xml.replace(str(secret), include).encode())
        with Opens() as opened:
            start = time.monotonic()
            panel._on_upload(None)
            run_posted(wb)
        assert time.monotonic() - start < FAST_S
        assert not [p for p in opened if str(tmp_path) in p], opened
        assert wb.session.behavior_tree is tree
        result = panel.result.content
        assert "<b>&lt;upload evil.xml&gt;, line 1, column 61</b>: " + expected in result
        assert "AlwaysSuccess" not in result  # nothing of the secret file is shown


def test_oversized_editor_text_and_uploads_are_refused(wb):
    panel = wb.bt_panel
    tree = wb.session.behavior_tree
    panel.editor._impl.value = "<root/>" * 300_000  # 2.1 MB, as if set past the gate
    start = time.monotonic()
    panel.apply_editor()
    run_posted(wb)
    assert panel.result.content == markup.message_html(
        "refused: the editor's text is 2.1 MB; the limit is 1.0 MB", ok=False)
    panel.upload._impl.value = SimpleNamespace(name="big.xml", content=b" " * (MAX_TREE_BYTES + 1))
    panel._on_upload(None)
    run_posted(wb)
    assert panel.result.content == markup.message_html(
        "refused: <upload big.xml> is 1.0 MB; the limit is 1.0 MB", ok=False)
    assert time.monotonic() - start < FAST_S
    assert wb.session.behavior_tree is tree
    panel.editor._impl.value = ""


def test_error_excerpts_quote_only_the_loaded_text():
    from core.bt import Diagnostic

    xml = "<root>\n  <Bad/>\n</root>"
    own = Diagnostic("unknown node", "<editor>", 2, 3, "Bad")
    included = Diagnostic("unknown node", "/elsewhere/other.xml", 2, 3, "Bad")
    html = markup.diagnostics_html([own, included], xml, source="<editor>")
    assert html.count("<pre") == 1 and "&lt;Bad/&gt;" in html
    many = [Diagnostic(f"problem {i}", "<editor>", 1, 100_000 + i) for i in range(5000)]
    start = time.monotonic()
    html = markup.diagnostics_html(many, "x" * 200_000, source="<editor>")
    assert time.monotonic() - start < FAST_S
    assert "5000 problems" in html and "… and 4980 more problems" in html
    assert len(html) < 20 * 1200, len(html)


# --- large trees --------------------------------------------------------------------------

def big_tree_xml(groups: int = 990, leaves: int = 99, name: str = "") -> str:
    body = "".join(f'<Sequence name="group{g}{name}">' + '<AlwaysSuccess/>' * leaves
                   + "</Sequence>" for g in range(groups))
    return (f'<root BTCPP_format="4"><BehaviorTree ID="Big"><Sequence name="top">{body}'
            "</Sequence></BehaviorTree></root>")


@pytest.fixture(scope="module")
def big_tree():
    tree = BehaviorTreeFactory().create_tree_from_text(big_tree_xml(name="x" * 300))
    tree.tick_once()
    return tree


def test_a_large_tree_gets_a_bounded_outline(big_tree):
    total = len(big_tree.nodes)
    assert total == 1 + 990 * 100
    start = time.monotonic()
    tracemalloc.start()
    outline = TreeOutline(big_tree)
    for layout in markup.LAYOUTS:
        snapshot = outline.snapshot()
        svg = outline.diagram(snapshot, layout)
        assert len(svg) < 1_000_000, len(svg)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert time.monotonic() - start < 10 * FAST_S
    assert peak < 60_000_000, peak
    assert len(snapshot["nodes"]) == markup.MAX_DIAGRAM_NODES
    assert f"{total} nodes: showing the outline ({markup.MAX_DIAGRAM_NODES} nearest the root" in svg
    assert svg.count('class="bt-node"') == markup.MAX_DIAGRAM_NODES
    # the root keeps 299 groups; each is collapsed over its 99 leaves; the root hides the rest
    assert outline.hidden[big_tree.root_node.uid] == (990 - 299) * 100
    assert svg.count('data-hidden="99"') == 299
    # the refresh cost no longer grows with the tree
    start = time.monotonic()
    outline.diagram(outline.snapshot(), "outline")
    assert time.monotonic() - start < 0.5


def test_a_full_snapshot_of_a_large_tree_is_cut_too(big_tree):
    svg = markup.diagram_svg(big_tree.snapshot())
    assert len(svg) < 1_000_000 and "99001 nodes: showing the outline" in svg
    small = markup.diagram_svg(big_tree.snapshot(), limit=10**6)
    assert "showing the outline" not in small


def test_the_bt_panel_draws_a_large_tree_as_its_outline(wb):
    with wb.loop.lock:
        wb.session.load_tree(big_tree_xml(), file_name="<editor>")
        start = time.monotonic()
        wb.bt_panel._count = 0
        wb.bt_panel.refresh(wb.session)
        elapsed = time.monotonic() - start
    content = wb.bt_panel.diagram.content
    assert "99001 nodes: showing the outline" in content and len(content) < 400_000
    assert elapsed < 5 * FAST_S


# --- the Nav tools ----------------------------------------------------------------------------

def test_non_finite_or_off_floor_points_are_refused_before_the_session(wb):
    nav, session = wb.nav_panel, wb.session
    nav.set_tool("Goal")
    task = session.current_task
    for point, message in [
        ((math.nan, 1.0), "the press point (nan, 1) is not finite: nothing was sent"),
        ((1.0, math.inf), "the press point (1, inf) is not finite: nothing was sent"),
        ((1e308, 1.0), "the press point (1e+308, 1) is off the floor"),
    ]:
        with pytest.raises(ValueError, match=re_escape(message)):
            nav.apply_tool(point, None)
    assert not session._commands and session.current_task is task and nav.tool == "Goal"

    def click(origin, direction):
        event = SimpleNamespace(ray_origin=origin, ray_direction=direction, client=None)
        start = time.monotonic()
        asyncio.run(nav._on_click(event))
        assert time.monotonic() - start < FAST_S
        return nav.last_error

    assert click((math.nan, 0.0, 5.0), (0.0, 0.0, -1.0)) == (
        "refused: the click's ray origin (nan, 0, 5) is not finite: nothing was sent")
    assert click((0.0, 0.0, 5.0), (1e308, 0.0, -1.0)).startswith(
        "refused: the press point (inf, 0) is not finite")
    assert not session._commands and session.current_task is task
    nav.set_tool("Orbit")


def re_escape(text: str) -> str:
    import re
    return re.escape(text)


# --- the command line -----------------------------------------------------------------------

def test_cli_allow_origin_is_repeatable_and_checked(capsys):
    args = build_parser().parse_args(["serve", "--allow-origin", "https://Lab.example:8443",
                                      "--allow-origin", "http://10.0.0.5:8080"])
    assert args.allow_origins == ["https://lab.example:8443", "http://10.0.0.5:8080"]
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["serve", "--allow-origin", "lab.example"])
    assert exc.value.code == 2
    assert "expected an origin like http://lab.example:8080" in capsys.readouterr().err


@pytest.mark.parametrize("error, name", [(RuntimeError("boom"), "RuntimeError"),
                                         (MemoryError(), "MemoryError"),
                                         (RecursionError("too deep"), "RecursionError"),
                                         (KeyError("start"), "KeyError")])
def test_cli_reports_an_internal_error_while_reading_and_exits_70(monkeypatch, capsys,
                                                                  tmp_path, error, name):
    scenario = tmp_path / "odd.yaml"
    scenario.write_text("seed: 1\n")

    def broken(*args, **kwargs):
        raise error
    monkeypatch.setattr("core.session.Session", broken)
    start = time.monotonic()
    assert main(["serve", "--port", "0", str(scenario)]) == EXIT_INTERNAL == 70
    assert time.monotonic() - start < FAST_S
    err = capsys.readouterr().err
    assert err.startswith(f"navlab serve: internal error while reading {scenario}: {name}")
    assert "Traceback" not in err


def test_cli_reports_an_unreadable_file_as_a_bad_file(monkeypatch, capsys, tmp_path):
    def unreadable(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / "map.pgm"))
    monkeypatch.setattr("core.session.Session", unreadable)
    assert main(["serve", "--port", "0"]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == (f"navlab serve: cannot read {tmp_path / 'map.pgm'}: "
                                       "Permission denied\n")


def test_start_viser_fails_closed_when_viser_no_longer_calls_serve(monkeypatch):
    import websockets.asyncio.server

    from app import security

    stopped = []

    class ViserWithoutServe:  # as if an upgrade opened its socket some other way
        def __init__(self, **kwargs) -> None:
            pass

        def stop(self) -> None:
            stopped.append(True)

    real_serve = websockets.asyncio.server.serve
    monkeypatch.setattr(security.viser, "ViserServer", ViserWithoutServe)
    with pytest.raises(RuntimeError, match="the page's Origin and token checks could not be "
                                           "installed"):
        security.start_viser(HandshakeGuard("127.0.0.1"), lambda handler: handler)
    assert stopped == [True]
    assert websockets.asyncio.server.serve is real_serve  # the hook is gone again


def test_the_hook_wraps_only_viser_and_is_gone_after_construction(wb):
    import websockets.asyncio.server

    assert wb.guard.installed and wb.guard.port == wb.port
    assert websockets.asyncio.server.serve.__module__ == "websockets.asyncio.server"
