"""The error-state inertial navigator: closed-form propagation and what the updates recover."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tofslam.slam.ins import InertialNavigator, InsNoise

G = 9.80665
NOISE = InsNoise(gyro_noise=1e-4, gyro_bias_walk=2e-5, accel_noise=2e-3, accel_bias_walk=4e-4,
                 initial_velocity_sigma=0.3, initial_tilt_sigma=math.radians(1.0), initial_gyro_bias_sigma=0.005,
                 initial_accel_bias_sigma=0.2, gap_accel_sigma=2.0, gap_rate_sigma=0.5, vertical_velocity_sigma=0.5)
T0 = 1_000_000_000


def _stream(duration_s, rate_hz=200.0):
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    gyro = np.zeros((len(t), 3))
    acc = np.zeros((len(t), 3))
    acc[:, 2] = G
    return t, gyro, acc


def _ns(t_s):
    return (T0 + np.round(np.asarray(t_s) * 1e9)).astype(np.int64)


def test_constant_acceleration_and_turn_rate_integrate_in_closed_form():
    t, gyro, acc = _stream(3.0)
    on = t >= 0.5  # level at rest first (the initial attitude comes from the first samples)
    acc[on, 0] = 0.8
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    nav.advance_to(T0 + 2_500_000_000)
    # x = a (t - 0.5)^2 / 2 at t = 2.5 s; the linear ramp between the two samples around 0.5 s
    # adds a / 2 * h * (2.0) with h = 5 ms of half-ramp: tolerance 5 mm.
    assert nav.position[0] == pytest.approx(0.5 * 0.8 * 2.0**2, abs=5e-3)
    assert nav.velocity[0] == pytest.approx(0.8 * 2.0, abs=5e-3)
    assert abs(nav.position[1]) < 1e-9 and abs(nav.position[2]) < 1e-6
    t, gyro, acc = _stream(3.0)
    gyro[:, 2] = 0.4
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    nav.advance_to(T0 + 2_000_000_000)
    assert nav.yaw == pytest.approx(0.8, abs=1e-9)
    assert np.allclose(nav.position, 0.0, atol=1e-9)


def test_position_updates_hold_an_accelerometer_bias_that_would_drift_metres():
    t, gyro, acc = _stream(20.0)
    acc[:, 0] += 0.05  # a bias appearing after the level start would drift 0.5 * 0.05 * 20^2 = 10 m
    acc[:100, 0] -= 0.05
    free = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    free.advance_to(T0 + 19_800_000_000)
    assert free.position[0] > 5.0
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    rng = np.random.default_rng(3)
    errs = []
    for k in range(1, 100):
        stamp = T0 + k * 200_000_000
        nav.update_pose(stamp, rng.normal(0.0, [0.03, 0.03, 0.01]), np.diag([0.03**2, 0.03**2, 0.01**2]))
        errs.append(np.hypot(*nav.position[:2]))
    assert max(errs[50:]) < 0.05
    # Bias and tilt cannot be told apart while the body does not turn; what the filter must get
    # right is their sum: the world acceleration it infers from the biased reading is ~0.
    a_world = nav.rotation @ (acc[-1] - nav.accel_bias) - np.array([0.0, 0.0, G])
    assert abs(a_world[0]) < 0.01
    assert abs(nav.velocity[0]) < 0.02


def test_yaw_updates_recover_a_gyro_bias():
    t, gyro, acc = _stream(40.0)
    gyro[:, 2] = 0.002  # rad/s bias, the true yaw stays 0
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    for k in range(1, 200):
        nav.update_pose(T0 + k * 200_000_000, np.zeros(3), np.diag([0.03**2, 0.03**2, math.radians(0.5) ** 2]))
    assert nav.gyro_bias[2] == pytest.approx(0.002, rel=0.1)
    assert abs(nav.yaw) < math.radians(0.2)


def _yaw_fixes(noise, gyro_bias_z, offset_deg, until_s, duration_s, rate_hz):
    """Navigator at rest given yaw fixes at ``rate_hz`` that read ``offset_deg`` until ``until_s``, 0 after;
    returns (gyro bias z, yaw, the matched yaw's slow error) at ``until_s`` and at the end."""
    t, gyro, acc = _stream(duration_s + 1.0)
    gyro[:, 2] = gyro_bias_z
    nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
    at = []
    n = int(duration_s * rate_hz)
    for k in range(1, n + 1):
        ts = k / rate_hz
        z = np.array([0.0, 0.0, math.radians(offset_deg) if ts < until_s else 0.0])
        nav.update_pose(T0 + round(ts * 1e9), z, np.diag([0.03**2, 0.03**2, math.radians(0.5) ** 2]))
        if k in (round(until_s * rate_hz), n):
            at.append((nav.gyro_bias[2], nav.yaw, float(nav.x[16])))
    return at


def test_a_persistent_yaw_offset_of_young_maps_is_not_learnt_as_a_gyro_bias():
    # The gyro is exact and the drone at rest, but for 5 s the matches read the yaw 0.2 deg off
    # (30 a second, each stated at 0.5 deg): the same scan against the same young map.
    noise = replace(NOISE, initial_gyro_bias_sigma=0.001)
    (b_white, yaw_white, _), _ = _yaw_fixes(noise, 0.0, 0.2, 5.0, 30.0, 30.0)
    # Taken as white, the offset is a bias of -1 mrad/s that turns the heading past the offset itself.
    assert b_white < -0.7e-3 and math.degrees(yaw_white) > 0.2
    on = replace(noise, map_yaw_sigma=math.radians(0.3), map_yaw_time_s=10.0)
    (b, yaw, err), (b_end, yaw_end, _) = _yaw_fixes(on, 0.0, 0.2, 5.0, 30.0, 30.0)
    # Held as the matched yaw's slow error instead: most of the offset is in it, the heading keeps the gyro's.
    assert abs(b) < 0.25e-3 and abs(math.degrees(yaw)) < 0.06 and math.degrees(err) > 0.1
    assert abs(b_end) < 0.05e-3 and abs(math.degrees(yaw_end)) < 0.05


def test_with_the_matched_yaws_slow_error_held_a_real_gyro_bias_is_still_recovered():
    on = replace(NOISE, initial_gyro_bias_sigma=0.001, map_yaw_sigma=math.radians(0.3), map_yaw_time_s=10.0)
    _, (b, yaw, err) = _yaw_fixes(on, 0.002, 0.0, 1.0, 40.0, 5.0)
    assert b == pytest.approx(0.002, rel=0.03)
    assert abs(math.degrees(yaw + err)) < 0.05  # the yaw the matches are expected to give meets the fixes


def test_the_matched_yaws_slow_error_decays_in_closed_form_between_fixes():
    # First-order Gauss-Markov over one correlation time: the mean falls by e, the variance rises
    # from 0 toward sigma^2 as 1 - e^-2 (the IMU samples split the step; the result is exact).
    sigma, tau = math.radians(0.1), 3.0
    t, gyro, acc = _stream(5.0)
    nav = InertialNavigator(_ns(t), gyro, acc, replace(NOISE, map_yaw_sigma=sigma, map_yaw_time_s=tau), max_gap_s=0.1)
    nav.x[16] = 0.002
    nav.P[15, :] = nav.P[:, 15] = 0.0
    nav.advance_to(T0 + round(tau * 1e9))
    assert nav.x[16] == pytest.approx(0.002 * math.exp(-1.0), rel=1e-9)
    assert nav.P[15, 15] == pytest.approx(sigma**2 * (1.0 - math.exp(-2.0)), rel=1e-9)
    assert nav.map_yaw == pytest.approx(nav.yaw + nav.x[16])


def test_an_update_before_the_propagated_time_rolls_back():
    t, gyro, acc = _stream(3.0)
    acc[200:, 1] = 0.5
    a = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    b = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    z, R = np.array([0.02, -0.01, 0.003]), np.diag([1e-4, 1e-4, 1e-5])
    a.update_pose(T0 + 1_500_000_000, z, R)
    b.advance_to(T0 + 2_000_000_000)  # e.g. a dense cloud levelled before the previous scan is matched
    b.update_pose(T0 + 1_500_000_000, z, R)
    assert np.allclose(a.x, b.x) and np.allclose(a.P, b.P)
    a.advance_to(T0 + 2_500_000_000)
    b.advance_to(T0 + 2_500_000_000)
    assert np.allclose(a.x, b.x)
    with pytest.raises(ValueError):
        b.update_pose(T0 + 1_000_000_000, z, R)


def test_imu_gap_inflates_the_velocity_uncertainty():
    t, gyro, acc = _stream(3.0)
    keep = (t < 1.0) | (t > 1.5)
    nav = InertialNavigator(_ns(t[keep]), gyro[keep], acc[keep], NOISE, max_gap_s=0.1)
    ref = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    nav.advance_to(T0 + 2_000_000_000)
    ref.advance_to(T0 + 2_000_000_000)
    assert nav.gaps and nav.gap_overlaps(T0 + 1_200_000_000, T0 + 1_300_000_000)
    # 2 m/s^2 of unknown acceleration over 0.5 s: at least 1 m/s more velocity sigma (added in quadrature).
    assert nav.P[3, 3] - ref.P[3, 3] > 0.9 * (2.0 * 0.5) ** 2


def test_levelling_turns_the_samples_back_with_the_gyro():
    # A hovering drone rocks in roll, 0.5 deg at 1.5 Hz, starting level: its specific force is
    # gravity seen from the rocking body. The plain mean over the first second gives the mean roll
    # (0.5 * 2 / (3 pi) = 0.106 deg); turned back with the gyro it gives the first sample's, and a
    # 0.1 deg tilt would leak 1.7 cm/s^2 of gravity: 14 cm in 4 s.
    from tofslam.slam.ins import _level_quaternion

    t = np.arange(0.0, 5.0, 1.0 / 200.0)
    amp, w = math.radians(0.5), 2 * math.pi * 1.5
    roll = amp * np.sin(w * t)
    gyro = np.zeros((len(t), 3))
    gyro[:, 0] = amp * w * np.cos(w * t)
    acc = np.column_stack([np.zeros_like(t), G * np.sin(roll), G * np.cos(roll)])  # R_x(roll)^T (0, 0, g)

    def roll_of(q):
        w0, x0, y0, z0 = q
        return math.atan2(2 * (w0 * x0 + y0 * z0), 1 - 2 * (x0 * x0 + y0 * y0))

    n = 200
    assert abs(math.degrees(roll_of(_level_quaternion(acc[:n])))) > 0.09
    assert abs(math.degrees(roll_of(_level_quaternion(acc[:n], gyro[:n], t[:n])))) < 0.005
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1, level_window_s=1.0)
    nav.advance_to(T0 + 4_000_000_000)
    assert np.hypot(*nav.position[:2]) < 0.01


def test_a_restart_after_divergence_reopens_the_states_that_caused_it():
    # Level and at rest, but the filter holds a wrong 0.3 m/s^2 x accelerometer bias, and tilt
    # and gyro bias, with tiny sigmas (as after a run of bad matches): the velocity it implies
    # keeps running away between position fixes at the origin. The old restart zeroed only the
    # velocity; the restart also reopens tilt and biases, so the fixes re-learn the bias fast.
    t, gyro, acc = _stream(20.0)
    stamps = _ns(t)

    def predicted_errors(restart: bool) -> np.ndarray:
        rng = np.random.default_rng(1)
        nav = InertialNavigator(stamps, gyro, acc, NOISE, max_gap_s=0.1)
        nav.x[13] = 0.3
        nav.P[12, 12] = 1e-10
        nav.P[6:8, 6:8] = np.eye(2) * 1e-12
        nav.P[9:11, 9:11] = np.eye(2) * 1e-14
        errs = []
        for k in range(1, 100):
            stamp = T0 + k * 200_000_000
            if k == 20 and restart:
                nav.restart_after_divergence(stamp, 0.3)
                assert np.all(nav.velocity == 0.0)
                assert nav.P[12, 12] == pytest.approx(NOISE.initial_accel_bias_sigma**2)
                assert nav.P[6, 6] == pytest.approx(NOISE.initial_tilt_sigma**2)
                assert nav.P[9, 9] == pytest.approx(NOISE.initial_gyro_bias_sigma**2)
                assert np.all(nav.P[12, :12] == 0.0) and np.all(nav.P[3, 4:] == 0.0)
                assert nav.P[0, 0] > 0.0 and nav.P[8, 8] > 0.0  # position and heading keep theirs
            elif k == 20:  # the velocity-only restart
                nav.x[7:10] = 0.0
                nav.P[3:6, :] = 0.0
                nav.P[:, 3:6] = 0.0
                nav.P[3:6, 3:6] = np.eye(3) * 0.3**2
            nav.advance_to(stamp)
            errs.append(abs(nav.position[0]))  # the prediction before the fix: what the matcher starts from
            nav.update_pose(stamp, rng.normal(0.0, [0.03, 0.03, 0.01]), np.diag([0.03**2, 0.03**2, 0.01**2]))
        return np.array(errs[24:])

    old, new = predicted_errors(False), predicted_errors(True)
    assert old.max() > 0.45 and np.sqrt(np.mean(old**2)) > 0.25
    assert new.max() < 0.3 and np.sqrt(np.mean(new**2)) < 0.15


def test_the_state_summary_reports_roll_and_pitch_of_a_tilted_start():
    # At rest, tilted by roll 3 deg and pitch -2 deg: the specific force is R^T (0, 0, g); the
    # levelled attitude must come back as those two angles, each in its own column.
    from scipy.spatial.transform import Rotation

    from tofslam.slam.ins import STATE_COLUMNS

    t, gyro, acc = _stream(2.0)
    R = Rotation.from_euler("ZYX", [0.0, math.radians(-2.0), math.radians(3.0)]).as_matrix()
    acc[:] = R.T @ np.array([0.0, 0.0, G])
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    s = dict(zip(STATE_COLUMNS, nav.state_summary()))
    assert s["roll_deg"] == pytest.approx(3.0, abs=1e-6)
    assert s["pitch_deg"] == pytest.approx(-2.0, abs=1e-6)
    assert s["sd_tilt_x_deg"] == pytest.approx(1.0) and s["sd_vx_mps"] == pytest.approx(0.3)
    # With the levelling's tie, the levelling's own 1 deg and the tilt it makes of the 0.2 m/s^2 bias.
    nav = InertialNavigator(_ns(t), gyro, acc, replace(NOISE, level_ties_accel_bias=True), max_gap_s=0.1)
    s = dict(zip(STATE_COLUMNS, nav.state_summary()))
    assert s["sd_tilt_x_deg"] == pytest.approx(math.hypot(1.0, math.degrees(0.2 / G)), rel=1e-3)


def test_the_levelling_ties_the_tilt_to_the_accelerometer_bias_so_their_sum_starts_known():
    # Tilted at rest with a horizontal accelerometer bias: the levelled attitude absorbs the bias,
    # so the predicted horizontal acceleration error g (dtheta_y, -dtheta_x) - (R db)_xy starts with
    # the levelling's own variance (g sigma_tilt)^2, not that plus the bias's 0.2^2.
    from scipy.spatial.transform import Rotation

    t, gyro, acc = _stream(2.0)
    R = Rotation.from_euler("ZYX", [0.0, math.radians(-2.0), math.radians(3.0)]).as_matrix()
    acc[:] = R.T @ np.array([0.0, 0.0, G]) + np.array([0.05, -0.03, 0.0])
    untied = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    nav = InertialNavigator(_ns(t), gyro, acc, replace(NOISE, level_ties_accel_bias=True), max_gap_s=0.1)
    Rn = nav.rotation
    H = np.zeros((2, nav.n_err))
    H[0, 7], H[1, 6] = G, -G
    H[:, 12:15] = -Rn[:2]
    cov = H @ nav.P @ H.T
    assert cov == pytest.approx(np.eye(2) * (G * NOISE.initial_tilt_sigma) ** 2, abs=1e-9)
    # Untied (the default), the two add up.
    assert np.diag(H @ untied.P @ H.T) == pytest.approx([(G * NOISE.initial_tilt_sigma) ** 2 + 0.2**2] * 2, rel=1e-6)
    # The bias alone keeps its prior, and the covariance stays symmetric positive definite.
    assert np.diag(nav.P)[12:15] == pytest.approx([0.2**2] * 3)
    assert np.allclose(nav.P, nav.P.T) and np.linalg.eigvalsh(nav.P).min() > 0
    # Left alone at rest for 2 s, the stated position sigma follows: 1/2 g sigma_tilt t^2 and the
    # initial velocity's 0.3 t, not the bias's 1/2 0.2 t^2 on top as untied.
    nav.advance_to(T0 + 1_990_000_000)
    t_s = 1.99
    expect = math.hypot(0.3 * t_s, 0.5 * G * NOISE.initial_tilt_sigma * t_s**2)
    assert math.sqrt(nav.P[0, 0]) == pytest.approx(expect, rel=0.02)
    untied.advance_to(T0 + 1_990_000_000)
    expect = math.hypot(0.3 * t_s, 0.5 * math.hypot(G * NOISE.initial_tilt_sigma, 0.2) * t_s**2)
    assert math.sqrt(untied.P[0, 0]) == pytest.approx(expect, rel=0.02)


def test_roll_pitch_of_matches_the_euler_angles_of_any_attitude():
    from scipy.spatial.transform import Rotation

    from tofslam.geometry import ypr_from_wxyz
    from tofslam.slam.ins import roll_pitch_of

    rng = np.random.default_rng(5)
    ypr = np.column_stack([rng.uniform(-math.pi, math.pi, 50), rng.uniform(-1.4, 1.4, 50), rng.uniform(-3.0, 3.0, 50)])
    for yaw, pitch, roll in ypr:
        q = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()[[3, 0, 1, 2]]
        assert roll_pitch_of(q) == pytest.approx((roll, pitch), abs=1e-9)
        assert roll_pitch_of(q) == pytest.approx(tuple(ypr_from_wxyz(q)[[2, 1]]), abs=1e-9)
    # Past the pole the rounding of 2 (wy - xz) beyond 1 is clamped, not a math domain error.
    assert roll_pitch_of(np.array([math.sqrt(0.5), 0.0, math.sqrt(0.5) + 1e-12, 0.0]))[1] == pytest.approx(math.pi / 2)


def test_the_yaw_jacobian_is_the_derivative_of_the_yaw_under_a_global_attitude_error():
    # Tilted (roll 8 deg, pitch -5 deg) and turned (yaw 130 deg): the analytic row of the pose
    # measurement must equal central differences of atan2(R10, R00) under R -> Exp(dtheta) R.
    from scipy.spatial.transform import Rotation

    t, gyro, acc = _stream(1.0)
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    rot = Rotation.from_euler("ZYX", [130.0, -5.0, 8.0], degrees=True)
    x, y, z, w = rot.as_quat()
    nav.x[0:4] = [w, x, y, z]
    H = nav._pose_jacobian()
    R0 = rot.as_matrix()
    eps = 1e-6
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        yaws = [math.atan2(Rk[1, 0], Rk[0, 0]) for Rk in (Rotation.from_rotvec(s * d).as_matrix() @ R0 for s in (1, -1))]
        assert H[2, 6 + k] == pytest.approx((yaws[0] - yaws[1]) / (2 * eps), abs=1e-6)
    assert abs(H[2, 6]) > 0.05 and abs(H[2, 7]) > 0.05  # a tilted attitude couples roll/pitch into yaw
    assert nav.yaw == pytest.approx(math.radians(130.0))


def _drag_flight(mu, v_x, bias_x, duration_s=20.0):
    """A multirotor cruising at v_x along x: pitched so the thrust cancels the rotor drag, its body
    specific force is R^T (0, 0, g), and its body x component equals -mu v_body_x (+ a bias)."""
    theta = math.atan2(mu * v_x, G)  # g sin(theta) = mu v cos(theta) with v_body_x = v cos(theta)
    t, gyro, acc = _stream(duration_s)
    acc[:] = [-G * math.sin(theta) + bias_x, 0.0, G * math.cos(theta)]
    return t, gyro, acc


def test_rotor_drag_measures_the_velocity_that_position_fixes_cannot():
    mu, v = 0.15, 1.2
    t, gyro, acc = _drag_flight(mu, v, 0.0)
    loose = np.diag([1e4, 1e4, 1e-4])  # no position information: a corridor along x, seen by nothing
    for drag, expect in ((True, v), (False, 0.0)):
        noise = replace(NOISE, initial_velocity_sigma=2.0, initial_accel_bias_sigma=0.01,
                        rotor_drag_per_s=mu if drag else None, rotor_drag_sigma=0.01)
        nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
        for k in range(1, 40):
            stamp = T0 + k * 250_000_000
            nav.update_pose(stamp, nav.predict_pose(stamp), loose)
        # With drag aiding the filter finds the cruise speed from the accelerometer alone; without
        # it the velocity stays at its initial zero (the level start took the tilt for level flight).
        assert nav.velocity[0] == pytest.approx(expect, abs=0.05)


def test_a_drag_only_update_finds_the_velocity_of_a_scan_that_could_not_be_matched():
    mu, v = 0.15, 1.2
    t, gyro, acc = _drag_flight(mu, v, 0.0)
    for drag, expect in ((mu, v), (None, 0.0)):
        noise = replace(NOISE, initial_velocity_sigma=2.0, initial_accel_bias_sigma=0.01, rotor_drag_per_s=drag,
                        rotor_drag_sigma=0.01)
        nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
        sd0 = float(np.sqrt(nav.P[3, 3]))
        for k in range(1, 40):
            stamp = T0 + k * 250_000_000
            nav.update_drag(stamp)
            nav.advance_to(stamp)
        # No pose measurement at all: with a coefficient the accelerometer gives the cruise speed
        # and the velocity sigma shrinks; without one nothing happens.
        assert nav.velocity[0] == pytest.approx(expect, abs=0.05)
        assert (float(np.sqrt(nav.P[3, 3])) < 0.2 * sd0) == (drag is not None)


def test_rotor_drag_along_a_direction_corrects_only_that_direction():
    mu, v = 0.15, 1.2
    t, gyro, acc = _drag_flight(mu, v, 0.0)
    loose = np.diag([1e4, 1e4, 1e-4])
    noise = replace(NOISE, initial_velocity_sigma=2.0, initial_accel_bias_sigma=0.01, rotor_drag_per_s=mu,
                    rotor_drag_sigma=0.01)
    for direction, expect in (((1.0, 0.0), v), ((0.0, 1.0), 0.0)):
        nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
        for k in range(1, 40):
            stamp = T0 + k * 250_000_000
            nav.update_pose(stamp, nav.predict_pose(stamp), loose, drag_direction=np.array(direction))
        # The cruise is along x: a drag measurement along y says nothing about it.
        assert nav.velocity[0] == pytest.approx(expect, abs=0.05)
        assert abs(nav.velocity[1]) < 0.05


def test_the_open_direction_is_turned_into_the_body_frame_by_the_matched_yaw():
    # The matches read the yaw 30 deg off the heading (the matched yaw's slow error, held fixed
    # here): the direction they leave open is given in their frame, where the body x axis points
    # at 30 deg. Turned by the matched yaw it is the cruise's axis and the drag finds the cruise
    # speed; turned by the navigator's heading it would be 30 deg off and give (0.9, 0.52) m/s.
    mu, v, off = 0.15, 1.2, math.radians(30.0)
    t, gyro, acc = _drag_flight(mu, v, 0.0)
    loose = np.diag([1e4, 1e4, 1e-4])
    noise = replace(NOISE, initial_velocity_sigma=2.0, initial_accel_bias_sigma=0.01, rotor_drag_per_s=mu,
                    rotor_drag_sigma=0.01, map_yaw_sigma=math.radians(1.0), map_yaw_time_s=1e9)
    nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
    nav.x[16] = off
    nav.P[15, :] = nav.P[:, 15] = 0.0
    for k in range(1, 40):
        stamp = T0 + k * 250_000_000
        z = nav.predict_pose(stamp)
        z[2] = nav.map_yaw
        nav.update_pose(stamp, z, loose, drag_direction=np.array([math.cos(off), math.sin(off)]))
    assert nav.map_yaw == pytest.approx(off, abs=1e-4) and abs(nav.yaw) < 1e-4
    assert nav.velocity[0] == pytest.approx(v, abs=0.05)
    assert abs(nav.velocity[1]) < 0.05


def test_the_drag_coefficient_comes_from_the_config_or_vehicle_yaml_beside_the_recording(tmp_path):
    from tofslam.slam.app import _rotor_drag
    from tofslam.slam.config import family_defaults
    from tofslam.slam.diagnostics import InputReport

    class Inp:
        def __init__(self, folder):
            self.folder = folder

        def beside(self, name):
            p = tmp_path / name
            return p if p.is_file() else None

    cfg = family_defaults("multizone")
    report = InputReport()
    assert _rotor_drag(Inp(tmp_path), cfg, report) is None and "rotor drag aiding off" in report.lines[-1]
    (tmp_path / "vehicle.yaml").write_text("rotor_drag_per_s: 0.2\nmass_kg: 1.5\nlinear_drag_n_s_m: [0.3, 0.3, 0.4]\n")
    assert _rotor_drag(Inp(tmp_path), cfg, report) == 0.2 and report.lines[-1] == "rotor drag 0.2 1/s (vehicle.yaml)"
    given = cfg.model_copy(update={"imu": cfg.imu.model_copy(update={"rotor_drag_per_s": 0.1})})
    assert _rotor_drag(Inp(tmp_path), given, report) == 0.1  # the config wins
    (tmp_path / "vehicle.yaml").write_text("rotor_drag_per_s: -1\nmass_kg: 1.5\nlinear_drag_n_s_m: [0.3, 0.3, 0.4]\n")
    assert _rotor_drag(Inp(tmp_path), cfg, report) is None
    assert "vehicle.yaml" in report.warnings[-1] and "rotor_drag_per_s" in report.warnings[-1]
    off = cfg.model_copy(update={"imu": cfg.imu.model_copy(update={"rotor_drag": False})})
    assert _rotor_drag(Inp(tmp_path), off, report) is None


def test_the_drag_velocity_gap_is_the_airspeed_the_drag_implies_minus_the_navigators():
    mu, v = 0.15, 1.2
    t, gyro, acc = _drag_flight(mu, v, 0.0)
    noise = replace(NOISE, initial_velocity_sigma=2.0, initial_accel_bias_sigma=0.01, rotor_drag_per_s=mu,
                    rotor_drag_sigma=0.01)
    nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
    # At rest in the navigator's eyes (velocity zero, no bias), the gap is the body specific force
    # over the drag coefficient: g sin(theta) / mu = v cos(theta) along the body x axis.
    theta = math.atan2(mu * v, G)
    gap, cov = nav.drag_velocity_gap(T0 + 250_000_000)
    assert gap == pytest.approx([G * math.sin(theta) / mu, 0.0], abs=1e-3)
    sd0 = math.sqrt(cov[0, 0])
    assert sd0 > 1.0  # 2 m/s of initial velocity uncertainty: a gap of 1.2 m/s is no contradiction yet
    for k in range(1, 40):
        stamp = T0 + k * 250_000_000
        nav.update_drag(stamp)
        nav.advance_to(stamp)
    gap, cov = nav.drag_velocity_gap(T0 + 40 * 250_000_000)
    assert np.hypot(*gap) < 0.05 and math.sqrt(cov[0, 0]) < 0.2 * sd0
    off = InertialNavigator(_ns(t), gyro, acc, replace(noise, rotor_drag_per_s=None), max_gap_s=0.1)
    assert off.drag_velocity_gap(T0 + 250_000_000) is None


def _settled_navigator():
    """A navigator at rest whose position updates have settled its covariance (10 s at 5 Hz)."""
    t, gyro, acc = _stream(12.0)
    nav = InertialNavigator(_ns(t), gyro, acc, NOISE, max_gap_s=0.1)
    for k in range(1, 50):
        nav.update_pose(T0 + k * 200_000_000, np.zeros(3), np.diag([0.01**2, 0.01**2, math.radians(0.5) ** 2]))
    return nav


def test_a_match_beyond_the_gate_fades_the_covariance_by_its_chi2_over_the_gate():
    import copy

    stamp = T0 + 10_200_000_000
    R = np.diag([0.01**2, 0.01**2, math.radians(0.5) ** 2])
    z = np.array([0.08, 0.0, 0.0])
    plain = _settled_navigator()
    faded, by_hand, capped = (copy.deepcopy(plain) for _ in range(3))
    d2 = plain.update_pose(stamp, z, R)
    assert 13.8 < d2 < 10 * 13.8  # beyond the gate, under the cap
    assert faded.update_pose(stamp, z, R, fade_beyond_chi2=13.8, max_fade=10.0) == pytest.approx(d2)
    # The same as a plain update on the covariance scaled by chi^2 / gate at that time.
    by_hand.advance_to(stamp)
    by_hand.P = by_hand.P * (d2 / 13.8)
    by_hand.update_pose(stamp, z, R)
    assert np.allclose(faded.x, by_hand.x, rtol=0, atol=1e-12) and np.allclose(faded.P, by_hand.P, rtol=1e-9, atol=0)
    # It pulls the position and the velocity further toward the match than the plain update.
    assert faded.position[0] > plain.position[0] + 0.005 and faded.velocity[0] > plain.velocity[0]
    # The scale is capped, and nothing fades within the gate.
    capped.update_pose(stamp, z, R, fade_beyond_chi2=13.8, max_fade=1.5)
    assert plain.position[0] < capped.position[0] < faded.position[0]
    within = copy.deepcopy(plain)
    again = copy.deepcopy(plain)
    z2 = z + np.array([0.001, 0.0, 0.0])
    within.update_pose(stamp + 200_000_000, z2, R, fade_beyond_chi2=1e6, max_fade=10.0)
    again.update_pose(stamp + 200_000_000, z2, R)
    assert np.array_equal(within.x, again.x) and np.array_equal(within.P, again.P)


def _gust_hover(wind_sigma, mu=0.15, gust=0.3, gust_from=(10.0, 12.0), duration_s=16.0):
    """A level hover at the origin, held there by position fixes every 0.25 s (5 cm), through a gust:
    the air moves at ``gust`` m/s along x over ``gust_from``, so the body specific force along x
    is -mu (0 - gust) = mu gust there. Returns the navigator's (t, v_x, wind_x) after every fix."""
    t, gyro, acc = _stream(duration_s)
    acc[(t >= gust_from[0]) & (t < gust_from[1]), 0] = mu * gust
    noise = replace(NOISE, initial_accel_bias_sigma=0.01, rotor_drag_per_s=mu, rotor_drag_sigma=0.005,
                    wind_sigma=wind_sigma, wind_time_s=2.0)
    nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
    fix = np.diag([0.05**2, 0.05**2, 1e-4])
    out = []
    for k in range(1, int(duration_s * 4)):
        stamp = T0 + k * 250_000_000
        nav.update_pose(stamp, np.zeros(3), fix)
        out.append((k * 0.25, float(nav.velocity[0]), float(nav.x[17])))
    return np.array(out)


def test_a_gust_is_taken_as_wind_not_as_velocity_when_the_wind_is_modelled():
    plain = _gust_hover(0.0)
    windy = _gust_hover(0.15)
    during = (plain[:, 0] > 10.5) & (plain[:, 0] <= 12.0)
    # Without a wind state the drag's airspeed is the ground velocity: the gust's 0.3 m/s of air
    # reads as the drone flying at -0.3 m/s, and only the position fixes resist it.
    assert plain[during, 1].min() < -0.1
    assert np.all(plain[:, 2] == 0.0)  # (the state is there but never moves)
    # With one the gust is wind (most of it, within its 0.15 m/s sigma) and the velocity stays near 0.
    assert np.abs(windy[during, 1]).max() < 0.5 * np.abs(plain[during, 1]).max()
    assert windy[during, 2].max() > 0.15
    # Once the gust has passed, the wind estimate falls back within a second instead of staying.
    after = (windy[:, 0] > 12.5) & (windy[:, 0] <= 13.0)
    assert np.abs(windy[after, 2]).max() < 0.05


def test_the_drag_jacobian_holds_the_wind_states():
    mu = 0.15
    t, gyro, acc = _drag_flight(mu, 1.0, 0.0)
    noise = replace(NOISE, rotor_drag_per_s=mu, wind_sigma=0.15, map_yaw_sigma=math.radians(0.1))
    nav = InertialNavigator(_ns(t), gyro, acc, noise, max_gap_s=0.1)
    nav.advance_to(T0 + 2_000_000_000)
    assert nav.n_err == 18 and nav.P[16, 16] == pytest.approx(0.15**2, rel=0.1)
    nav.x[7:10] = [0.8, -0.3, 0.0]
    nav.x[17:19] = [0.1, 0.05]
    r0, H = nav._drag_rows(mu)
    for j, i in ((17, 16), (18, 17)):  # the nominal wind index, its error state's
        nav.x[j] += 1e-6
        r1, _ = nav._drag_rows(mu)
        nav.x[j] -= 1e-6
        # r = f - h: a wind dw changes h by -mu R^T (-dw) = mu R^T dw, so r by -H dw.
        np.testing.assert_allclose((r1 - r0) / 1e-6, -H[:, i], atol=1e-6)
    assert np.abs(H[:, 16:18]).max() > 0.1
