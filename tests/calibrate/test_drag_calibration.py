"""Rotor-drag calibration: a flight whose IMU obeys f_xy = -mu v_body + b gives mu and b back."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

MU = 0.21
BIAS = np.array([0.04, -0.07])


def _flight(duration_s=80.0, mu=MU, bias=BIAS, speed=1.0, wind_sigma=0.02, seed=3):
    """Level figure-eight with the heading turning through +-120 degrees; IMU = the drag model."""
    from tofslam.geometry import Trajectory, quat_wxyz_from_rotation
    from tofslam.io.bag import ImuSamples

    t = np.arange(0.0, duration_s, 0.005)
    w = 2 * np.pi / 20.0
    pos = np.column_stack([2.5 * speed * np.sin(w * t) / w / 2.5, 1.2 * speed * np.sin(2 * w * t) / w / 2.5,
                           np.full_like(t, 1.0)])
    vel = np.column_stack([speed * np.cos(w * t), 2 * 1.2 * speed * np.cos(2 * w * t) / 2.5, np.zeros_like(t)])
    yaw = np.radians(120.0) * np.sin(0.5 * w * t)
    R = Rotation.from_euler("z", yaw[:, None])
    v_body = R.inv().apply(vel)
    rng = np.random.default_rng(seed)
    f = np.zeros((len(t), 3))
    f[:, :2] = -mu * v_body[:, :2] + bias + rng.normal(0.0, wind_sigma, (len(t), 2))
    f[:, 2] = 9.80665
    stamps = (1_000_000_000 + np.round(t * 1e9)).astype(np.int64)
    gyro = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.gradient(yaw, t)])
    return ImuSamples(stamps, gyro, f), Trajectory(stamps, pos, quat_wxyz_from_rotation(R))


def _write(folder, imu, gt, with_gt=True, bag_name="bag"):
    from tofslam.io.bag import RecordingWriter

    folder.mkdir(parents=True, exist_ok=True)
    with RecordingWriter(folder / bag_name) as wr:
        wr.write_imu(imu)
        if with_gt:
            wr.write_ground_truth(gt)
    return folder


def test_fit_recovers_the_planted_coefficient_and_bias():
    from tofslam.calibrate import fit_rotor_drag, window_means

    imu, gt = _flight()
    f, v = window_means(imu.stamps_ns, imu.linear_acceleration_xyz, gt, 1.0)
    assert len(f) == 79  # 80 s of data, the last window needs the trajectory's end
    fit = fit_rotor_drag(f, v, 1.0, "test")
    assert fit.rotor_drag_per_s == pytest.approx(MU, rel=0.02)
    assert abs(fit.rotor_drag_per_s - MU) < 4 * fit.standard_error_per_s
    np.testing.assert_allclose(fit.bias_mps2, BIAS, atol=0.005)
    np.testing.assert_allclose(fit.per_axis_per_s, MU, rtol=0.05)
    # The 1 s mean of white noise of 0.02 (200 samples) is 0.0014; turning within a window adds a little.
    assert fit.residual_mps2 < 0.006 and fit.explained > 0.99


def test_velocity_is_taken_in_the_body_frame():
    """The heading swings +-120 degrees: a fit against map-frame velocity would be far off."""
    from tofslam.calibrate import fit_rotor_drag, window_means
    from tofslam.geometry import Trajectory

    imu, gt = _flight()
    level = Trajectory(gt.stamps_ns, gt.positions_xyz, np.tile([1.0, 0.0, 0.0, 0.0], (len(gt), 1)))
    f, v = window_means(imu.stamps_ns, imu.linear_acceleration_xyz, level, 1.0)
    wrong = fit_rotor_drag(f, v, 1.0, "map frame")
    assert abs(wrong.rotor_drag_per_s - MU) > 0.05 and wrong.residual_mps2 > 0.05


def test_windows_with_an_imu_gap_are_skipped():
    from tofslam.calibrate import window_means
    from tofslam.io.bag import ImuSamples

    imu, gt = _flight(duration_s=30.0)
    keep = (imu.stamps_ns < 11_200_000_000) | (imu.stamps_ns > 11_400_000_000)  # 0.2 s missing in [11, 12) s
    gapped = ImuSamples(imu.stamps_ns[keep], imu.angular_velocity_xyz[keep], imu.linear_acceleration_xyz[keep])
    assert len(window_means(gapped.stamps_ns, gapped.linear_acceleration_xyz, gt, 1.0)[0]) == 28


def test_a_hover_or_a_short_flight_is_refused():
    from tofslam.calibrate import CalibrationError, fit_rotor_drag, window_means

    imu, gt = _flight(speed=0.02)
    f, v = window_means(imu.stamps_ns, imu.linear_acceleration_xyz, gt, 1.0)
    with pytest.raises(CalibrationError, match="hardly varies"):
        fit_rotor_drag(f, v, 1.0, "hover")
    imu, gt = _flight(duration_s=10.0)
    f, v = window_means(imu.stamps_ns, imu.linear_acceleration_xyz, gt, 1.0)
    with pytest.raises(CalibrationError, match="only 9 windows"):
        fit_rotor_drag(f, v, 1.0, "short")


def test_cli_writes_a_vehicle_yaml_the_slam_reads(tmp_path):
    from tofslam.cli import main
    from tofslam.io.tum import write_tum
    from tofslam.sim.vehicle import read_rotor_drag

    imu, gt = _flight()
    rec = _write(tmp_path / "rec", imu, gt)
    assert main(["calibrate", "drag", str(rec)]) == 0
    assert read_rotor_drag(rec / "vehicle.yaml") == pytest.approx(MU, rel=0.02)
    assert (rec / "vehicle_drag_fit.png").stat().st_size > 10_000
    before = (rec / "vehicle.yaml").read_text()
    assert main(["calibrate", "drag", str(rec)]) == 2  # exists, no --force
    assert (rec / "vehicle.yaml").read_text() == before
    # A trajectory file instead of /ground_truth (e.g. a SLAM run's), at 4 Hz like SLAM nodes.
    bare = _write(tmp_path / "bare", imu, gt, with_gt=False)
    tum = tmp_path / "traj.tum"
    from tofslam.geometry import Trajectory

    sub = np.arange(0, len(gt), 50)
    write_tum(tum, Trajectory(gt.stamps_ns[sub], gt.positions_xyz[sub], gt.quats_wxyz[sub]))
    assert main(["calibrate", "drag", str(bare)]) == 2  # no ground truth, no --trajectory
    assert not (bare / "vehicle.yaml").exists()
    out = tmp_path / "cal" / "v.yaml"
    assert main(["calibrate", "drag", str(bare), "--trajectory", str(tum), "--out", str(out)]) == 0
    # Linear interpolation between 4 Hz poses smooths the velocity a little.
    assert read_rotor_drag(out) == pytest.approx(MU, rel=0.05)
    assert main(["calibrate", "drag", str(bare), "--trajectory", str(tum), "--out", str(out), "--force",
                 "--window", "0.1"]) == 2  # poses 0.25 s apart: a 0.1 s window cannot see velocity


def test_cli_errors_are_one_line(tmp_path, capsys):
    from tofslam.cli import main

    imu, gt = _flight()
    rec = _write(tmp_path / "rec", imu, gt)
    assert main(["calibrate", "drag", str(rec / "bag")]) == 0  # the bag of a recording folder: beside it
    assert (rec / "vehicle.yaml").is_file()
    bare = _write(tmp_path / "bare", imu, gt, bag_name="flight")
    assert main(["calibrate", "drag", str(bare / "flight")]) == 2
    assert "give --out" in capsys.readouterr().err
    assert main(["calibrate", "drag", str(rec), "--out", str(tmp_path / "v.txt")]) == 2
    assert "expected a .yaml" in capsys.readouterr().err
    assert main(["calibrate", "drag", str(rec), "--window", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --window -1") and err.count("\n") == 1


def test_a_trajectory_that_slipped_is_reported_as_doubtful(tmp_path, capsys):
    """A trajectory off by a wandering velocity (a slipping SLAM run) explains little: warned."""
    from tofslam.cli import main
    from tofslam.geometry import Trajectory
    from tofslam.io.tum import write_tum

    imu, gt = _flight()
    rng = np.random.default_rng(5)
    dt = 0.005
    slip = np.cumsum(rng.normal(0.0, 0.03, (len(gt), 2)), axis=0)  # velocity error, random walk
    slip = np.cumsum(np.clip(slip, -0.8, 0.8), axis=0) * dt
    pos = gt.positions_xyz.copy()
    pos[:, :2] += slip
    write_tum(tmp_path / "slipped.tum", Trajectory(gt.stamps_ns, pos, gt.quats_wxyz))
    rec = _write(tmp_path / "rec", imu, gt)
    assert main(["calibrate", "drag", str(rec), "-o", str(tmp_path / "good.yaml")]) == 0
    assert "warning" not in capsys.readouterr().out
    assert main(["calibrate", "drag", str(rec), "-t", str(tmp_path / "slipped.tum"), "-o", str(tmp_path / "v.yaml")]) == 0
    assert "warning: the fit explains only" in capsys.readouterr().out.replace("\n", " ")
