"""nav2_amcl for navlab: the ``amcl`` node and its parts (reference localization.md §2).

* :mod:`.node` — :class:`AmclNode`, the ROS face (topics, TF, parameters, services);
* :mod:`.particle_filter` — pf.c: the sample set, KLD resampling, recovery, clusters;
* :mod:`.motion_model` — DifferentialMotionModel and OmniMotionModel;
* :mod:`.sensor_model` — likelihood_field, likelihood_field_prob (beam skipping), beam;
* :mod:`.amcl_map` — the map as AMCL sees it (0/100 only, rounding lookup, likelihood field);
* :mod:`.messages` — nav2_msgs/ParticleCloud;
* :mod:`.params` — the parameters with nav2's names and defaults.
"""

from core.estimation.amcl.messages import Particle, ParticleCloud
from core.estimation.amcl.node import AmclNode, AmclStatus
from core.estimation.amcl.params import AmclParams
from core.estimation.amcl.particle_filter import ParticleFilter

__all__ = ["AmclNode", "AmclParams", "AmclStatus", "Particle", "ParticleCloud", "ParticleFilter"]
