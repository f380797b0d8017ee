"""slam_toolbox's online asynchronous mapper (reference §3): the ``slam_toolbox`` node, its
correlative scan matcher, pose graph (GTSAM), OccupancyGrid builder and pose-graph files."""

from core.estimation.slam.node import SlamStatus, SlamToolboxNode
from core.estimation.slam.params import SlamToolboxParams
from core.estimation.slam.serialization import PoseGraphFileError

__all__ = ["PoseGraphFileError", "SlamStatus", "SlamToolboxNode", "SlamToolboxParams"]
