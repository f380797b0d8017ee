"""Helpers shared by the browser tests."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
from PIL import Image


def poll(predicate, timeout: float = 15.0, interval: float = 0.1):
    """Wait until ``predicate()`` is truthy; return its value (fail on timeout)."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {predicate.__doc__ or predicate}")
        time.sleep(interval)


# --- a raw WebSocket client speaking viser's wire format (no browser) ----------------------

import msgspec  # noqa: E402
import viser  # noqa: E402
import zstandard  # noqa: E402
from viser import _messages as vm  # noqa: E402

SUBPROTOCOL = f"viser-v{viser.__version__}"


def encode(message) -> bytes:
    """A client → server message as viser's client sends it (msgpack of its fields + type)."""
    return msgspec.msgpack.encode(message.as_serializable_dict())


def decode_frame(data: bytes) -> list[dict]:
    """The messages of one server → client frame (zstd-compressed msgpack, see
    viser.infra._infra._message_producer)."""
    inner = int.from_bytes(data[:8], "little")
    size = int.from_bytes(data[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(data[16:16 + size], max_output_size=inner)
    return msgspec.msgpack.decode(payload)["messages"]


def camera_message() -> vm.ViewerCameraMessage:
    """What a page sends first (viser lists a client once its camera is known)."""
    return vm.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, 2.0, 8.0), fov=1.0, near=0.01, far=1000.0,
        image_height=600, image_width=800, look_at=(2.0, 2.0, 0.0), up_direction=(0.0, 0.0, 1.0))


async def notifications(ws, timeout: float, want: str | None = None) -> list[str]:
    """Bodies of the notifications the server sends within ``timeout`` seconds (stops early
    at one containing ``want``)."""
    import asyncio

    bodies: list[str] = []
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while (left := deadline - loop.time()) > 0:
        try:
            frame = await asyncio.wait_for(ws.recv(), left)
        except asyncio.TimeoutError:
            break
        for m in decode_frame(frame):
            if m["type"] == "NotificationShowMessage":
                bodies.append(m["props"]["body"])
                if want is not None and want in bodies[-1]:
                    return bodies
    return bodies


def canvas_pixels(page, path: str) -> np.ndarray:
    """A screenshot of the 3D view only, as an (H, W, 3) int array (saved to ``path`` for a
    human to look at)."""
    box = page.locator("canvas").first.bounding_box()
    png = page.screenshot(path=path, clip=box)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
