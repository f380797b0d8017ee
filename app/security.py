"""Who may open the page: its own origins only, and a token when it is reachable from others.

viser 1.1.1 serves the page and its WebSocket from one ``websockets`` server and accepts any
``Origin``, so any web site open in the user's browser could connect to ws://127.0.0.1:8080
and drive the session. :func:`start_viser` builds the ``viser.ViserServer`` with every opening
handshake checked by a :class:`HandshakeGuard` first:

- a WebSocket whose ``Origin`` is not the page's own (``http://127.0.0.1:PORT``,
  ``http://localhost:PORT``, ``http://[::1]:PORT``, ``http://HOST:PORT``, plus the origins
  given to ``navlab serve --allow-origin``) gets an HTTP 403 and no WebSocket; a request
  without an ``Origin`` (no browser sends one) is refused as well;
- with a token (required when ``--host`` is not a loopback address, as Jupyter does), every
  request must carry it: ``?token=...`` in the URL, or the cookie the page's first load set
  (viser's client builds its WebSocket URL from the page URL without the query string, so the
  cookie is how the token reaches the WebSocket handshake).

The browser's messages are checked after the handshake by :mod:`app.message_gate`.
"""

from __future__ import annotations

import contextlib
import http
import http.cookies
import logging
import secrets
import socket
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator
from urllib.parse import parse_qs, urlsplit

import viser
import websockets.asyncio.server
from websockets.asyncio.server import ServerConnection
from websockets.http11 import Request, Response

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
WILDCARD_HOSTS = ("0.0.0.0", "::", "")
TOKEN_PARAM = "token"
MAX_FRAME_BYTES = 16 * 1024 * 1024  # websockets closes the connection (1009) beyond this
MAX_LOGGED_REFUSALS = 64            # distinct refusals logged, so a retrying page can't spam

log = logging.getLogger(__name__)

ProcessRequest = Callable[[ServerConnection, Request], Any]


def new_token() -> str:
    """A fresh random page token (URL-safe, 32 bytes of entropy)."""
    return secrets.token_urlsafe(32)


def is_loopback(host: str) -> bool:
    """True when ``host`` only accepts connections from this machine."""
    return host.strip("[]").lower() in LOOPBACK_HOSTS or host.startswith("127.")


def origin_of(scheme: str, host: str, port: int | None) -> str:
    """The ``Origin`` header a browser sends for a page at ``scheme://host:port``."""
    host = host.lower()
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"  # an IPv6 address
    default = {"http": 80, "https": 443}.get(scheme)
    return f"{scheme}://{host}" if port is None or port == default else f"{scheme}://{host}:{port}"


def normalize_origin(text: str) -> str:
    """``text`` (e.g. ``http://lab.example:8080``) as a browser writes it in ``Origin``.

    Raises ValueError naming what was expected when ``text`` is not ``scheme://host[:port]``."""
    expected = "expected an origin like http://lab.example:8080 (scheme://host[:port], no path)"
    try:
        parts = urlsplit(text.strip())
        port = parts.port
    except ValueError:
        raise ValueError(f"{expected}, got {text!r}") from None
    if (parts.scheme not in ("http", "https") or not parts.hostname
            or parts.path not in ("", "/") or parts.query or parts.fragment
            or parts.username or parts.password):
        raise ValueError(f"{expected}, got {text!r}")
    return origin_of(parts.scheme, parts.hostname, port)


def host_names(host: str) -> list[str]:
    """The names a browser may use for a server bound to ``host``: the name itself, and for
    a wildcard bind (``0.0.0.0``) this machine's host names and addresses."""
    names = [host] if host not in ("", "::") else []
    if host in WILDCARD_HOSTS:
        with contextlib.suppress(OSError):
            hostname = socket.gethostname()
            names += [hostname, socket.getfqdn()]
            names += socket.gethostbyname_ex(hostname)[2]
    return [n for n in dict.fromkeys(names) if n]


def page_origins(host: str, port: int, extra: tuple[str, ...] = ()) -> frozenset[str]:
    """Every origin the page at ``host:port`` is served under, plus ``extra``."""
    names = [*LOOPBACK_HOSTS, *host_names(host)]
    return frozenset({origin_of("http", n, port) for n in names} | set(extra))


def request_token(request: Request, cookie_name: str) -> str | None:
    """The token a request carries: ``?token=`` in its path, else the page's cookie."""
    values = parse_qs(urlsplit(request.path).query).get(TOKEN_PARAM)
    if values:
        return values[0]
    for header in request.headers.get_all("Cookie"):
        jar = http.cookies.SimpleCookie()
        with contextlib.suppress(http.cookies.CookieError):
            jar.load(header)
        if cookie_name in jar:
            return jar[cookie_name].value
    return None


def is_websocket_upgrade(request: Request) -> bool:
    """True when ``websockets`` would treat ``request`` as an opening handshake."""
    return any("websocket" in v.lower() for v in request.headers.get_all("Upgrade"))


@dataclass
class HandshakeGuard:
    """The page's handshake policy: allowed origins, and the token when one is required.

    ``port`` is filled in once viser has bound its socket; until then every request is
    refused (no origin is known yet)."""

    host: str
    extra_origins: tuple[str, ...] = ()
    token: str | None = None
    port: int | None = None
    installed: bool = False
    _origins: frozenset[str] = frozenset()
    _logged: set[str] = field(default_factory=set)

    def bind(self, port: int) -> None:
        """Record the port the server listens on (its origins depend on it)."""
        self.port = port
        self._origins = page_origins(self.host, port, self.extra_origins)

    @property
    def origins(self) -> frozenset[str]:
        return self._origins

    @property
    def cookie_name(self) -> str:
        return f"navlab-token-{self.port}"  # cookies are per host, not per port

    def refusal(self, request: Request) -> str | None:
        """Why ``request`` is refused (HTTP 403 text), or None when it may go on."""
        if self.token is not None:
            given = request_token(request, self.cookie_name)
            if given is None:
                return ("navlab: this page needs its token: open the URL that `navlab serve` "
                        "printed (it ends in ?token=...)")
            if not secrets.compare_digest(given.encode(), self.token.encode()):
                return "navlab: wrong token: open the URL that `navlab serve` printed"
        if is_websocket_upgrade(request):
            return self.origin_refusal(request.headers.get_all("Origin"))
        return None

    def origin_refusal(self, origins: list[str]) -> str | None:
        """Why a WebSocket with these ``Origin`` header values is refused, or None."""
        if len(origins) != 1:
            got = "no Origin header" if not origins else f"{len(origins)} Origin headers"
            return f"navlab: refused a WebSocket with {got}: only the page itself may connect"
        origin = origins[0].strip().lower()
        if origin in self._origins:
            return None
        return (f"navlab: refused a WebSocket from origin {origins[0][:200]!r}: only the "
                f"page's own origin may connect (start navlab serve with --allow-origin "
                f"{origins[0][:200]} to allow it)")

    def process_request(self, inner: ProcessRequest | None) -> ProcessRequest:
        """``inner`` (viser's static file server) behind this guard."""
        def guarded(connection: ServerConnection, request: Request) -> Any:
            refused = self.refusal(request)
            if refused is not None:
                self._log_once(refused)
                return connection.respond(http.HTTPStatus.FORBIDDEN, refused + "\n")
            response = inner(connection, request) if inner is not None else None
            if isinstance(response, Response) and self.token is not None:
                self._set_cookie(response)
            return response
        return guarded

    def _set_cookie(self, response: Response) -> None:
        assert self.token is not None
        response.headers["Set-Cookie"] = (f"{self.cookie_name}={self.token}; Path=/; "
                                          "HttpOnly; SameSite=Strict")

    def _log_once(self, text: str) -> None:
        if text not in self._logged and len(self._logged) < MAX_LOGGED_REFUSALS:
            self._logged.add(text)
            log.warning("%s", text)


_PATCH_LOCK = threading.Lock()  # one ViserServer built at a time while serve() is wrapped

Handler = Callable[[ServerConnection], Any]


@contextlib.contextmanager
def _wrapped_serve(guard: HandshakeGuard, wrap_handler: Callable[[Handler], Handler]
                   ) -> Iterator[None]:
    """While building a ViserServer: viser's background thread calls
    ``websockets.asyncio.server.serve(ws_handler, host, port, process_request=...)`` once per
    port it tries. This is the one place we hook viser: in that call we put the guard in
    front of viser's ``process_request`` (called for every HTTP request and every opening
    handshake), lower ``max_size``, and wrap the connection handler (``wrap_handler``: the
    message gate). Calls that are not viser's pass through untouched."""
    real_serve = websockets.asyncio.server.serve

    def serve(handler: Handler, *args: Any, **kwargs: Any) -> Any:
        if getattr(handler, "__module__", None) != "viser.infra._infra":
            return real_serve(handler, *args, **kwargs)
        guard.installed = True
        kwargs["process_request"] = guard.process_request(kwargs.get("process_request"))
        kwargs["max_size"] = MAX_FRAME_BYTES
        return real_serve(wrap_handler(handler), *args, **kwargs)

    with _PATCH_LOCK:
        websockets.asyncio.server.serve = serve
        try:
            yield
        finally:
            websockets.asyncio.server.serve = real_serve


def start_viser(guard: HandshakeGuard, wrap_handler: Callable[[Handler], Handler],
                **viser_kwargs: Any) -> viser.ViserServer:
    """A running ``viser.ViserServer(**viser_kwargs)`` whose handshakes ``guard`` checks and
    whose connections ``wrap_handler`` wraps. Raises RuntimeError (and stops the server) if
    viser did not open its socket through ``websockets.asyncio.server.serve``: a viser
    upgrade must not silently drop the checks."""
    with _wrapped_serve(guard, wrap_handler):
        server = viser.ViserServer(**viser_kwargs)
    if not guard.installed:
        server.stop()
        raise RuntimeError("viser did not open its server through websockets.asyncio.server."
                           "serve: the page's Origin and token checks could not be installed")
    guard.bind(server.get_port())
    return server


def page_url(host: str, port: int, token: str | None) -> str:
    """The URL a person opens for a page served on ``host:port`` (loopback as ``localhost``,
    a wildcard address as this machine's name), with the token when one is required."""
    name = "localhost" if host in ("127.0.0.1", "::1") else host
    if host in WILDCARD_HOSTS:  # listening everywhere: the name others reach us by
        name = socket.gethostname()
    if ":" in name:
        name = f"[{name}]"
    query = f"?token={token}" if token else ""
    return f"http://{name}:{port}/{query}"

