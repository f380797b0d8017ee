"""Rigid-transform math for tf: quaternions, slerp, composition, inversion, 4x4 matrices.

Two layers:

* tuple functions (``quat_multiply``, ``quat_rotate``, ``compose``, ``invert``, ``slerp``) on
  plain float tuples ``(x, y, z)`` and quaternions ``(x, y, z, w)``. The tf buffer calls these
  hundreds of times per simulated second, and on 3-vectors plain floats beat numpy's per-call
  overhead;
* message functions on ``core.messages`` types (``compose_transforms``, ``invert_transform``,
  ``transform_to_matrix``, ``do_transform_pose`` ...), numpy for matrices.

Convention (tf2): a ``TransformStamped`` with ``header.frame_id = A`` and
``child_frame_id = B`` is T_A←B: it maps a point given in B into A, p_A = R·p_B + t.
"""

from __future__ import annotations

import math

import numpy as np

from core.messages import (
    Header,
    Point,
    Pose,
    PoseStamped,
    Quaternion,
    Transform,
    TransformStamped,
    Vector3,
)

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY_VEC: Vec3 = (0.0, 0.0, 0.0)
IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)

# Below this angle between two quaternions slerp falls back to normalised lerp (sin θ ≈ 0).
_SLERP_EPS = 1e-9


# --- tuple layer ---------------------------------------------------------------------------


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a·b (apply b first, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_conjugate(q: Quat) -> Quat:
    """Conjugate; the inverse of a unit quaternion."""
    return (-q[0], -q[1], -q[2], q[3])


def quat_normalize(q: Quat) -> Quat:
    """Unit quaternion in the direction of q. Raises ValueError on a zero quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n == 0.0:
        raise ValueError("cannot normalise a zero quaternion")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """Rotate vector v by unit quaternion q (v' = q v q*), without building a matrix."""
    qx, qy, qz, qw = q
    vx, vy, vz = v
    # t = 2 q_vec × v ; v' = v + w t + q_vec × t
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (
        vx + qw * tx + (qy * tz - qz * ty),
        vy + qw * ty + (qz * tx - qx * tz),
        vz + qw * tz + (qx * ty - qy * tx),
    )


def compose(t1: Vec3, q1: Quat, t2: Vec3, q2: Quat) -> tuple[Vec3, Quat]:
    """(t1, q1) ∘ (t2, q2): the transform that applies (t2, q2) first, then (t1, q1)."""
    r = quat_rotate(q1, t2)
    return (r[0] + t1[0], r[1] + t1[1], r[2] + t1[2]), quat_multiply(q1, q2)


def invert(t: Vec3, q: Quat) -> tuple[Vec3, Quat]:
    """Inverse of a rigid transform (t, q)."""
    qi = quat_conjugate(q)
    r = quat_rotate(qi, t)
    return (-r[0], -r[1], -r[2]), qi


def lerp(a: Vec3, b: Vec3, ratio: float) -> Vec3:
    """Linear interpolation a + ratio·(b − a)."""
    return (
        a[0] + ratio * (b[0] - a[0]),
        a[1] + ratio * (b[1] - a[1]),
        a[2] + ratio * (b[2] - a[2]),
    )


def slerp(q0: Quat, q1: Quat, ratio: float) -> Quat:
    """Spherical linear interpolation along the shortest arc (as tf2's ``slerp``).

    ``ratio`` 0 gives q0, 1 gives q1 (or −q1, the same rotation, when that is nearer)."""
    dot = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]
    if dot < 0.0:  # q and −q are the same rotation: take the short way round
        q1 = (-q1[0], -q1[1], -q1[2], -q1[3])
        dot = -dot
    dot = min(dot, 1.0)
    theta = math.acos(dot)
    s = math.sin(theta)
    if s < _SLERP_EPS:
        w0, w1 = 1.0 - ratio, ratio
        q = tuple(w0 * a + w1 * b for a, b in zip(q0, q1))
        return quat_normalize(q)  # type: ignore[arg-type]
    w0 = math.sin((1.0 - ratio) * theta) / s
    w1 = math.sin(ratio * theta) / s
    return (
        w0 * q0[0] + w1 * q1[0],
        w0 * q0[1] + w1 * q1[1],
        w0 * q0[2] + w1 * q1[2],
        w0 * q0[3] + w1 * q1[3],
    )


def quat_angle(q0: Quat, q1: Quat) -> float:
    """Angle in radians (0..π) of the rotation taking q0 to q1."""
    dot = abs(q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3])
    return 2.0 * math.acos(min(1.0, dot))


def quat_from_axis_angle(axis: Vec3, angle: float) -> Quat:
    """Unit quaternion for a rotation of ``angle`` rad about ``axis`` (any non-zero length)."""
    n = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    if n == 0.0:
        raise ValueError("rotation axis has zero length")
    s = math.sin(angle / 2.0) / n
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2.0))


# --- conversion between messages and tuples --------------------------------------------------


def vec_of(v: Vector3 | Point) -> Vec3:
    return (v.x, v.y, v.z)


def quat_of(q: Quaternion) -> Quat:
    return (q.x, q.y, q.z, q.w)


# (positional fields below: these build the messages of every TF lookup and broadcast)


def to_vector3(v: Vec3) -> Vector3:
    return Vector3(float(v[0]), float(v[1]), float(v[2]))


def to_quaternion(q: Quat) -> Quaternion:
    return Quaternion(float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def make_transform(t: Vec3, q: Quat) -> Transform:
    """geometry_msgs/Transform from tuples."""
    return Transform(Vector3(float(t[0]), float(t[1]), float(t[2])),
                     Quaternion(float(q[0]), float(q[1]), float(q[2]), float(q[3])))


# --- message layer --------------------------------------------------------------------------


def quaternion_slerp(q0: Quaternion, q1: Quaternion, ratio: float) -> Quaternion:
    """Slerp on geometry_msgs/Quaternion messages."""
    return to_quaternion(slerp(quat_of(q0), quat_of(q1), ratio))


def compose_transforms(a: TransformStamped, b: TransformStamped) -> TransformStamped:
    """Chain T_A←B (``a``) and T_B←C (``b``) into T_A←C.

    ``a.child_frame_id`` must equal ``b.header.frame_id``. The result carries the older of the
    two stamps: the latest time at which both are known, as tf2's latest common time."""
    if a.child_frame_id != b.header.frame_id:
        raise ValueError(
            f"cannot compose: first transform's child_frame_id '{a.child_frame_id}' "
            f"is not the second's header.frame_id '{b.header.frame_id}'"
        )
    t, q = compose(
        vec_of(a.transform.translation), quat_of(a.transform.rotation),
        vec_of(b.transform.translation), quat_of(b.transform.rotation),
    )
    stamp = min(a.header.stamp, b.header.stamp)
    return TransformStamped(
        header=Header(stamp=stamp, frame_id=a.header.frame_id),
        child_frame_id=b.child_frame_id,
        transform=make_transform(t, q),
    )


def invert_transform(ts: TransformStamped) -> TransformStamped:
    """T_B←A from T_A←B: frames swapped, same stamp."""
    t, q = invert(vec_of(ts.transform.translation), quat_of(ts.transform.rotation))
    return TransformStamped(
        header=Header(stamp=ts.header.stamp, frame_id=ts.child_frame_id),
        child_frame_id=ts.header.frame_id,
        transform=make_transform(t, q),
    )


def quaternion_to_matrix(q: Quaternion | Quat) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion."""
    x, y, z, w = quat_of(q) if isinstance(q, Quaternion) else q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(r: np.ndarray) -> Quaternion:
    """Unit quaternion (w ≥ 0) of a 3x3 rotation matrix (Shepperd's method, stable for all angles)."""
    r = np.asarray(r, dtype=float)[:3, :3]
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
    q = quat_normalize(q)
    if q[3] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return to_quaternion(q)


def transform_to_matrix(tf: Transform | TransformStamped) -> np.ndarray:
    """4x4 homogeneous matrix of a Transform (or the transform of a TransformStamped)."""
    if isinstance(tf, TransformStamped):
        tf = tf.transform
    m = np.eye(4)
    m[:3, :3] = quaternion_to_matrix(tf.rotation)
    m[:3, 3] = vec_of(tf.translation)
    return m


def matrix_to_transform(m: np.ndarray) -> Transform:
    """geometry_msgs/Transform of a 4x4 homogeneous matrix."""
    m = np.asarray(m, dtype=float)
    return Transform(translation=to_vector3(tuple(m[:3, 3])), rotation=matrix_to_quaternion(m))


def pose_to_matrix(pose: Pose) -> np.ndarray:
    """4x4 matrix of a geometry_msgs/Pose."""
    m = np.eye(4)
    m[:3, :3] = quaternion_to_matrix(pose.orientation)
    m[:3, 3] = vec_of(pose.position)
    return m


def do_transform_point(point: Point, ts: TransformStamped) -> Point:
    """Point in ``ts.child_frame_id`` → the same point in ``ts.header.frame_id``."""
    r = quat_rotate(quat_of(ts.transform.rotation), vec_of(point))
    t = ts.transform.translation
    return Point(x=r[0] + t.x, y=r[1] + t.y, z=r[2] + t.z)


def do_transform_pose(pose: Pose, ts: TransformStamped) -> Pose:
    """Pose in ``ts.child_frame_id`` → the same pose in ``ts.header.frame_id``."""
    t, q = compose(
        vec_of(ts.transform.translation), quat_of(ts.transform.rotation),
        vec_of(pose.position), quat_of(pose.orientation),
    )
    return Pose(Point(t[0], t[1], t[2]), to_quaternion(q))


def do_transform_pose_stamped(pose: PoseStamped, ts: TransformStamped) -> PoseStamped:
    """PoseStamped re-expressed in ``ts.header.frame_id`` (stamp taken from ``ts``, as tf2)."""
    return PoseStamped(Header(ts.header.stamp, ts.header.frame_id), do_transform_pose(pose.pose, ts))
