"""The thesis's metric (section 3.6): offset compensation eq. 3.11-3.12 and per-axis RMS eq. 3.13."""

import numpy as np
import pytest

from tofslam.evaluate.thesis import OffsetCompensation, thesis_metric
from tofslam.geometry import Trajectory, quat_wxyz_from_rotation


def test_constant_offset_and_yaw_compensate_to_zero(synth) -> None:
    gt = synth.lissajous()
    est = synth.in_other_frame(gt, yaw_rad=np.radians(37.0), start_xyz=[-4.0, 7.5, 0.3])
    ev = thesis_metric(est, gt, "3d")
    m = ev.metric
    assert m.rms_error_x_m < 1e-9 and m.rms_error_y_m < 1e-9 and m.rms_error_z_m < 1e-9
    assert m.cumulated_rms_error_m < 3e-9
    assert m.yaw_offset_deg == pytest.approx(37.0, abs=1e-9)
    np.testing.assert_allclose(m.position_offset_xyz_m, np.array([-4.0, 7.5, 0.3]) - gt.positions_xyz[0], atol=1e-12)
    np.testing.assert_allclose(ev.yaw_error_rad, 0.0, atol=1e-9)
    # the uncompensated estimate is far off: the test would fail without compensation
    assert np.sqrt(np.mean(np.sum((est.positions_xyz - gt.positions_xyz) ** 2, axis=1))) > 3.0


def test_pure_rotation_offset_compensated(synth) -> None:
    """Same start point, heading off by -120 degrees: a pure rotation about the first pose."""
    gt = synth.lissajous()
    est = synth.in_other_frame(gt, yaw_rad=np.radians(-120.0), start_xyz=gt.positions_xyz[0])
    ev = thesis_metric(est, gt, "2d")
    np.testing.assert_allclose(ev.metric.position_offset_xyz_m, 0.0, atol=1e-12)
    assert ev.metric.yaw_offset_deg == pytest.approx(-120.0, abs=1e-9)
    assert ev.metric.cumulated_rms_error_m < 2e-9
    np.testing.assert_allclose(ev.estimate_compensated.positions_xyz, gt.positions_xyz, atol=1e-9)


def test_eq_3_11_3_12_by_hand(synth) -> None:
    """Estimate yaw 30 deg, truth yaw 0, both at the origin: a point at (1, 0) in the estimate
    maps to x' = x cos(theta) + y sin(theta), y' = -x sin(theta) + y cos(theta)."""
    theta = np.radians(30.0)
    stamps = np.array([0, 1_000_000_000], dtype=np.int64)
    est = Trajectory(stamps, [[0, 0, 0], [1.0, 0.0, 0]], quat_wxyz_from_rotation(synth.yaw_rotation([theta, theta])))
    comp = OffsetCompensation.from_first_poses(est, Trajectory(stamps, np.zeros((2, 3)), [[1, 0, 0, 0]] * 2))
    out = comp.apply(est).positions_xyz[1]
    np.testing.assert_allclose(out, [np.cos(theta), -np.sin(theta), 0.0], atol=1e-12)
    # and the inverse brings ground truth into the estimate's frame
    np.testing.assert_allclose(comp.ground_truth_to_estimate_frame(out[None]), [[1.0, 0.0, 0.0]], atol=1e-12)


def _pattern(n: int, amplitude: float, phase: int) -> np.ndarray:
    """+-amplitude alternating, zero at the first pose (the compensation's anchor)."""
    e = amplitude * np.where((np.arange(n) + phase) % 2 == 0, 1.0, -1.0)
    e[0] = 0.0
    return e


@pytest.mark.parametrize("dim", ["2d", "3d"])
def test_known_per_axis_error_gives_closed_form_rms(synth, dim: str) -> None:
    gt = synth.lissajous()
    n = len(gt)
    ax, ay, az = 0.04, 0.07, 0.025
    err = np.column_stack([_pattern(n, ax, 0), _pattern(n, ay, 1), _pattern(n, az, 0)])
    est = synth.in_other_frame(gt, yaw_rad=np.radians(-75.0), start_xyz=[10.0, -3.0, 0.0], positions_offset=err)
    m = thesis_metric(est, gt, dim).metric
    scale = np.sqrt((n - 1) / n)  # the first pose has zero error
    assert m.rms_error_x_m == pytest.approx(ax * scale, rel=1e-9)
    assert m.rms_error_y_m == pytest.approx(ay * scale, rel=1e-9)
    if dim == "3d":
        assert m.rms_error_z_m == pytest.approx(az * scale, rel=1e-9)
        assert m.cumulated_rms_error_m == pytest.approx((ax + ay + az) * scale, rel=1e-9)
    else:
        assert m.rms_error_z_m is None
        assert m.cumulated_rms_error_m == pytest.approx((ax + ay) * scale, rel=1e-9)  # a sum, not a norm


def test_seeded_noise_matches_sample_rms(synth) -> None:
    gt = synth.lissajous()
    rng = np.random.default_rng(11)
    sigma = np.array([0.05, 0.02, 0.08])
    err = rng.normal(0.0, 1.0, (len(gt), 3)) * sigma
    err[0] = 0.0
    est = synth.in_other_frame(gt, yaw_rad=1.1, start_xyz=[0.0, 0.0, 0.0], positions_offset=err)
    m = thesis_metric(est, gt, "3d").metric
    np.testing.assert_allclose([m.rms_error_x_m, m.rms_error_y_m, m.rms_error_z_m], np.sqrt(np.mean(err**2, axis=0)), rtol=1e-9)
    # and the sample RMS is near the configured sigma (1500 samples)
    np.testing.assert_allclose([m.rms_error_x_m, m.rms_error_y_m, m.rms_error_z_m], sigma, rtol=0.06)


def test_stamps_must_match(synth) -> None:
    gt = synth.lissajous(duration_s=2.0)
    shifted = Trajectory(gt.stamps_ns + 1, gt.positions_xyz, gt.quats_wxyz)
    with pytest.raises(ValueError, match="same stamps"):
        thesis_metric(shifted, gt, "2d")
    assert gt.stamps_ns[0] == synth.T0_NS
