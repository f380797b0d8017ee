"""core.io: the files navlab reads and writes in ROS 2 formats.

* :mod:`core.io.map_server`: nav2_map_server map YAML + image (``load_map``, ``save_map``).
* :mod:`core.io.params`: ROS 2 parameter YAML (``load_params``, ``ParameterSet``,
  ``parameters_for``) and the line-tracking YAML reader other loaders use for their errors.
"""

from core.io.map_server import MapError, grid_array, load_map, save_map
from core.io.params import (ParameterSet, ParamsError, YamlFileError, load_params,
                            load_yaml_with_lines, parameters_for)

__all__ = ["MapError", "ParameterSet", "ParamsError", "YamlFileError", "grid_array",
           "load_map", "load_params", "load_yaml_with_lines", "parameters_for", "save_map"]
