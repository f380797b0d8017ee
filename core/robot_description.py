"""The robot description: a URDF read with yourdfpy, and the numbers navlab takes from it.

``load_robot_description(path)`` checks the file (XML syntax, links named by joints, the frames
and joints navlab needs) with line numbers, loads it with yourdfpy without visual meshes, and
derives:

* ``footprint``: the 2D polygon (convex hull, counter-clockwise, metres, in ``base_link``) of the
  collision geometry of ``base_link`` and the links fixed to it; collision meshes are read with
  trimesh (only those);
* ``wheel_radius``: the largest cylinder radius of the left wheel link;
* ``wheel_separation``: distance between the two wheel joint origins, in ``base_link``;
* ``laser_mount``: T_base_link←laser (4x4) through the fixed joints;
* joint names, split into fixed and moving, as robot_state_publisher needs them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
import yourdfpy
from lxml import etree

from core.bt.xml_doc import safe_parser
from scipy.spatial import ConvexHull

from core.messages import Transform
from core.tf.transforms import matrix_to_transform

# Joint types robot_state_publisher moves; the others (fixed, floating, planar) are published as
# fixed, as kdl_parser turns them into fixed segments.
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")
_CIRCLE_POINTS = 32  # polygon resolution for cylinders and spheres in the footprint


class RobotDescriptionError(ValueError):
    """The URDF is unreadable or lacks what navlab needs; the message names file and line."""


@dataclass
class RobotDescription:
    """A loaded URDF and the numbers derived from it (see the module docstring)."""

    path: Path
    urdf: yourdfpy.URDF
    root_frame: str
    base_frame: str
    laser_frame: str
    left_wheel_joint: str
    right_wheel_joint: str
    wheel_radius: float
    wheel_separation: float
    footprint: list[tuple[float, float]]
    laser_mount: np.ndarray
    joint_names: list[str] = field(default_factory=list)
    fixed_joint_names: list[str] = field(default_factory=list)
    moving_joint_names: list[str] = field(default_factory=list)

    def laser_mount_transform(self) -> Transform:
        """``laser_mount`` as a geometry_msgs/Transform (base_link → laser)."""
        return matrix_to_transform(self.laser_mount)

    def footprint_string(self) -> str:
        """The footprint in Nav2's costmap parameter syntax: ``[[x, y], [x, y], ...]``."""
        return "[" + ", ".join(f"[{x:.4f}, {y:.4f}]" for x, y in self.footprint) + "]"


def load_robot_description(path: str | Path, *, base_frame: str = "base_link",
                           laser_frame: str = "laser",
                           left_wheel_joint: str = "left_wheel_joint",
                           right_wheel_joint: str = "right_wheel_joint") -> RobotDescription:
    """Read and check a URDF; raise RobotDescriptionError naming file, line and what was
    expected when it cannot serve as navlab's robot."""
    path = Path(path)
    if not path.is_file():
        raise RobotDescriptionError(f"{path}: no such URDF file")
    tree = _parse_xml(path)
    lines = _check_structure(path, tree, base_frame, laser_frame,
                             (left_wheel_joint, right_wheel_joint))
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    except Exception as exc:  # yourdfpy raises assorted types on malformed elements
        raise RobotDescriptionError(f"{path}: yourdfpy could not load the URDF: {exc}") from exc
    joints = {j.name: j for j in urdf.robot.joints}
    for name in (left_wheel_joint, right_wheel_joint):
        _check_wheel_joint(path, lines, joints[name], urdf, base_frame)

    left, right = joints[left_wheel_joint], joints[right_wheel_joint]
    left_pos = _pose(urdf, left.child, base_frame)[:3, 3]
    right_pos = _pose(urdf, right.child, base_frame)[:3, 3]
    return RobotDescription(
        path=path,
        urdf=urdf,
        root_frame=urdf.base_link,
        base_frame=base_frame,
        laser_frame=laser_frame,
        left_wheel_joint=left_wheel_joint,
        right_wheel_joint=right_wheel_joint,
        wheel_radius=_wheel_radius(path, lines, urdf, left.child),
        wheel_separation=float(np.linalg.norm((left_pos - right_pos)[:2])),
        footprint=_footprint(path, lines, urdf, base_frame),
        laser_mount=_pose(urdf, laser_frame, base_frame),
        joint_names=[j.name for j in urdf.robot.joints],
        fixed_joint_names=[j.name for j in urdf.robot.joints if j.type not in MOVING_JOINT_TYPES],
        moving_joint_names=[j.name for j in urdf.robot.joints if j.type in MOVING_JOINT_TYPES],
    )


# --- XML-level checks (these know line numbers) ------------------------------------------------


def _parse_xml(path: Path) -> etree._ElementTree:
    try:
        return etree.parse(str(path), safe_parser())
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else "?"
        raise RobotDescriptionError(
            f"{path}:{line}: XML syntax error: {exc.msg}; expected a well-formed URDF") from exc


def _check_structure(path: Path, tree: etree._ElementTree, base_frame: str, laser_frame: str,
                     wheel_joints: tuple[str, str]) -> dict[str, int]:
    """Check links, joints and required names. Returns 'link:NAME' / 'joint:NAME' → line."""
    root = tree.getroot()
    if root.tag != "robot":
        raise RobotDescriptionError(
            f"{path}:{root.sourceline}: root element is <{root.tag}>; expected <robot>")
    lines: dict[str, int] = {}
    for el in root.iterchildren("link", "joint"):
        name = el.get("name")
        if not name:
            raise RobotDescriptionError(
                f"{path}:{el.sourceline}: <{el.tag}> without a name attribute; expected name=\"...\"")
        key = f"{el.tag}:{name}"
        if key in lines:
            raise RobotDescriptionError(
                f"{path}:{el.sourceline}: {el.tag} '{name}' is defined twice "
                f"(first on line {lines[key]}); expected unique names")
        lines[key] = el.sourceline
    links = sorted(k[5:] for k in lines if k.startswith("link:"))
    for joint in root.iterchildren("joint"):
        for role in ("parent", "child"):
            el = joint.find(role)
            link = el.get("link") if el is not None else None
            where = el.sourceline if el is not None else joint.sourceline
            if not link:
                raise RobotDescriptionError(
                    f"{path}:{where}: joint '{joint.get('name')}' has no <{role} link=\"...\"/>; "
                    "expected one")
            if f"link:{link}" not in lines:
                raise RobotDescriptionError(
                    f"{path}:{where}: joint '{joint.get('name')}' names {role} link '{link}', "
                    f"which is not defined; expected one of: {', '.join(links)}")
    for frame, what in ((base_frame, "the robot base frame"), (laser_frame, "the laser frame")):
        if f"link:{frame}" not in lines:
            raise RobotDescriptionError(
                f"{path}: no link '{frame}' ({what}); expected <link name=\"{frame}\">")
    for name in wheel_joints:
        if f"joint:{name}" not in lines:
            joints = sorted(k[6:] for k in lines if k.startswith("joint:"))
            raise RobotDescriptionError(
                f"{path}: no joint '{name}' (a drive wheel); expected <joint name=\"{name}\" "
                f"type=\"continuous\">; the file has joints: {', '.join(joints) or 'none'}")
    return lines


def _check_wheel_joint(path: Path, lines: dict[str, int], joint, urdf: yourdfpy.URDF,
                       base_frame: str) -> None:
    where = f"{path}:{lines[f'joint:{joint.name}']}"
    if joint.type not in ("continuous", "revolute"):
        raise RobotDescriptionError(
            f"{where}: wheel joint '{joint.name}' has type '{joint.type}'; "
            "expected 'continuous' (or 'revolute')")
    axis_in_base = _pose(urdf, joint.child, base_frame)[:3, :3] @ np.asarray(joint.axis, float)
    if abs(abs(axis_in_base[1]) - np.linalg.norm(axis_in_base)) > 1e-6:
        raise RobotDescriptionError(
            f"{where}: wheel joint '{joint.name}' turns about {np.round(axis_in_base, 4).tolist()} "
            f"in {base_frame}; expected an axis along y (0 1 0)")


# --- derived numbers ---------------------------------------------------------------------------


def _pose(urdf: yourdfpy.URDF, frame: str, base_frame: str) -> np.ndarray:
    """T_base←frame at the zero configuration."""
    return np.asarray(urdf.get_transform(frame_to=frame, frame_from=base_frame), dtype=float)


def _wheel_radius(path: Path, lines: dict[str, int], urdf: yourdfpy.URDF, link_name: str) -> float:
    link = urdf.link_map[link_name]
    radii = [g.geometry.cylinder.radius for g in [*link.collisions, *link.visuals]
             if g.geometry is not None and g.geometry.cylinder is not None]
    if not radii:
        raise RobotDescriptionError(
            f"{path}:{lines[f'link:{link_name}']}: wheel link '{link_name}' has no <cylinder> "
            "in its <collision> or <visual>; expected the tyre as a cylinder (its radius is the "
            "wheel radius)")
    return float(max(radii))


def _rigid_links(urdf: yourdfpy.URDF, base_frame: str) -> list[str]:
    """base_frame and every link attached to it through fixed joints only (downwards)."""
    out, stack = [], [base_frame]
    while stack:
        link = stack.pop()
        out.append(link)
        stack += [j.child for j in urdf.robot.joints if j.parent == link and j.type == "fixed"]
    return out


def _footprint(path: Path, lines: dict[str, int], urdf: yourdfpy.URDF,
               base_frame: str) -> list[tuple[float, float]]:
    points = []
    for link_name in _rigid_links(urdf, base_frame):
        link_pose = _pose(urdf, link_name, base_frame)
        for col in urdf.link_map[link_name].collisions:
            origin = col.origin if col.origin is not None else np.eye(4)
            local = _geometry_points(path, lines, link_name, col.geometry)
            pts = (link_pose @ origin @ np.column_stack([local, np.ones(len(local))]).T).T
            points.append(pts[:, :2])
    if not points:
        raise RobotDescriptionError(
            f"{path}:{lines[f'link:{base_frame}']}: link '{base_frame}' has no <collision> "
            "geometry; expected the robot footprint as its collision (box, cylinder or mesh)")
    xy = np.vstack(points)
    hull = ConvexHull(xy)  # 2D hulls come out counter-clockwise
    return [(float(x), float(y)) for x, y in xy[hull.vertices]]


def _geometry_points(path: Path, lines: dict[str, int], link: str, geometry) -> np.ndarray:
    """Points whose convex hull is the geometry (in its own frame), for the footprint."""
    angles = np.linspace(0.0, 2 * np.pi, _CIRCLE_POINTS, endpoint=False)
    if geometry.box is not None:
        sx, sy, sz = np.asarray(geometry.box.size, float) / 2.0
        return np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
    if geometry.cylinder is not None:
        r, h = geometry.cylinder.radius, geometry.cylinder.length / 2.0
        ring = np.column_stack([r * np.cos(angles), r * np.sin(angles)])
        return np.vstack([np.column_stack([ring, np.full(len(ring), z)]) for z in (-h, h)])
    if geometry.sphere is not None:
        r = geometry.sphere.radius
        return np.column_stack([r * np.cos(angles), r * np.sin(angles), np.zeros(len(angles))])
    if geometry.mesh is not None:
        fname = yourdfpy.filename_handler_magic(geometry.mesh.filename, dir=str(path.parent))
        try:
            mesh = trimesh.load(fname, force="mesh")
        except Exception as exc:
            raise RobotDescriptionError(
                f"{path}:{lines[f'link:{link}']}: collision mesh '{geometry.mesh.filename}' of "
                f"link '{link}' could not be read ({exc}); expected a mesh file next to the "
                "URDF") from exc
        scale = np.asarray(geometry.mesh.scale if geometry.mesh.scale is not None else 1.0)
        return np.asarray(mesh.vertices, float) * scale
    raise RobotDescriptionError(
        f"{path}:{lines[f'link:{link}']}: collision of link '{link}' has no geometry; "
        "expected <box>, <cylinder>, <sphere> or <mesh>")
