"""nav2_amcl wired into the Session (scenario ``localization: amcl``, scenarios/lab_amcl.yaml):
map → odom from the particle filter, the services as Session commands, its parameters from the
scenario's parameter sources (errors with file:line), the kidnapped robot, LoadMap and the map
saver. The filter's own behaviour is tests/test_amcl.py's."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from core import paths
from core.geometry import Pose2D, normalize_angle
from core.io.map_saver import save_map
from core.io.map_server import MapError, grid_array
from core.messages import Time
from core.parameters import ParameterError
from core.scenario import Scenario, ScenarioError
from core.nav.wander import Wanderer
from core.session import Session
from core.validate import CommandError

LAB_AMCL = paths.SCENARIOS / "lab_amcl.yaml"


def amcl_error(session: Session) -> tuple[float, float]:
    """(position m, |yaw| rad) of map → base_footprint through AMCL's map → odom, against truth."""
    est = Pose2D.from_transform(session.tf.lookup_transform("map", "base_footprint", Time()).transform)
    true = session.ground_truth_pose()
    return math.hypot(est.x - true.x, est.y - true.y), abs(normalize_angle(est.yaw - true.yaw))


def wander(session: Session, seconds: float, seed: int = 0) -> None:
    """Drive at up to 0.4 m/s away from walls, a /cmd_vel every 0.1 s (teleop at 10 Hz)."""
    driver = Wanderer(np.random.default_rng(seed), speed=0.4, turn_noise=0.2, react_at=1.2,
                      turn_rate=0.9)
    for _ in range(int(seconds * 10)):
        driver(session)
        session.run(0.1)


def shut_doors(session: Session) -> None:
    """The lab's outer doors closed (as tests/test_amcl.py), so the robot stays on the map."""
    session.add_obstacle(1.45, -0.05, 1.0, 0.1)
    session.add_obstacle(-0.05, 6.45, 0.1, 1.0)


def test_lab_amcl_publishes_map_to_odom_and_nothing_else_does():
    session = Session(LAB_AMCL)
    publishers: set[str] = set()
    session.topics.subscribe_with_info("/tf", lambda msg, info: publishers.update(
        info.publisher for t in msg.transforms if (t.header.frame_id, t.child_frame_id) == ("map", "odom")))
    session.run(1.0)
    assert publishers == {"amcl"}
    assert "/amcl" in session.list_nodes()
    assert session.get_parameters("/amcl", ["max_particles"])[0] == 60000  # lab profile
    assert session.latest("/amcl_pose") is not None and session.latest("/particle_cloud") is not None
    assert amcl_error(session)[0] < 0.05
    ground = Session(Scenario(navigation=False))
    assert ground.amcl is None and "/amcl" not in ground.list_nodes()
    with pytest.raises(CommandError, match="localization is 'ground_truth', not 'amcl'"):
        ground.reinitialize_global_localization()


def test_converges_from_a_wrong_initial_pose_while_driving():
    session = Session(LAB_AMCL)
    session.run(1.0)  # map → odom is future-dated: TF can tell map → base after 1 s
    true = session.ground_truth_pose()
    session.set_initial_pose(true.x + 0.4, true.y - 0.3, true.yaw + math.radians(20))  # 0.5 m, 20°
    cov = session.latest("/initialpose").pose.covariance
    assert (cov[0], cov[7], cov[35]) == (0.25, 0.25, pytest.approx(0.0685389))  # RViz's default
    session.run(0.3)
    wrong = session.amcl.estimate()
    assert math.hypot(wrong.x - true.x, wrong.y - true.y) > 0.3
    wander(session, 15.0)
    pos, yaw = amcl_error(session)
    assert pos < 0.10 and yaw < math.radians(5), (pos, yaw)  # from 0.5 m, 20°
    status = session.localization_status()
    assert status.particle_count < 5000  # KLD shrank the 60000 as the cloud gathered


def test_kidnapped_robot_found_again_by_global_localization():
    session = Session(LAB_AMCL, seed=1)
    shut_doors(session)
    session.run(0.5)
    session.teleport_robot(10.0, 1.2, 2.0)
    with pytest.raises(CommandError, match="teleport_robot: .*would overlap"):
        session.teleport_robot(1.45, -0.05, 0.0)  # in the shut door
    session.run(0.5)
    assert amcl_error(session)[0] > 5.0  # the filter still believes the old place
    session.reinitialize_global_localization()
    cloud = session.latest("/particle_cloud")
    session.run(0.2)
    spread = np.ptp(session.latest("/particle_cloud").poses_array()[:, :2], axis=0)
    assert spread.min() > 5.0  # all over the lab
    wander(session, 40.0, seed=1)
    pos, yaw = amcl_error(session)
    assert pos < 0.15 and yaw < math.radians(10), (pos, yaw)  # found (tracking: bench)
    assert cloud is not None


def test_nomotion_update_updates_without_motion():
    session = Session(LAB_AMCL)
    session.run(1.0)
    before = session.localization_status().filter_updates
    session.run(1.0)
    assert session.localization_status().filter_updates == before  # standing still: no update
    session.request_nomotion_update()
    session.run(0.3)
    assert session.localization_status().filter_updates == before + 1


def scenario_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(f"map: {paths.MAPS / 'lab.yaml'}\nlocalization: amcl\n" + text)
    return path


def test_bad_amcl_parameters_are_refused_with_file_and_line(tmp_path: Path):
    path = scenario_file(tmp_path, "navigation: false\nparameters:\n  amcl:\n    max_particles: many\n")
    with pytest.raises(ParameterError, match=rf"{path}:6: .*max_particles"):
        Session(path)
    params = tmp_path / "amcl.yaml"
    params.write_text("amcl:\n  ros__parameters:\n    z_hit: 1.5\n")
    path = scenario_file(tmp_path, f"parameter_files: [{params}]\n")
    with pytest.raises(ParameterError, match=rf"{params}:3: .*z_hit"):
        Session(path)
    path = tmp_path / "nomap.yaml"
    path.write_text("map: null\nlocalization: amcl\n")
    with pytest.raises(ScenarioError, match=rf"{path}:2: field 'localization': .*needs a map"):
        Session(path)
    session = Session(LAB_AMCL)
    result = session.set_parameters("/amcl", {"resample_interval": 0})[0]
    assert not result.successful and session.amcl.params.resample_interval == 2  # unchanged


def test_save_map_then_load_map_gives_the_identical_grid_and_amcl_and_costmaps_follow(tmp_path):
    session = Session(LAB_AMCL)
    session.run(0.5)
    lab = grid_array(session.latest("/map")).copy()
    saved = session.save_map(tmp_path / "lab")
    assert (saved.yaml_path.name, saved.image_path.name) == ("lab.yaml", "lab.pgm")
    assert np.array_equal(grid_array(session.load_map(saved.yaml_path)), lab)
    # an edited map: a wall across free space at (3.0, 1.0); AMCL and the global costmap take it
    edited = copy.deepcopy(session.latest("/map"))
    cells = grid_array(edited).copy()
    res, ox, oy = edited.info.resolution, edited.info.origin.position.x, edited.info.origin.position.y
    i, j = int((3.0 - ox) / res), int((1.0 - oy) / res)
    assert cells[j, i] == 0
    cells[j - 2:j + 3, i - 2:i + 3] = 100
    edited.data = cells.reshape(-1)
    save_map(edited, tmp_path / "edited", mode="raw")  # map_saver_cli on the edited grid
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: edited.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(MapError, match=rf"{bad}:2"):
        session.load_map(bad)
    assert np.array_equal(grid_array(session.latest("/map")), lab)  # a refused map changes nothing
    session.load_map(tmp_path / "edited.yaml")
    assert np.array_equal(grid_array(session.latest("/map")), cells)
    assert session.amcl.map.occ_state[j, i] == 1  # occupied in AMCL's map
    session.run(1.5)
    assert session.nav.global_costmap.costmap.cost_at_world(3.0, 1.0) == 254
    assert amcl_error(session)[0] < 0.1  # restarted from its last pose
    with pytest.raises(MapError, match="occupied_thresh must be 1.0 or less"):
        session.save_map(tmp_path / "x", occupied_thresh=1.5)
