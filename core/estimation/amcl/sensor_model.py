"""nav2_amcl's laser models: likelihood_field, likelihood_field_prob (beam skipping) and beam.

Each model scores every particle against one scan at once (particles × beams in numpy) and
returns the factor each particle's weight is multiplied by (reference §2.4):

* ``likelihood_field``: for each used beam with range < range_max (NaN skipped), the end point's
  distance z to the nearest obstacle (off-map: the cap), pz = z_hit·exp(−z²/2σ²) + z_rand/range_max
  (no 1/(√(2π)σ)), and the particle's factor is the ad-hoc cube sum 1 + Σ pz³;
  beams are every ``(n − 1) // (max_beams − 1)``-th (at least 1);
* ``likelihood_field_prob``: the same pz (off-map: z_hit·exp(−cap²/2σ²)), combined as a product
  exp(Σ log pz); beams every ``ceil(n / max_beams)``-th. With ``do_beamskip`` and a converged
  set, beams for which at most ``beam_skip_threshold`` of the particles see an obstacle within
  ``beam_skip_distance`` are skipped, unless ``beam_skip_error_threshold`` of all max_beams
  slots are skipped (then every beam is integrated: "pf may have converged to wrong pose");
* ``beam``: the map range is ray-cast with nav2's Bresenham ``map_calc_range`` (stopping at any
  cell that is not free, or at the map edge), pz = z_hit·exp(−(obs−map)²/2σ²)
  + [obs < map]·z_short·λ·e^(−λ·obs) + [obs = max]·z_max + [obs < max]·z_rand/max, cube sum.

Particles carry the laser's pose in the base frame as (x, y, 0): the mounting yaw is already
in the bearings (nav2 converts angle_min and angle_increment into the base frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from core.estimation.amcl.amcl_map import FREE, AmclMap

LIKELIHOOD_FIELD = "likelihood_field"
LIKELIHOOD_FIELD_PROB = "likelihood_field_prob"
BEAM = "beam"
LASER_MODEL_TYPES = (LIKELIHOOD_FIELD, BEAM, LIKELIHOOD_FIELD_PROB)


@dataclass
class LaserModelParams:
    z_hit: float = 0.5
    z_short: float = 0.05
    z_max: float = 0.05
    z_rand: float = 0.5
    sigma_hit: float = 0.2
    lambda_short: float = 0.1
    max_beams: int = 60
    do_beamskip: bool = False
    beam_skip_distance: float = 0.5
    beam_skip_threshold: float = 0.3
    beam_skip_error_threshold: float = 0.9


@dataclass
class LaserData:
    """nav2_amcl::LaserData: ranges (short readings already mapped to range_max) and bearings
    in the base frame."""

    ranges: np.ndarray
    bearings: np.ndarray
    range_max: float


def laser_poses(poses: np.ndarray, laser_pose: tuple[float, float]) -> tuple[np.ndarray, ...]:
    """pf_vector_coord_add(laser_pose, pose): x, y, cos θ, sin θ of the laser per particle."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    lx, ly = laser_pose
    return poses[:, 0] + lx * c - ly * s, poses[:, 1] + lx * s + ly * c, c, s


@njit(cache=True)
def _end_point_sums(poses: np.ndarray, laser_x: float, laser_y: float, rc: np.ndarray,
                    rs: np.ndarray, field: np.ndarray, origin_x: float, origin_y: float,
                    resolution: float, size_x: int, size_y: int) -> np.ndarray:
    """Σ over the beams of ``field`` (a padded, flattened map field) at each particle's beam end
    points: the likelihood field's kernel, compiled. The end point of beam b from the particle
    (x, y, θ) is the laser (x, y) + R(θ)·(rc[b], rs[b]), its cell nav2's rounding
    ``floor((x − origin) / res + 0.5)``, clipped to [−1, size] (off the map: the padding)."""
    n, m = poses.shape[0], rc.shape[0]
    row = size_x + 2
    hi_x, hi_y = float(size_x + 1), float(size_y + 1)
    u = rc / resolution  # the beam's end point in the laser frame, in cells
    v = rs / resolution
    out = np.empty(n)
    for k in range(n):
        c, s = math.cos(poses[k, 2]), math.sin(poses[k, 2])
        # grid coordinates + the rounding's 0.5 + the padding's 1: clipped to [0, size + 1]
        # they are >= 0, so truncation is the floor
        gx = (poses[k, 0] + laser_x * c - laser_y * s - origin_x) / resolution + 1.5
        gy = (poses[k, 1] + laser_x * s + laser_y * c - origin_y) / resolution + 1.5
        total = 0.0
        for b in range(m):
            i = gx + c * u[b] - s * v[b]
            j = gy + s * u[b] + c * v[b]
            i = min(i, hi_x) if i > 0.0 else 0.0  # NaN → 0: never an index off the field
            j = min(j, hi_y) if j > 0.0 else 0.0
            total += field[int(j) * row + int(i)]
        out[k] = total
    return out


class LaserModel:
    """Common part: the map, the laser pose in the base frame, the parameters."""

    type_name = ""

    def __init__(self, params: LaserModelParams, amcl_map: AmclMap,
                 laser_pose: tuple[float, float] = (0.0, 0.0)) -> None:
        self.params = params
        self.map = amcl_map
        self.laser_pose = laser_pose
        self.last_skipped_beams = 0  # likelihood_field_prob with beam skipping
        self.last_skip_error = False

    def beam_step(self, count: int) -> int:
        p = self.params
        return max(1, (count - 1) // (p.max_beams - 1))

    def used_beams(self, data: LaserData) -> np.ndarray:
        return np.arange(0, len(data.ranges), self.beam_step(len(data.ranges)))

    def weights(self, poses: np.ndarray, data: LaserData, converged: bool = False) -> np.ndarray:
        """The factor each particle's weight is multiplied by."""
        raise NotImplementedError

    def end_point_cells(self, poses: np.ndarray, ranges: np.ndarray,
                        bearings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid cells (i, j), each (particles, beams), of the beams' end points."""
        x, y, c, s = laser_poses(poses, self.laser_pose)
        rc, rs = ranges * np.cos(bearings), ranges * np.sin(bearings)
        hx = x[:, None] + c[:, None] * rc - s[:, None] * rs
        hy = y[:, None] + s[:, None] * rc + c[:, None] * rs
        return self.map.world_to_grid(hx, hy)

    def end_point_sums(self, poses: np.ndarray, ranges: np.ndarray, bearings: np.ndarray,
                       field: np.ndarray) -> np.ndarray:
        """Σ over the beams of the padded ``field`` at each particle's end points (the cells of
        :meth:`end_point_cells`, in float64 as nav2; compiled, no particles × beams arrays)."""
        m = self.map
        lx, ly = self.laser_pose
        return _end_point_sums(np.ascontiguousarray(poses, dtype=np.float64), float(lx), float(ly),
                               np.ascontiguousarray(ranges * np.cos(bearings), dtype=np.float64),
                               np.ascontiguousarray(ranges * np.sin(bearings), dtype=np.float64),
                               field, float(m.origin_x), float(m.origin_y), float(m.resolution),
                               int(m.size_x), int(m.size_y))

    def end_point_indices(self, poses: np.ndarray, ranges: np.ndarray,
                          bearings: np.ndarray) -> np.ndarray:
        """Flat indices into the map's padded fields of the beams' end points, (particles,
        beams); off-map end points land on the border. The same cells as
        :meth:`end_point_cells`, computed in grid units and float32 (exact for the integer
        arithmetic; a floor can differ from float64 only within a micrometre of a cell edge).

        One float32 matrix product gives every end point's grid coordinates (plus the
        rounding's 0.5 and the padding's 1): rows (cos θ, −sin θ, x₀) and (sin θ, cos θ, y₀)
        of each particle times columns (r cos b, r sin b, 1) of each beam. Clipped to
        [0, size + 1] they are ≥ 0, so truncation is the floor."""
        m = self.map
        x, y, c, s = laser_poses(poses, self.laser_pose)
        n = len(poses)
        rows = np.empty((2, n, 3), dtype=np.float32)
        rows[0, :, 0], rows[0, :, 1] = c, -s
        rows[1, :, 0], rows[1, :, 1] = s, c
        rows[0, :, 2] = (x - m.origin_x) / m.resolution + 1.5
        rows[1, :, 2] = (y - m.origin_y) / m.resolution + 1.5
        cols = np.empty((3, len(ranges)), dtype=np.float32)
        cols[0] = ranges * np.cos(bearings) / m.resolution
        cols[1] = ranges * np.sin(bearings) / m.resolution
        cols[2] = 1.0
        g = rows @ cols  # (2, particles, beams)
        np.clip(g[0], 0, m.size_x + 1, out=g[0])
        np.clip(g[1], 0, m.size_y + 1, out=g[1])
        cells = g.astype(np.intp)
        cells[1] *= m.size_x + 2
        cells[1] += cells[0]
        return cells[1]


class LikelihoodFieldModel(LaserModel):
    """nav2_amcl::LikelihoodFieldModel (the default)."""

    type_name = LIKELIHOOD_FIELD

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._cube_cache: tuple[float, np.ndarray] | None = None

    def pz_cubed_field(self, range_max: float) -> np.ndarray:
        """pz³ of every cell (padded: off-map cells get the cap's value), cached per range_max."""
        if self._cube_cache is None or self._cube_cache[0] != range_max:
            p, m = self.params, self.map
            pz = lambda z: p.z_hit * np.exp(-(z * z) / (2 * p.sigma_hit ** 2)) + p.z_rand / range_max
            self._cube_cache = (range_max, m.padded(pz(m.occ_dist) ** 3, float(pz(m.max_occ_dist)) ** 3))
        return self._cube_cache[1]

    def weights(self, poses: np.ndarray, data: LaserData, converged: bool = False) -> np.ndarray:
        idx = self.used_beams(data)
        r = data.ranges[idx]
        keep = (r < data.range_max) & ~np.isnan(r)  # max-range readings and NaN are ignored
        r, b = r[keep], data.bearings[idx][keep]
        return 1.0 + self.end_point_sums(poses, r, b, self.pz_cubed_field(data.range_max))


class LikelihoodFieldProbModel(LaserModel):
    """nav2_amcl::LikelihoodFieldModelProb: a product of pz, with optional beam skipping."""

    type_name = LIKELIHOOD_FIELD_PROB

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._log_cache: tuple[float, np.ndarray] | None = None

    def beam_step(self, count: int) -> int:
        return max(1, math.ceil(count / self.params.max_beams))

    def log_pz_field(self, range_max: float) -> np.ndarray:
        """log pz of every cell (padded: off-map cells get z_hit·exp(−cap²/2σ²) + z_rand/max),
        cached per range_max."""
        if self._log_cache is None or self._log_cache[0] != range_max:
            p, m = self.params, self.map
            pz = lambda z: p.z_hit * np.exp(-(z * z) / (2 * p.sigma_hit ** 2)) + p.z_rand / range_max
            with np.errstate(divide="ignore"):
                field = m.padded(np.log(pz(m.occ_dist)), float(np.log(pz(m.max_occ_dist))))
            self._log_cache = (range_max, field)
        return self._log_cache[1]

    def weights(self, poses: np.ndarray, data: LaserData, converged: bool = False) -> np.ndarray:
        p, m = self.params, self.map
        idx = self.used_beams(data)
        r, b = data.ranges[idx], data.bearings[idx]
        keep = (r < data.range_max) & ~np.isnan(r)  # max-range readings and NaN are ignored
        self.last_skipped_beams, self.last_skip_error = 0, False
        if not (p.do_beamskip and converged):  # beam skipping only once the set has converged
            return np.exp(self.end_point_sums(poses, r[keep], b[keep],
                                              self.log_pz_field(data.range_max)))
        cells = self.end_point_indices(poses, r[keep], b[keep])
        log_pz = self.log_pz_field(data.range_max).take(cells)
        # a beam "agrees" where its end point is on the map within beam_skip_distance of a wall
        near = m.padded(m.occ_dist < p.beam_skip_distance, 0.0).take(cells) > 0.5
        integrate = near.sum(axis=0) / len(poses) > p.beam_skip_threshold
        # slots up to max_beams that no beam fills count as skipped (as in nav2)
        skipped = p.max_beams - int(integrate.sum())
        self.last_skipped_beams = skipped
        if skipped >= p.max_beams * p.beam_skip_error_threshold:
            self.last_skip_error = True  # probably converged to a wrong pose: integrate all
            return np.exp(log_pz.sum(axis=1))
        return np.exp(log_pz[:, integrate].sum(axis=1))


class BeamModel(LaserModel):
    """nav2_amcl::BeamModel: ray-cast expected ranges (Bresenham, as map_calc_range)."""

    type_name = BEAM

    def weights(self, poses: np.ndarray, data: LaserData, converged: bool = False) -> np.ndarray:
        p = self.params
        idx = self.used_beams(data)
        obs, b = data.ranges[idx], data.bearings[idx]
        x, y, c, s = laser_poses(poses, self.laser_pose)
        yaw = np.arctan2(s, c)
        expected = map_calc_range(self.map, x, y, yaw[:, None] + b[None, :], data.range_max)
        z = obs[None, :] - expected
        pz = p.z_hit * np.exp(-(z * z) / (2 * p.sigma_hit ** 2))
        pz += np.where(z < 0, p.z_short * p.lambda_short * np.exp(-p.lambda_short * obs), 0.0)
        pz += np.where(obs == data.range_max, p.z_max, 0.0)
        pz += np.where(obs < data.range_max, p.z_rand / data.range_max, 0.0)
        return 1.0 + (pz ** 3).sum(axis=1)


def map_calc_range(amcl_map: AmclMap, ox: np.ndarray, oy: np.ndarray, angles: np.ndarray,
                   max_range: float, chunk: int = 24) -> np.ndarray:
    """nav2's ``map_calc_range`` for rays from (ox[k], oy[k]) at ``angles[k, :]``.

    Bresenham from the start cell (rounded, the map quirk) towards the cell of the point at
    ``max_range``; the range is the cell distance × resolution of the first cell that is not
    free or off the map (0 when the start is), or ``max_range`` if the line ends in free space.
    The k-th step of a Bresenham line with error 0 and test 2·err ≥ dx moves the minor axis
    ``floor((2·k·dy + dx) / (2·dx))`` cells, so a ray's k-th cell is a flat index into the
    padded grid, start + k·major stride + minor·minor stride; each step reaches a neighbour
    cell, so a ray leaving the map stops on the padding. Rays march ``chunk`` cells at a time
    and the finished ones drop out."""
    m = amcl_map
    row = m.size_x + 2
    ox = np.broadcast_to(np.asarray(ox, dtype=float)[:, None], angles.shape).reshape(-1)
    oy = np.broadcast_to(np.asarray(oy, dtype=float)[:, None], angles.shape).reshape(-1)
    a = angles.reshape(-1)
    x0, y0 = m.world_to_grid(ox, oy)
    x1, y1 = m.world_to_grid(ox + max_range * np.cos(a), oy + max_range * np.sin(a))
    ddx, ddy = np.abs(x1 - x0), np.abs(y1 - y0)
    steep = ddy > ddx
    dx, dy = np.where(steep, ddy, ddx), np.where(steep, ddx, ddy)  # along the major, minor axis
    xstep, ystep = np.where(x0 < x1, 1, -1), np.where(y0 < y1, 1, -1)
    major = np.where(steep, row * ystep, xstep)  # flat strides
    minor_stride = np.where(steep, xstep, row * ystep)
    out = np.full(a.shape, float(max_range))
    on_map = m.valid(x0, y0)
    out[~on_map] = 0.0
    blocked = m.padded(m.occ_state != FREE, 1.0) > 0.5
    start = (y0 + 1) * row + (x0 + 1)
    active = np.nonzero(on_map)[0]
    k0 = 0
    while active.size:
        k = np.arange(k0, k0 + chunk)[None, :]  # step k (0 = the start cell)
        dxa, dya = dx[active, None], dy[active, None]
        minor = np.where(dxa > 0, (2 * k * dya + dxa) // np.maximum(2 * dxa, 1), k)
        cells = start[active, None] + k * major[active, None] + minor * minor_stride[active, None]
        # past a ray's first blocked cell the indices may leave the grid: clip (never read)
        hit = blocked[np.clip(cells, 0, blocked.size - 1)] & (k <= dxa + 1)
        first = hit.argmax(axis=1)
        found = hit[np.arange(len(active)), first]
        out[active[found]] = np.hypot(first[found] + k0, minor[found, first[found]]) * m.resolution
        k0 += chunk
        active = active[~found & (k0 <= dx[active] + 1)]
    return out.reshape(angles.shape)


def create_laser_model(type_name: str, params: LaserModelParams, amcl_map: AmclMap,
                       laser_pose: tuple[float, float] = (0.0, 0.0)) -> LaserModel:
    """The model for ``laser_model_type``; any other string falls back to likelihood_field,
    as nav2_amcl's createLaserObject does."""
    cls = {BEAM: BeamModel, LIKELIHOOD_FIELD_PROB: LikelihoodFieldProbModel}.get(
        type_name, LikelihoodFieldModel)
    return cls(params, amcl_map, laser_pose)
