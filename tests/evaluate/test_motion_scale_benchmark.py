"""benchmarks/motion_scale.py: the whole-trajectory fit recovers a planted scale and turn."""

import numpy as np
import pytest


def test_map_fit_recovers_a_planted_axis_scale_turn_and_shift(bench_script):
    map_fit = bench_script("motion_scale").map_fit
    t = np.linspace(0.0, 2 * np.pi, 400)
    gt = np.column_stack([6.0 * np.cos(t) + 1.0, 3.0 * np.sin(2 * t) - 2.0])
    p = gt - gt[0]
    th = np.radians(0.4)
    # est = R(th) diag(0.995, 0.98) p + shift + gt[0], then the fit's small-turn model recovers it.
    q = p * np.array([0.995, 0.98])
    q = q @ np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    est = q + gt[0] + np.array([0.03, -0.02])
    sx, sy, turn, before, after = map_fit(est, gt)
    assert sx == pytest.approx(0.995, abs=2e-4) and sy == pytest.approx(0.98, abs=2e-4)
    assert turn == pytest.approx(0.4, abs=0.01)
    assert before > 0.05 and after < 0.002
    # A trajectory on the truth fits to nothing.
    assert map_fit(gt, gt)[3:] == pytest.approx((0.0, 0.0), abs=1e-12)


def test_axis_window_scales_recover_a_planted_scale_per_axis(bench_script):
    scales = bench_script("motion_scale").axis_window_scales
    t = np.linspace(0.0, 4 * np.pi, 800)
    stamps = (t * 5e9).astype(np.int64)  # 20 s per turn of the figure
    gt = np.column_stack([5.0 * np.cos(t), 2.0 * np.sin(3 * t)])
    est = (gt - gt[0]) * np.array([0.97, 1.015]) + gt[0] + 0.1  # a shift changes no displacement
    sx, sy = scales(est, gt, stamps, window_s=3.0)
    assert sx == pytest.approx(0.97, abs=1e-9) and sy == pytest.approx(1.015, abs=1e-9)
    # No window moves 0.5 m along y: that axis has no scale.
    flat = np.column_stack([gt[:, 0], 0.01 * np.sin(t)])
    assert np.isnan(scales(flat, flat, stamps, window_s=3.0)[1])
