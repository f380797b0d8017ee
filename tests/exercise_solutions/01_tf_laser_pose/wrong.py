"""A deliberately wrong solution: it adds the translations up the chain and ignores every
rotation, so it is right in base_link (no rotation on the way) and wrong in map when the
robot is turned."""


def laser_pose(transforms, target, source):
    parents = {t["child"]: t for t in transforms}
    x = y = z = 0.0
    frame = source
    while frame != target and frame in parents:
        t = parents[frame]
        x += t["translation"][0]
        y += t["translation"][1]
        z += t["translation"][2]
        frame = t["parent"]
    return [x, y, z, 0.0]
