"""Horizontal motion filter: closed-form propagation, update and innovation test."""

import numpy as np
import pytest

from tofslam.slam.motion import HorizontalKalman


def test_propagation_integrates_velocity_and_imu_velocity_change():
    kf = HorizontalKalman(0.5, 0.0, 0.3, 0.0)
    kf.x[2:4] = [1.0, -0.5]
    kf.propagate(0.2, np.array([0.1, 0.2]))  # dv over the step, applied as constant acceleration
    np.testing.assert_allclose(kf.position, [1.0 * 0.2 + 0.5 * 0.1 * 0.2, -0.5 * 0.2 + 0.5 * 0.2 * 0.2])
    np.testing.assert_allclose(kf.velocity, [1.1, -0.3])
    # Velocity variance grows by q_a dt: 0.3^2 + 0.25 * 0.2.
    assert kf.P[2, 2] == pytest.approx(0.09 + 0.25 * 0.2)


def test_update_weights_measurement_by_covariances():
    kf = HorizontalKalman(0.5, 0.0, 0.3, 0.0)
    kf.P[:2, :2] = np.eye(2) * 0.04
    kf.update_position(np.array([0.2, 0.0]), np.eye(2) * 0.04)
    assert kf.position[0] == pytest.approx(0.1)  # equal variances: halfway
    assert kf.P[0, 0] == pytest.approx(0.02)


def test_innovation_distance_is_chi2_of_the_residual():
    kf = HorizontalKalman(0.5, 0.0, 0.3, 0.0)
    kf.P[:2, :2] = np.diag([0.01, 0.04])
    d2 = kf.innovation_distance(np.array([0.3, 0.4]), np.diag([0.03, 0.06]))
    assert d2 == pytest.approx(0.3**2 / 0.04 + 0.4**2 / 0.1)
