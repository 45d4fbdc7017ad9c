"""Dense LIDAR: the INTERFACES.md pattern and ranges against closed-form planes."""

from __future__ import annotations

import numpy as np

from tofslam.sim.config import LidarConfig
from tofslam.sim.lidar import AZIMUTHS, RINGS, DenseLidar, SweepPoses, hemisphere_directions
from tofslam.world import RayCaster

ROOM_MAX = np.array([6.0, 4.0, 2.5])  # the room of conftest.py: air x 0..6, y 0..4, z 0..2.5


def test_pattern_matches_the_interface():
    top, bottom = hemisphere_directions(1.0), hemisphere_directions(-1.0)
    assert top.shape == bottom.shape == (RINGS, AZIMUTHS, 3) == (64, 128, 3)
    np.testing.assert_allclose(np.linalg.norm(top, axis=2), 1.0, atol=1e-12)
    el_top = np.degrees(np.arcsin(top[:, 0, 2]))
    el_bottom = np.degrees(np.arcsin(bottom[:, 0, 2]))
    np.testing.assert_allclose(el_top, (np.arange(64) + 0.5) * 90 / 64, atol=1e-9)
    np.testing.assert_allclose(el_bottom, -(np.arange(64) + 0.5) * 90 / 64, atol=1e-9)
    az = np.degrees(np.arctan2(top[10, :, 1], top[10, :, 0]))
    np.testing.assert_allclose(az, -180 + (np.arange(128) + 0.5) * 360 / 128, atol=1e-9)


def test_ranges_equal_the_distance_to_known_planes(room_world):
    """Level pose at (2, 2, 1.2): a top ray at elevation e hits the ceiling (z = 2.5) at
    (2.5 - 1.26) / sin(e) unless a wall is nearer; the closed form of each plane decides."""
    caster = RayCaster(room_world.vertices, room_world.faces, threads=1)
    lidar = DenseLidar(caster, LidarConfig(), seed=0)
    pos = np.array([2.0, 2.0, 1.2])
    yaw = np.radians(30.0)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    (_, top), (_, bottom) = lidar.cast_batch(0, SweepPoses(np.array([0]), pos[None], R[None]))
    for cloud, sign, z0 in ((top, 1.0, 1.26), (bottom, -1.0, 1.10)):
        d = hemisphere_directions(sign) @ R.T  # map frame
        origin = np.array([2.0, 2.0, z0])
        # distance along each ray to the six planes of the room's box (x 0..6, y 0..4, z 0..2.5)
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(d[..., 0] > 0, (ROOM_MAX[0] - origin[0]) / d[..., 0], -origin[0] / d[..., 0])
            ty = np.where(d[..., 1] > 0, (ROOM_MAX[1] - origin[1]) / d[..., 1], -origin[1] / d[..., 1])
            tz = np.where(d[..., 2] > 0, (ROOM_MAX[2] - origin[2]) / d[..., 2], -origin[2] / d[..., 2])
        expected = np.minimum.reduce([tx, ty, tz])
        # rays towards the column (x 4.3..4.7, y 1.8..2.2: azimuth within 5 deg of +x from
        # (2, 2)) are left out of the closed form
        hits_column = np.abs(np.arctan2(d[..., 1], d[..., 0])) < np.radians(12)
        expected = np.where(expected < 4.0, expected, np.inf)
        ok = ~hits_column
        finite = np.isfinite(expected) & ok
        assert finite.sum() > 4000
        np.testing.assert_allclose(cloud.ranges_m[finite], expected[finite], rtol=0, atol=2e-5)
        assert np.all(np.isinf(cloud.ranges_m[ok & ~np.isfinite(expected)]))
        # points: the hit point in the sensor frame, or the point at max range for no return
        reach = np.where(np.isfinite(cloud.ranges_m), cloud.ranges_m, 4.0)
        np.testing.assert_allclose(cloud.points_xyz, hemisphere_directions(sign) * reach[..., None], atol=1e-5)
        assert cloud.points_xyz.dtype == np.float32 and cloud.ranges_m.dtype == np.float32


def test_range_noise_is_seeded_per_sweep(room_world):
    caster = RayCaster(room_world.vertices, room_world.faces, threads=1)
    poses = SweepPoses(np.array([0, 1]), np.array([[2.0, 2.0, 1.2]] * 2), np.stack([np.eye(3)] * 2))
    clean = DenseLidar(caster, LidarConfig(), seed=0).cast_batch(0, poses)
    noisy = DenseLidar(caster, LidarConfig(range_noise_std_m=0.01), seed=0).cast_batch(0, poses)
    again = DenseLidar(caster, LidarConfig(range_noise_std_m=0.01, sweeps_per_batch=1), seed=0)
    split = [c for k in range(2) for c in again.cast_batch(k, SweepPoses(poses.stamps_ns[k:k + 1], poses.positions_xyz[k:k + 1], poses.rotations[k:k + 1]))]
    hit = np.isfinite(clean[0][1].ranges_m)
    diff = noisy[0][1].ranges_m[hit] - clean[0][1].ranges_m[hit]
    assert 0.009 < diff.std() < 0.011
    for a, b in zip(noisy, split, strict=True):  # same noise however the sweeps are batched
        np.testing.assert_array_equal(a[1].ranges_m, b[1].ranges_m)
    assert not np.array_equal(noisy[0][1].ranges_m, noisy[2][1].ranges_m)
