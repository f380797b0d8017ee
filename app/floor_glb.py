"""The floor composite as ONE opaque textured quad in a glTF binary (GLB), unlit.

Why not viser's ``add_image``: its plane is a transparent, double-sided ``MeshBasicMaterial``
whose texture is sampled trilinearly (three.js's default ``LinearMipmapLinear``), and in
software WebGL (SwiftShader) that sampling is most of what the floor costs a frame (the
page's lead measured, on one page load: the floor untextured 199 → 143 GPU-process ms a frame,
its filter Nearest 221 → 201). viser offers no way to set an image's filter; a glTF *sampler*
does (three-stdlib's GLTFLoader honours ``samplers[].minFilter / magFilter``), and a glTF
material can be opaque (``alphaMode`` OPAQUE: no blending, drawn in the opaque pass) and
single-sided.

The GLB holds one quad of four vertices at z = :data:`Z` facing +z, UVs that put the
composite's row 0 at −y and column 0 at −x (where ``add_image`` put them), a material with
``KHR_materials_unlit`` (GLTFLoader makes it a ``MeshBasicMaterial``), and the composite as a
PNG in the BIN chunk (``images[].bufferView`` + ``mimeType``).

Colours. viser's image is not tone-mapped (``toneMapped={false}``), so the screen shows its
texels as they are. A glTF material is tone-mapped (R3F's default: ACES filmic, exposure 1)
and its texture is decoded from sRGB, so the screen shows
``sRGB(ACES(f · linear(texel)))`` for a ``baseColorFactor`` f. ACES never quite reaches 1
(``ACES(12) ≈ 254/255``) and the floor's free map cells are 254, so f > 1 is needed: the
glTF schema asks for factors in [0, 1], but GLTFLoader copies them into the material's colour
unclamped (``Color.setRGB``), and the browser test reads the factor back from the material.
Each texel is then the pre-image of the colour it must show: ACES inverted in closed form
(its output matrix, the per-channel rational RRT/ODT fit -- a quadratic -- and its input
matrix), divided by f, encoded to 8-bit sRGB, and refined by trying the texels around it
with the forward model (8-bit texels cannot hit every screen level: ACES's toe squeezes the
darks, and its mid-tone contrast is > 1). :data:`FACTOR` = 8.8 is the compromise: the
colours of the default floor (its ground and lines, the map's free 254, unknown 205 and
occupied 0) show exactly, every other grey within two levels (255 as 253), the global
costmap's blends mostly within one or two; colours outside what ACES can show (its inscribed
cyan, the ramp's bluest end: ACES desaturates) come out as near as the search finds (up to
~40 levels off in red for the cyan ring). Texture filtering happens before the tone mapping,
so where the GPU blends two texels (edges of lines and walls, far mip levels) the blend
differs from the image plane's by up to ~10 levels (~130 at a wall's black-to-white edge
half-way). The pre-images are cached in a table of all 2²⁴ colours, filled lazily (its pages are
allocated as they are touched), so a composite costs a few array gathers.
"""

from __future__ import annotations

import io
import itertools
from typing import Final

import numpy as np
from PIL import Image

from app.baked_lighting import aces_filmic, aces_filmic_inverse, linear_to_srgb8, srgb_to_linear
from app.lab_mesh import glb_bytes

# glTF sampler filters (the WebGL enums)
NEAREST: Final = 9728
LINEAR: Final = 9729
NEAREST_MIPMAP_NEAREST: Final = 9984
LINEAR_MIPMAP_NEAREST: Final = 9985
NEAREST_MIPMAP_LINEAR: Final = 9986
LINEAR_MIPMAP_LINEAR: Final = 9987
CLAMP_TO_EDGE: Final = 33071
FILTERS = {"nearest": NEAREST, "linear": LINEAR, "linear_mipmap_nearest": LINEAR_MIPMAP_NEAREST,
           "linear_mipmap_linear": LINEAR_MIPMAP_LINEAR}

FACTOR = 8.8                       # baseColorFactor (see the module docstring)
MIN_FILTER = LINEAR_MIPMAP_NEAREST  # the cheapest that looks the same (bench: floor A/B)
MAG_FILTER = LINEAR
Z = 0.0
PNG_COMPRESS_LEVEL = 1             # zlib level: a 1600² composite in ~60 ms rather than ~300

def shown(texels: np.ndarray, factor: float = FACTOR) -> np.ndarray:
    """The 8-bit sRGB colour the page shows for ``texels`` (..., 3) of the GLB floor,
    sRGB(ACES(factor · linear(texel))), as float levels (so that differences are signed)."""
    return linear_to_srgb8(aces_filmic(factor * srgb_to_linear(texels))).astype(float)


_NEIGHBOURS = np.array(list(itertools.product((-1, 0, 1), repeat=3)))
_COARSE_STEP = 5
_coarse: dict[float, tuple[np.ndarray, np.ndarray]] = {}
FAR = 2  # levels: a colour the local search leaves further off gets the global search too


def _coarse_grid(factor: float) -> tuple[np.ndarray, np.ndarray]:
    """Every :data:`_COARSE_STEP`-th texel of the cube and what it shows (once a factor)."""
    grid = _coarse.get(factor)
    if grid is None:
        axis = np.arange(0, 256, _COARSE_STEP)
        texels = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
        grid = _coarse[factor] = (texels.astype(float), shown(texels, factor))
    return grid


def _score(err: np.ndarray) -> np.ndarray:
    return err.max(axis=-1) * 1024 + err.sum(axis=-1)


def _refine(targets: np.ndarray, guess: np.ndarray, factor: float, rounds: int) -> np.ndarray:
    for _ in range(rounds):
        cand = np.clip(guess[:, None, :] + _NEIGHBOURS[None], 0, 255)
        score = _score(np.abs(shown(cand, factor) - targets[:, None, :]))
        guess = cand[np.arange(len(targets)), score.argmin(axis=1)]
    return guess


def preimage(targets: np.ndarray, factor: float = FACTOR) -> np.ndarray:
    """For each 8-bit sRGB colour in ``targets`` (N, 3), the 8-bit texel whose
    :func:`shown` colour is nearest (largest channel error first, then their sum): the
    closed-form inverse, then the 27 texels around it tried, twice. A colour still more
    than :data:`FAR` levels off (outside what ACES shows: saturated cyans, yellows) is
    looked up among every 5th texel of the cube and refined from the best there."""
    targets = np.asarray(targets, dtype=float).reshape(-1, 3)
    guess = linear_to_srgb8(aces_filmic_inverse(srgb_to_linear(targets)) / factor).astype(float)
    guess = _refine(targets, guess, factor, 2)
    err = np.abs(shown(guess, factor) - targets).max(axis=1)
    far = np.flatnonzero(err > FAR)
    if len(far):
        texels, colours = _coarse_grid(factor)
        for k in far:
            best = texels[_score(np.abs(colours - targets[k])).argmin()]
            best = _refine(targets[k:k + 1], best[None], factor, _COARSE_STEP)[0]
            if _score(np.abs(shown(best, factor) - targets[k])) \
                    < _score(np.abs(shown(guess[k], factor) - targets[k])):
                guess[k] = best
    return guess.astype(np.uint8)


class TexelTable:
    """screen colour → GLB texel for all 2²⁴ 8-bit colours, filled as colours turn up.

    One little-endian uint32 a colour (texel r, g, b in its low bytes; in the top byte 1 + how
    many levels the shown colour is off, at most 254, once filled); ``np.zeros`` leaves
    untouched pages unallocated, so the table costs memory only for the parts of the colour
    cube a floor uses."""

    def __init__(self, factor: float = FACTOR) -> None:
        self.factor = float(factor)
        self._table = np.zeros(1 << 24, dtype="<u4")
        self.filled = 0

    def texels(self, image: np.ndarray) -> tuple[np.ndarray, int]:
        """The (H, W, 3) uint8 texels that show as ``image`` (H, W, 3 uint8) on the page, and
        the most levels (any channel) by which a pixel of ``image`` shows off its colour
        through them (flat areas: texture filtering at edges aside)."""
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"TexelTable.texels: an (H, W, 3) uint8 image, got "
                             f"{image.shape} {image.dtype}")
        codes = (image[..., 0].astype(np.uint32) << 16) | (image[..., 1].astype(np.uint32) << 8)
        codes |= image[..., 2]
        values = self._table[codes]
        missing = values == 0
        if missing.any():
            new = np.unique(codes[missing])
            rgb = np.stack([(new >> 16) & 255, (new >> 8) & 255, new & 255], axis=1)
            t = preimage(rgb, self.factor)
            err = np.abs(shown(t, self.factor) - rgb).max(axis=1).astype(np.uint32)
            t = t.astype(np.uint32)
            self._table[new] = (t[:, 0] | (t[:, 1] << 8) | (t[:, 2] << 16)
                                | ((1 + np.minimum(err, 254)) << 24))
            self.filled += len(new)
            values = self._table[codes]
        quads = values.view(np.uint8).reshape(image.shape[:2] + (4,))
        worst = int(quads[..., 3].max()) - 1 if quads.size else 0
        return np.ascontiguousarray(quads[..., :3]), worst


_tables: dict[float, TexelTable] = {}


def texel_table(factor: float = FACTOR) -> TexelTable:
    """The process's one table for ``factor`` (shared by every page's floor)."""
    table = _tables.get(factor)
    if table is None:
        table = _tables[factor] = TexelTable(factor)
    return table


def encode_png(image: np.ndarray, compress_level: int = PNG_COMPRESS_LEVEL) -> bytes:
    """An (H, W, 3) uint8 image as PNG bytes (no gamma or colour-profile chunks, so the
    browser decodes the bytes as they are)."""
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image), "RGB").save(
        out, format="PNG", compress_level=compress_level)
    return out.getvalue()


def floor_glb(png: bytes, centre: tuple[float, float], size: float, factor: float = FACTOR,
              min_filter: int = MIN_FILTER, mag_filter: int = MAG_FILTER,
              z: float = Z) -> bytes:
    """A GLB of one ``size`` × ``size`` m quad centred on ``centre`` at height ``z``, facing
    +z, textured with ``png`` (its row 0 at −y, column 0 at −x), unlit, opaque, one-sided,
    ``baseColorFactor`` (factor, factor, factor, 1), the sampler's filters as given
    (clamped to the edge)."""
    if not png.startswith(b"\x89PNG\r\n\x1a\n"):
        raise ValueError("floor_glb: the texture must be PNG bytes")
    if not (size > 0) or not (factor > 0):
        raise ValueError(f"floor_glb: size {size} m and factor {factor} must be > 0")
    if min_filter not in (NEAREST, LINEAR, NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST,
                          NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR) \
            or mag_filter not in (NEAREST, LINEAR):
        raise ValueError(f"floor_glb: filters {min_filter} / {mag_filter} are not glTF's")
    x0, y0 = centre[0] - size / 2, centre[1] - size / 2
    x1, y1 = x0 + size, y0 + size
    positions = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype="<f4")
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype="<f4")  # v = 0: image row 0
    indices = np.array([0, 1, 2, 0, 2, 3], dtype="<u2")            # counter-clockwise from +z
    blobs = [positions.tobytes(), uvs.tobytes(), indices.tobytes() + b"\0\0", png]
    offsets = np.cumsum([0] + [len(b) for b in blobs])
    views = [{"buffer": 0, "byteOffset": int(offsets[k]), "byteLength": len(blobs[k])}
             for k in range(4)]
    views[0]["target"] = views[1]["target"] = 34962
    views[2]["target"], views[2]["byteLength"] = 34963, 12
    doc = {
        "asset": {"version": "2.0", "generator": "navlab app.floor_glb"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "floor"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                    "indices": 2, "material": 0, "mode": 4}]}],
        "materials": [{"name": "floor",
                       "pbrMetallicRoughness": {"baseColorFactor": [factor, factor, factor, 1],
                                                "baseColorTexture": {"index": 0},
                                                "metallicFactor": 0, "roughnessFactor": 1},
                       "alphaMode": "OPAQUE", "doubleSided": False,
                       "extensions": {"KHR_materials_unlit": {}}}],
        "textures": [{"sampler": 0, "source": 0}],
        "samplers": [{"magFilter": mag_filter, "minFilter": min_filter,
                      "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE}],
        "images": [{"bufferView": 3, "mimeType": "image/png"}],
        "buffers": [{"byteLength": int(offsets[-1])}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": positions.min(axis=0).tolist(), "max": positions.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
    }
    return glb_bytes(doc, b"".join(blobs))
