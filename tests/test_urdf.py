"""urdf/p3dx.urdf, core.robot_description and core.tf.RobotStatePublisher."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from core.messages import Header, JointState, Time
from core.robot_description import RobotDescriptionError, load_robot_description
from core.tf import Buffer, RobotStatePublisher
from core.tf import transforms as tfm

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"
P3DX = URDF_DIR / "p3dx.urdf"


@pytest.fixture(scope="module")
def desc():
    return load_robot_description(P3DX)


@pytest.fixture
def buffer(desc) -> Buffer:
    rsp = RobotStatePublisher(desc)
    b = Buffer()
    for t in rsp.static_transforms(Time()):
        assert b.set_transform_static(t, "robot_state_publisher")
    return b


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # yourdfpy calls trimesh's Scene.dump
def test_loads_with_yourdfpy_plain_and_with_meshes():
    plain = yourdfpy.URDF.load(str(P3DX), load_meshes=False)
    assert plain.validate()
    full = yourdfpy.URDF.load(str(P3DX), load_meshes=True, build_collision_scene_graph=True,
                              load_collision_meshes=True)
    # every mesh the URDF names resolves (the generated STLs are in urdf/meshes/)
    assert len(full.scene.geometry) >= 15
    assert len(full.collision_scene.geometry) == 1


def test_frames_and_parents(desc):
    parents = {j.child: (j.parent, j.type, j.name) for j in desc.urdf.robot.joints}
    assert desc.root_frame == "base_footprint"
    assert parents["base_link"] == ("base_footprint", "fixed", "base_footprint_joint")
    assert parents["left_wheel"] == ("base_link", "continuous", "left_wheel_joint")
    assert parents["right_wheel"] == ("base_link", "continuous", "right_wheel_joint")
    assert parents["caster_swivel"][:2] == ("base_link", "continuous")
    assert parents["caster_wheel"][:2] == ("caster_swivel", "continuous")
    assert parents["laser"][:2] == ("base_link", "fixed")
    assert {"chassis", "top_plate"} <= set(parents)
    assert set(desc.moving_joint_names) == {"left_wheel_joint", "right_wheel_joint",
                                            "caster_swivel_joint", "caster_wheel_joint"}


def test_wheel_numbers(desc):
    assert desc.wheel_radius == pytest.approx(0.0975)  # Ø 195 mm
    assert desc.wheel_separation == pytest.approx(0.33, abs=1e-9)
    left = desc.urdf.get_transform("left_wheel", "base_link")
    assert left[2, 3] == pytest.approx(desc.wheel_radius)  # axle at wheel-radius height


def test_footprint_is_mobilesim_octagon(desc):
    fp = np.array(desc.footprint)
    assert len(fp) == 8
    assert fp[:, 0].max() == pytest.approx(0.211, abs=1e-3)  # front from rotation centre
    assert fp[:, 0].min() == pytest.approx(-0.300, abs=1e-3)  # rear
    assert fp[:, 0].max() - fp[:, 0].min() == pytest.approx(0.511, abs=1e-6)
    assert fp[:, 1].max() - fp[:, 1].min() == pytest.approx(0.400, abs=1e-6)
    x, y = fp[:, 0], fp[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area > 0  # counter-clockwise
    assert area == pytest.approx(0.511 * 0.400 - 2 * 0.1022 * 0.1061, abs=2e-3)
    assert desc.footprint_string().startswith("[[")


def test_visuals_stay_inside_footprint_and_look_like_a_p3dx(desc):
    scene = yourdfpy.URDF.load(str(P3DX), load_meshes=True).scene
    lo, hi = scene.bounds
    assert hi[0] - lo[0] == pytest.approx(0.485, abs=0.01)  # body length (Webots guide)
    assert hi[1] - lo[1] == pytest.approx(0.381, abs=0.005)  # width over the wheels
    assert lo[2] == pytest.approx(0.0, abs=1e-9)  # wheels touch the floor
    fp = np.array(desc.footprint)
    assert fp[:, 0].min() <= lo[0] and hi[0] <= fp[:, 0].max()  # nothing outside the footprint
    assert fp[:, 1].min() <= lo[1] and hi[1] <= fp[:, 1].max()
    colors = {tuple(np.round(desc.urdf.robot.materials[i].color.rgba[:3], 2))
              for i in range(len(desc.urdf.robot.materials))}
    assert (0.86, 0.08, 0.06) in colors  # red body (bright: it must stand out in the GUI)


def test_laser_mount(desc):
    np.testing.assert_allclose(desc.laser_mount[:3, 3], [0.12, 0.0, 0.30])
    np.testing.assert_allclose(desc.laser_mount[:3, :3], np.eye(3))
    t = desc.laser_mount_transform()
    assert (t.translation.x, t.translation.z, t.rotation.w) == pytest.approx((0.12, 0.30, 1.0))


def test_published_tree_gives_urdf_laser_pose(desc, buffer):
    out = buffer.lookup_transform("base_footprint", "laser", Time(sec=7))
    assert (out.header.frame_id, out.child_frame_id) == ("base_footprint", "laser")
    expected = desc.urdf.get_transform("laser", "base_footprint")
    np.testing.assert_allclose(tfm.transform_to_matrix(out.transform), expected, atol=1e-12)
    top = buffer.lookup_transform("base_footprint", "top_plate", Time())
    assert top.transform.translation.z == pytest.approx(0.234)


def test_static_transforms_cover_fixed_joints(desc):
    rsp = RobotStatePublisher(desc)
    stamp = Time(sec=3, nanosec=5)
    static = rsp.static_transforms(stamp)
    assert {(t.header.frame_id, t.child_frame_id) for t in static} == {
        ("base_footprint", "base_link"), ("base_link", "chassis"),
        ("base_link", "top_plate"), ("base_link", "laser")}
    assert all(t.header.stamp == stamp for t in static)


def test_wheel_angle_rotates_wheel_frame(desc, buffer):
    rsp = RobotStatePublisher(desc)
    angle = 0.7
    for t in rsp.moving_transforms({"left_wheel_joint": angle, "right_wheel_joint": -angle},
                                   Time(sec=1)):
        assert buffer.set_transform(t, "robot_state_publisher")
    left = buffer.lookup_transform("base_link", "left_wheel", Time(sec=1))
    m = tfm.transform_to_matrix(left.transform)
    np.testing.assert_allclose(m[:3, 3], [0.0, 0.165, 0.0975], atol=1e-12)
    # rotation about +y: a wheel-frame x point swings toward -z (rolling forward)
    np.testing.assert_allclose(m[:3, :3] @ [1, 0, 0], [math.cos(angle), 0, -math.sin(angle)],
                               atol=1e-12)
    right = tfm.transform_to_matrix(
        buffer.lookup_transform("base_link", "right_wheel", Time(sec=1)).transform)
    np.testing.assert_allclose(right[:3, :3] @ [1, 0, 0], [math.cos(angle), 0, math.sin(angle)],
                               atol=1e-12)
    # the caster was not in the joint positions: not published, so not transformable
    assert not buffer.can_transform("base_link", "caster_wheel", Time(sec=1))


def test_caster_chain_and_joint_state(desc, buffer):
    rsp = RobotStatePublisher(desc)
    msg = JointState(header=Header(stamp=Time(sec=2)),
                     name=["caster_swivel_joint", "caster_wheel_joint", "not_a_joint"],
                     position=[math.pi / 2, 0.0, 1.0])
    out = rsp.joint_state_transforms(msg)
    assert [t.child_frame_id for t in out] == ["caster_swivel", "caster_wheel"]
    for t in out:
        buffer.set_transform(t, "robot_state_publisher")
    wheel = buffer.lookup_transform("base_footprint", "caster_wheel", Time(sec=2))
    # swivel turned 90° left: the trailing offset (-0.025, 0) becomes (0, -0.025)
    tr = wheel.transform.translation
    assert (tr.x, tr.y, tr.z) == pytest.approx((-0.185, -0.025, 0.0375), abs=1e-12)
    with pytest.raises(ValueError, match="2 names but 1 positions"):
        rsp.joint_state_transforms(JointState(name=["a", "b"], position=[0.0]))
    with pytest.raises(ValueError, match="not finite"):
        rsp.moving_transforms({"left_wheel_joint": float("nan")}, Time())


def test_frame_prefix(desc):
    rsp = RobotStatePublisher(desc, frame_prefix="robot1/")
    t = rsp.static_transforms(Time())[0]
    assert t.header.frame_id.startswith("robot1/") and t.child_frame_id.startswith("robot1/")


# --- bad files --------------------------------------------------------------------------------


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "robot.urdf"
    p.write_text(text)
    return p


GOOD_MINIMAL = """<?xml version="1.0"?>
<robot name="r">
  <link name="base_footprint"/>
  <link name="base_link">
    <collision><geometry><box size="0.4 0.3 0.2"/></geometry></collision>
  </link>
  <link name="laser"/>
  <link name="lw"><visual><geometry><cylinder radius="0.1" length="0.02"/></geometry></visual></link>
  <link name="rw"><visual><geometry><cylinder radius="0.1" length="0.02"/></geometry></visual></link>
  <joint name="base_joint" type="fixed"><parent link="base_footprint"/><child link="base_link"/></joint>
  <joint name="laser_joint" type="fixed"><parent link="base_link"/><child link="laser"/>
    <origin xyz="0.1 0 0.2"/></joint>
  <joint name="left_wheel_joint" type="continuous"><parent link="base_link"/><child link="lw"/>
    <origin xyz="0 0.15 0.1"/><axis xyz="0 1 0"/></joint>
  <joint name="right_wheel_joint" type="continuous"><parent link="base_link"/><child link="rw"/>
    <origin xyz="0 -0.15 0.1"/><axis xyz="0 1 0"/></joint>
</robot>
"""


def test_minimal_good_file_with_box_footprint(tmp_path):
    d = load_robot_description(_write(tmp_path, GOOD_MINIMAL))
    assert d.wheel_radius == pytest.approx(0.1) and d.wheel_separation == pytest.approx(0.3)
    assert sorted(d.footprint) == sorted([(0.2, 0.15), (-0.2, 0.15), (-0.2, -0.15), (0.2, -0.15)])


def test_xml_syntax_error_names_file_and_line(tmp_path):
    bad = GOOD_MINIMAL.replace('<link name="laser"/>', '<link name="laser">')
    path = _write(tmp_path, bad)
    with pytest.raises(RobotDescriptionError) as err:
        load_robot_description(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}:") and "XML syntax error" in msg
    assert int(msg.split(":")[1]) >= 6


def test_missing_link_names_joint_and_line(tmp_path):
    bad = GOOD_MINIMAL.replace('<child link="lw"/>', '<child link="left_wheel"/>')
    path = _write(tmp_path, bad)
    with pytest.raises(RobotDescriptionError) as err:
        load_robot_description(path)
    line = next(i for i, l in enumerate(bad.splitlines(), 1) if 'link="left_wheel"' in l)
    assert str(err.value).startswith(
        f"{path}:{line}: joint 'left_wheel_joint' names child link 'left_wheel', which is not "
        "defined; expected one of:")


def test_missing_wheel_joint(tmp_path):
    path = _write(tmp_path, GOOD_MINIMAL.replace('name="right_wheel_joint"', 'name="rwj"'))
    with pytest.raises(RobotDescriptionError, match=r"no joint 'right_wheel_joint' \(a drive "
                                                    r"wheel\); expected <joint"):
        load_robot_description(path)


def test_fixed_wheel_joint_rejected(tmp_path):
    bad = GOOD_MINIMAL.replace('name="left_wheel_joint" type="continuous"',
                               'name="left_wheel_joint" type="fixed"')
    path = _write(tmp_path, bad)
    with pytest.raises(RobotDescriptionError,
                       match=r":\d+: wheel joint 'left_wheel_joint' has type 'fixed'; expected "
                             r"'continuous'"):
        load_robot_description(path)


def test_wheel_axis_must_be_lateral(tmp_path):
    path = _write(tmp_path, GOOD_MINIMAL.replace('<axis xyz="0 1 0"/></joint>\n  <joint name="r',
                                                 '<axis xyz="1 0 0"/></joint>\n  <joint name="r'))
    with pytest.raises(RobotDescriptionError, match="expected an axis along y"):
        load_robot_description(path)


def test_missing_laser_and_collision_and_mesh(tmp_path):
    path = _write(tmp_path, GOOD_MINIMAL.replace('<link name="laser"/>', "")
                  .replace('<joint name="laser_joint" type="fixed"><parent link="base_link"/>'
                           '<child link="laser"/>\n    <origin xyz="0.1 0 0.2"/></joint>', ""))
    with pytest.raises(RobotDescriptionError, match="no link 'laser'"):
        load_robot_description(path)
    no_col = GOOD_MINIMAL.replace(
        '<collision><geometry><box size="0.4 0.3 0.2"/></geometry></collision>', "")
    with pytest.raises(RobotDescriptionError, match="has no <collision> geometry"):
        load_robot_description(_write(tmp_path, no_col))
    missing_mesh = GOOD_MINIMAL.replace('<box size="0.4 0.3 0.2"/>',
                                        '<mesh filename="meshes/nope.stl"/>')
    with pytest.raises(RobotDescriptionError, match="collision mesh 'meshes/nope.stl'"):
        load_robot_description(_write(tmp_path, missing_mesh))


def test_not_a_robot_and_no_file(tmp_path):
    with pytest.raises(RobotDescriptionError, match="expected <robot>"):
        load_robot_description(_write(tmp_path, "<model/>"))
    with pytest.raises(RobotDescriptionError, match="no such URDF file"):
        load_robot_description(tmp_path / "absent.urdf")


def test_meshes_are_reproducible(tmp_path):
    """urdf/make_meshes.py regenerates exactly the committed meshes."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_meshes", URDF_DIR / "make_meshes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for name, mesh in mod.build().items():
        data = mesh.export(file_type="stl_ascii")
        data = data.encode() if isinstance(data, str) else data
        assert (URDF_DIR / "meshes" / name).read_bytes() == data, name
