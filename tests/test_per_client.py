"""``navlab serve --per-client``'s front server (app/per_client.py) against real worker
processes: a cookie brings a browser back to its own worker, a forged or stale cookie gets a
new session (never someone else's), the cap answers 503 with a page saying so, a worker with
no client ends after the idle timeout and the front forgets it, and the front bounds what it
reads. Two workers at most, a short idle timeout."""

from __future__ import annotations

import asyncio
import contextlib
import http.client
import socket
import time

import msgspec
import pytest
import viser
from viser import _messages as vm
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from app.per_client import (MAX_HEAD_BYTES, SESSION_COOKIE, ClassConfig, ClassServerThread,
                            full_page, parse_head, without_token)

IDLE_S = 8.0
SUBPROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def front():
    with ClassServerThread(ClassConfig(port=0, max_sessions=2, idle_timeout_s=IDLE_S,
                                       start_timeout_s=300.0)) as f:
        yield f


def get(port: int, path: str = "/", cookie: str | None = None, timeout: float = 330.0):
    """(status, headers as a dict of lists, body) of one GET."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    conn.request("GET", path, headers={"Cookie": cookie} if cookie else {})
    r = conn.getresponse()
    headers: dict[str, list[str]] = {}
    for k, v in r.getheaders():
        headers.setdefault(k.lower(), []).append(v)
    body = r.read()
    conn.close()
    return r.status, headers, body


def session_cookie(headers: dict[str, list[str]]) -> str:
    """``navlab-session=ID`` from a Set-Cookie, after checking its attributes."""
    (cookie,) = [c for c in headers.get("set-cookie", []) if c.startswith(SESSION_COOKIE)]
    attributes = {a.strip() for a in cookie.split(";")[1:]}
    assert {"HttpOnly", "SameSite=Strict", "Path=/"} <= attributes
    return cookie.split(";")[0]


def raw(port: int, data: bytes) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=15) as s:
        s.sendall(data)
        chunks = []
        while chunk := s.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


def camera() -> bytes:
    return msgspec.msgpack.encode(vm.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, 2.0, 8.0), fov=1.0, near=0.01, far=1000.0,
        image_height=600, image_width=800, look_at=(2.0, 2.0, 0.0),
        up_direction=(0.0, 0.0, 1.0)).as_serializable_dict())


async def open_ws(port: int, cookie: str, origin: str | None = None):
    ws = await connect(f"ws://127.0.0.1:{port}/", origin=origin or f"http://127.0.0.1:{port}",
                       additional_headers={"Cookie": cookie}, subprotocols=[SUBPROTOCOL],
                       max_size=None, open_timeout=30)
    await ws.send(camera())
    return ws


# --- no worker needed -------------------------------------------------------------------------

def test_the_front_bounds_and_checks_what_it_reads(front):
    port = front.server.port
    huge = b"GET / HTTP/1.1\r\nHost: x\r\nX-Pad: " + b"a" * (MAX_HEAD_BYTES + 10) + b"\r\n\r\n"
    assert raw(port, huge).startswith(b"HTTP/1.1 431 ")
    assert raw(port, b"POST / HTTP/1.1\r\nHost: x\r\n\r\n").startswith(b"HTTP/1.1 405 ")
    assert raw(port, b"GET /\r\n\r\n").startswith(b"HTTP/1.1 400 ")
    many = b"GET / HTTP/1.1\r\n" + b"".join(b"X-%d: 1\r\n" % i for i in range(101)) + b"\r\n"
    assert raw(port, many).startswith(b"HTTP/1.1 431 ")
    # no session: an asset or a WebSocket does not start one; the page says what to do
    status, _, body = get(port, "/assets/index.js")
    assert status == 403 and b"no session" in body
    assert not front.server.sessions


def test_heads_and_token_query():
    head = parse_head(b"GET /?a=1 HTTP/1.1\r\nCookie: x=1; navlab-session=abc\r\n"
                      b"Upgrade: websocket\r\n\r\n")
    assert head.session_id() == "abc" and head.is_upgrade and head.target == "/?a=1"
    assert without_token("/?token=s3cret&a=1") == "/?a=1"
    assert without_token("/?token=s3cret") == "/"
    assert without_token("/?a=1") is None
    assert "2 sessions are running (at most 2)" in full_page(2, 2)
    assert "1 session is running" in full_page(1, 1)
    with pytest.raises(ValueError, match="max_sessions"):
        ClassConfig(max_sessions=0)


def test_a_wide_front_needs_the_class_token_to_start_a_session():
    with ClassServerThread(ClassConfig(port=0, max_sessions=1)) as f:
        f.server.class_token = "the-class-token"  # as on --host 0.0.0.0
        status, _, body = get(f.server.port, "/")
        assert status == 403 and b"needs its token" in body
        status, _, body = get(f.server.port, "/?token=wrong")
        assert status == 403 and b"wrong token" in body
        assert not f.server.sessions


# --- with workers -----------------------------------------------------------------------------

def test_sessions_cookies_cap_and_idle_timeout(front):
    asyncio.run(sessions_flow(front))


async def pump(ws, frames: list[int]) -> None:
    """Read what the page would, counting frames, until the WebSocket closes."""
    with contextlib.suppress(ConnectionClosed):
        async for _ in ws:
            frames[0] += 1


async def sessions_flow(front) -> None:
    port, table = front.server.port, front.server.sessions

    async def aget(*args, **kwargs):
        return await asyncio.to_thread(get, *args, **kwargs)

    status, headers, _ = await aget(port, "/")
    assert status == 303 and headers["location"] == ["/"]
    a = session_cookie(headers)
    (worker_a,) = table.values()
    assert a == f"{SESSION_COOKIE}={worker_a.session_id}"
    assert str(worker_a.port) not in a.split("=", 1)[1]   # an id, never a port
    ws = await open_ws(port, a)   # a's page is open from now on: a lives on
    frames = [0]
    reading = asyncio.create_task(pump(ws, frames))

    # a reload with the cookie: the same worker's page, its token kept from the browser
    status, headers, body = await aget(port, "/", cookie=a)
    assert status == 200 and b"<!doctype html>" in body[:200].lower()
    assert not any("navlab-token" in c for c in headers.get("set-cookie", []))
    assert list(table) == [worker_a.session_id]

    # a forged cookie: a new session under a new id, not the forged one and not a's
    forged = f"{SESSION_COOKIE}=AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"
    status, headers, _ = await aget(port, "/", cookie=forged)
    assert status == 303
    b = session_cookie(headers)
    assert b not in (a, forged) and len(table) == 2
    worker_b = table[b.split("=", 1)[1]]
    assert worker_b.port != worker_a.port and worker_b.process.pid != worker_a.process.pid

    # full: a new browser (or a forged cookie) gets the 503 page; sessions go on
    for cookie in (None, forged):
        status, headers, body = await aget(port, "/", cookie=cookie)
        assert status == 503 and headers["content-type"][0].startswith("text/html")
        assert b"the server is full" in body and b"2 sessions are running" in body
    assert (await aget(port, "/", cookie=a))[0] == 200

    # the worker itself: loopback only, and its token is required
    status, _, body = await aget(worker_a.port, "/")
    assert status == 403 and b"token" in body
    with pytest.raises(InvalidStatus) as refused:   # a foreign page, even with a's cookie
        await open_ws(port, a, origin="http://evil.example")
    assert refused.value.response.status_code == 403
    with pytest.raises(InvalidStatus) as refused:   # a forged cookie opens no WebSocket
        await open_ws(port, forged)
    assert refused.value.response.status_code == 403

    # b has no client: it ends after the idle timeout and the front forgets it; a goes on
    deadline = time.monotonic() + IDLE_S + 20
    while b.split("=", 1)[1] in table:
        assert time.monotonic() < deadline, "the idle worker did not end"
        await asyncio.sleep(0.2)
    assert worker_b.process.returncode == 0 and b.split("=", 1)[1] in front.server.ended
    seen = frames[0]
    await asyncio.sleep(1.0)
    assert frames[0] > seen > 0, "a's page stopped getting updates"
    assert worker_a.session_id in table and worker_a.alive

    # a's tab closed: it ends after the idle timeout too
    await ws.close()
    await reading
    deadline = time.monotonic() + IDLE_S + 20
    while worker_a.session_id in table:
        assert time.monotonic() < deadline, "the worker whose tab closed did not end"
        await asyncio.sleep(0.2)
    assert worker_a.process.returncode == 0
