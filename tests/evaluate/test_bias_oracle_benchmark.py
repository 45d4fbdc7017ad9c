"""benchmarks/bias_oracle.py: the IMU samples with the simulator's bias taken out, part by part."""

import numpy as np
import pytest

from tofslam.io.bag import ImuSamples
from tofslam.sim.imu import ImuBiasTrack


def _imu_with_ramp_bias():
    t0 = 5_000_000_000
    stamps = t0 + np.arange(0, 201) * 5_000_000  # 1 s at 200 Hz
    s = (stamps - t0) * 1e-9
    rng = np.random.default_rng(3)
    true_gyro = rng.normal(0.0, 0.3, (len(s), 3))
    true_accel = rng.normal(0.0, 0.5, (len(s), 3)) + [0.0, 0.0, 9.81]
    # The bias track at 10 Hz, linear in time, so interpolating it is exact.
    tb = t0 + np.arange(0, 11) * 100_000_000
    sb = (tb - t0) * 1e-9
    gb = np.column_stack([1e-3 + 0 * sb, -2e-3 * sb, 4e-3 * sb + 1e-3])
    ab = np.column_stack([0.1 * sb, -0.05 + 0 * sb, 0.2 - 0.1 * sb])
    track = ImuBiasTrack(tb, gb, ab)
    g_at = np.column_stack([1e-3 + 0 * s, -2e-3 * s, 4e-3 * s + 1e-3])
    a_at = np.column_stack([0.1 * s, -0.05 + 0 * s, 0.2 - 0.1 * s])
    imu = ImuSamples(stamps, true_gyro + g_at, true_accel + a_at)
    return imu, track, true_gyro, true_accel, g_at, a_at


@pytest.mark.parametrize("part", ["gyro-z", "gyro", "accel", "all"])
def test_each_part_takes_out_exactly_its_bias(bench_script, part):
    debiased = bench_script("bias_oracle").debiased
    imu, track, true_gyro, true_accel, g_at, a_at = _imu_with_ramp_bias()
    out = debiased(imu, track, part)
    want_gyro = imu.angular_velocity_xyz.copy()
    want_accel = imu.linear_acceleration_xyz.copy()
    if part == "gyro-z":
        want_gyro[:, 2] = true_gyro[:, 2]
    if part in ("gyro", "all"):
        want_gyro = true_gyro
    if part in ("accel", "all"):
        want_accel = true_accel
    np.testing.assert_allclose(out.angular_velocity_xyz, want_gyro, atol=1e-12)
    np.testing.assert_allclose(out.linear_acceleration_xyz, want_accel, atol=1e-12)
    np.testing.assert_array_equal(out.stamps_ns, imu.stamps_ns)
    # The input is left as it was.
    np.testing.assert_allclose(imu.angular_velocity_xyz, true_gyro + g_at, atol=1e-12)


def test_unknown_part_and_a_recording_without_bias_are_errors(bench_script, tmp_path, capsys):
    mod = bench_script("bias_oracle")
    imu, track, *_ = _imu_with_ramp_bias()
    with pytest.raises(ValueError, match="bias part 'yaw'"):
        mod.debiased(imu, track, "yaw")
    (tmp_path / "rec").mkdir()
    assert mod.main([str(tmp_path / "rec")]) == 2
    assert "no imu_bias.csv" in capsys.readouterr().err
    assert mod.main([str(tmp_path / "missing")]) == 2
    assert "no such recording folder" in capsys.readouterr().err
