"""core.io: the files navlab reads and writes in ROS 2 formats.

* :mod:`core.io.yaml_files`: the one YAML reader every YAML file goes through (line numbers,
  rcl's floats, size, alias and nesting limits, duplicate-key warnings).
* :mod:`core.io.map_server`: nav2_map_server map YAML + image (``load_map``, ``save_map``).
* :mod:`core.io.params`: ROS 2 parameter YAML (``load_params``, ``ParameterSet``,
  ``parameters_for``).
"""

from core.io.map_server import MapError, grid_array, load_map, save_map
from core.io.params import ParameterSet, ParamsError, load_params, parameters_for
from core.io.yaml_files import YamlFileError, YamlWarning, load_yaml_with_lines, parse_yaml

__all__ = ["MapError", "ParameterSet", "ParamsError", "YamlFileError", "YamlWarning", "grid_array",
           "load_map", "load_params", "load_yaml_with_lines", "parameters_for", "parse_yaml",
           "save_map"]
