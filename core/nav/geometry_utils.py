"""nav2_util's geometry_utils: distances along poses and paths, in one place."""

from __future__ import annotations

import math
from typing import Sequence

from core.messages import Path, PoseStamped


def euclidean_distance(a: PoseStamped, b: PoseStamped) -> float:
    """nav2_util ``euclidean_distance`` in the plane between two poses."""
    pa, pb = a.pose.position, b.pose.position
    return math.hypot(pa.x - pb.x, pa.y - pb.y)


def calculate_path_length(path: Path | Sequence[PoseStamped], start_index: int = 0) -> float:
    """nav2_util ``calculate_path_length``: the polyline's length from ``start_index`` on."""
    poses = path.poses if isinstance(path, Path) else path
    return sum(euclidean_distance(poses[i], poses[i + 1]) for i in range(start_index, len(poses) - 1))
