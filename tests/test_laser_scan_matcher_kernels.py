"""laser_scan_matcher's compiled analysis (normals, association with the previous scan, thinning,
information, its inverse, the 2×2 eigen-decomposition) against its numpy statement
(``PlanarIcpOdometry(compiled=False)``), scan by scan on a drive through the lab with people."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from core.estimation.laser_scan_matcher import (LaserScanMatcherParameters, PlanarIcpOdometry,
                                                _eigh2, _inverse3, _normals, scan_normals,
                                                scan_points)
from core.scenario import Scenario
from core.session import Session


@pytest.fixture(scope="module")
def drive():
    """Scans of a 12 s drive (arcs, a spin in place, people walking) and the laser offset."""
    s = Session(Scenario(navigation=False, seed=3, start=(1.0, 1.0, 0.0), odometry="ekf"))
    scans = []
    s.topics.subscribe("/scan", scans.append)
    for i in range(120):
        w = 0.9 if 40 <= i < 60 else (0.3 if (i // 20) % 2 else -0.2)
        s.send_cmd_vel(0.0 if 40 <= i < 60 else 0.4, w)
        s.step(0.1)
    return scans, s.odometry.laser_scan_matcher.odometry.laser_offset


def test_compiled_analysis_matches_the_numpy_statement(drive):
    scans, offset = drive
    params = LaserScanMatcherParameters(max_points_per_voxel=5)
    odometry = {c: PlanarIcpOdometry(params, scans[0].range_max, scans[0].range_min, compiled=c)
                for c in (True, False)}
    flagged = set()
    for scan in scans:
        points = scan_points(scan, 0.0, 0.0)
        out = {}
        for compiled, odo in odometry.items():
            odo.laser_offset = offset
            out[compiled] = odo.register(points)
        (step, q), (step_ref, q_ref) = out[True], out[False]
        assert step.x == pytest.approx(step_ref.x, abs=1e-9)
        assert step.yaw == pytest.approx(step_ref.yaw, abs=1e-9)
        assert q.flags == q_ref.flags and q.points == q_ref.points
        assert q.residual_rms == pytest.approx(q_ref.residual_rms, rel=1e-9, abs=1e-12)
        assert q.dynamic_ratio == pytest.approx(q_ref.dynamic_ratio, rel=1e-9, abs=1e-12)
        assert q.agreement == pytest.approx(q_ref.agreement, rel=1e-9, abs=1e-12)
        assert q.rejected == q_ref.rejected
        assert q.translation_ratio == pytest.approx(q_ref.translation_ratio, rel=1e-7, abs=1e-12)
        assert np.allclose(q.covariance, q_ref.covariance, rtol=1e-7, atol=1e-15)
        flagged.update(q.flags)
    assert "rotation" in flagged  # the spin in place went through the inflation
    assert np.allclose(odometry[True].pose_covariance, odometry[False].pose_covariance, rtol=1e-6)


def test_scan_points_equal_the_direct_projection_bit_for_bit(drive):
    """scan_points' cos/sin held per scan geometry give exactly r·cos(a), r·sin(a) of the
    beams kept, for the lab's lidar and for another geometry (the table is keyed by it)."""
    scans, _ = drive
    for scan in scans[::7]:
        for shift, lo, hi in ((0.0, 0.0, 0.0), (0.3, 0.5, 4.0), (0.0, 0.5, 4.0)):
            moved = dataclasses.replace(scan, angle_min=scan.angle_min + shift)
            ranges = np.asarray(moved.ranges, dtype=float)
            a = moved.angle_min + moved.angle_increment * np.arange(ranges.size)
            low = max(moved.range_min, lo)
            high = min(moved.range_max, hi) if hi > 0 else moved.range_max
            ok = np.isfinite(ranges) & (ranges > low) & (ranges < high)
            expected = np.stack([ranges[ok] * np.cos(a[ok]), ranges[ok] * np.sin(a[ok])], axis=1)
            got = scan_points(moved, lo, hi)
            assert got.shape == expected.shape and got.tobytes() == expected.tobytes()


def test_compiled_normals_match_scan_normals(drive):
    scans, _ = drive
    for scan in scans[::10]:
        points = scan_points(scan, 0.0, 0.0)
        normals, valid = scan_normals(points)
        n2, v2 = _normals(points, 3, 0.15)
        assert np.array_equal(valid, v2)
        assert np.allclose(normals[valid], n2[v2], rtol=0, atol=1e-12)


def test_small_linear_algebra():
    rng = np.random.default_rng(2)
    for _ in range(20):
        a = rng.normal(size=(3, 3))
        m = a @ a.T + np.eye(3) * 1e-3
        assert np.allclose(_inverse3(m), np.linalg.inv(m), rtol=1e-9, atol=1e-12)
        s = m[:2, :2]
        low, high, v = _eigh2(s[0, 0], s[0, 1], s[1, 1])
        w, vec = np.linalg.eigh(s)
        assert (low, high) == pytest.approx(tuple(w), rel=1e-9, abs=1e-12)
        assert abs(np.dot(v, vec[:, 0])) == pytest.approx(1.0, abs=1e-9)
    assert _eigh2(2.0, 0.0, 2.0)[:2] == (2.0, 2.0)
    low, high, v = _eigh2(5.0, 0.0, 1e-9)  # a corridor: nothing across x … along y
    assert low == pytest.approx(1e-9) and abs(v[1]) == pytest.approx(1.0)


def test_compiled_analysis_is_cheaper(drive):
    """CPU per scan, registration included: the compiled analysis costs less than the numpy one."""
    scans, offset = drive
    params = LaserScanMatcherParameters(max_points_per_voxel=5)
    points = [scan_points(s, 0.0, 0.0) for s in scans]
    cost = {}
    for compiled in (True, False):
        odo = PlanarIcpOdometry(params, scans[0].range_max, scans[0].range_min, compiled=compiled)
        odo.laser_offset = offset
        odo.register(points[0])
        start = time.process_time()
        for p in points[1:]:
            odo.register(p)
        cost[compiled] = time.process_time() - start
    assert cost[True] < 0.8 * cost[False], cost
