"""evo-based ATE/RPE against independent closed-form computations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tofslam.evaluate.standard import standard_metrics
from tofslam.geometry import Trajectory, quat_wxyz_from_rotation


def umeyama_se3(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form least-squares rigid transform dst ~ R src + t (Umeyama 1991, no scale), by SVD."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    cov = (dst - mu_d).T @ (src - mu_s) / len(src)
    u, _, vt = np.linalg.svd(cov)
    s = np.eye(src.shape[1])
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[-1, -1] = -1.0
    r = u @ s @ vt
    return r, mu_d - r @ mu_s


def _noisy_estimate(gt: Trajectory, seed: int, sigma_m: float, planar: bool = False) -> Trajectory:
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, sigma_m, (len(gt), 3))
    if planar:
        noise[:, 2] = 0.0
    rot = Rotation.from_euler("z", 0.9) if planar else Rotation.from_rotvec([0.3, -0.2, 0.9])
    pos = rot.apply(gt.positions_xyz + noise) + [4.0, -2.0, 0.0 if planar else 1.5]
    return Trajectory(gt.stamps_ns, pos, quat_wxyz_from_rotation(rot * gt.rotations))


def test_ate_matches_independent_umeyama_3d(synth) -> None:
    gt = synth.lissajous()
    est = _noisy_estimate(gt, seed=3, sigma_m=0.05)
    before = est.positions_xyz.copy()
    sm = standard_metrics(est, gt, "3d")
    r, t = umeyama_se3(est.positions_xyz, gt.positions_xyz)
    err = np.linalg.norm((est.positions_xyz @ r.T + t) - gt.positions_xyz, axis=1)
    assert sm.ate_se3_m.rmse == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-9)
    assert sm.ate_se3_m.max == pytest.approx(err.max(), rel=1e-9)
    assert sm.ate_se3_m.median == pytest.approx(np.median(err), rel=1e-9)
    assert sm.ate_se3_m.mean == pytest.approx(err.mean(), rel=1e-9)
    assert sm.ate_se3_m.n == len(gt)
    # evo's align works in place: our inputs must be untouched
    np.testing.assert_array_equal(est.positions_xyz, before)


def test_ate_2d_ignores_height_and_matches_planar_umeyama(synth) -> None:
    gt = synth.lissajous(z_amp_m=0.5)
    est = _noisy_estimate(gt, seed=5, sigma_m=0.03, planar=True)
    est = Trajectory(est.stamps_ns, est.positions_xyz * [1, 1, 0], est.quats_wxyz)  # a 2D SLAM reports z = 0
    sm = standard_metrics(est, gt, "2d")
    r, t = umeyama_se3(est.positions_xyz[:, :2], gt.positions_xyz[:, :2])
    err = np.linalg.norm(est.positions_xyz[:, :2] @ r.T + t - gt.positions_xyz[:, :2], axis=1)
    assert sm.ate_se3_m.rmse == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-7)
    assert sm.se3_alignment_yaw_deg == pytest.approx(-np.degrees(0.9), abs=0.5)


def test_origin_alignment_by_hand(synth) -> None:
    gt = synth.lissajous()
    est = _noisy_estimate(gt, seed=8, sigma_m=0.04)
    sm = standard_metrics(est, gt, "3d")
    t_align = gt.matrices()[0] @ np.linalg.inv(est.matrices()[0])
    p = est.positions_xyz @ t_align[:3, :3].T + t_align[:3, 3]
    err = np.linalg.norm(p - gt.positions_xyz, axis=1)
    assert sm.ate_origin_m.rmse == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-9)
    assert sm.ate_origin_m.min == pytest.approx(0.0, abs=1e-9)


def test_rpe_of_a_scale_drift_is_closed_form(synth) -> None:
    """Straight line at 0.5 m/s; the estimate travels 4% too far: every 1 s the relative error is
    0.02 m, over every 1 m of true path 0.04 m; the rotation error is zero."""
    t = np.arange(0.0, 20.0 + 1e-9, 0.02)
    stamps = synth.T0_NS + np.round(t * 1e9).astype(np.int64)
    q = quat_wxyz_from_rotation(synth.yaw_rotation(np.zeros(len(t))))
    gt = Trajectory(stamps, np.column_stack([0.5 * t, 0 * t, 0 * t]), q)
    est = Trajectory(stamps, np.column_stack([0.52 * t, 0 * t, 0 * t]), q)
    sm = standard_metrics(est, gt, "3d")
    assert sm.rpe_per_s_translation_m.rmse == pytest.approx(0.02, rel=1e-6)
    assert sm.rpe_per_s_translation_m.n == 20  # 21 grid stamps over 0..20 s
    # pairs are 1 m of reference path apart, up to one 1 cm step
    assert sm.rpe_per_m_translation_m.rmse == pytest.approx(0.04, abs=0.04 * 0.011)
    assert sm.rpe_per_m_rotation_deg.max < 1e-6


def test_rpe_undefined_on_a_short_flight(synth) -> None:
    gt = synth.lissajous(duration_s=0.5, rate_hz=20.0)
    est = synth.in_other_frame(gt, 0.2, [0, 0, 0])
    sm = standard_metrics(est, gt, "3d")
    assert sm.rpe_per_s_translation_m is None
    assert sm.ate_se3_m.rmse < 1e-9


def test_collinear_path_has_no_se3_ate(synth) -> None:
    t = np.arange(0.0, 5.0, 0.1)
    stamps = synth.T0_NS + np.round(t * 1e9).astype(np.int64)
    q = quat_wxyz_from_rotation(synth.yaw_rotation(np.zeros(len(t))))
    gt = Trajectory(stamps, np.column_stack([t, 0 * t, 0 * t]), q)
    sm = standard_metrics(gt, gt, "3d")
    assert sm.ate_se3_m is None and sm.se3_alignment_yaw_deg is None
    assert sm.ate_origin_m.rmse == pytest.approx(0.0, abs=1e-12)
