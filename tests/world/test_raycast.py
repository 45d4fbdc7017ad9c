"""RayCaster: ranges against closed-form geometry, max range, batching, pickling."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from tofslam.world import RayCaster

# a 20 m x 20 m square at z = 0 (two triangles)
PLANE_V = np.array([[-10, -10, 0], [10, -10, 0], [10, 10, 0], [-10, 10, 0]], dtype=float)
PLANE_F = np.array([[0, 1, 2], [0, 2, 3]])


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_range_equals_distance_to_plane_straight_and_oblique() -> None:
    rc = RayCaster(PLANE_V, PLANE_F, threads=1)
    origin = np.array([0.3, -0.2, 2.0])
    angles = np.radians([0.0, 10.0, 30.0, 45.0, 60.0])  # from the downward normal
    az = np.radians([0.0, 40.0, 100.0, 200.0, 300.0])
    dirs = np.column_stack([np.sin(angles) * np.cos(az), np.sin(angles) * np.sin(az), -np.cos(angles)])
    ranges = rc.cast(origin, dirs, max_range_m=10.0)
    assert ranges.dtype == np.float32 and ranges.shape == (5,)
    np.testing.assert_allclose(ranges, 2.0 / np.cos(angles), rtol=1e-6)


def test_no_hit_and_beyond_max_range_are_inf() -> None:
    rc = RayCaster(PLANE_V, PLANE_F, threads=1)
    dirs = unit([[0, 0, 1], [1, 0, 0], [np.sin(np.radians(60)), 0, -np.cos(np.radians(60))], [0, 0, -1]])
    ranges = rc.cast([0, 0, 2.0], dirs, max_range_m=3.0)  # the 60 degree ray would hit at 4 m
    assert np.isinf(ranges[:3]).all()
    assert ranges[3] == pytest.approx(2.0)


def test_per_ray_origins_match_a_shared_origin() -> None:
    rc = RayCaster(PLANE_V, PLANE_F, threads=1)
    dirs = unit(np.random.default_rng(1).normal(size=(50, 3)))
    origin = np.array([1.0, 2.0, 1.5])
    a = rc.cast(origin, dirs, 8.0)
    b = rc.cast(np.tile(origin, (50, 1)), dirs, 8.0)
    np.testing.assert_array_equal(a, b)
    down = dirs[:, 2] < 0
    np.testing.assert_allclose(a[down], np.where(1.5 / -dirs[down, 2] < 8.0, 1.5 / -dirs[down, 2], np.inf), rtol=1e-5)
    assert np.isinf(a[~down]).all()


def test_thread_split_gives_the_same_ranges_as_one_thread() -> None:
    rng = np.random.default_rng(2)
    n = 40000  # large enough to be split over threads
    origins = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(0.5, 3, n)])
    dirs = unit(rng.normal(size=(n, 3)))
    one = RayCaster(PLANE_V, PLANE_F, threads=1).cast(origins, dirs, 4.0)
    two = RayCaster(PLANE_V, PLANE_F, threads=2).cast(origins, dirs, 4.0)
    np.testing.assert_array_equal(one, two)
    expected = np.where(dirs[:, 2] < 0, origins[:, 2] / -np.minimum(dirs[:, 2], -1e-12), np.inf)
    expected[expected >= 4.0] = np.inf
    finite = np.isfinite(expected) & (expected < 3.99)  # away from the max-range edge
    np.testing.assert_allclose(one[finite], expected[finite], rtol=1e-5)
    assert np.isinf(one[np.isinf(expected)]).all()


def test_pickled_caster_is_rebuilt_and_casts_the_same() -> None:
    rc = RayCaster(PLANE_V, PLANE_F, threads=1)
    clone = pickle.loads(pickle.dumps(rc))
    dirs = unit([[0.1, 0.2, -1.0], [0, 0, -1]])
    np.testing.assert_array_equal(clone.cast([0, 0, 1.0], dirs, 5.0), rc.cast([0, 0, 1.0], dirs, 5.0))
    assert clone.threads == 1 and len(clone.faces) == 2


def test_bad_shapes_and_range_raise() -> None:
    rc = RayCaster(PLANE_V, PLANE_F, threads=1)
    with pytest.raises(ValueError):
        rc.cast(np.zeros((3, 3)), unit(np.ones((4, 3))), 1.0)
    with pytest.raises(ValueError):
        rc.cast([0, 0, 1], unit([[0, 0, -1]]), 0.0)
    with pytest.raises(ValueError):
        RayCaster(PLANE_V, np.zeros((0, 3), dtype=int))
