"""The pose-graph file of navlab's slam_toolbox (``serialize_map`` / ``deserialize_map``).

slam_toolbox writes ``.posegraph`` (boost serialization of Karto's mapper) and ``.data``;
navlab writes one NumPy ``.npz`` archive of plain arrays instead (read with
``allow_pickle=False``, so a file can never run code). Keys, with N vertices, B beams (the most
of any scan; shorter scans are padded with NaN) and M edges:

=================  ============  =========================================================
key                shape, dtype  meaning
=================  ============  =========================================================
format             () str        ``"navlab-slam-posegraph"``
version            () int64      1
resolution         () float64    the map resolution the graph was built with (m)
laser_offset       (3,) float64  the laser in base_frame (x, y, yaw)
poses              (N, 3) f8     corrected pose of base_frame in map_frame per vertex
odom               (N, 3) f8     odometric pose of base_frame in odom_frame at the scan
stamps             (N,) int64    scan stamps (ns)
scan_info          (N, 4) f8     angle_min, angle_increment, range_min, range_max
ranges             (N, B) f4     the ranges (NaN padding)
beam_count         (N,) int64    beams of each scan
edges              (M, 2) int64  source, target vertex
edge_kind          (M,) int64    0 sequential (scan matching), 1 loop closure, 2 near chain
edge_measurement   (M, 3) f8     target in source's frame (x, y, yaw)
edge_covariance    (M, 3, 3) f8  the measurement's covariance in source's frame
=================  ============  =========================================================

A file that does not hold these keys with these shapes, finite poses, edges that name
existing vertices and positive-definite covariances (or holds more than 512 MiB of arrays) is
refused with :class:`PoseGraphFileError` naming the file and the key.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "navlab-slam-posegraph"
VERSION = 1
MAX_VERTICES = 100_000
MAX_BEAMS = 10_000
MAX_UNCOMPRESSED_BYTES = 512 * 2**20  # all arrays together, checked before anything is read


class PoseGraphFileError(ValueError):
    """A pose-graph file that cannot be read or is not ours."""


@dataclass
class PoseGraphData:
    """The arrays of a pose-graph file (see the module docstring)."""

    resolution: float
    laser_offset: np.ndarray
    poses: np.ndarray
    odom: np.ndarray
    stamps: np.ndarray
    scan_info: np.ndarray
    ranges: list[np.ndarray]
    edges: np.ndarray
    edge_kind: np.ndarray
    edge_measurement: np.ndarray
    edge_covariance: np.ndarray


def write(path: str | os.PathLike, data: PoseGraphData) -> Path:
    """Write ``data`` to ``path`` (``.npz`` appended when missing); returns the path written."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    n = len(data.ranges)
    beams = max((len(r) for r in data.ranges), default=0)
    ranges = np.full((n, beams), np.nan, dtype=np.float32)
    for i, r in enumerate(data.ranges):
        ranges[i, :len(r)] = r
    with open(path, "wb") as f:
        np.savez_compressed(
            f, format=np.array(FORMAT), version=np.array(VERSION, dtype=np.int64),
            resolution=np.array(float(data.resolution)),
            laser_offset=np.asarray(data.laser_offset, dtype=float),
            poses=np.asarray(data.poses, dtype=float).reshape(n, 3),
            odom=np.asarray(data.odom, dtype=float).reshape(n, 3),
            stamps=np.asarray(data.stamps, dtype=np.int64).reshape(n),
            scan_info=np.asarray(data.scan_info, dtype=float).reshape(n, 4), ranges=ranges,
            beam_count=np.array([len(r) for r in data.ranges], dtype=np.int64),
            edges=np.asarray(data.edges, dtype=np.int64).reshape(-1, 2),
            edge_kind=np.asarray(data.edge_kind, dtype=np.int64).reshape(-1),
            edge_measurement=np.asarray(data.edge_measurement, dtype=float).reshape(-1, 3),
            edge_covariance=np.asarray(data.edge_covariance, dtype=float).reshape(-1, 3, 3))
    return path


def read(path: str | os.PathLike) -> PoseGraphData:
    """Read and check a pose-graph file; raises PoseGraphFileError (file and key named)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            total = sum(info.file_size for info in z.infolist())
    except (OSError, zipfile.BadZipFile) as exc:
        raise PoseGraphFileError(f"{path}: not a readable pose-graph file ({exc})") from None
    if total > MAX_UNCOMPRESSED_BYTES:
        raise PoseGraphFileError(f"{path}: {total} bytes of arrays, more than navlab reads "
                                 f"({MAX_UNCOMPRESSED_BYTES})")
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise PoseGraphFileError(f"{path}: not a readable pose-graph file ({exc})") from None
    with archive:
        def get(key: str, shape: tuple, kind: str) -> np.ndarray:
            if key not in archive.files:
                raise PoseGraphFileError(f"{path}: key '{key}' missing (a navlab pose graph has "
                                         f"{', '.join(_KEYS)})")
            try:
                a = archive[key]
            except ValueError as exc:
                raise PoseGraphFileError(f"{path}: key '{key}': {exc}") from None
            if a.dtype.kind not in kind:
                raise PoseGraphFileError(f"{path}: key '{key}': expected dtype kind {kind!r}, "
                                         f"got {a.dtype}")
            if len(shape) != a.ndim or any(s is not None and s != t for s, t in zip(shape, a.shape)):
                want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
                raise PoseGraphFileError(f"{path}: key '{key}': expected shape {want}, got {a.shape}")
            return a

        fmt = get("format", (), "U")
        if str(fmt) != FORMAT:
            raise PoseGraphFileError(f"{path}: key 'format': expected {FORMAT!r}, got {str(fmt)!r}")
        version = int(get("version", (), "iu"))
        if version != VERSION:
            raise PoseGraphFileError(f"{path}: key 'version': expected {VERSION}, got {version}")
        poses = get("poses", (None, 3), "f")
        n = len(poses)
        if n > MAX_VERTICES:
            raise PoseGraphFileError(f"{path}: key 'poses': at most {MAX_VERTICES} vertices, got {n}")
        ranges = get("ranges", (n, None), "f")
        if ranges.shape[1] > MAX_BEAMS:
            raise PoseGraphFileError(f"{path}: key 'ranges': at most {MAX_BEAMS} beams, "
                                     f"got {ranges.shape[1]}")
        counts = get("beam_count", (n,), "iu")
        if np.any(counts < 0) or np.any(counts > ranges.shape[1]):
            raise PoseGraphFileError(f"{path}: key 'beam_count': values must lie in "
                                     f"0..{ranges.shape[1]}")
        edges = get("edges", (None, 2), "iu")
        m = len(edges)
        data = PoseGraphData(
            resolution=float(get("resolution", (), "f")),
            laser_offset=get("laser_offset", (3,), "f").astype(float),
            poses=poses.astype(float), odom=get("odom", (n, 3), "f").astype(float),
            stamps=get("stamps", (n,), "iu").astype(np.int64),
            scan_info=get("scan_info", (n, 4), "f").astype(float),
            ranges=[ranges[i, :counts[i]].astype(np.float32) for i in range(n)],
            edges=edges.astype(np.int64), edge_kind=get("edge_kind", (m,), "iu").astype(np.int64),
            edge_measurement=get("edge_measurement", (m, 3), "f").astype(float),
            edge_covariance=get("edge_covariance", (m, 3, 3), "f").astype(float))
    for key in ("poses", "odom", "scan_info", "laser_offset", "edge_measurement", "edge_covariance"):
        if not np.all(np.isfinite(getattr(data, key))):
            raise PoseGraphFileError(f"{path}: key '{key}': values must be finite")
    if not (0.0 < data.resolution <= 10.0):
        raise PoseGraphFileError(f"{path}: key 'resolution': expected 0 < resolution <= 10, "
                                 f"got {data.resolution}")
    if m and (edges.min() < 0 or edges.max() >= n):
        raise PoseGraphFileError(f"{path}: key 'edges': vertex indices must lie in 0..{n - 1}")
    for i, c in enumerate(data.edge_covariance):
        if not np.allclose(c, c.T, atol=1e-9) or np.linalg.eigvalsh(c).min() <= 0:
            raise PoseGraphFileError(f"{path}: key 'edge_covariance': entry {i} is not symmetric "
                                     f"positive definite")
    if np.any((data.edge_kind < 0) | (data.edge_kind > 2)):
        raise PoseGraphFileError(f"{path}: key 'edge_kind': values must be 0, 1 or 2")
    return data


_KEYS = ("format", "version", "resolution", "laser_offset", "poses", "odom", "stamps",
         "scan_info", "ranges", "beam_count", "edges", "edge_kind", "edge_measurement",
         "edge_covariance")
