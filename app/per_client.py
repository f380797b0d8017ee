"""``navlab serve --per-client``: one server for a whole class, one session per browser.

The default ``navlab serve`` shows one shared Session (a lecture demo). With ``--per-client``
a small front server listens on ``--host:--port`` instead and gives every browser its own
session, each in its own worker process:

- a browser that opens ``/`` without a session cookie gets a new worker: a child process
  (``python -m app.per_client``, settings on its stdin) running a :class:`app.server.Workbench` (its own Session, robot, tree, parameters and seed,
  its own loop thread) on a free port of 127.0.0.1 that requires a token. The front answers
  ``303 See Other`` back to ``/`` with an HttpOnly, SameSite=Strict cookie naming the session
  by a random id (never a port or a path);
- every request that carries a known session cookie, the page's WebSocket included, is
  passed through to that session's worker: the front parses the request head (bounded), drops
  the browser's cookies, adds the worker's token, and then copies bytes both ways. Workers
  therefore never listen beyond this machine, the browser never learns a worker's port or
  token, and a class reaches every session through the one ``--port`` even when the front
  listens on ``0.0.0.0``. The worker checks the page's Origin as usual: it accepts the
  front's origins;
- a reload carries the cookie and reaches the same worker (same robot, same pose); a cookie
  the front does not know (forged, or of a session that ended) is answered like no cookie:
  a new session with a new id, never someone else's;
- each worker ends itself once it has had no client for ``--idle-timeout`` seconds (a closed
  tab), or when the front is gone (its stdin closes); the front notices the process exit and
  forgets the session;
- at ``--max-sessions`` running sessions a new browser gets an HTML page saying the server
  is full (HTTP 503);
- when the front listens on a non-loopback address it requires a class token, like the
  shared workbench: the URL it prints ends in ``?token=...``; a browser that opens it gets its
  session cookie and is sent on to ``/`` (the class token is not passed to the worker).

Why processes and not viser's per-client handles in one process: the sessions must step in
parallel so one student's heavy SLAM does not freeze the others, and one Python process runs
one thread at a time (the GIL); a worker process per session also isolates a crash or a
runaway tree. The cost is memory (one interpreter, viser and numpy per session).

The front uses only the session cookie (and, on a wide host, the class token) from the
browser, looked up in its own table; the path is forwarded as is and never opened here.
"""

from __future__ import annotations

import asyncio
import contextlib
import http
import http.cookies
import logging
import math
import json
import os
import secrets
import select
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence
from urllib.parse import parse_qsl, urlencode, urlsplit

from app.security import TOKEN_PARAM, is_loopback, new_token, page_origins, page_url

log = logging.getLogger(__name__)

SESSION_COOKIE = "navlab-session"
MAX_HEAD_BYTES = 16 * 1024          # a request head (request line + headers)
MAX_RESPONSE_HEAD_BYTES = 64 * 1024  # a worker's response head
MAX_HEADERS = 100
HEAD_TIMEOUT_S = 10.0               # to send a request head (slow clients are dropped)
MAX_CONNECTIONS = 256               # open browser connections, all sessions together
COPY_CHUNK = 64 * 1024
WORKER_IDLE_POLL_S = 0.25
MAX_SETTINGS_BYTES = 64 * 1024
PROJECT_ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class ClassConfig:
    """What ``navlab serve --per-client`` was asked for."""

    host: str = "127.0.0.1"
    port: int = 8080
    scenario: Path | None = None
    seed: int | None = None
    speed: float = 1.0
    idle_timeout_s: float = 120.0
    max_sessions: int = 8
    start_timeout_s: float = 120.0   # spawn + imports + Session + viser, on a loaded machine
    allow_origins: tuple[str, ...] = ()  # more origins the workers accept (--allow-origin)

    def __post_init__(self) -> None:
        if not (self.max_sessions >= 1):
            raise ValueError(f"max_sessions: expected at least 1, got {self.max_sessions}")
        if not (math.isfinite(self.idle_timeout_s) and self.idle_timeout_s > 0):
            raise ValueError(f"idle_timeout_s: expected a positive number of seconds, "
                             f"got {self.idle_timeout_s}")


# --- the worker process ----------------------------------------------------------------------

def worker_main(stdin: Any = None, ready_fd: int | None = None) -> int:
    """``python -m app.per_client``: one Workbench on 127.0.0.1 (a free port, a token
    required) until it has had no client (and no request passed on by the front, which
    writes a line on stdin for each) for ``idle_timeout_s``, or the front is gone (its end
    of stdin closed). Reads its settings as one JSON line on stdin and answers one JSON
    line on stdout, ``{"port": P, "token": T}`` or ``{"error": text}``; anything printed
    afterwards goes to stderr."""
    stdin = stdin or sys.stdin.buffer
    if ready_fd is None:  # stdout is the front's pipe: keep it for the one line
        ready_fd = os.dup(1)
        os.dup2(2, 1)
    with os.fdopen(ready_fd, "w") as ready:
        try:
            settings = json.loads(stdin.readline(MAX_SETTINGS_BYTES))
            from app.server import Workbench
            from core.session import Session

            scenario = settings["scenario"]
            session = Session(Path(scenario) if scenario else None, seed=settings["seed"])
            wb = Workbench(session, host="127.0.0.1", port=0, speed=float(settings["speed"]),
                           allow_origins=settings["origins"], require_token=True,
                           token=new_token())
        except Exception as exc:  # noqa: BLE001 - reported to the front, which says why
            ready.write(json.dumps({"error": f"{type(exc).__name__}: {str(exc)[:500]}"}) + "\n")
            return 1
        wb.start()
        ready.write(json.dumps({"port": wb.port, "token": wb.token}) + "\n")
    idle_timeout_s = float(settings["idle_timeout_s"])
    idle_since = time.monotonic()
    try:
        while True:
            readable, _, _ = select.select([stdin], [], [], WORKER_IDLE_POLL_S)
            touched = False
            if readable:
                if not stdin.read1(1024):
                    break  # the front is gone
                touched = True  # the front passed a request on: the page is loading
            now = time.monotonic()
            if touched or wb.server.get_clients():
                idle_since = now
            elif now - idle_since >= idle_timeout_s:
                break
    finally:
        wb.stop()
    return 0


@dataclass
class Worker:
    """One session: its worker process and where the front reaches it."""

    session_id: str
    process: asyncio.subprocess.Process
    port: int
    token: str
    started_at: float

    @property
    def alive(self) -> bool:
        return self.process.returncode is None

    def touch(self) -> None:
        """Tell the worker a request came for it (its idle clock starts again): a page
        still loading has no WebSocket client yet."""
        if self.process.stdin is not None and not self.process.stdin.is_closing():
            self.process.stdin.write(b"\n")


# --- the front -------------------------------------------------------------------------------

class BadRequest(Exception):
    """A request the front answers with ``status`` and ``text`` (and then closes)."""

    def __init__(self, status: int, text: str) -> None:
        super().__init__(text)
        self.status, self.text = status, text


@dataclass
class RequestHead:
    """A parsed request head: its request line and header lines (names as sent)."""

    method: str
    target: str
    version: str
    headers: list[tuple[str, str]]

    def values(self, name: str) -> list[str]:
        name = name.lower()
        return [v for k, v in self.headers if k.lower() == name]

    @property
    def is_upgrade(self) -> bool:
        return any("websocket" in v.lower() for v in self.values("Upgrade"))

    def session_id(self) -> str | None:
        """The value of the session cookie, if the request carries one."""
        for header in self.values("Cookie"):
            jar = http.cookies.SimpleCookie()
            with contextlib.suppress(http.cookies.CookieError):
                jar.load(header)
            if SESSION_COOKIE in jar:
                return jar[SESSION_COOKIE].value
        return None


def parse_head(data: bytes) -> RequestHead:
    """``data`` (a request head ending in a blank line) parsed; BadRequest when malformed."""
    try:
        text = data.decode("latin-1")
    except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes every byte
        raise BadRequest(400, "bad request head") from None
    lines = text.split("\r\n")
    parts = lines[0].split(" ")
    if len(parts) != 3 or not parts[2].startswith("HTTP/1."):
        raise BadRequest(400, "bad request line")
    headers: list[tuple[str, str]] = []
    for line in lines[1:]:
        if not line:
            continue
        name, sep, value = line.partition(":")
        if not sep or not name or name != name.strip():
            raise BadRequest(400, "bad header line")
        headers.append((name, value.strip()))
    if len(headers) > MAX_HEADERS:
        raise BadRequest(431, f"more than {MAX_HEADERS} headers")
    return RequestHead(parts[0], parts[1], parts[2], headers)


def without_token(target: str) -> str | None:
    """``target`` without its ``token`` query parameter, or None when it has none."""
    parts = urlsplit(target)
    query = parse_qsl(parts.query, keep_blank_values=True)
    if not any(k == TOKEN_PARAM for k, _ in query):
        return None
    rest = urlencode([(k, v) for k, v in query if k != TOKEN_PARAM])
    return (parts.path or "/") + (f"?{rest}" if rest else "")


def full_page(running: int, cap: int) -> str:
    """The HTML a browser gets when every session slot is taken."""
    return ("<!doctype html><html><head><meta charset=\"utf-8\"><title>navlab: server full"
            "</title></head><body style=\"font-family:sans-serif;margin:3em\">"
            "<h1>navlab: the server is full</h1>"
            f"<p>{running} session{'s are' if running != 1 else ' is'} running (at most {cap}). Try again later: a "
            "session ends a while after its tab is closed.</p></body></html>")


def response(status: int, body: str, *, content_type: str = "text/plain; charset=utf-8",
             extra: Sequence[tuple[str, str]] = ()) -> bytes:
    """A complete HTTP/1.1 response that closes the connection."""
    payload = body.encode()
    reason = http.HTTPStatus(status).phrase
    lines = [f"HTTP/1.1 {status} {reason}", f"Content-Type: {content_type}",
             f"Content-Length: {len(payload)}", "Connection: close",
             "Cache-Control: no-store", *(f"{k}: {v}" for k, v in extra)]
    return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + payload


class ClassServer:
    """The front server of ``navlab serve --per-client`` (see the module docstring).

    Run it with ``await start()`` and ``await close()`` in an event loop, or with
    :class:`ClassServerThread`. :attr:`sessions` is the table of running sessions."""

    def __init__(self, config: ClassConfig) -> None:
        self.config = config
        self.class_token = None if is_loopback(config.host) else new_token()
        self.sessions: dict[str, Worker] = {}
        self.starting = 0
        self.ended: list[str] = []   # ids of sessions whose worker has exited, oldest first
        self.connections = 0
        self._server: asyncio.Server | None = None
        self._watchers: set[asyncio.Task] = set()
        self.port: int | None = None

    # -- lifecycle --

    async def start(self) -> None:
        """Listen on ``config.host:config.port`` (0: any free port)."""
        self._server = await asyncio.start_server(self._handle, self.config.host,
                                                  self.config.port, limit=MAX_HEAD_BYTES)
        self.port = self._server.sockets[0].getsockname()[1]

    @property
    def url(self) -> str:
        assert self.port is not None, "start() first"
        return page_url(self.config.host, self.port, self.class_token)

    @property
    def origins(self) -> list[str]:
        """The origins of the front's page: the ones its workers accept WebSockets from."""
        assert self.port is not None
        return sorted(page_origins(self.config.host, self.port, self.config.allow_origins))

    async def close(self) -> None:
        """Stop listening and end every worker."""
        if self._server is not None:
            self._server.close()
        workers = list(self.sessions.values())
        for worker in workers:
            with contextlib.suppress(ProcessLookupError):
                worker.process.terminate()
        for worker in workers:
            try:
                await asyncio.wait_for(worker.process.wait(), 10.0)
            except TimeoutError:
                with contextlib.suppress(ProcessLookupError):
                    worker.process.kill()
                await worker.process.wait()
        self.sessions.clear()

    async def _watch(self, worker: Worker) -> None:
        """Forget ``worker``'s session once its process has exited."""
        await worker.process.wait()
        if self.sessions.get(worker.session_id) is worker:
            del self.sessions[worker.session_id]
            self.ended.append(worker.session_id)
            log.info("navlab: a session ended (%d running)", len(self.sessions))

    # -- sessions --

    async def _new_session(self) -> Worker:
        """A new worker, ready; BadRequest(503) when the server is full or it fails."""
        running = len(self.sessions) + self.starting
        if running >= self.config.max_sessions:
            raise BadRequest(503, full_page(running, self.config.max_sessions))
        self.starting += 1
        try:
            return await self._spawn()
        finally:
            self.starting -= 1

    async def _spawn(self) -> Worker:
        c = self.config
        process = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "app.per_client", stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE, cwd=str(PROJECT_ROOT), limit=MAX_SETTINGS_BYTES)
        assert process.stdin is not None and process.stdout is not None
        settings = {"scenario": str(c.scenario.resolve()) if c.scenario else None, "seed": c.seed,
                    "speed": c.speed, "origins": self.origins, "idle_timeout_s": c.idle_timeout_s}
        process.stdin.write(json.dumps(settings).encode() + b"\n")
        answer: dict = {}
        try:
            await process.stdin.drain()
            line = await asyncio.wait_for(process.stdout.readline(), c.start_timeout_s)
            answer = json.loads(line) if line else {"error": "it exited before it was ready"}
        except TimeoutError:
            answer = {"error": f"it did not start within {c.start_timeout_s:g} s"}
        except (ConnectionError, ValueError) as exc:
            answer = {"error": f"{type(exc).__name__}: {exc}"}
        if "port" not in answer:
            with contextlib.suppress(ProcessLookupError):
                process.kill()
            await process.wait()
            why = str(answer.get("error", "no answer"))
            log.warning("navlab: a session worker failed: %s", why)
            raise BadRequest(503, f"navlab: could not start a session: {why}")
        sid = secrets.token_urlsafe(24)
        worker = Worker(sid, process, int(answer["port"]), str(answer["token"]), time.monotonic())
        self.sessions[sid] = worker
        self._watchers.add(task := asyncio.create_task(self._watch(worker)))
        task.add_done_callback(self._watchers.discard)
        log.info("navlab: a session started (%d running)", len(self.sessions))
        return worker

    # -- one browser connection --

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        try:
            if self.connections > MAX_CONNECTIONS:
                writer.write(response(503, "navlab: too many connections\n"))
                return
            try:
                await self._serve_one(reader, writer)
            except BadRequest as exc:
                html_body = exc.text.startswith("<!doctype")
                writer.write(response(exc.status, exc.text if html_body else exc.text + "\n",
                                      content_type="text/html; charset=utf-8" if html_body
                                      else "text/plain; charset=utf-8"))
            with contextlib.suppress(ConnectionError):
                await writer.drain()
        except (ConnectionError, asyncio.IncompleteReadError, TimeoutError):
            pass
        finally:
            self.connections -= 1
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()

    async def _serve_one(self, reader: asyncio.StreamReader,
                         writer: asyncio.StreamWriter) -> None:
        try:
            data = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HEAD_TIMEOUT_S)
        except asyncio.LimitOverrunError:
            raise BadRequest(431, f"request head over {MAX_HEAD_BYTES} bytes") from None
        except asyncio.IncompleteReadError:
            return  # closed before a full head: nothing to answer
        head = parse_head(data)
        if head.method not in ("GET", "HEAD"):
            raise BadRequest(405, f"navlab: {head.method[:20]!r} is not served here")
        worker = self.sessions.get(head.session_id() or "")
        if worker is not None and not worker.alive:
            worker = None
        stripped = without_token(head.target)
        if worker is None:
            if urlsplit(head.target).path != "/" or head.is_upgrade:
                raise BadRequest(403, "navlab: no session here: open the page's address "
                                      "again to start one")
            self._check_class_token(head)
            worker = await self._new_session()
            cookie = (f"{SESSION_COOKIE}={worker.session_id}; Path=/; HttpOnly; "
                      "SameSite=Strict")
            writer.write(response(303, "navlab: your session is ready\n",
                                  extra=[("Location", stripped or head.target),
                                         ("Set-Cookie", cookie)]))
            return
        if stripped is not None:  # the printed URL opened again: keep its session
            writer.write(response(303, "navlab: your session\n", extra=[("Location", stripped)]))
            return
        await self._forward(head, worker, reader, writer)

    def _check_class_token(self, head: RequestHead) -> None:
        if self.class_token is None:
            return
        given = dict(parse_qsl(urlsplit(head.target).query)).get(TOKEN_PARAM)
        if given is None:
            raise BadRequest(403, "navlab: this page needs its token: open the URL that "
                                  "`navlab serve --per-client` printed (it ends in ?token=...)")
        if not secrets.compare_digest(given.encode(), self.class_token.encode()):
            raise BadRequest(403, "navlab: wrong token: open the URL that `navlab serve "
                                  "--per-client` printed")

    async def _forward(self, head: RequestHead, worker: Worker, reader: asyncio.StreamReader,
                       writer: asyncio.StreamWriter) -> None:
        """Pass this request (and, for a WebSocket, the whole connection) to ``worker``."""
        try:
            up_reader, up_writer = await asyncio.open_connection(
                "127.0.0.1", worker.port, limit=MAX_RESPONSE_HEAD_BYTES)
        except OSError:
            raise BadRequest(503, "navlab: this session has ended: reload the page") from None
        worker.touch()
        lines = [f"{head.method} {head.target} {head.version}"]
        lines += [f"{k}: {v}" for k, v in head.headers if k.lower() != "cookie"]
        lines.append(f"Cookie: navlab-token-{worker.port}={worker.token}")
        up_writer.write(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1"))
        try:
            answer = await up_reader.readuntil(b"\r\n\r\n")
            # the worker's own token cookie stays between the front and the worker
            kept = [line for line in answer.split(b"\r\n")
                    if not line.lower().startswith(b"set-cookie:")]
            writer.write(b"\r\n".join(kept))
            await asyncio.gather(_copy(reader, up_writer), _copy(up_reader, writer))
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, ConnectionError):
            pass
        finally:
            up_writer.close()


async def _copy(source: asyncio.StreamReader, sink: asyncio.StreamWriter) -> None:
    """Copy ``source`` to ``sink`` until ``source`` ends, then close ``sink``'s writing side."""
    try:
        while chunk := await source.read(COPY_CHUNK):
            sink.write(chunk)
            await sink.drain()
    except ConnectionError:
        pass
    finally:
        with contextlib.suppress(Exception):
            if sink.can_write_eof():
                sink.write_eof()
            else:
                sink.close()


@dataclass
class ClassServerThread:
    """A :class:`ClassServer` on its own event loop in a background thread (tests, benches).

        >>> with ClassServerThread(ClassConfig(port=0, max_sessions=2)) as front:
        ...     print(front.server.url)
    """

    config: ClassConfig
    server: ClassServer = field(init=False)
    _loop: asyncio.AbstractEventLoop = field(init=False)
    _thread: threading.Thread = field(init=False)

    def __enter__(self) -> "ClassServerThread":
        self.server = ClassServer(self.config)
        self._loop = asyncio.new_event_loop()
        started = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(self._loop)
            self._loop.run_until_complete(self.server.start())
            started.set()
            self._loop.run_forever()

        self._thread = threading.Thread(target=run, name="navlab-front", daemon=True)
        self._thread.start()
        if not started.wait(30):
            raise RuntimeError("the front server did not start")
        return self

    def call(self, coroutine: Any, timeout: float | None = None) -> Any:
        """Run ``coroutine`` on the front's loop and return its result."""
        return asyncio.run_coroutine_threadsafe(coroutine, self._loop).result(timeout)

    def __exit__(self, *exc: object) -> None:
        self.call(self.server.close(), 60)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)


async def serve_forever(config: ClassConfig) -> None:
    """Serve ``config`` until cancelled (Ctrl-C), printing the URL a class opens."""
    server = ClassServer(config)
    await server.start()
    print(f"navlab is running at {server.url}  (one session per browser, at most "
          f"{config.max_sessions}; Ctrl-C to stop)", flush=True)
    try:
        await asyncio.Event().wait()
    finally:
        await server.close()


def serve_command(args: Any) -> int:
    """``navlab serve --per-client``: the scenario is loaded once here, so a bad file is
    reported (file:line: field) before any browser comes; exit status as ``navlab serve``."""
    import signal

    from app import cli

    for flag, value in (("--record", getattr(args, "record", None)),
                        ("--foxglove", getattr(args, "foxglove", None))):
        if value is not None:
            print(f"navlab serve: {flag} records or bridges one session; it cannot be "
                  "combined with --per-client", file=sys.stderr)
            return cli.EXIT_BAD_INPUT
    try:
        scenario = cli.resolve_scenario(args.scenario)
    except FileNotFoundError as exc:
        print(f"navlab serve: {exc}", file=sys.stderr)
        return cli.EXIT_BAD_INPUT
    session, status = cli.load_session(scenario, args.seed)
    if session is None:
        return status
    for warning in session.warnings:
        print(f"navlab serve: warning: {warning}", file=sys.stderr)
    del session
    config = ClassConfig(host=args.host, port=args.port, scenario=scenario, seed=args.seed,
                         speed=cli.speed_value(args.speed), idle_timeout_s=args.idle_timeout,
                         max_sessions=args.max_sessions,
                         allow_origins=tuple(args.allow_origins))
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # `kill` ends workers as Ctrl-C
    try:
        asyncio.run(serve_forever(config))
    except OSError as exc:
        print(f"navlab serve: cannot start the web server on {args.host}:{args.port}: {exc}",
              file=sys.stderr)
        return cli.EXIT_NO_SERVER
    except KeyboardInterrupt:
        print("\nnavlab: stopping", flush=True)
    return 0

if __name__ == "__main__":
    sys.exit(worker_main())
