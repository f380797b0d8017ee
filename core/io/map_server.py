"""nav2_map_server map files: a YAML description plus an image (PGM, PNG, BMP).

Semantics follow nav2_map_server ``map_io`` as in Jazzy and later (reference:
shared/reference/localization.md §4):

* ``image`` is resolved against the YAML's folder (``~/`` is expanded); ``resolution``,
  ``origin: [x, y, yaw]`` (pose of the lower-left pixel's corner), ``occupied_thresh``,
  ``free_thresh`` and ``negate`` are required; ``mode`` is trinary (default), scale or raw,
  case-insensitive.
* the pixel is converted to grey by luminance (0.299 R + 0.587 G + 0.114 B), p = grey / 255;
  occ = 1 − p unless negate, then occ = p.
* trinary: occ ≥ occupied_thresh → 100, occ ≤ free_thresh → 0, otherwise −1; scale: the same
  ends, in between round((occ − free) / (occupied − free) · 100); a pixel with alpha < 255 is −1
  in both. raw: the grey value itself, −1 outside [0, 100].
* image row 0 is the top of the map (largest y); OccupancyGrid row 0 is at the origin, so rows
  are flipped.

Saving goes through core.io.map_saver (one implementation), which writes what ``map_saver`` writes: trinary 254 free / 0 occupied / 205 unknown, scale grey
(100 − v)/100 with transparent unknown, raw v with 255 unknown, and the YAML with 3-decimal
numbers (trinary always writes ``occupied_thresh: 0.65`` and ``free_thresh: 0.196``).

Limits (nav2_map_server has none; a hostile file would exhaust memory): a map has at most
:data:`MAX_MAP_CELLS` cells (2048 x 2048, a 100 m square at 5 cm), checked from the image
header before any pixel is decoded; ``resolution`` lies in [:data:`MIN_RESOLUTION`,
:data:`MAX_RESOLUTION`] m and the origin within ±:data:`MAX_ORIGIN` m.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, UnidentifiedImageError

from core.io.yaml_files import YamlFileError, YamlMap, load_yaml_with_lines
from core.messages import Header, MapMetaData, OccupancyGrid, Point, Pose, Quaternion

MODES = ("trinary", "scale", "raw")
FREE_PIXEL, OCCUPIED_PIXEL, UNKNOWN_PIXEL = 254, 0, 205
# map_saver writes these fixed thresholds for trinary maps (Jazzy map_io.cpp, localization.md §4)
DEFAULT_OCCUPIED_THRESH, DEFAULT_FREE_THRESH = 0.65, 0.25

MAX_MAP_CELLS = 2048 * 2048  # 4 Mi cells; the lab map has 44 196
MIN_RESOLUTION, MAX_RESOLUTION = 1e-3, 100.0  # m per cell: 1 mm .. 100 m
MAX_ORIGIN = 1e5  # m
MAX_IMAGE_BYTES = 64 << 20  # an uncompressed 2048 x 2048 RGBA image is 16 MiB


class MapError(ValueError):
    """A map YAML or image that cannot be loaded or saved; names file, field, expectation."""


# --- loading --------------------------------------------------------------------------------


def _number(doc: YamlMap, key: str, path: Path) -> float:
    value = doc.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(f"{path}:{doc.line_of(key)}: field '{key}': expected a finite number, "
                       f"got {value!r}")
    return float(value)


def _require(doc: YamlMap, key: str, path: Path) -> Any:
    if key not in doc:
        raise MapError(f"{path}:{doc.line}: missing required field '{key}'")
    return doc[key]


def _origin(doc: YamlMap, path: Path) -> list[float]:
    origin = _require(doc, "origin", path)
    if (not isinstance(origin, list) or len(origin) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in origin)):
        raise MapError(f"{path}:{doc.line_of('origin')}: field 'origin': expected 3 numbers "
                       f"[x, y, yaw], got {origin!r}")
    for i, (name, limit) in enumerate((("x", MAX_ORIGIN), ("y", MAX_ORIGIN), ("yaw", math.inf))):
        if not math.isfinite(origin[i]) or abs(origin[i]) > limit:
            within = f" within ±{limit:g} m" if math.isfinite(limit) else ""
            raise MapError(f"{path}:{origin.line_of(i)}: field 'origin[{i}]' ({name}): expected a "
                           f"finite number{within}, got {origin[i]!r}")
    return [float(v) for v in origin]


def read_map_yaml(yaml_path: str | Path, warnings: list[str] | None = None) -> dict[str, Any]:
    """Parse and validate a map YAML; returns image (absolute Path), resolution, origin,
    negate (bool), occupied_thresh, free_thresh, mode, and ``image_line`` (the line of
    ``image``). Duplicate keys are reported into ``warnings``."""
    path = Path(yaml_path)
    try:
        doc = load_yaml_with_lines(path, warnings)
    except YamlFileError as exc:
        raise MapError(str(exc)) from None
    if not isinstance(doc, YamlMap):
        raise MapError(f"{path}: expected a mapping with image, resolution, origin, negate, "
                       f"occupied_thresh, free_thresh")
    image = _require(doc, "image", path)
    if not isinstance(image, str) or not image.strip():
        raise MapError(f"{path}:{doc.line_of('image')}: field 'image': expected a non-empty "
                       f"file name, got {image!r}")
    image_path = Path(image).expanduser()
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    for key in ("resolution", "occupied_thresh", "free_thresh"):
        _require(doc, key, path)
    resolution = _number(doc, "resolution", path)
    if resolution <= 0:
        raise MapError(f"{path}:{doc.line_of('resolution')}: field 'resolution': expected > 0 "
                       f"(metres per cell), got {resolution}")
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise MapError(f"{path}:{doc.line_of('resolution')}: field 'resolution': expected "
                       f"{MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} metres per cell, got {resolution!r}")
    origin = _origin(doc, path)
    occ, free = _number(doc, "occupied_thresh", path), _number(doc, "free_thresh", path)
    if not (0.0 <= free <= occ <= 1.0):
        raise MapError(f"{path}:{doc.line_of('free_thresh')}: fields 'free_thresh' {free} and "
                       f"'occupied_thresh' {occ}: expected 0 <= free_thresh <= occupied_thresh <= 1")
    negate = _require(doc, "negate", path)
    if not isinstance(negate, (int, bool)):
        raise MapError(f"{path}:{doc.line_of('negate')}: field 'negate': expected 0, 1 or a bool, "
                       f"got {negate!r}")
    mode = doc.get("mode", "trinary")
    if not isinstance(mode, str) or mode.lower() not in MODES:
        raise MapError(f"{path}:{doc.line_of('mode')}: field 'mode': expected one of "
                       f"{', '.join(MODES)}, got {mode!r}")
    return {"image": image_path, "resolution": resolution, "origin": origin,
            "negate": bool(negate), "occupied_thresh": occ, "free_thresh": free,
            "mode": mode.lower(), "image_line": doc.line_of("image")}


def _read_image(image_path: Path, yaml_path: Path, line: int = 0
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey level 0..255 (float) and alpha 0..255 (or None) of every pixel, top row first.
    The size is checked from the header (PIL reads it lazily) before any pixel is decoded."""
    where = f"{yaml_path}:{line}" if line else str(yaml_path)
    if not image_path.is_file():
        raise MapError(f"{where}: field 'image': file {image_path} not found")
    size = image_path.stat().st_size
    if size > MAX_IMAGE_BYTES:
        raise MapError(f"{where}: field 'image': {image_path} is {size} bytes; a map image may "
                       f"be at most {MAX_IMAGE_BYTES} bytes ({MAX_IMAGE_BYTES >> 20} MiB)")
    try:
        with Image.open(image_path) as img:
            _check_image_size(img.size, image_path, where)
            img.load()
            if img.mode in ("I;16", "I;16B", "I"):
                return np.asarray(img, dtype=np.float64) * (255.0 / 65535.0), None
            if img.mode == "P":
                img = img.convert("RGBA")
            if img.mode == "1":
                img = img.convert("L")
            arr = np.asarray(img, dtype=np.float64)
    except MapError:
        raise
    except Image.DecompressionBombError as exc:  # over twice PIL's own limit: no size given
        raise MapError(f"{where}: field 'image': {image_path} is far too large ({exc}); a map "
                       f"may have at most {MAX_MAP_CELLS} cells ({_SIDE} x {_SIDE})") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise MapError(f"{where}: field 'image': {image_path} is not a readable image "
                       f"({exc})") from None
    if arr.ndim == 2:
        return arr, None
    if arr.shape[2] == 2:  # LA
        return arr[:, :, 0], arr[:, :, 1]
    grey = 0.299 * arr[:, :, 0] + 0.587 * arr[:, :, 1] + 0.114 * arr[:, :, 2]
    alpha = arr[:, :, 3] if arr.shape[2] == 4 else None
    return grey, alpha


_SIDE = math.isqrt(MAX_MAP_CELLS)


def _check_image_size(size: tuple[int, int], image_path: Path, where: str) -> None:
    width, height = size
    if width * height > MAX_MAP_CELLS:
        raise MapError(f"{where}: field 'image': {image_path} is {width} x {height} = "
                       f"{width * height} pixels; a map may have at most {MAX_MAP_CELLS} cells "
                       f"({_SIDE} x {_SIDE})")


def occupancy_from_pixels(grey: np.ndarray, alpha: np.ndarray | None, mode: str, negate: bool,
                          occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """Cell values (int8, image layout: row 0 at the top) from grey levels, per map_server."""
    if mode == "raw":
        raw = np.rint(grey)
        return np.where((raw >= 0) & (raw <= 100), raw, -1).astype(np.int8)
    p = grey / 255.0
    occ = p if negate else 1.0 - p
    cells = np.full(grey.shape, -1, dtype=np.int16)
    if mode == "scale" and occupied_thresh > free_thresh:
        middle = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
        cells = middle.astype(np.int16)
    cells[occ >= occupied_thresh] = 100
    cells[occ <= free_thresh] = 0
    if alpha is not None:
        cells[alpha < 255] = -1
    return cells.astype(np.int8)


def load_map(yaml_path: str | Path, frame_id: str = "map",
             warnings: list[str] | None = None) -> OccupancyGrid:
    """Load a nav2_map_server map (YAML + image) as a nav_msgs/OccupancyGrid.

    ``data`` is an int8 numpy array of width × height, row 0 at the origin. ``map_load_time``
    and the header stamp stay zero (there is no wall clock in core); set them from the sim clock.
    Raises :class:`MapError` naming the file, line, field and what was expected; duplicate
    keys in the YAML are reported into ``warnings``."""
    yaml_path = Path(yaml_path)
    meta = read_map_yaml(yaml_path, warnings)
    grey, alpha = _read_image(meta["image"], yaml_path, meta["image_line"])
    if grey.size == 0:
        raise MapError(f"{yaml_path}: field 'image': {meta['image']} has no pixels")
    cells = occupancy_from_pixels(grey, alpha, meta["mode"], meta["negate"],
                                  meta["occupied_thresh"], meta["free_thresh"])
    height, width = cells.shape
    x, y, yaw = meta["origin"]
    info = MapMetaData(resolution=meta["resolution"], width=width, height=height,
                       origin=Pose(position=Point(x, y, 0.0), orientation=Quaternion.from_yaw(yaw)))
    data = np.ascontiguousarray(cells[::-1]).reshape(-1)
    return OccupancyGrid(header=Header(frame_id=frame_id), info=info, data=data)


def grid_array(grid: OccupancyGrid) -> np.ndarray:
    """The grid's cells as a (height, width) int8 array, row 0 at the origin (a view when
    ``data`` already is an int8 array)."""
    data = np.asarray(grid.data, dtype=np.int8)
    expected = grid.info.width * grid.info.height
    if data.size != expected:
        raise MapError(f"OccupancyGrid: field 'data': expected width*height = {expected} cells, "
                       f"got {data.size}")
    return data.reshape(grid.info.height, grid.info.width)


# --- saving ---------------------------------------------------------------------------------


def save_map(grid: OccupancyGrid, yaml_path: str | Path, image_format: str | None = None,
             mode: str = "trinary", occupied_thresh: float = DEFAULT_OCCUPIED_THRESH,
             free_thresh: float = DEFAULT_FREE_THRESH) -> Path:
    """Write ``grid`` as ``NAME.yaml`` + ``NAME.<image_format>`` through the one map saver
    (:func:`core.io.map_saver.save_map`, ``map_saver_cli -f NAME``); ``yaml_path`` is
    ``NAME.yaml``. Returns the image path.

    Stricter than map_saver, for files written by navlab itself: an image format other than
    pgm, png or bmp is refused (map_saver falls back to png), and so is scale mode in a format
    without transparency (map_saver only warns and loses the unknown cells). Raises MapError
    (nothing is written then)."""
    from core.io.map_saver import save_map as map_saver_cli  # map_saver imports this module

    fmt = (image_format or ("png" if str(mode).lower() == "scale" else "pgm")).lower()
    if fmt not in ("pgm", "png", "bmp"):
        raise MapError(f"save_map: image_format: expected pgm, png or bmp, got {fmt!r}")
    if str(mode).lower() == "scale" and fmt != "png":
        raise MapError(f"save_map: image_format {fmt!r} cannot store the transparency that "
                       f"scale mode uses for unknown cells: expected png")
    yaml_path = Path(yaml_path)
    name = yaml_path.with_suffix("") if yaml_path.suffix == ".yaml" else yaml_path
    return map_saver_cli(grid, name, mode, free_thresh, occupied_thresh, fmt).image_path
