"""Everything drawn flat on the floor, composited into ONE texture on ONE plane.

In software WebGL (SwiftShader) a frame costs what its pixels cost, and every full-floor
image plane (the floor's grid picture, the occupancy map, the map panel's grid, its
difference overlay, AMCL's likelihood field) is one more pass over most of the screen
(measured with ``bench/page.py --attribute``: the floor picture and the map's grid each cost
a frame ~90 ms of the GPU process's CPU on a 2-core machine). So the panels no longer add
image planes of their own: each hands its picture to the :class:`FloorComposite` of the page
(``floor_for(server)``) as a *layer* -- an image placed as viser's ``add_image`` would place
it (centre, yaw, render width and height; row 0 at −y) -- and the composite paints the layers
in a fixed order (:data:`ORDER`, bottom first: opaque RGB layers cover, RGBA layers blend
with their alpha as the GPU's alpha blending did) into one RGB image the size of the floor,
sent to the browser only when a layer changed and no more often than every
``MIN_PERIOD_S`` of wall time (this is the viewer, not the core), so a map growing under
SLAM still shows within half a second.

Each layer is resampled onto the composite's pixels by nearest neighbour, through an index
map computed once per layer geometry (separable for an axis-aligned layer), so a re-composite
is a few array gathers and blends; the PNG encoding of the result is most of its cost.

The composite goes to the browser as ONE opaque, unlit, textured quad in a GLB
(app.floor_glb: a glTF sampler picks a cheaper texture filter than the image plane's
trilinear one, and an opaque one-sided quad is not blended), its texels the pre-images of the
composite's colours under the page's tone mapping, so the screen shows the composite's
colours -- as long as the tone mapping can show them: ``kind="auto"`` (the default) sends
the GLB while every colour of the composite shows within :data:`EXACT_LEVELS` (the floor, its
grid lines and the map do) and viser's image plane (``add_image``, not tone-mapped) while a
layer holds colours that it cannot (the global costmap's saturated cyan, the likelihood
field's ramp), so what the user sees is never the cheaper floor's approximation;
``"glb"`` and ``"image"`` pin one (bench/page.py --floor-ab). viser drops a replaced GLB at
once and shows nothing until the new one is parsed, so each new composite is a NEW node under
``name`` (``/floor/v<k>``) and the one before it is removed :data:`SWAP_DELAY_S` of wall time
later: meanwhile both are drawn, the newer over the older (same quad and depth; three.js
sorts opaque objects by material id, i.e. age, and depth-tests LessEqual; an image plane is
transparent, so it is drawn after either), so the floor is never absent. An image plane
followed by an image plane is updated in place (viser keeps the old texture until the new
one is decoded).
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import viser

from app import floor_glb

# Bottom first. The local costmap is not here: it is small and moves with the robot at
# ~2 Hz, so it stays a small plane of its own (re-sending the whole floor for it would cost
# more than the pixels it covers).
ORDER = ("floor", "map", "map_panel", "difference", "global_costmap", "likelihood_field")
MIN_PERIOD_S = 0.5        # at most 2 composites a second
MAX_PX = 2048             # the composite is at most this many pixels on a side
Z = 0.0
SWAP_DELAY_S = 1.0        # a replaced floor GLB stays this long under its successor
KINDS = ("auto", "glb", "image")
EXACT_LEVELS = 1          # "auto": the GLB only while it shows every colour this close

_registry: "weakref.WeakKeyDictionary[viser.ViserServer, FloorComposite]" = (
    weakref.WeakKeyDictionary())


def floor_for(server: viser.ViserServer) -> "FloorComposite | None":
    """The floor composite of the page served by ``server`` (None before the scene is built)."""
    return _registry.get(server)


@dataclass
class FloorLayer:
    """One picture on the floor, placed as viser places an image: ``centre`` (x, y) and
    ``yaw`` of the plane, ``width`` × ``height`` metres, row 0 of ``image`` at −y."""

    image: np.ndarray
    centre: tuple[float, float]
    yaw: float
    width: float
    height: float
    visible: bool = True
    _index: tuple | None = field(default=None, repr=False)  # (key, index arrays)

    def geometry(self) -> tuple:
        return (self.image.shape[:2], self.centre, self.yaw, self.width, self.height)


class FloorComposite:
    """The one floor plane of a page: a square of ``size`` metres centred on ``centre``, at
    ``px_per_m`` pixels a metre (fewer if that would exceed :data:`MAX_PX`)."""

    def __init__(self, server: viser.ViserServer, centre: tuple[float, float], size: float,
                 px_per_m: float, name: str = "/floor", min_period_s: float = MIN_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic, kind: str = "auto",
                 min_filter: int = floor_glb.MIN_FILTER,
                 swap_delay_s: float = SWAP_DELAY_S) -> None:
        if kind not in KINDS:
            raise ValueError(f"FloorComposite kind {kind!r}: expected one of {list(KINDS)}")
        self.server, self.name, self.size = server, name, float(size)
        self.kind, self.min_filter, self.swap_delay_s = kind, int(min_filter), swap_delay_s
        self.centre = (float(centre[0]), float(centre[1]))
        self.n = max(2, min(MAX_PX, int(round(size * px_per_m))))
        self.px_per_m = self.n / self.size
        self.min_period_s, self.clock = min_period_s, clock
        self.layers: dict[str, FloorLayer] = {}
        self.sends = 0                 # composites sent (tests read it)
        self.image: np.ndarray | None = None  # the composite last sent
        # the node showing the composite last sent (a child of ``root``): viser's ImageHandle
        # or GlbHandle, as ``shown_as`` says; those it replaced, with when they go
        self.handle: viser.ImageHandle | viser.GlbHandle | None = None
        self.shown_as: str | None = None
        self.root: viser.FrameHandle | None = None
        self.retiring: list[tuple[viser.SceneNodeHandle, float]] = []
        self._dirty = True
        self._sent_at = -math.inf
        _registry[server] = self

    # --- layers ----------------------------------------------------------------------------

    def set_layer(self, name: str, image: np.ndarray, centre: tuple[float, float],
                  yaw: float, width: float, height: float, visible: bool = True) -> None:
        """Put (or replace) layer ``name`` (one of :data:`ORDER`); RGB covers, RGBA blends."""
        if name not in ORDER:
            raise ValueError(f"floor layer {name!r}: expected one of {list(ORDER)}")
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] not in (3, 4) or image.dtype != np.uint8 \
                or image.shape[0] < 1 or image.shape[1] < 1:
            raise ValueError(f"floor layer {name!r}: an (H, W, 3|4) uint8 image, got "
                             f"{image.shape} {image.dtype}")
        if not (width > 0 and height > 0):
            raise ValueError(f"floor layer {name!r}: size {width} × {height} m")
        old = self.layers.get(name)
        layer = FloorLayer(image, (float(centre[0]), float(centre[1])), float(yaw),
                           float(width), float(height), bool(visible))
        if old is not None and old._index is not None and old.geometry() == layer.geometry():
            layer._index = old._index
        self.layers[name] = layer
        self._dirty = True

    def remove_layer(self, name: str) -> None:
        if self.layers.pop(name, None) is not None:
            self._dirty = True

    def set_visible(self, name: str, visible: bool) -> None:
        layer = self.layers.get(name)
        if layer is not None and layer.visible != bool(visible):
            layer.visible = bool(visible)
            self._dirty = True

    def shows(self, name: str) -> bool:
        """Whether layer ``name`` is in the composite (present and visible)."""
        layer = self.layers.get(name)
        return layer is not None and layer.visible

    # --- compositing -----------------------------------------------------------------------

    def pixel_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x of each column's and y of each row's pixel centres (row 0 at −y)."""
        half = self.size / 2
        step = self.size / self.n
        xs = self.centre[0] - half + (np.arange(self.n) + 0.5) * step
        ys = self.centre[1] - half + (np.arange(self.n) + 0.5) * step
        return xs, ys

    def _index(self, layer: FloorLayer) -> tuple:
        """Where each composite pixel falls in ``layer.image``: ('axis', rows, cols, r0, r1,
        c0, c1) for an axis-aligned layer (the covered block and its source rows / columns),
        else ('general', flat pixel indices, flat source indices)."""
        key = layer.geometry()
        if layer._index is not None and layer._index[0] == key:
            return layer._index[1]
        rows_img, cols_img = layer.image.shape[:2]
        xs, ys = self.pixel_centres()
        c, s = math.cos(layer.yaw), math.sin(layer.yaw)
        sx, sy = cols_img / layer.width, rows_img / layer.height
        if abs(s) < 1e-9 and c > 0:
            cols = np.floor((xs - layer.centre[0] + layer.width / 2) * sx).astype(np.int64)
            rows = np.floor((ys - layer.centre[1] + layer.height / 2) * sy).astype(np.int64)
            in_c = np.flatnonzero((cols >= 0) & (cols < cols_img))
            in_r = np.flatnonzero((rows >= 0) & (rows < rows_img))
            if len(in_c) == 0 or len(in_r) == 0:
                index: tuple = ("axis", None, None, 0, 0, 0, 0)
            elif (rows_img, cols_img) == (self.n, self.n) and len(in_r) == len(in_c) == self.n \
                    and np.array_equal(rows, np.arange(self.n)) \
                    and np.array_equal(cols, np.arange(self.n)):
                index = ("same",)  # the composite's own pixels (the floor picture)
            else:
                index = ("axis", rows[in_r[0]:in_r[-1] + 1], cols[in_c[0]:in_c[-1] + 1],
                         int(in_r[0]), int(in_r[-1]) + 1, int(in_c[0]), int(in_c[-1]) + 1)
        else:
            dx = xs[None, :] - layer.centre[0]
            dy = ys[:, None] - layer.centre[1]
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            cols = np.floor((lx + layer.width / 2) * sx).astype(np.int64)
            rows = np.floor((ly + layer.height / 2) * sy).astype(np.int64)
            inside = (cols >= 0) & (cols < cols_img) & (rows >= 0) & (rows < rows_img)
            flat = np.flatnonzero(inside)
            index = ("general", flat, rows.ravel()[flat] * cols_img + cols.ravel()[flat])
        layer._index = (key, index)
        return index

    def composite(self) -> np.ndarray:
        """The floor as one (n, n, 3) RGB image, the visible layers painted in ORDER."""
        out = np.zeros((self.n, self.n, 3), dtype=np.uint8)
        for name in ORDER:
            layer = self.layers.get(name)
            if layer is None or not layer.visible:
                continue
            index = self._index(layer)
            if index[0] == "same":
                _paint(out, layer.image)
            elif index[0] == "axis":
                _, rows, cols, r0, r1, c0, c1 = index
                if rows is None:
                    continue
                src = layer.image[rows[:, None], cols[None, :]]
                _paint(out[r0:r1, c0:c1], src)
            else:
                _, flat, source = index
                if len(flat) == 0:
                    continue
                pixels = out.reshape(-1, 3)
                src = layer.image.reshape(-1, layer.image.shape[2])[source]
                block = pixels[flat]
                _paint(block, src)
                pixels[flat] = block
        return out

    def flush(self, force: bool = False) -> bool:
        """Send the composite if a layer changed and the last send is ``min_period_s`` old
        (or ``force``); True when it sent. Removes the replaced floor nodes whose
        ``swap_delay_s`` is over."""
        now = self.clock()
        self._retire(now)
        if not self._dirty and self.handle is not None:
            return False
        if not force and self.handle is not None and now - self._sent_at < self.min_period_s:
            return False
        self.image = self.composite()
        self._dirty, self._sent_at = False, now
        kind, texels = self._pick()
        if kind == "image" and self.shown_as == "image":
            self.handle.image = self.image
        else:
            self._send(kind, texels, now)
        self.sends += 1
        return True

    def _pick(self) -> tuple[str, np.ndarray | None]:
        """How to show :attr:`image` ("glb" with its texels, or "image") under :attr:`kind`."""
        if self.kind == "image":
            return "image", None
        texels, worst = floor_glb.texel_table().texels(self.image)
        if self.kind == "glb" or worst <= EXACT_LEVELS:
            return "glb", texels
        return "image", None

    def _send(self, kind: str, texels: np.ndarray | None, now: float) -> None:
        """A new node showing :attr:`image`; the one it replaces goes after the swap delay."""
        if self.root is None:
            self.root = self.server.scene.add_frame(self.name, show_axes=False)
        name, old = f"{self.name}/v{self.sends}", self.handle
        if kind == "glb":
            glb = floor_glb.floor_glb(floor_glb.encode_png(texels), self.centre, self.size,
                                      min_filter=self.min_filter, z=Z)
            self.handle = self.server.scene.add_glb(name, glb, cast_shadow=False,
                                                    receive_shadow=False)
        else:
            self.handle = self.server.scene.add_image(
                name, self.image, render_width=self.size, render_height=self.size,
                format="png", position=(self.centre[0], self.centre[1], Z),
                cast_shadow=False, receive_shadow=False)
        self.shown_as = kind
        if old is not None:
            self.retiring.append((old, now + self.swap_delay_s))

    def _retire(self, now: float) -> None:
        while self.retiring and self.retiring[0][1] <= now:
            self.retiring.pop(0)[0].remove()

    def set_kind(self, kind: str, min_filter: int | None = None) -> None:
        """Show the floor as ``kind`` (one of :data:`KINDS`; "glb" and "image" for A/B
        measurements) with ``min_filter`` (the GLB's), re-sent now; what showed it before is
        removed."""
        if kind not in KINDS:
            raise ValueError(f"FloorComposite kind {kind!r}: expected one of {list(KINDS)}")
        for handle, _ in self.retiring:
            handle.remove()
        self.retiring.clear()
        if self.handle is not None:
            self.handle.remove()
        self.handle, self.shown_as, self.kind = None, None, kind
        if min_filter is not None:
            self.min_filter = int(min_filter)
        self._dirty = True
        self.flush(force=True)

    @property
    def pending(self) -> bool:
        """A layer changed since the last send."""
        return self._dirty


def _paint(dst: np.ndarray, src: np.ndarray) -> None:
    """``src`` (RGB: covers; RGBA: blends by its alpha) onto ``dst`` (RGB), in place."""
    if src.shape[-1] == 3:
        dst[...] = src
        return
    alpha = src[..., 3:4].astype(np.uint16)
    if not alpha.any():
        return
    blended = (src[..., :3].astype(np.uint16) * alpha
               + dst.astype(np.uint16) * (255 - alpha) + 127) // 255
    dst[...] = blended.astype(np.uint8)
