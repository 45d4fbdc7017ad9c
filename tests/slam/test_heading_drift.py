"""The heading the pose graph had to correct: its trend, and the warning when the navigator's
z-gyro bias must have been off by more than its own sigma says."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tofslam.slam.app import _report_heading
from tofslam.slam.diagnostics import InputReport, heading_drift
from tofslam.slam.ins import STATE_COLUMNS


def test_a_planted_ramp_is_recovered_across_the_wrap():
    # Local yaw integrates a gyro whose bias the navigator missed by b: it turns at +b against the
    # truth, so the optimized (true) heading minus the local one falls at -b. The local yaw
    # crosses +-pi on the way; the correction must not jump by 2 pi there.
    b = 0.0013
    t_ns = np.arange(0, 120_000_000_000, 250_000_000, dtype=np.int64)
    t = t_ns * 1e-9
    truth = 3.0 + 0.05 * t
    local = (truth + b * t + math.pi) % (2 * math.pi) - math.pi
    optimized = truth + 0.4  # the graph's frame may sit at any constant offset
    d = heading_drift(t_ns, local, optimized)
    assert d.rate_rad_s == pytest.approx(-b, rel=1e-9)
    assert d.net_rad == pytest.approx(-b * t[-1], rel=1e-9)
    assert d.span_s == pytest.approx(t[-1])


def test_the_trend_is_the_least_squares_slope():
    # A step (one loop closure) halfway: the least-squares slope of a step of h at a on [0, T] is
    # 6 h a (T - a) / T^3 (cov(t, step) / var(t)), -0.003 rad/s here; sampled, exactly numpy's fit.
    t_ns = np.arange(0, 10_000_000_000, 10_000_000, dtype=np.int64)
    t = t_ns * 1e-9
    corr = np.where(t > 5.0, -0.02, 0.0)
    d = heading_drift(t_ns, np.zeros_like(t), corr)
    assert d.rate_rad_s == pytest.approx(-0.003, rel=0.01)
    assert d.rate_rad_s == pytest.approx(np.polyfit(t, corr, 1)[0], rel=1e-9)
    assert d.net_rad == pytest.approx(-0.02)


def test_too_few_nodes_give_no_trend():
    assert heading_drift(np.array([0, 1], np.int64), np.zeros(2), np.zeros(2)) is None
    assert heading_drift(np.zeros(3, np.int64), np.zeros(3), np.zeros(3)) is None


def _output(rate_rad_s: float, sd_bias_z: float, bias_z=lambda i: 0.0):
    stamps = np.arange(0, 60_000_000_000, 200_000_000, dtype=np.int64)
    nodes = []
    for i, s in enumerate(stamps):
        nav = np.zeros(len(STATE_COLUMNS))
        nav[STATE_COLUMNS.index("sd_gyro_bias_z_rad_s")] = sd_bias_z
        nav[STATE_COLUMNS.index("gyro_bias_z_rad_s")] = bias_z(i)
        nodes.append(SimpleNamespace(stamp_ns=int(s), pose_local=np.array([0.0, 0.0, 0.1]), navigator=nav))
    poses = np.column_stack([np.zeros((len(stamps), 2)), 0.1 + rate_rad_s * stamps * 1e-9])
    return SimpleNamespace(nodes=nodes, poses_xy_yaw=poses)


def test_a_drift_beyond_three_sigma_of_the_bias_is_a_warning():
    report = InputReport()
    _report_heading(_output(-0.0010, 1e-4), report)  # 10 sigma
    assert report.values["heading_drift_deg_s"] == pytest.approx(math.degrees(-0.0010))
    assert report.values["heading_correction_deg"] == pytest.approx(math.degrees(-0.0010 * 59.8))
    assert any("heading: the pose graph turned the local trajectory by -3.4 deg" in line for line in report.lines)
    assert len(report.warnings) == 1 and "10 sigma" in report.warnings[0]


def test_a_drift_within_the_bias_sigma_is_only_logged():
    report = InputReport()
    _report_heading(_output(0.0002, 1e-4), report)  # 2 sigma
    assert report.warnings == []
    assert any("2.0 times its stated sigma" in line for line in report.lines)


def test_the_flight_bias_is_the_mean_estimate_plus_the_missed_rate():
    # The graph turned the local heading back at -1e-3 rad/s: the navigator missed +1e-3 on average.
    # Its estimate ramps from 0 to 4e-4 (mean 2e-4), so the flight's bias is 1.2e-3 rad/s.
    report = InputReport()
    _report_heading(_output(-0.0010, 1e-4, bias_z=lambda i: 4e-4 * i / 299), report)
    assert report.values["z_gyro_bias_rad_s"] == pytest.approx(1.2e-3, rel=1e-9)
    assert any(line.startswith("z-gyro bias over the flight: +1.20e-03 rad/s (the navigator's mean estimate +2.00e-04")
               for line in report.lines)
