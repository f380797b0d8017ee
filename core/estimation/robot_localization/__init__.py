"""robot_localization (ekf_node / ukf_node) for navlab.

The filters and the node follow cra-ros-pkg/robot_localization (ros2 branch), read for semantics
only (../shared/reference/localization.md §1):

* :mod:`.state` — the 15-dimensional state and the ``*_config`` order;
* :mod:`.motion_model` — the omnidirectional constant-velocity/acceleration model and its
  Jacobian (ekf.cpp), and the control term (filter_base.cpp);
* :mod:`.filter_base` — what every filter shares: first-measurement initialisation,
  predict-then-correct, Q·dt, dynamic process noise, sensor timeout;
* :mod:`.ekf`, :mod:`.ukf` — the two filters on filterpy (the EKF's predict and correct
  compiled with numba in :mod:`.ekf_kernels`);
* :mod:`.measurement` — turning odomN / poseN / twistN / imuN messages into measurements
  (masks, frames, differential, relative, two_d_mode, gating thresholds);
* :mod:`.node` — ``ekf_filter_node`` / ``ukf_filter_node``: parameters, timer, outputs, TF.
"""

from core.estimation.robot_localization.ekf import Ekf
from core.estimation.robot_localization.node import EkfFilterNode, RosFilterNode, UkfFilterNode
from core.estimation.robot_localization.ukf import Ukf

__all__ = ["Ekf", "EkfFilterNode", "RosFilterNode", "Ukf", "UkfFilterNode"]
