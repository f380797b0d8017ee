"""nav2_map_server's map saver: ``map_saver_cli -f PATH`` and the ``map_saver`` node.

:func:`save_map` writes ``PATH.yaml`` and ``PATH.<format>`` exactly as nav2's ``map_io``
``saveMapToFile`` does (reference localization.md §4), so a map from navlab opens in Nav2 and
:func:`core.io.map_server.load_map` reads it back:

* ``PATH`` is taken as given and the suffixes are appended (``-f lab`` → ``lab.yaml`` +
  ``lab.pgm``; ``-f lab.yaml`` would give ``lab.yaml.yaml``, as nav2); an empty path becomes
  ``map_<seconds>`` in nav2 (wall clock): navlab refuses it instead;
* thresholds: 0 means the default (occupied 0.65, free 0.25); occupied must be ≤ 1, free ≥ 0,
  free < occupied; compared as integer percents ``rint(t·100)``;
* pixels: trinary 254 for 0 ≤ v ≤ free%, 0 for occ% ≤ v ≤ 100, 205 otherwise (unknown, other
  values); scale grey (100 − v)/100 and transparent unknown (TrueColorMatte); raw v, 255 unknown;
  rows top-down from the last OccupancyGrid row;
* format: default pgm, png in scale mode; pgm, png and bmp are written; any other falls back to
  png with a warning; scale mode in pgm/bmp is written without transparency (nav2 warns);
* the YAML: ``image`` (the image's file name), ``mode``, ``resolution``, ``origin: [x, y, yaw]``,
  ``negate: 0``, and in trinary mode always ``occupied_thresh: 0.65`` / ``free_thresh: 0.196``
  (the saved pixels' own thresholds), otherwise the thresholds used; numbers with 3 decimals.

:class:`MapSaver` is the node: its parameters (``save_map_timeout``, ``free_thresh_default``,
``occupied_thresh_default``, ``map_subscribe_transient_local``) and the ``save_map`` service
(nav2_msgs/SaveMap) saving the latest map of a topic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from PIL import Image

from core.io.map_server import MapError, grid_array
from core.messages import OccupancyGrid
from core.parameters import NodeParameters, declare_dataclass, param
from core.topics import TopicBus, absolute_topic

MODES = ("trinary", "scale", "raw")
BLESSED_FORMATS = ("bmp", "pgm", "png")
FALLBACK_FORMAT = "png"
FREE_PIXEL, OCCUPIED_PIXEL, UNKNOWN_PIXEL = 254, 0, 205
DEFAULT_OCCUPIED, DEFAULT_FREE = 0.65, 0.25
TRINARY_YAML_OCCUPIED, TRINARY_YAML_FREE = 0.65, 0.196  # ≈ 205/255: the saved pixels' thresholds


class MapSaveError(MapError):
    """A map that cannot be saved as asked; the message names the argument and expectation
    (a core.io.map_server.MapError, which map_server's ``save_map`` raises too)."""


@dataclass
class SavedMap:
    """What :func:`save_map` wrote, and what nav2 would have warned about."""

    yaml_path: Path
    image_path: Path
    warnings: list[str] = field(default_factory=list)


def check_save_parameters(mode: str, free_thresh: float, occupied_thresh: float,
                          image_format: str | None, warnings: list[str]) -> tuple[str, float, float, str]:
    """map_io's checkSaveParameters: (mode, free, occupied, format) or MapSaveError."""
    mode = str(mode).lower()
    if mode not in MODES:
        raise MapSaveError(f"save_map: map_mode: expected one of {', '.join(MODES)}, got {mode!r}")
    for name, value in (("free_thresh", free_thresh), ("occupied_thresh", occupied_thresh)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise MapSaveError(f"save_map: {name}: expected a finite number, got {value!r}")
    if occupied_thresh == 0.0:
        occupied_thresh = DEFAULT_OCCUPIED
        warnings.append(f"Occupied threshold unspecified. Setting it to default value: {DEFAULT_OCCUPIED}")
    if free_thresh == 0.0:
        free_thresh = DEFAULT_FREE
        warnings.append(f"Free threshold unspecified. Setting it to default value: {DEFAULT_FREE}")
    if occupied_thresh > 1.0:
        raise MapSaveError(f"save_map: occupied_thresh must be 1.0 or less (nav2: "
                           f"Threshold_occupied must be 1.0 or less), got {occupied_thresh}")
    if free_thresh < 0.0:
        raise MapSaveError(f"save_map: free_thresh must be 0.0 or greater (nav2: Free threshold "
                           f"must be 0.0 or greater), got {free_thresh}")
    if occupied_thresh <= free_thresh:
        raise MapSaveError(f"save_map: Threshold_free must be smaller than threshold_occupied "
                           f"(free_thresh {free_thresh} must be smaller than occupied_thresh {occupied_thresh})")
    fmt = (image_format or "").lower()
    if not fmt:
        fmt = "png" if mode == "scale" else "pgm"
    if fmt not in BLESSED_FORMATS:
        warnings.append(f"Requested image format '{fmt}' is not one of the recommended formats: "
                        f"{', '.join(BLESSED_FORMATS)}. Falling back to '{FALLBACK_FORMAT}'")
        fmt = FALLBACK_FORMAT
    if mode == "scale" and fmt != "png":
        warnings.append(f"Map mode 'scale' requires transparency, but format '{fmt}' does not "
                        "support it. Consider switching image format to 'png'.")
    return mode, float(free_thresh), float(occupied_thresh), fmt


def map_pixels(cells: np.ndarray, mode: str, free_thresh: float, occupied_thresh: float) -> np.ndarray:
    """The saved image (top row first) of cells (row 0 at the origin): (h, w) grey, or
    (h, w, 2) grey + alpha in scale mode."""
    v = cells[::-1].astype(np.int16)
    unknown = (v < 0) | (v > 100)
    if mode == "trinary":
        free_pct, occ_pct = int(np.rint(free_thresh * 100)), int(np.rint(occupied_thresh * 100))
        out = np.full(v.shape, UNKNOWN_PIXEL, dtype=np.uint8)
        out[~unknown & (v >= occ_pct)] = OCCUPIED_PIXEL
        out[~unknown & (v <= free_pct)] = FREE_PIXEL
        return out
    if mode == "scale":
        grey = np.where(unknown, np.rint(0.5 * 255), np.rint(255.0 * (100 - v) / 100.0))
        alpha = np.where(unknown, 0, 255)
        return np.stack([grey, alpha], axis=-1).astype(np.uint8)
    return np.where(unknown, 255, v).astype(np.uint8)


def map_yaml_text(grid: OccupancyGrid, image_name: str, mode: str, free_thresh: float,
                  occupied_thresh: float) -> str:
    """The YAML map_saver writes (keys in its order)."""
    if mode == "trinary":
        occupied_thresh, free_thresh = TRINARY_YAML_OCCUPIED, TRINARY_YAML_FREE
    o = grid.info.origin
    num = lambda x: f"{float(x):.3f}"
    return (f"image: {image_name}\n"
            f"mode: {mode}\n"
            f"resolution: {num(grid.info.resolution)}\n"
            f"origin: [{num(o.position.x)}, {num(o.position.y)}, {num(o.orientation.yaw())}]\n"
            f"negate: 0\n"
            f"occupied_thresh: {num(occupied_thresh)}\n"
            f"free_thresh: {num(free_thresh)}\n")


def save_map(grid: OccupancyGrid, path: str | Path, mode: str = "trinary",
             free_thresh: float = DEFAULT_FREE, occupied_thresh: float = DEFAULT_OCCUPIED,
             image_format: str | None = None) -> SavedMap:
    """``map_saver_cli -f path --mode mode --free f --occ o --fmt image_format``: write
    ``path.yaml`` and ``path.<format>``. Raises MapSaveError (nothing is written then)."""
    warnings: list[str] = []
    if not str(path).strip():
        raise MapSaveError("save_map: map_url: expected a file name (nav2 would invent "
                           "map_<wall-clock seconds>)")
    mode, free_thresh, occupied_thresh, fmt = check_save_parameters(
        mode, free_thresh, occupied_thresh, image_format, warnings)
    try:
        cells = grid_array(grid)
    except ValueError as exc:
        raise MapSaveError(f"save_map: {exc}") from None
    if cells.size == 0:
        raise MapSaveError("save_map: the map has no cells (width or height is 0)")
    pixels = map_pixels(cells, mode, free_thresh, occupied_thresh)
    if pixels.ndim == 3 and fmt != "png":
        pixels = pixels[..., 0]  # pgm / bmp have no alpha: nav2 loses the transparency too
    image_path = Path(f"{path}.{fmt}")
    yaml_path = Path(f"{path}.yaml")
    text = map_yaml_text(grid, image_path.name, mode, free_thresh, occupied_thresh)
    try:
        Image.fromarray(pixels, mode="LA" if pixels.ndim == 3 else "L").save(
            image_path, format={"pgm": "PPM"}.get(fmt, fmt.upper()))
        yaml_path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MapSaveError(f"save_map: cannot write {image_path} / {yaml_path}: {exc}") from None
    return SavedMap(yaml_path, image_path, warnings)


@dataclass
class MapSaverParams:
    """nav2_map_server's map_saver parameters (code defaults; nav2_params.yaml sets the
    timeout to 5.0)."""

    save_map_timeout: float = param(2.0, "Timeout to attempt saving the map (s)", range=(0.0, 3600.0))
    free_thresh_default: float = param(DEFAULT_FREE, "Free space maximum probability threshold "
                                       "value for occupancy grid", range=(0.0, 1.0))
    occupied_thresh_default: float = param(DEFAULT_OCCUPIED, "Occupied space minimum probability "
                                           "threshold value for occupancy grid", range=(0.0, 1.0))
    map_subscribe_transient_local: bool = param(True, "Use transient local QoS for the map "
                                                "subscription")
    introspection_mode: str = param("disabled", "Service introspection (no effect in navlab)")


class MapSaver:
    """The ``map_saver`` node: ``save_map`` (nav2_msgs/SaveMap) from the latest message on a
    map topic. Thresholds of 0 take the node's ``*_thresh_default`` parameters."""

    name = "map_saver"

    def __init__(self, topics: TopicBus, params: Mapping[str, Any] | None = None) -> None:
        self.topics = topics
        self.parameters = NodeParameters(self.name)
        block = params if params is not None else {}
        self.params = declare_dataclass(self.parameters, MapSaverParams, block,
                                        where=getattr(block, "where", None))

    def save_map(self, map_url: str | Path, map_topic: str = "/map", image_format: str = "",
                 map_mode: str = "trinary", free_thresh: float = 0.0,
                 occupied_thresh: float = 0.0) -> SavedMap:
        """The SaveMap service; raises MapSaveError when there is no map or it cannot be saved."""
        topic = absolute_topic(map_topic)
        grid = self.topics.latest(topic)
        if grid is None:
            raise MapSaveError(f"save_map: no map received on {topic}")
        p = self.parameters
        free = free_thresh or p.get_parameter("free_thresh_default")
        occupied = occupied_thresh or p.get_parameter("occupied_thresh_default")
        return save_map(grid, map_url, map_mode, free, occupied, image_format or None)
