"""Reference solution of scenarios/exercises/01_tf_laser_pose.yaml: climb from each frame to
the root, then compose target ← root ← source (as tf2's lookupTransform)."""

import math


def _mul(q, r):
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = r
    return (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)


def _rotate(q, v):
    x, y, z, w = q
    p = _mul(_mul(q, (v[0], v[1], v[2], 0.0)), (-x, -y, -z, w))
    return p[:3]


def _compose(a, b):
    """a ∘ b for (translation, quaternion) pairs."""
    ta, qa = a
    tb, qb = b
    r = _rotate(qa, tb)
    return (ta[0] + r[0], ta[1] + r[1], ta[2] + r[2]), _mul(qa, qb)


def _inverse(a):
    t, (x, y, z, w) = a
    qi = (-x, -y, -z, w)
    r = _rotate(qi, t)
    return (-r[0], -r[1], -r[2]), qi


def _in_root(frame, edges):
    """(root frame, pose of ``frame`` in it), climbing parent by parent."""
    pose = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    while frame in edges:
        parent, edge = edges[frame]
        pose = _compose(edge, pose)
        frame = parent
    return frame, pose


def laser_pose(transforms, target, source):
    edges = {t["child"]: (t["parent"], (tuple(t["translation"]), tuple(t["rotation"])))
             for t in transforms}
    root_s, source_in_root = _in_root(source, edges)
    root_t, target_in_root = _in_root(target, edges)
    if root_s != root_t:
        raise ValueError(f"{source} and {target} are not connected")
    t, q = _compose(_inverse(target_in_root), source_in_root)
    yaw = math.atan2(2 * (q[3] * q[2] + q[0] * q[1]), 1 - 2 * (q[1] ** 2 + q[2] ** 2))
    return [t[0], t[1], t[2], yaw]
