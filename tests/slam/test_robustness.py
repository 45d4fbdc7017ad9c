"""Degraded inputs: the run goes on, the log says what it saw, low-quality stretches are marked."""

from dataclasses import replace

import numpy as np
import pytest

from tofslam.io.bag import ImuSamples
from tofslam.slam import run_slam
from tofslam.slam.synthetic import synthetic_loop_flight



@pytest.fixture(scope="module")
def degraded():
    fl = synthetic_loop_flight(24.0)
    tof, imu = fl.tof, fl.imu
    rng = np.random.default_rng(7)
    t0 = int(tof.stamps_ns[0])
    # Sensor 3 stops reporting 8 s in.
    keep = ~((tof.sensor == 3) & (tof.stamps_ns > t0 + 8_000_000_000))
    # 10 % of the readings get an invalid status.
    status = tof.status.copy()
    status[rng.random(len(status)) < 0.10] = 4
    # Read-out timestamps jitter by up to +-8 ms (whole messages, as a host clock would).
    hs_unique, inv = np.unique(tof.header_stamps_ns, return_inverse=True)
    jit = rng.integers(-8_000_000, 8_000_001, size=len(hs_unique))[inv]
    tof2 = replace(tof, status=status, header_stamps_ns=tof.header_stamps_ns + jit, stamps_ns=tof.stamps_ns + jit)
    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(tof2.stamps_ns[idx], kind="stable")]
    tof2 = replace(tof2, **{f: getattr(tof2, f)[idx] for f in
                            ("stamps_ns", "header_stamps_ns", "points_base", "ranges_m", "sensor", "zone", "status")})
    # A burst of 0.4 s of IMU samples is missing 12 s in.
    ti = imu.stamps_ns
    gap = (ti > t0 + 12_000_000_000) & (ti < t0 + 12_400_000_000)
    imu2 = ImuSamples(ti[~gap], imu.angular_velocity_xyz[~gap], imu.linear_acceleration_xyz[~gap])
    bad = replace(fl, tof=tof2, imu=imu2)
    return fl, bad, run_slam(bad), t0


def test_log_reports_what_went_wrong(degraded):
    _, _, result, _ = degraded
    log = "\n".join(result.report.lines)
    assert "sensor 3 stopped reporting at 8." in log
    assert "IMU gap of 0.40" in log
    share = result.report.values["invalid_share"]
    clean_share = float(np.mean(degraded[0].tof.status != 0))
    assert share > clean_share + 0.05 and "with non-zero status" in log
    assert result.report.values["tof_period_jitter_ms"] > 2.0


def test_imu_gap_marks_low_quality_nodes(degraded):
    _, _, result, t0 = degraded
    flagged = [n for n in result.output.nodes if "imu_gap" in n.flags]
    assert flagged
    for n in flagged:
        assert t0 + 12_000_000_000 <= n.stamp_ns <= t0 + 13_500_000_000


def test_tracking_survives_the_degradations(degraded, rms_error_m):
    clean, _, result, _ = degraded
    assert rms_error_m(result, clean) < 0.3
