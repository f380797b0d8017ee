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

Before yourdfpy sees the file, it is checked as XML with line numbers: at most
:data:`MAX_URDF_BYTES` bytes and :data:`MAX_ELEMENTS` links and joints; the links and joints
form a tree (each link the child of one joint at most, no cycle: a cycle of fixed joints would
send any tree walk round for ever); every number (origins, axes, geometry sizes, limits,
inertia) is finite, and sizes are > 0. The derived wheel radius and separation must be at
least :data:`MIN_WHEEL_RADIUS` and :data:`MIN_WHEEL_SEPARATION`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import math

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

MAX_URDF_BYTES = 4 << 20  # the P3DX's is 9 KB; large generated robots stay under 1 MB
MAX_ELEMENTS = 2000  # links + joints
MAX_MESH_BYTES = 64 << 20  # one collision mesh file
MAX_OFFSET = 1000.0  # m: an origin further out than this is a typo
MIN_WHEEL_RADIUS = 1e-3  # m
MIN_WHEEL_SEPARATION = 1e-2  # m: the odometry divides by it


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
    _check_tree(path, tree)
    _check_numbers(path, tree)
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
    separation = float(np.linalg.norm((left_pos - right_pos)[:2]))
    if not separation >= MIN_WHEEL_SEPARATION:
        raise RobotDescriptionError(
            f"{path}:{lines[f'joint:{left.name}']}: wheel joints '{left.name}' and '{right.name}' "
            f"(line {lines[f'joint:{right.name}']}) are {separation:g} m apart in {base_frame}; "
            f"expected a wheel separation of at least {MIN_WHEEL_SEPARATION:g} m")
    return RobotDescription(
        path=path,
        urdf=urdf,
        root_frame=urdf.base_link,
        base_frame=base_frame,
        laser_frame=laser_frame,
        left_wheel_joint=left_wheel_joint,
        right_wheel_joint=right_wheel_joint,
        wheel_radius=_wheel_radius(path, lines, urdf, left.child),
        wheel_separation=separation,
        footprint=_footprint(path, lines, urdf, base_frame),
        laser_mount=_pose(urdf, laser_frame, base_frame),
        joint_names=[j.name for j in urdf.robot.joints],
        fixed_joint_names=[j.name for j in urdf.robot.joints if j.type not in MOVING_JOINT_TYPES],
        moving_joint_names=[j.name for j in urdf.robot.joints if j.type in MOVING_JOINT_TYPES],
    )


# --- XML-level checks (these know line numbers) ------------------------------------------------


def _parse_xml(path: Path) -> etree._ElementTree:
    try:
        with path.open("rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)
    except OSError as exc:
        raise RobotDescriptionError(f"{path}: cannot read the URDF: {exc.strerror or exc}") from None
    if len(data) > MAX_URDF_BYTES:
        raise RobotDescriptionError(f"{path}: larger than {MAX_URDF_BYTES} bytes; a URDF may be "
                                    f"at most {MAX_URDF_BYTES >> 20} MiB")
    try:
        return etree.ElementTree(etree.fromstring(data, safe_parser(), base_url=str(path)))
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
    count = sum(1 for _ in root.iterchildren("link", "joint"))
    if count > MAX_ELEMENTS:
        raise RobotDescriptionError(f"{path}: {count} links and joints; a URDF may have at most "
                                    f"{MAX_ELEMENTS}")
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


def _check_tree(path: Path, tree: etree._ElementTree) -> None:
    """Each link is the child of one joint at most, and no chain of joints comes back to a
    link it started from (the links and joints form a tree, as URDF requires)."""
    parent_joint: dict[str, etree._Element] = {}
    for joint in tree.getroot().iterchildren("joint"):
        child = joint.find("child").get("link")
        if child in parent_joint:
            first = parent_joint[child]
            raise RobotDescriptionError(
                f"{path}:{joint.sourceline}: joint '{joint.get('name')}' makes link '{child}' the "
                f"child of a second joint (the first is '{first.get('name')}', line "
                f"{first.sourceline}); expected a tree: each link has one parent joint at most")
        parent_joint[child] = joint
    done: set[str] = set()
    for start in parent_joint:
        chain: list[etree._Element] = []
        link = start
        while link in parent_joint and link not in done:
            joint = parent_joint[link]
            if joint in chain:
                cycle = chain[chain.index(joint):]
                names = " -> ".join(f"'{j.get('name')}' (line {j.sourceline})" for j in cycle)
                raise RobotDescriptionError(
                    f"{path}:{joint.sourceline}: joints {names} form a cycle (back to link "
                    f"'{link}'); expected a tree of links and joints")
            chain.append(joint)
            link = joint.find("parent").get("link")
        done.update(j.find("child").get("link") for j in chain)


# (element, attribute) -> (count, what it must be): "any" finite, "positive", "offset" (metres)
_NUMBERS = {
    ("origin", "xyz"): (3, "offset"), ("origin", "rpy"): (3, "any"),
    ("axis", "xyz"): (3, "any"), ("box", "size"): (3, "positive"),
    ("cylinder", "radius"): (1, "positive"), ("cylinder", "length"): (1, "positive"),
    ("sphere", "radius"): (1, "positive"), ("mesh", "scale"): (3, "any"),
    ("mass", "value"): (1, "any"),
    **{("inertia", k): (1, "any") for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    **{("limit", k): (1, "any") for k in ("lower", "upper", "effort", "velocity")},
    **{("dynamics", k): (1, "any") for k in ("damping", "friction")},
    **{("mimic", k): (1, "any") for k in ("multiplier", "offset")},
}
_REQUIRED = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",)}


def _owner(el: etree._Element) -> str:
    """``link 'name'`` or ``joint 'name'`` holding ``el``."""
    node = el
    while node is not None and node.tag not in ("link", "joint"):
        node = node.getparent()
    return f"{node.tag} '{node.get('name')}'" if node is not None else "robot"


def _check_numbers(path: Path, tree: etree._ElementTree) -> None:
    """Every numeric attribute URDF defines is finite (sizes > 0, offsets within
    :data:`MAX_OFFSET`), with the file, line, link or joint and attribute in the error."""
    for el in tree.getroot().iter("origin", "axis", "box", "cylinder", "sphere", "mesh", "mass",
                                  "inertia", "limit", "dynamics", "mimic"):
        for attr in _REQUIRED.get(el.tag, ()):
            if el.get(attr) is None:
                raise RobotDescriptionError(
                    f"{path}:{el.sourceline}: {_owner(el)}: <{el.tag}> has no {attr}=\"...\"; "
                    f"expected one")
        for attr, text in el.attrib.items():
            spec = _NUMBERS.get((el.tag, attr))
            if spec is not None:
                _check_value(path, el, attr, text, *spec)


def _check_value(path: Path, el: etree._Element, attr: str, text: str, count: int,
                 kind: str) -> None:
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    ok = len(values) == count and all(math.isfinite(v) for v in values)
    if kind == "positive":
        ok = ok and all(v > 0 for v in values)
    if kind == "offset":
        ok = ok and all(abs(v) <= MAX_OFFSET for v in values)
    if not ok:
        want = {"any": "finite", "positive": "finite and > 0",
                "offset": f"finite, within ±{MAX_OFFSET:g} m"}[kind]
        shown = text if len(text) <= 60 else text[:60] + "..."
        raise RobotDescriptionError(
            f"{path}:{el.sourceline}: {_owner(el)}: <{el.tag} {attr}=\"{shown}\">: expected "
            f"{count} number{'s' if count > 1 else ''}, {want}")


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
    radius = float(max(radii))
    if radius < MIN_WHEEL_RADIUS:
        raise RobotDescriptionError(
            f"{path}:{lines[f'link:{link_name}']}: wheel link '{link_name}': the largest "
            f"<cylinder> radius is {radius:g} m; expected a wheel radius of at least "
            f"{MIN_WHEEL_RADIUS:g} m")
    return radius


def _rigid_links(urdf: yourdfpy.URDF, base_frame: str) -> list[str]:
    """base_frame and every link attached to it through fixed joints only (downwards; the
    links form a tree, checked at load, but a link is visited once whatever the joints say)."""
    out, stack, seen = [], [base_frame], set()
    while stack:
        link = stack.pop()
        if link in seen:
            continue
        seen.add(link)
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
        size = Path(fname).stat().st_size if Path(fname).is_file() else 0
        if size > MAX_MESH_BYTES:
            raise RobotDescriptionError(
                f"{path}:{lines[f'link:{link}']}: collision mesh '{geometry.mesh.filename}' of "
                f"link '{link}' is {size} bytes; a mesh may be at most {MAX_MESH_BYTES >> 20} MiB")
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
