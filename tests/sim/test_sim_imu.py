"""IMU model: gravity sign, integration back to the ground truth, noise statistics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tofslam.geometry import rotation_from_wxyz
from tofslam.sim.config import ImuConfig, SimConfig
from tofslam.sim.flight import fly
from tofslam.sim.imu import simulate_imu
from tofslam.sim.mission import mission_from_arrays
from tofslam.sim.planner import plan_reference
from tofslam.sim.vehicle import GRAVITY_MPS2

CFG = SimConfig()


@pytest.fixture(scope="module")
def manoeuvre():
    """A 3D flight with turns and yaw, with disturbances (so the motion is rich)."""
    m = mission_from_arrays([[1, 2, 1.2], [3, 1, 1.0], [3.5, 2.8, 1.4], [1.6, 3.0, 1.2]], yaw_deg=[0, -40, 90, 200])
    planner = CFG.planner.model_copy(update={"hold_start_s": 0.5, "hold_end_s": 0.5})
    ref = plan_reference(m, planner)
    return fly(ref, CFG.vehicle, CFG.controller, CFG.disturbances, CFG.physics_rate_hz, np.random.default_rng(2))


def test_level_hover_reads_plus_g():
    m = mission_from_arrays([[1, 2, 1.2], [2, 2, 1.2]])
    ref = plan_reference(m, CFG.planner)
    dist = CFG.disturbances.model_copy(update={"enabled": False})
    log = fly(ref, CFG.vehicle, CFG.controller, dist, 1000.0, np.random.default_rng(0), duration_s=1.0)
    imu = simulate_imu(log, ImuConfig(noise=False), np.random.default_rng(0))
    np.testing.assert_allclose(imu.linear_acceleration_xyz, np.tile([0, 0, GRAVITY_MPS2], (len(imu), 1)), atol=1e-9)
    np.testing.assert_allclose(imu.angular_velocity_xyz, 0.0, atol=1e-12)
    assert len(imu) == 51 and imu.stamps_ns[1] - imu.stamps_ns[0] == 20_000_000


def test_noise_free_imu_integrates_back_to_ground_truth(manoeuvre):
    """Strapdown integration of the recorded IMU from the true initial state reproduces the
    ground-truth position and attitude (trapezoidal rule, 1 kHz) over a 2 s window."""
    log = manoeuvre
    imu = simulate_imu(log, ImuConfig(noise=False, rate_hz=1000.0), np.random.default_rng(0))
    i0 = int(np.argmax(np.linalg.norm(log.velocities_xyz, axis=1) > 0.5))  # mid-manoeuvre
    n = 2000
    dt = 1e-3
    R = rotation_from_wxyz(log.quats_wxyz[i0])
    p = log.positions_xyz[i0].copy()
    v = log.velocities_xyz[i0].copy()
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    pos_err = att_err = 0.0
    for k in range(i0, i0 + n):
        a0 = R.apply(imu.linear_acceleration_xyz[k]) + g
        R_next = R * Rotation.from_rotvec(0.5 * (imu.angular_velocity_xyz[k] + imu.angular_velocity_xyz[k + 1]) * dt)
        a1 = R_next.apply(imu.linear_acceleration_xyz[k + 1]) + g
        p = p + v * dt + (2 * a0 + a1) / 6 * dt * dt
        v = v + 0.5 * (a0 + a1) * dt
        R = R_next
        truth = rotation_from_wxyz(log.quats_wxyz[k + 1])
        pos_err = max(pos_err, float(np.linalg.norm(p - log.positions_xyz[k + 1])))
        att_err = max(att_err, float(np.degrees((truth.inv() * R).magnitude())))
    travelled = float(np.linalg.norm(log.positions_xyz[i0 + n] - log.positions_xyz[i0]))
    assert travelled > 1.0  # the window does move
    assert pos_err < 2e-3  # metres over 2 s
    assert att_err < 0.05  # degrees


def test_imu_noise_matches_its_densities():
    m = mission_from_arrays([[1, 2, 1.2], [2, 2, 1.2]])
    planner = CFG.planner.model_copy(update={"hold_start_s": 70.0})
    dist = CFG.disturbances.model_copy(update={"enabled": False})
    log = fly(plan_reference(m, planner), CFG.vehicle, CFG.controller, dist, 1000.0, np.random.default_rng(0), duration_s=60.0)
    cfg = ImuConfig(rate_hz=200.0)
    imu = simulate_imu(log, cfg, np.random.default_rng(5))
    gyro_err = imu.angular_velocity_xyz  # truth is zero: a still hover
    acc_err = imu.linear_acceleration_xyz - [0, 0, GRAVITY_MPS2]
    # white noise: first differences have variance 2 sigma^2 (the bias barely moves per sample)
    sigma_gyro = cfg.gyro_noise_density_rad_s_sqrt_hz * np.sqrt(cfg.rate_hz)
    sigma_acc = cfg.accel_noise_density_m_s2_sqrt_hz * np.sqrt(cfg.rate_hz)
    np.testing.assert_allclose(np.diff(gyro_err, axis=0).std(axis=0) / np.sqrt(2), sigma_gyro, rtol=0.05)
    np.testing.assert_allclose(np.diff(acc_err, axis=0).std(axis=0) / np.sqrt(2), sigma_acc, rtol=0.05)
    # a turn-on bias is present (mean over a minute well away from zero on some axis)
    assert np.abs(gyro_err.mean(axis=0)).max() > 3 * sigma_gyro / np.sqrt(len(imu))
    np.testing.assert_allclose(imu.angular_velocity_covariance, np.eye(3) * sigma_gyro**2)
    # seeded: same seed same noise, another seed another noise
    same = simulate_imu(log, cfg, np.random.default_rng(5))
    np.testing.assert_array_equal(same.angular_velocity_xyz, imu.angular_velocity_xyz)
    other = simulate_imu(log, cfg, np.random.default_rng(6))
    assert np.abs(other.angular_velocity_xyz - imu.angular_velocity_xyz).max() > 0


def test_the_bias_track_is_the_bias_in_the_readings(tmp_path):
    # A still hover: the readings minus the truth are the bias track plus white noise only.
    from tofslam.sim.imu import simulate_imu_and_bias

    m = mission_from_arrays([[1, 2, 1.2], [2, 2, 1.2]])
    planner = CFG.planner.model_copy(update={"hold_start_s": 70.0})
    dist = CFG.disturbances.model_copy(update={"enabled": False})
    log = fly(plan_reference(m, planner), CFG.vehicle, CFG.controller, dist, 1000.0, np.random.default_rng(0), duration_s=30.0)
    cfg = ImuConfig(rate_hz=200.0)
    imu, track = simulate_imu_and_bias(log, cfg, np.random.default_rng(5))
    np.testing.assert_array_equal(simulate_imu(log, cfg, np.random.default_rng(5)).angular_velocity_xyz,
                                  imu.angular_velocity_xyz)  # the same draws as before
    sigma_gyro = cfg.gyro_noise_density_rad_s_sqrt_hz * np.sqrt(cfg.rate_hz)
    sigma_acc = cfg.accel_noise_density_m_s2_sqrt_hz * np.sqrt(cfg.rate_hz)
    white_g = imu.angular_velocity_xyz - track.gyro_bias
    white_a = imu.linear_acceleration_xyz - [0, 0, GRAVITY_MPS2] - track.accel_bias
    np.testing.assert_allclose(white_g.std(axis=0), sigma_gyro, rtol=0.05)
    np.testing.assert_allclose(white_a.std(axis=0), sigma_acc, rtol=0.05)
    n = len(imu.stamps_ns)
    assert np.abs(white_g.mean(axis=0)).max() < 4 * sigma_gyro / np.sqrt(n)
    assert np.abs(white_a.mean(axis=0)).max() < 4 * sigma_acc / np.sqrt(n)
    # Without noise there is no track; its CSV is at 10 Hz with a header.
    assert simulate_imu_and_bias(log, ImuConfig(noise=False), np.random.default_rng(5))[1] is None
    lines = track.to_csv().splitlines()
    assert lines[1].startswith("t_s,gyro_bias_x_rad_s") and len(lines) == 2 + 301  # 0 to 30 s inclusive
    row = [float(v) for v in lines[2 + 100].split(",")]
    assert row[0] == pytest.approx(10.0)
    np.testing.assert_allclose(row[1:4], track.gyro_bias[2000], rtol=1e-8)


def test_bias_track_csv_reads_back_and_interpolates(tmp_path):
    from tofslam.sim.imu import ImuBiasTrack

    # A track at 10 Hz (what to_csv keeps), linear in time: from_csv returns it, at() interpolates it exactly.
    t0 = 1_700_000_000_000_000_000
    stamps = t0 + np.arange(0, 21) * 100_000_000
    s = (stamps - t0) * 1e-9
    gyro = np.column_stack([1e-3 * s, -2e-4 * s + 1e-3, np.full_like(s, 5e-4)])
    accel = np.column_stack([0.01 * s, np.full_like(s, -0.05), 0.1 - 0.002 * s])
    path = tmp_path / "imu_bias.csv"
    path.write_text(ImuBiasTrack(stamps, gyro, accel).to_csv())
    back = ImuBiasTrack.from_csv(path)
    np.testing.assert_array_equal(back.stamps_ns, stamps)
    np.testing.assert_allclose(back.gyro_bias, gyro, rtol=1e-8, atol=1e-15)
    np.testing.assert_allclose(back.accel_bias, accel, rtol=1e-8, atol=1e-15)
    q = t0 + np.array([50_000_000, 1_234_567_891])  # 0.05 s and 1.2345... s
    g, a = back.at(q)
    qs = (q - t0) * 1e-9
    np.testing.assert_allclose(g[:, 0], 1e-3 * qs, rtol=1e-7)
    np.testing.assert_allclose(a[:, 2], 0.1 - 0.002 * qs, rtol=1e-7)
    path.write_text("t_s,gyro\n1,2\n")
    with pytest.raises(ValueError, match="imu_bias.csv: expected"):
        ImuBiasTrack.from_csv(path)
