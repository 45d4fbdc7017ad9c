"""The dense LIDAR path (the thesis's 'unfiltered' row) and the conversion of zone readings to rays."""

import numpy as np
import pytest

from tofslam.io.bag import StaticTransform, TofPoints
from tofslam.slam import run_slam
from tofslam.slam.readings import estimate_reach, sigma_fail_dropped, tof_rays
from tofslam.slam.synthetic import box_world, loop_path, make_dense_flight, write_recording


@pytest.fixture(scope="module")
def dense_flight():
    t, xyz, yaw = loop_path(6.0, 100.0, radius_x_m=0.8, radius_y_m=0.5)
    return make_dense_flight(box_world(), t, xyz, yaw)


def test_dense_flight_is_tracked(dense_flight):
    from scipy.spatial.transform import Rotation

    r = run_slam(dense_flight)
    assert r.family == "dense"
    gt = dense_flight.ground_truth.interpolate(r.trajectory.stamps_ns)
    gyaw = Rotation.from_quat(gt.quats_wxyz[:, [1, 2, 3, 0]]).as_euler("ZYX")[:, 0]
    est = r.output.poses_xy_yaw
    d = est[0, 2] - gyaw[0]
    R = np.array([[np.cos(d), -np.sin(d)], [np.sin(d), np.cos(d)]])
    g = (gt.positions_xyz[:, :2] - gt.positions_xyz[0, :2]) @ R.T + est[0, :2]
    rms = float(np.sqrt(np.mean(np.sum((est[:, :2] - g) ** 2, axis=1))))
    # Measured 7.5 cm with the inertial navigator (1.9 cm with the complementary estimator, which
    # loses on the real flights: 9.6 vs 5.5 cm on thesis-a's dense row): this 6 s loop accelerates
    # from t = 0 and its first matches against a one-scan submap sit 1.6 cm off, a velocity error
    # the navigator carries. A broken dense path (no levelling, wrong z band, no matching) is off
    # by metres.
    assert rms < 0.10
    # Floor and ceiling rays never become hits: every hit of every scan is a wall point.
    n = r.output.nodes[len(r.output.nodes) // 2]
    assert len(n.scan.hits_xy) > 50


def test_dense_bag_through_run_slam(dense_flight, tmp_path):
    from dataclasses import replace

    short = replace(dense_flight, dense=dense_flight.dense[:60])
    rec = write_recording(short, tmp_path / "dense")
    r = run_slam(rec, out_dir=tmp_path / "run", evaluate_ground_truth=False)
    assert (tmp_path / "run" / "map.pgm").is_file()
    assert "input: dense" in (tmp_path / "run" / "log.txt").read_text()
    assert len(r.output.nodes) >= 10


def test_reach_detects_clamped_readings():
    rng = np.random.default_rng(0)
    ranges = np.concatenate([rng.uniform(0.3, 2.7, 900), np.full(100, 2.75)])
    est = estimate_reach(ranges, np.ones(1000, bool), None, None)
    assert est.reach_m == pytest.approx(2.75)
    assert est.max_hit_range_m == pytest.approx(2.745)
    assert est.clamped_share == pytest.approx(0.1)
    free = estimate_reach(rng.uniform(0.3, 2.7, 1000), np.ones(1000, bool), None, None)
    assert free.max_hit_range_m == np.inf


def test_reach_finds_a_smear_of_readings_toward_the_reach():
    # Readings thinning out with range (to a fifth of their density at 3.9 m), plus a smear
    # of 2000 readings in the last 0.5 m and a clamp of 200 at exactly 4.0 m above it.
    rng = np.random.default_rng(1)
    cand = rng.uniform(0.3, 3.9, 20000)
    thin = cand[rng.uniform(0, 1, 20000) < 0.2 + 0.8 * (3.9 - cand) / 3.6]  # density falling to a fifth at 3.9 m
    smear = rng.uniform(3.4, 3.9, 2000)
    ranges = np.concatenate([thin, smear, np.full(200, 4.0)])
    valid = np.ones(len(ranges), bool)
    top = float(np.concatenate([thin, smear]).max())
    est = estimate_reach(ranges, valid, None, None, 0.5)
    assert est.max_hit_range_m == pytest.approx(3.995)  # the clamp stays no-target
    assert est.smear_from_m == pytest.approx(top - 0.5)
    n_top = np.sum(np.concatenate([thin, smear]) >= top - 0.5)
    n_below = np.sum((thin >= top - 1.0) & (thin < top - 0.5))
    assert est.smear_ratio == pytest.approx(n_top / n_below) and est.smear_ratio > 2.0
    assert est.smear_share == pytest.approx(n_top / len(ranges))
    # without the smear the density falls: checked, not found
    plain = estimate_reach(np.concatenate([thin, np.full(200, 4.0)]), np.ones(len(thin) + 200, bool), None, None, 0.5)
    assert plain.smear_from_m == np.inf and 0.5 < plain.smear_ratio < 1.0
    # off by default, and not judged on a band below with too few readings
    assert np.isnan(estimate_reach(ranges, valid, None, None).smear_ratio)
    few = estimate_reach(np.array([1.0, 1.2, 3.6, 3.7, 3.8]), np.ones(5, bool), None, None, 0.5)
    assert few.smear_from_m == np.inf and np.isnan(few.smear_ratio)


def test_smeared_readings_are_neither_hits_nor_free_space():
    tf = {"tof_00": StaticTransform("base_link", "tof_00", np.zeros(3), np.array([1.0, 0, 0, 0]))}
    r = np.array([1.0, 3.0, 3.6, 4.0], np.float32)
    pts = np.column_stack([r, np.zeros(4), np.zeros(4)]).astype(np.float32)
    tof = TofPoints(np.arange(4, dtype=np.int64), np.arange(4, dtype=np.int64), pts, r,
                    np.zeros(4, np.uint16), np.zeros(4, np.uint8), np.zeros(4, np.uint8))
    from dataclasses import replace

    reach = replace(estimate_reach(tof.ranges_m, tof.status == 0, 1.0, 3.9), smear_from_m=3.5)
    rays, _ = tof_rays(tof, tf, reach, 0.05)
    # 3.6 m (in the smear) is gone; 4.0 m (beyond the hit limit) stays a free-space ray
    assert rays.stamps_ns.tolist() == [0, 1, 3]
    assert rays.is_hit.tolist() == [True, True, False]
    np.testing.assert_allclose(rays.ends_base[2], [1.0, 0.0, 0.0], atol=1e-6)


def test_no_target_reading_becomes_free_ray_along_its_zone_axis():
    # One sensor at (0.05, 0, 0) looking along +y (yaw 90 deg); zone 0 valid twice, then no target.
    q = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
    tf = {"tof_00": StaticTransform("base_link", "tof_00", np.array([0.05, 0.0, 0.0]), q)}
    axis = np.array([0.1, 1.0, 0.05])
    axis /= np.linalg.norm(axis)
    pts = np.array([[0.05, 0, 0] + 1.0 * axis, [0.05, 0, 0] + 2.0 * axis, [np.nan] * 3], np.float32)
    tof = TofPoints(np.array([1, 2, 3], np.int64), np.array([1, 2, 3], np.int64), pts,
                    np.array([1.0, 2.0, 0.0], np.float32), np.zeros(3, np.uint16), np.zeros(3, np.uint8),
                    np.array([0, 0, 2], np.uint8))
    reach = estimate_reach(tof.ranges_m, tof.status == 0, 2.5, 2.6)
    rays, missing = tof_rays(tof, tf, reach, 0.05)
    assert missing == []
    assert rays.is_hit.tolist() == [True, True, False]
    np.testing.assert_allclose(rays.origins_base[2], [0.05, 0.0, 0.0])
    np.testing.assert_allclose(rays.ends_base[2], np.array([0.05, 0, 0]) + 2.5 * axis, atol=1e-5)


def test_sigma_fail_readings_with_a_range_are_hits_only_when_asked():
    # Along +x: a valid reading at 1.0 m, a sigma-fail (status 1) one that reports 1.5 m, a
    # sigma-fail one without a range and a signal-fail (status 2) one.
    tf = {"tof_00": StaticTransform("base_link", "tof_00", np.zeros(3), np.array([1.0, 0, 0, 0]))}
    r = np.array([1.0, 1.5, np.nan, np.nan], np.float32)
    pts = np.column_stack([r, np.zeros(4), np.zeros(4)]).astype(np.float32)
    tof = TofPoints(np.arange(4, dtype=np.int64), np.arange(4, dtype=np.int64), pts, r, np.zeros(4, np.uint16),
                    np.zeros(4, np.uint8), np.array([0, 1, 1, 2], np.uint8))
    reach = estimate_reach(tof.ranges_m, tof.status == 0, 0.8, 4.0)
    off, _ = tof_rays(tof, tf, reach, 0.05)
    assert off.is_hit.tolist() == [True, False, False, False]
    np.testing.assert_allclose(off.ends_base[1], [0.8, 0.0, 0.0], atol=1e-6)  # free space to the no-target reach
    on, _ = tof_rays(tof, tf, reach, 0.05, sigma_fail_hits=True)
    assert on.is_hit.tolist() == [True, True, False, False]
    np.testing.assert_allclose(on.ends_base[1], [1.5, 0.0, 0.0], atol=1e-6)  # a hit at its reported range


def test_sigma_fail_hits_stop_at_a_share_of_the_hit_limit_and_farther_ones_are_dropped():
    # Along +x: sigma-fail readings at 1.0, 1.9 and 2.4 m, a valid one at 2.4 m and a sigma-fail
    # one at 3.5 m, beyond the hit limit (3.0 m) where every reading is no target. Share 2/3: 2.0 m.
    tf = {"tof_00": StaticTransform("base_link", "tof_00", np.zeros(3), np.array([1.0, 0, 0, 0]))}
    r = np.array([1.0, 1.9, 2.4, 2.4, 3.5], np.float32)
    pts = np.column_stack([r, np.zeros(5), np.zeros(5)]).astype(np.float32)
    tof = TofPoints(np.arange(5, dtype=np.int64), np.arange(5, dtype=np.int64), pts, r, np.zeros(5, np.uint16),
                    np.zeros(5, np.uint8), np.array([1, 1, 1, 0, 1], np.uint8))
    reach = estimate_reach(tof.ranges_m, tof.status == 0, 0.8, 3.0)
    rays, _ = tof_rays(tof, tf, reach, 0.05, sigma_fail_hits=True, sigma_fail_share=2.0 / 3.0)
    # 2.4 m sigma-fail is gone (neither hit nor free space); the valid 2.4 m reading stays a hit.
    assert rays.stamps_ns.tolist() == [0, 1, 3, 4]
    assert rays.is_hit.tolist() == [True, True, True, False]
    np.testing.assert_allclose(rays.ends_base[:3, 0], [1.0, 1.9, 2.4], atol=1e-6)
    np.testing.assert_allclose(rays.ends_base[3], [0.8, 0.0, 0.0], atol=1e-6)  # beyond the limit: free space
    assert sigma_fail_dropped(tof, reach, None, 2.0 / 3.0) == 1
    # A sensor's own (mode) limit scales the cut: at 2.5 m the cut is at 1.67 m, so 1.9 m goes too.
    assert sigma_fail_dropped(tof, reach, {0: 2.5}, 2.0 / 3.0) == 2
    assert tof_rays(tof, tf, reach, 0.05, {0: 2.5}, True, 2.0 / 3.0)[0].stamps_ns.tolist() == [0, 3, 4]


def test_readings_beyond_a_sensors_mode_reach_are_no_target_for_that_sensor_only():
    # Two sensors looking along +x, each with a reading at 1.0 m and one at 2.6 m; sensor 0's
    # mode reaches 2.5 m (beyond it the VL53L1X compresses ranges), sensor 1 has no limit.
    tf = {f"tof_{s:02d}": StaticTransform("base_link", f"tof_{s:02d}", np.zeros(3), np.array([1.0, 0, 0, 0]))
          for s in (0, 1)}
    r = np.array([1.0, 2.6, 1.0, 2.6], np.float32)
    pts = np.column_stack([r, np.zeros(4), np.zeros(4)]).astype(np.float32)
    tof = TofPoints(np.arange(4, dtype=np.int64), np.arange(4, dtype=np.int64), pts, r,
                    np.array([0, 0, 1, 1], np.uint16), np.zeros(4, np.uint8), np.zeros(4, np.uint8))
    reach = estimate_reach(tof.ranges_m, tof.status == 0, 1.0, 4.0)
    rays, _ = tof_rays(tof, tf, reach, 0.05, {0: 2.5})
    assert rays.is_hit.tolist() == [True, False, True, True]
    # The cut reading adds free space along its axis to the no-target reach (1.0 m), not to 2.6 m.
    np.testing.assert_allclose(rays.ends_base[1], [1.0, 0.0, 0.0], atol=1e-6)


def test_mode_reaches_come_from_each_sensors_mode():
    from tofslam.sensors.layout import load_layout
    from tofslam.slam.readings import mode_reaches

    layout = load_layout("ring:4", "3x3-33ms-long")
    reaches = mode_reaches(layout)
    assert sorted(reaches) == [0, 1, 2, 3]
    # The thesis measured 3x3 zones at 33 ms (long preset) reliable to 2.5 m (section 4.1.2).
    assert list(reaches.values()) == pytest.approx([2.5] * 4)
    assert list(mode_reaches(layout, 0.93).values()) == pytest.approx([2.325] * 4)
    assert mode_reaches(load_layout("ring:4", "1x1-33ms-long"))[0] > 3.0


def test_cycles_are_split_the_same_whether_the_rays_come_sorted_or_not():
    from tofslam.slam.readings import RangeRays, iter_cycles

    n = 12
    cycle = np.repeat([10, 20, 30], 4).astype(np.int64)
    rays = RangeRays(np.arange(n, dtype=np.int64), cycle, np.zeros((n, 3)), np.arange(3 * n, dtype=float).reshape(n, 3),
                     np.ones(n, bool), np.arange(n, dtype=np.int32), np.zeros(n, np.int32))
    sorted_parts = list(iter_cycles(rays))
    perm = np.random.default_rng(0).permutation(n)
    shuffled_parts = list(iter_cycles(rays.take(perm)))
    assert [len(p) for p in sorted_parts] == [4, 4, 4]
    for a, b in zip(sorted_parts, shuffled_parts):
        assert set(np.unique(a.cycle_ns)) == set(np.unique(b.cycle_ns)) and len(np.unique(a.cycle_ns)) == 1
        assert sorted(a.sensor.tolist()) == sorted(b.sensor.tolist())


def test_rays_do_not_depend_on_the_conversion_chunk(monkeypatch):
    import tofslam.slam.readings as readings
    from tofslam.slam.synthetic import synthetic_loop_flight

    f = synthetic_loop_flight(4.0)
    reach = estimate_reach(f.tof.ranges_m, f.tof.status == 0, 1.0, None)
    whole, _ = tof_rays(f.tof, f.tf_static, reach, 0.05, {0: 1.5})
    monkeypatch.setattr(readings, "_CHUNK", 97)  # many chunks, boundaries inside read-out cycles
    parts, _ = tof_rays(f.tof, f.tf_static, reach, 0.05, {0: 1.5})
    assert len(whole) == len(parts) > 500
    for name in ("stamps_ns", "cycle_ns", "origins_base", "ends_base", "is_hit", "sensor", "zone"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(parts, name))
    assert not whole.is_hit[(whole.sensor == 0) & (np.linalg.norm(whole.ends_base - whole.origins_base, axis=1) > 1.5)].any()
