"""What a browser may send: every message is screened before viser sees it.

viser dispatches whatever a client sends: a dropdown value that was never offered, a slider
value outside its range (or the string "nan"), any property of any control (``removed``,
``disabled``), a 40 MB editor text, an upload of any size, a request to open a public share
tunnel, NaN rays. :class:`MessageGate` sits in front of viser's receive loop (see
:func:`app.security.start_viser`) and drops a message unless

- its size and the sender's rate stay within :class:`Limits` (token buckets per connection);
- its type is one the navlab page uses (:data:`ACCEPTED`), and it decodes as that type
  (msgspec checks it against viser's own message annotations);
- every number in it is finite;
- a control update sets only ``value``, of a control the page shows, enabled and visible, to
  a value it offered: one of a dropdown's or button group's options, a number within a
  slider's or vector's range, a bool for a checkbox, a text within ``max_text_bytes``;
- an upload declares a size within ``max_upload_bytes`` and its parts add up to no more.

A refused message changes nothing: the control shows the server's value again and the page
that sent it gets a red "navlab refused ..." notification (at most a few a second).

Limits (documented in the README): text and uploads 1 MB; one message 1.1 MB (larger ones are
refused unread; over 16 MiB websockets closes the connection); 100 messages a second (bursts
of 200) and 8 MB a second (bursts of 16 MB) per connection.
"""

from __future__ import annotations

import collections
import logging
import math
import time
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Callable

import msgspec
import viser
from viser import _messages as vm

log = logging.getLogger(__name__)

# The messages the navlab page sends; anything else (share-tunnel requests, render
# responses nobody asked for, command-palette triggers, ...) is refused.
ACCEPTED: dict[str, type] = {cls.__name__: cls for cls in (
    vm.ViewerCameraMessage, vm.GuiUpdateMessage, vm.FileTransferStartUpload,
    vm.FileTransferPart, vm.SceneNodeClickMessage, vm.SceneNodeDragMessage,
    vm.ScenePointerMessage, vm.GuiButtonHoldMessage)}
MAX_WALKED = 100_000         # values looked at for non-finite numbers, per message
MAX_UPLOADS_IN_FLIGHT = 4    # per connection
NOTICES_PER_S, NOTICE_BURST = 1.0, 3.0


@dataclass(frozen=True)
class Limits:
    """What one browser connection may send."""

    max_text_bytes: int = 1_000_000
    max_upload_bytes: int = 1_000_000
    max_message_bytes: int = 1_100_000
    messages_per_s: float = 100.0
    message_burst: float = 200.0
    bytes_per_s: float = 8e6
    byte_burst: float = 16e6


def megabytes(n: float) -> str:
    return f"{n / 1e6:.1f} MB"


class TokenBucket:
    """``capacity`` tokens, refilled at ``rate`` a second; :meth:`take` spends them."""

    def __init__(self, rate: float, capacity: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.rate, self.capacity, self.clock = rate, capacity, clock
        self.tokens, self._last = capacity, clock()

    def take(self, amount: float = 1.0) -> bool:
        """Spend ``amount`` tokens if there are that many; False (nothing spent) if not."""
        now = self.clock()
        self.tokens = min(self.capacity, self.tokens + (now - self._last) * self.rate)
        self._last = now
        if amount > self.tokens:
            return False
        self.tokens -= amount
        return True


class _Head(msgspec.Struct):
    """The two fields read from a message before it is decoded in full."""

    type: str
    uuid: str = ""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def first_non_finite(obj: Any, path: str) -> str | None:
    """The path of the first NaN or infinite number inside ``obj``, or None."""
    stack, seen = [(obj, path)], 0
    while stack and seen < MAX_WALKED:
        value, where = stack.pop()
        seen += 1
        if isinstance(value, float) and not math.isfinite(value):
            return f"{where} = {value}"
        if is_dataclass(value) and not isinstance(value, type):
            stack += [(getattr(value, f.name), f"{where}.{f.name}") for f in fields(value)]
        elif isinstance(value, (list, tuple)):
            stack += [(v, f"{where}[{i}]") for i, v in enumerate(value)]
        elif isinstance(value, dict):
            stack += [(v, f"{where}.{k}") for k, v in value.items()]
    return None


def _range_text(lo: Any, hi: Any) -> str:
    return f"{'-inf' if lo is None else lo} to {'inf' if hi is None else hi}"


def _check_number(value: Any, lo: float | None, hi: float | None, integral: bool) -> str | None:
    if not _is_number(value):
        return f"expected a number, got {type(value).__name__} {str(value)[:40]!r}"
    if not math.isfinite(value):
        return f"expected a finite number, got {value}"
    if integral and value != int(value):
        return f"expected a whole number, got {value}"
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        return f"{value} is outside the range {_range_text(lo, hi)}"
    return None


def _check_vector(handle: Any, value: Any) -> str | None:
    n = len(handle.value)
    if not isinstance(value, (list, tuple)) or len(value) != n:
        return f"expected {n} numbers, got {str(value)[:60]!r}"
    lo, hi = handle.min or (None,) * n, handle.max or (None,) * n
    for i, v in enumerate(value):
        problem = _check_number(v, lo[i], hi[i], integral=False)
        if problem:
            return f"component {i + 1}: {problem}"
    return None


def _check_choice(handle: Any, value: Any) -> str | None:
    if isinstance(value, str) and value in handle.options:
        return None
    return f"{str(value)[:200]!r} is not one of the {len(handle.options)} options offered"


def check_value(handle: Any, value: Any, limits: Limits) -> str | None:
    """Why ``value`` sent for the control ``handle`` is refused, or None when the control
    offered it."""
    if handle.disabled:
        return "the control is disabled"
    if not handle.visible:
        return "the control is hidden"
    if isinstance(handle, viser.GuiButtonHandle):
        return None if value is True else f"a button sends true, got {str(value)[:40]!r}"
    if isinstance(handle, (viser.GuiDropdownHandle, viser.GuiButtonGroupHandle)):
        return _check_choice(handle, value)
    if isinstance(handle, viser.GuiCheckboxHandle):
        return None if isinstance(value, bool) else f"expected true or false, got {value!r:.40}"
    if isinstance(handle, viser.GuiTextHandle):
        if not isinstance(value, str):
            return f"expected text, got {type(value).__name__}"
        size = len(value.encode("utf-8", "surrogatepass"))
        if size > limits.max_text_bytes:
            return f"the text is {megabytes(size)}; the limit is {megabytes(limits.max_text_bytes)}"
        return None
    if isinstance(handle, (viser.GuiSliderHandle, viser.GuiNumberHandle)):
        integral = isinstance(handle.value, int)
        return _check_number(value, handle.min, handle.max, integral)
    if isinstance(handle, (viser.GuiVector2Handle, viser.GuiVector3Handle)):
        return _check_vector(handle, value)
    return f"navlab takes no values from a {type(handle).__name__} from the page"


@dataclass
class _Upload:
    declared: int
    received: int = 0


@dataclass
class Peer:
    """What the gate keeps per connection: its buckets, uploads and refusal notices."""

    limits: Limits
    clock: Callable[[], float] = time.monotonic
    uploads: dict[str, _Upload] = field(default_factory=dict)
    refused_uploads: collections.deque = field(default_factory=lambda: collections.deque(maxlen=16))
    suppressed: int = 0

    def __post_init__(self) -> None:
        lim = self.limits
        self.messages = TokenBucket(lim.messages_per_s, lim.message_burst, self.clock)
        self.bytes = TokenBucket(lim.bytes_per_s, lim.byte_burst, self.clock)
        self.notices = TokenBucket(NOTICES_PER_S, NOTICE_BURST, self.clock)


class Refused(Exception):
    """A message was dropped; ``str(exc)`` says why (shown in the page).

    ``quiet`` refusals (the rest of an upload already refused) are dropped without a notice;
    ``resync`` is the control whose value the page must be shown again; ``upload`` the
    refused upload whose progress the page must stop showing."""

    def __init__(self, text: str, *, quiet: bool = False, resync: Any = None,
                 upload: vm.FileTransferStartUpload | None = None) -> None:
        super().__init__(text)
        self.quiet, self.resync, self.upload = quiet, resync, upload


class MessageGate:
    """Screens every message of every connection of one viser server (see module doc)."""

    def __init__(self, limits: Limits = Limits()) -> None:
        self.limits = limits
        self.server: viser.ViserServer | None = None
        self.recent: collections.deque[str] = collections.deque(maxlen=100)
        self.refused_count = 0
        self._checks: dict[str, Callable[[Peer, Any], None]] = {
            "GuiUpdateMessage": self._check_update,
            "FileTransferStartUpload": self._check_upload_start,
            "FileTransferPart": self._check_upload_part,
            "ScenePointerMessage": self._check_pointer,
            "GuiButtonHoldMessage": self._check_hold,
        }

    def bind(self, server: viser.ViserServer) -> None:
        """Start screening for ``server`` (until then every message is refused)."""
        self.server = server

    # --- the hook (see app.security.start_viser) ------------------------------------------

    def wrap_handler(self, handler: Callable[[Any], Any]) -> Callable[[Any], Any]:
        """viser's connection handler, with the connection's ``recv`` screened."""
        async def gated(connection: Any) -> None:
            peer = Peer(self.limits)
            receive = connection.recv

            async def recv(*args: Any, **kwargs: Any) -> Any:
                while True:
                    data = await receive(*args, **kwargs)
                    try:
                        self.screen(peer, data)
                        return data
                    except Refused as refused:
                        self._refused(peer, connection, refused)
            connection.recv = recv
            await handler(connection)
        return gated

    # --- screening ------------------------------------------------------------------------

    def screen(self, peer: Peer, data: Any) -> None:
        """Raise :class:`Refused` unless the message ``data`` may reach viser."""
        try:
            self._screen(peer, data)
        except Refused:
            raise
        except Exception as exc:  # a bug here must drop the message, not let it through
            log.exception("the message gate failed on a message")
            raise Refused(f"a message navlab could not check ({type(exc).__name__})") from exc

    def _screen(self, peer: Peer, data: Any) -> None:
        if self.server is None:
            raise Refused("the page is still starting")
        if not isinstance(data, bytes):
            raise Refused("a text frame (the page sends binary messages)")
        if not peer.messages.take():
            raise Refused(f"too many messages from this page (over "
                          f"{peer.limits.messages_per_s:g} a second)")
        if not peer.bytes.take(min(len(data), peer.limits.byte_burst)):
            raise Refused(f"too much data from this page (over "
                          f"{megabytes(peer.limits.bytes_per_s)} a second)")
        head = self._head(data)
        if len(data) > self.limits.max_message_bytes:
            raise self._oversized(head, len(data))
        cls = ACCEPTED.get(head.type)
        if cls is None:
            raise Refused(f"a {head.type[:60]} message: the navlab page does not use it")
        try:
            message = msgspec.msgpack.decode(data, type=cls)
        except (msgspec.DecodeError, RecursionError) as exc:
            raise Refused(f"a malformed {head.type}: {str(exc)[:200]}") from None
        bad = first_non_finite(message, head.type)
        if bad is not None:
            raise Refused(f"a number that is not finite: {bad}")
        check = self._checks.get(head.type)
        if check is not None:
            check(peer, message)

    @staticmethod
    def _head(data: bytes) -> _Head:
        try:
            return msgspec.msgpack.decode(data, type=_Head)
        except (msgspec.DecodeError, RecursionError) as exc:
            raise Refused(f"a malformed message: {str(exc)[:200]}") from None

    def _oversized(self, head: _Head, size: int) -> Refused:
        limit = megabytes(self.limits.max_message_bytes)
        handle = self._input(head.uuid) if head.type == "GuiUpdateMessage" else None
        if handle is not None:
            return Refused(f"{handle.label}: a value of {megabytes(size)}; the limit is "
                           f"{megabytes(self.limits.max_text_bytes)}", resync=handle)
        return Refused(f"a {head.type[:60]} message of {megabytes(size)}; the limit is {limit}")

    def _input(self, uuid: str) -> Any:
        assert self.server is not None
        return self.server.gui._gui_input_handle_from_uuid.get(uuid)  # viser's registry

    def _check_update(self, peer: Peer, message: vm.GuiUpdateMessage) -> None:
        handle = self._input(message.uuid)
        if handle is None or handle._impl.removed:
            raise Refused("an update for a control this page does not show")
        if set(message.updates) != {"value"}:
            names = ", ".join(sorted(map(str, message.updates)))[:120]
            raise Refused(f"{handle.label}: the page may set only its value, not {names}",
                          resync=handle)
        problem = check_value(handle, message.updates["value"], self.limits)
        if problem is not None:
            raise Refused(f"{handle.label}: {problem}", resync=handle)

    def _check_hold(self, peer: Peer, message: vm.GuiButtonHoldMessage) -> None:
        """A held button (the Drive tab's hold-to-drive): one the page shows, at a rate it offered."""
        handle = self._input(message.uuid)
        if not isinstance(handle, viser.GuiButtonHandle) or handle._impl.removed:
            raise Refused("a hold for a button this page does not show")
        if message.frequency not in handle._button_impl.hold_cbs_from_freq:
            raise Refused(f"{handle.label}: held at {message.frequency:g} Hz, a rate it does not offer")

    def _check_upload_start(self, peer: Peer, message: vm.FileTransferStartUpload) -> None:
        handle = self._input(message.source_component_uuid)
        name = message.filename[:80]
        if not isinstance(handle, viser.GuiUploadButtonHandle) or handle.disabled:
            self._refuse_upload(peer, message, f"an upload of {name!r} to no upload button")
        if message.size_bytes > self.limits.max_upload_bytes:
            self._refuse_upload(peer, message, (
                f"{handle.label}: {name!r} is {megabytes(message.size_bytes)}; the limit is "
                f"{megabytes(self.limits.max_upload_bytes)}"))
        if (message.size_bytes < 0 or not 0 <= message.part_count <= message.size_bytes
                or (message.part_count == 0) != (message.size_bytes == 0)):
            self._refuse_upload(peer, message, f"{handle.label}: {name!r} declares "
                                f"{message.part_count} parts for {message.size_bytes} bytes")
        if len(peer.uploads) >= MAX_UPLOADS_IN_FLIGHT:
            self._refuse_upload(peer, message, f"{handle.label}: more than "
                                f"{MAX_UPLOADS_IN_FLIGHT} uploads at once")
        if message.size_bytes:
            peer.uploads[message.transfer_uuid] = _Upload(message.size_bytes)

    @staticmethod
    def _refuse_upload(peer: Peer, message: vm.FileTransferStartUpload, text: str) -> None:
        peer.refused_uploads.append(message.transfer_uuid)
        raise Refused(text, upload=message)

    def _check_upload_part(self, peer: Peer, message: vm.FileTransferPart) -> None:
        upload = peer.uploads.get(message.transfer_uuid)
        if upload is None:
            quiet = message.transfer_uuid in peer.refused_uploads
            raise Refused("a file part for no upload in progress", quiet=quiet)
        upload.received += len(message.content)
        if upload.received > upload.declared:
            del peer.uploads[message.transfer_uuid]
            peer.refused_uploads.append(message.transfer_uuid)
            raise Refused(f"an upload sent more than the {upload.declared} bytes it declared")
        if upload.received == upload.declared:
            del peer.uploads[message.transfer_uuid]

    def _check_pointer(self, peer: Peer, message: vm.ScenePointerMessage) -> None:
        if message.event_type == "click" and (message.ray_origin is None
                                              or message.ray_direction is None):
            raise Refused("a click without its ray")
        if not 1 <= len(message.screen_pos) <= 2:
            raise Refused(f"a pointer event with {len(message.screen_pos)} screen positions")

    # --- refusals -------------------------------------------------------------------------

    def _refused(self, peer: Peer, connection: Any, refused: Refused) -> None:
        self.refused_count += 1
        if refused.resync is not None:
            self._resync(refused.resync)
        if refused.upload is not None:
            self._end_upload(connection, refused.upload)
        if refused.quiet:
            return
        text = f"refused: {refused}"
        self.recent.append(text)
        if not peer.notices.take():
            peer.suppressed += 1
            return
        if peer.suppressed:
            text += f" (and {peer.suppressed} more refused)"
            peer.suppressed = 0
        log.warning("navlab %s", text)
        self._notify(connection, text)

    @staticmethod
    def _resync(handle: Any) -> None:
        """Send the control's server value again, so the page stops showing the refused one."""
        if not isinstance(handle, (viser.GuiButtonHandle, viser.GuiUploadButtonHandle)):
            handle._queue_update("value", handle.value)

    def _end_upload(self, connection: Any, start: vm.FileTransferStartUpload) -> None:
        """Tell the page a refused upload is over: viser's client keeps its upload button
        disabled and a spinner up until every byte is acknowledged."""
        client = self._client_of(connection)
        if client is None:
            return
        size = max(start.size_bytes, 0)
        client._websock_connection.queue_message(vm.FileTransferPartAck(
            start.source_component_uuid, start.transfer_uuid, size, size))
        client._websock_connection.queue_message(
            vm.RemoveNotificationMessage(f"upload-{start.transfer_uuid}"))  # the client's id

    def _notify(self, connection: Any, text: str) -> None:
        client = self._client_of(connection)
        if client is not None:
            client.add_notification("navlab refused a message", text, color="red",
                                    auto_close_seconds=10.0)

    def _client_of(self, connection: Any) -> viser.ClientHandle | None:
        """The viser client of a websockets connection (none before its first camera message)."""
        assert self.server is not None
        live = getattr(self.server._websock_server, "_live_connections", {})
        for client_id, conn in list(live.items()):
            if conn is connection:
                return self.server.get_clients().get(client_id)
        return None
