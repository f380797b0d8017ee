"""ROS 2 parameter YAML loading (core.io.params) on the reference files and on bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.io.params import (ParamsError, load_params, load_yaml_with_lines,
                            node_matches, parameters_for)

REF = Path(__file__).resolve().parents[2] / "shared" / "reference" / "ros_params"
if not REF.is_dir():
    REF = Path("/work/shared/reference/ros_params")
ROS_FILES = sorted(p for p in REF.glob("*.yaml")
                   if not p.name.startswith(("kiss_icp", "nav2_map_server__test")))
NOT_ROS_FILES = sorted(p for p in REF.glob("*.yaml")
                       if p.name.startswith(("kiss_icp", "nav2_map_server__test")))

needs_ref = pytest.mark.skipif(not REF.is_dir(), reason="reference files not present")


def write(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@needs_ref
@pytest.mark.parametrize("path", ROS_FILES, ids=lambda p: p.name)
def test_every_reference_parameter_file_loads(path: Path) -> None:
    sets = load_params(path)
    assert sets, path
    for node, block in sets.items():
        assert node.startswith("/") and len(block) > 0
        for name, value in block.values.items():
            assert isinstance(value, (bool, int, float, str, list)), (name, value)
            assert block.lines[name] > 0
        assert block.nested()  # nested view rebuilds without clashes


@needs_ref
@pytest.mark.parametrize("path", NOT_ROS_FILES, ids=lambda p: p.name)
def test_non_ros_yaml_is_refused_with_line(path: Path) -> None:
    # kiss-icp configs and map YAMLs are plain YAML, not node: ros__parameters: files
    with pytest.raises(ParamsError, match=r"ros__parameters") as err:
        load_params(path)
    assert f"{path}:" in str(err.value)


@needs_ref
def test_full_nav2_params_nodes_and_namespaces() -> None:
    sets = load_params(REF / "nav2_params__full__main.yaml")
    assert len(sets) == 20
    assert "/local_costmap/local_costmap" in sets and "/global_costmap/global_costmap" in sets
    ctrl = sets["/controller_server"]
    assert ctrl["FollowPath.plugin"] == "nav2_mppi_controller::MPPIController"
    assert ctrl.get("FollowPath.vx_max") == 0.5
    assert ctrl.lines["FollowPath.vx_max"] == 150
    assert ctrl.nested()["FollowPath"]["vx_max"] == 0.5
    assert ctrl.sub("FollowPath")["vx_max"] == 0.5
    local = sets["/local_costmap/local_costmap"]
    assert local["plugins"] == ["voxel_layer", "inflation_layer"]
    assert local["voxel_layer.scan.raytrace_max_range"] == 3.0
    assert local["resolution"] == 0.05 and local["width"] == 3 and isinstance(local["width"], int)


@needs_ref
def test_robot_localization_types_like_rcl() -> None:
    ekf = load_params(REF / "robot_localization__params__ekf.yaml")["/ekf_filter_node"]
    assert ekf["frequency"] == 30.0 and ekf.lines["frequency"] == 7
    assert ekf["two_d_mode"] is False
    config = ekf["odom0_config"]
    assert len(config) == 15 and all(isinstance(v, bool) for v in config)
    dual = load_params(REF / "robot_localization__params__dual_ekf_navsat_example.yaml")
    q = dual["/ekf_filter_node_odom"]["process_noise_covariance"]
    # rcl reads "1e-3" as a double; PyYAML alone would give the string "1e-3"
    assert q[:3] == [1e-3, 1e-3, 1e-3] and all(isinstance(v, float) for v in q)
    assert set(dual) == {"/ekf_filter_node_odom", "/ekf_filter_node_map", "/navsat_transform"}


@needs_ref
def test_amcl_sections_across_distros() -> None:
    for distro in ("humble", "jazzy", "main"):
        amcl = parameters_for(load_params(REF / f"nav2_params__amcl_section__{distro}.yaml"), "amcl")
        assert amcl.get("max_particles", expected=int) == 2000
        assert amcl.get("z_hit", expected=float) == 0.5
        assert amcl.get("laser_model_type") == "likelihood_field"


def test_wildcards_and_namespaces(tmp_path: Path) -> None:
    path = write(tmp_path, """\
/**:
  ros__parameters:
    use_sim_time: true
    rate: 1.0
/**/amcl:
  ros__parameters:
    rate: 2.0
/robot1/amcl:
  ros__parameters:
    rate: 3.0
    base_frame_id: robot1/base_footprint
/*:
  ros__parameters:
    top_level_only: 1
""")
    sets = load_params(path)
    assert list(sets) == ["/**", "/**/amcl", "/robot1/amcl", "/*"]
    amcl = parameters_for(sets, "amcl")
    assert amcl["rate"] == 2.0 and amcl["use_sim_time"] is True and amcl["top_level_only"] == 1
    ns_amcl = parameters_for(sets, "/robot1/amcl")
    assert ns_amcl["rate"] == 3.0 and "top_level_only" not in ns_amcl
    other = parameters_for(sets, "/robot1/ekf")
    assert other["rate"] == 1.0 and "base_frame_id" not in other
    assert node_matches("/**", "/a/b/c") and node_matches("/*/amcl", "/x/amcl")
    assert not node_matches("/*/amcl", "/amcl") and not node_matches("/amcl", "/x/amcl")


def test_repeated_node_entries_merge(tmp_path: Path) -> None:
    path = write(tmp_path, "amcl:\n  ros__parameters:\n    a: 1\n    b: 2\n"
                           "/amcl:\n  ros__parameters:\n    b: 3\n")
    amcl = load_params(path)["/amcl"]
    assert amcl.values == {"a": 1, "b": 3} and amcl.lines["b"] == 7


@pytest.mark.parametrize("text, line, pattern", [
    ("amcl:\n  alpha1: 0.2\n", 2, r"'alpha1' is not a node.*ros__parameters"),
    ("amcl:\n  params:\n    x: 1\n", 3, r"'x' is not a node"),
    ("amcl:\n  params:\n    sub: {}\n", 3, r"node '/amcl/params/sub' has no 'ros__parameters'"),
    ("ros__parameters:\n  x: 1\n", 1, r"top level.*node name"),
    ("amcl:\n  ros__parameters: 5\n", 2, r"must be a mapping"),
    ("amcl:\n  ros__parameters:\n    x: [1, 2.5]\n", 3, r"'x'.*one type"),
    ("amcl:\n  ros__parameters:\n    x:\n", 3, r"'x'.*got null"),
    ("amcl:\n  ros__parameters:\n    x: [[1, 2]]\n", 3, r"'x'.*array items"),
    ("amcl:\n  ros__parameters:\n    x: [1, 2\n", 4, r"not valid YAML"),
    ("amcl:\n  ros__parameters:\n    ns: {}\n", 3, r"'ns' is empty"),
])
def test_bad_parameter_files_name_file_and_line(tmp_path: Path, text: str, line: int,
                                                pattern: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ParamsError, match=pattern) as err:
        load_params(path)
    assert f"{path}:{line}:" in str(err.value)


def test_empty_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ParamsError, match="empty file"):
        load_params(write(tmp_path, "# nothing\n"))
    with pytest.raises(ParamsError, match="file not found"):
        load_params(tmp_path / "missing.yaml")
    with pytest.raises(ParamsError, match="mapping of node names"):
        load_params(write(tmp_path, "- a\n- b\n"))


def test_typed_get_reports_line(tmp_path: Path) -> None:
    path = write(tmp_path, "ekf:\n  ros__parameters:\n    frequency: fast\n    two_d_mode: true\n")
    ekf = load_params(path)["/ekf"]
    with pytest.raises(ParamsError, match=r":3: parameter 'frequency' of node '/ekf': expected float"):
        ekf.get("frequency", 30.0, expected=float)
    assert ekf.get("two_d_mode", expected=bool) is True
    assert ekf.get("sensor_timeout", 0.1, expected=float) == 0.1
    with pytest.raises(KeyError, match="no parameter 'nope'"):
        ekf["nope"]


def test_line_tracking_loader_merge_keys(tmp_path: Path) -> None:
    data = load_yaml_with_lines(write(tmp_path, "base: &b {x: 1}\nother:\n  <<: *b\n  y: 2\n"))
    assert data["other"] == {"x": 1, "y": 2}
    assert data.line_of("other") == 2 and data["other"].line_of("y") == 4
