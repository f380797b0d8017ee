"""The page's defences against the real server: a raw WebSocket client (the ``websockets``
library) with a foreign Origin gets an HTTP 403 and nothing else; the page's own origin
connects; hostile values for every control open no file and come back as a refusal; rates
and sizes are bounded; the token is required when the workbench asks for one; and in
Chromium a refused upload or editor text shows its "refused: ..." notice."""

from __future__ import annotations

import asyncio
import math
import sys
import time

import pytest
import websockets
from support import SUBPROTOCOL, camera_message, decode_frame, encode, notifications, poll
from viser import _messages as vm
from websockets.asyncio.client import connect

from app.server import Workbench
from core.session import Session

pytestmark = pytest.mark.browser

FAST_S = 3.0
HOSTILE_PATHS = ("../../etc/passwd", "/etc/passwd", "/proc/self/environ", "..\\..\\etc\\passwd")


class Opens:
    """Files the server process opens while active (a Python audit hook)."""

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


def hostile_opens(opened: list[str]) -> list[str]:
    return [p for p in opened if "passwd" in p or "environ" in p]


def own_origin(wb: Workbench) -> str:
    return f"http://127.0.0.1:{wb.port}"


async def open_client(wb: Workbench, path: str = "", origin: str | None = None):
    """A raw client with the page's origin, listed by viser (it sent its camera)."""
    before = set(wb.server.get_clients())  # ids: another test's page may leave meanwhile
    ws = await connect(f"ws://127.0.0.1:{wb.port}{path}", origin=origin or own_origin(wb),
                       subprotocols=[SUBPROTOCOL], max_size=None)
    await ws.send(encode(camera_message()))
    deadline = time.monotonic() + 30  # a loaded machine: viser lists it within seconds
    while not set(wb.server.get_clients()) - before:
        assert time.monotonic() < deadline, "viser never listed the raw client"
        await asyncio.sleep(0.05)
    return ws


def current_tree(wb: Workbench):
    with wb.loop.lock:
        return wb.session.behavior_tree


# --- the handshake ----------------------------------------------------------------------------

@pytest.mark.parametrize("origin, reason", [
    ("http://evil.example", "refused a WebSocket from origin 'http://evil.example'"),
    ("null", "refused a WebSocket from origin 'null'"),
    (None, "refused a WebSocket with no Origin header"),
])
def test_a_foreign_origin_gets_403_and_nothing(workbench, origin, reason):
    live = dict(workbench.server._websock_server._live_connections)

    async def attempt():
        start = time.monotonic()
        with pytest.raises(websockets.exceptions.InvalidStatus) as info:
            async with connect(f"ws://127.0.0.1:{workbench.port}", origin=origin,
                               subprotocols=[SUBPROTOCOL]):
                pytest.fail("the handshake was accepted")
        assert time.monotonic() - start < FAST_S
        return info.value.response

    response = asyncio.run(attempt())
    assert response.status_code == 403
    assert reason in response.body.decode()
    assert workbench.server._websock_server._live_connections.keys() == live.keys()


def test_the_page_own_origin_connects_and_gets_the_scene(workbench):
    async def session():
        for origin in (own_origin(workbench), f"http://localhost:{workbench.port}"):
            async with connect(f"ws://127.0.0.1:{workbench.port}", origin=origin,
                               subprotocols=[SUBPROTOCOL], max_size=None) as ws:
                frame = await asyncio.wait_for(ws.recv(), FAST_S)
                types = {m["type"] for m in decode_frame(frame)}
                assert types, "an empty first frame"
    asyncio.run(session())


# --- values from the page ---------------------------------------------------------------------

def test_an_unlisted_tree_file_opens_nothing_and_is_refused(workbench):
    picker = workbench.bt_panel.picker
    tree = current_tree(workbench)

    async def attack() -> list[str]:
        ws = await open_client(workbench)
        try:
            await ws.send(encode(vm.GuiUpdateMessage(picker._impl.uuid,
                                                     {"value": "../../etc/passwd"})))
            return await notifications(ws, FAST_S, want="etc/passwd")
        finally:
            await ws.close()

    with Opens() as opened:
        start = time.monotonic()
        bodies = asyncio.run(attack())
        elapsed = time.monotonic() - start
    assert bodies[-1] == (f"refused: Tree file: '../../etc/passwd' is not one of the "
                          f"{len(picker.options)} options offered")
    assert elapsed < 2 * FAST_S
    assert hostile_opens(opened) == []
    assert picker.value == "(pick a file)" and current_tree(workbench) is tree


def hostile_values(handle) -> list:
    return [*HOSTILE_PATHS, math.inf, -1e308, 1e308, True, [1e308, -1e308], {"path": "/etc"},
            "nan"]


def test_no_value_for_any_control_opens_a_file_outside_what_was_listed(workbench):
    handles = list(workbench.server.gui._gui_input_handle_from_uuid.values())
    assert len(handles) > 20
    offered = set(workbench.bt_panel.offered.values())

    async def attack() -> list[str]:
        ws = await open_client(workbench)
        bodies: list[str] = []
        try:
            for handle in handles:
                for value in hostile_values(handle):
                    await ws.send(encode(vm.GuiUpdateMessage(handle._impl.uuid, {"value": value})))
                bodies += await notifications(ws, 0.6)  # stay under the rate limit
            bodies += await notifications(ws, 1.0)
        finally:
            await ws.close()
        return bodies

    with Opens() as opened:
        asyncio.run(attack())
    assert hostile_opens(opened) == []
    xml_opened = {p for p in opened if p.endswith(".xml")}
    assert xml_opened <= {str(p) for p in offered}, xml_opened
    t0 = workbench.session.time
    poll(lambda: workbench.session.time > t0 + 0.3, timeout=10)  # the loop runs on
    assert workbench.gate.refused_count > len(handles)


def test_too_many_messages_are_refused_with_a_notice(workbench):
    async def flood() -> list[str]:
        ws = await open_client(workbench)
        try:
            data = encode(camera_message())
            for _ in range(400):
                await ws.send(data)
            return await notifications(ws, FAST_S, want="too many messages")
        finally:
            await ws.close()

    start = time.monotonic()
    bodies = asyncio.run(flood())
    assert time.monotonic() - start < 3 * FAST_S
    assert bodies[0].startswith("refused: too many messages from this page (over 100 a second)")
    t0 = workbench.session.time
    poll(lambda: workbench.session.time > t0 + 0.3, timeout=10)


def test_a_nan_click_is_refused_and_the_session_untouched(workbench):
    task = workbench.session.current_task

    async def click() -> list[str]:
        ws = await open_client(workbench)
        try:
            await ws.send(encode(vm.ScenePointerMessage(
                "click", (math.nan, 1.0, 5.0), (0.0, 0.0, -1.0), ((0.5, 0.5),), None)))
            return await notifications(ws, FAST_S, want="not finite")
        finally:
            await ws.close()

    bodies = asyncio.run(click())
    assert bodies[-1] == ("refused: a number that is not finite: "
                          "ScenePointerMessage.ray_origin[0] = nan")
    assert workbench.session.current_task is task and workbench.loop.last_error is None


# --- the token ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def token_bench():
    """As ``navlab serve --host 0.0.0.0`` would be, but bound to 127.0.0.1."""
    wb = Workbench(Session(), port=0, require_token=True)
    wb.start()
    try:
        yield wb
    finally:
        wb.stop()


def test_the_token_is_required_in_the_handshake(token_bench):
    assert token_bench.token and len(token_bench.token) >= 40
    assert token_bench.url == f"http://localhost:{token_bench.port}/?token={token_bench.token}"

    async def attempts():
        for path, reason in (("", "this page needs its token"),
                             ("/?token=guess", "wrong token")):
            with pytest.raises(websockets.exceptions.InvalidStatus) as info:
                async with connect(f"ws://127.0.0.1:{token_bench.port}{path}",
                                   origin=own_origin(token_bench), subprotocols=[SUBPROTOCOL]):
                    pytest.fail("accepted without the token")
            assert info.value.response.status_code == 403
            assert reason in info.value.response.body.decode()
        ws = await open_client(token_bench, f"/?token={token_bench.token}")
        await ws.close()
    asyncio.run(attempts())


def test_chromium_needs_the_token_url_then_keeps_it_in_a_cookie(token_bench, browser_context):
    base = f"http://127.0.0.1:{token_bench.port}/"
    browser_context.clear_cookies()
    page = browser_context.new_page()
    try:
        response = page.goto(base)
        assert response.status == 403
        assert "this page needs its token" in page.inner_text("body")
        page.goto(token_bench.url.replace("localhost", "127.0.0.1"))
        page.wait_for_function("() => !document.body.innerText.includes('Connecting...')",
                               timeout=30_000)
        page.get_by_role("tab", name="BT").wait_for(timeout=30_000)
        cookies = {c["name"]: c for c in browser_context.cookies(base)}
        cookie = cookies[f"navlab-token-{token_bench.port}"]
        assert cookie["value"] == token_bench.token and cookie["httpOnly"]
        page.goto(base)  # the cookie carries the token to the page and its WebSocket
        page.get_by_role("tab", name="BT").wait_for(timeout=30_000)
        poll(lambda: len(token_bench.server.get_clients()) >= 1, timeout=15)
    finally:
        page.close()
        browser_context.clear_cookies()


# --- in the page --------------------------------------------------------------------------

def notice_text(page) -> str:
    return page.evaluate("() => Array.from(document.querySelectorAll('.mantine-Notification-root'))"
                         ".map(n => n.innerText).join('\\n')")


def test_a_refused_upload_shows_its_notice_in_the_page(page, workbench):
    page.get_by_role("tab", name="BT").click()
    page.get_by_role("button", name="Apply", exact=True).wait_for()
    tree = current_tree(workbench)
    big = b"<!-- " + b"x" * 2_000_000 + b" -->"
    start = time.monotonic()
    page.locator("input[type=file]").set_input_files(
        files=[{"name": "huge_tree.xml", "mimeType": "text/xml", "buffer": big}])
    expected = "refused: Upload XML: 'huge_tree.xml' is 2.0 MB; the limit is 1.0 MB"
    poll(lambda: expected in notice_text(page), timeout=10)
    assert time.monotonic() - start < 10
    assert "navlab refused a message" in notice_text(page)
    # the page drops its "Uploading" spinner and the button takes another file
    poll(lambda: "Uploading huge_tree.xml" not in notice_text(page), timeout=10)
    poll(lambda: page.get_by_role("button", name="Upload XML").is_enabled(), timeout=10)
    time.sleep(0.5)  # let the notice finish sliding in
    page.screenshot(path="/tmp/navlab_refused_upload.png")
    assert current_tree(workbench) is tree
    xml = (f'<root BTCPP_format="4"><BehaviorTree ID="AfterRefusal"><AlwaysSuccess/>'
           f"</BehaviorTree></root>")
    page.locator("input[type=file]").set_input_files(
        files=[{"name": "small.xml", "mimeType": "text/xml", "buffer": xml.encode()}])
    poll(lambda: (t := current_tree(workbench)) is not None and t.tree_id == "AfterRefusal")


def test_a_refused_editor_text_shows_its_notice_and_the_editor_is_restored(page, workbench):
    page.get_by_role("tab", name="BT").click()
    editor = page.locator("textarea.mantine-Textarea-input")
    before = workbench.bt_panel.editor.value
    tree = current_tree(workbench)
    editor.fill("<root/>" * 200_000)  # 1.4 MB
    expected = "refused: XML: a value of 1.4 MB; the limit is 1.0 MB"
    poll(lambda: expected in notice_text(page), timeout=15)
    time.sleep(0.5)
    page.screenshot(path="/tmp/navlab_refused_editor.png")
    assert workbench.bt_panel.editor.value == before
    poll(lambda: editor.input_value() == before, timeout=10)  # the page shows the server's text
    assert current_tree(workbench) is tree
