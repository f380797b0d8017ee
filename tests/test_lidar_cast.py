"""The lidar's compiled ray cast (core.sim.lidar.cast_rays) gives the numpy statement's ranges
bit for bit (cast_rays_numpy), in the lab with its people, for every preset, culled or not."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from core.scenario import Scenario
from core.session import Session
from core.sim.lidar import LIDAR_PRESETS, beam_angles, cast_rays, cast_rays_numpy


@pytest.fixture(scope="module")
def lab_segments() -> np.ndarray:
    s = Session(Scenario(navigation=False, seed=0, odometry="wheel"))
    return s.sim.lidar_segments()


@pytest.mark.parametrize("preset", sorted(LIDAR_PRESETS))
@pytest.mark.parametrize("oriented", [True, False])
def test_compiled_cast_matches_numpy(lab_segments, preset, oriented):
    p = LIDAR_PRESETS[preset]
    angles = beam_angles(p)
    rng = np.random.default_rng(len(preset))
    for _ in range(40):
        pose = (rng.uniform(0.3, 11.7), rng.uniform(0.3, 7.7), rng.uniform(-math.pi, math.pi))
        ours = cast_rays(lab_segments, *pose, angles, p.range_max, oriented)
        ref = cast_rays_numpy(lab_segments, *pose, angles, p.range_max, oriented)
        assert np.array_equal(ours, ref)
        assert np.isfinite(ours).any()


def test_edge_cases():
    angles = beam_angles(LIDAR_PRESETS["rplidar_a2"])
    assert np.all(np.isinf(cast_rays(np.zeros((0, 4)), 0.0, 0.0, 0.0, angles, 12.0)))
    # a segment through the laser's own position, one seen edge-on, one beyond range
    segs = np.array([[-1.0, 0.0, 1.0, 0.0], [2.0, -1.0, 2.0, 1.0], [3.0, 3.0, 4.0, 4.0],
                     [20.0, -1.0, 20.0, 1.0]])
    assert np.array_equal(cast_rays(segs, 0.0, 0.0, 0.3, angles, 12.0),
                          cast_rays_numpy(segs, 0.0, 0.0, 0.3, angles, 12.0))


def test_compiled_cast_is_cheaper(lab_segments):
    p = LIDAR_PRESETS["rplidar_a2"]
    angles = beam_angles(p)
    poses = [(1.0 + 0.1 * i, 2.0, 0.05 * i) for i in range(60)]
    cost = {}
    for fn in (cast_rays, cast_rays_numpy):
        fn(lab_segments, *poses[0], angles, p.range_max, True)
        start = time.process_time()
        for pose in poses:
            fn(lab_segments, *pose, angles, p.range_max, True)
        cost[fn.__name__] = time.process_time() - start
    assert cost["cast_rays"] < 0.5 * cost["cast_rays_numpy"], cost
