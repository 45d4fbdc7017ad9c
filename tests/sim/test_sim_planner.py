"""Minimum-snap reference: closed-form shape, continuity, limits, and the clearance check."""

from __future__ import annotations


import numpy as np
import pytest

from tofslam.errors import MissionError
from tofslam.sim.config import PlannerConfig
from tofslam.sim.mission import mission_from_arrays
from tofslam.sim.planner import check_mission_clearance, min_snap_leg, plan_reference


def test_single_segment_is_the_septic_smoothstep():
    # Rest-to-rest minimum snap between two points: p0 + (p1 - p0)(35t^4 - 84t^5 + 70t^6 - 20t^7).
    c = min_snap_leg(np.array([[0.0, 0.0, 1.0], [2.0, -1.0, 1.5]]), np.array([3.0]))
    expected = np.zeros(8)
    expected[4:] = [35.0, -84.0, 70.0, -20.0]
    np.testing.assert_allclose(c[0, :, 0], 2.0 * expected, atol=1e-9)
    np.testing.assert_allclose(c[0, :, 1], -1.0 * expected, atol=1e-9)
    np.testing.assert_allclose(c[0, 0, 2], 1.0, atol=1e-12)


def _dense(ref, dt=0.001):
    t = np.arange(0.0, ref.duration_s, dt)
    return t, ref.sample(t)


def test_reference_passes_waypoints_is_smooth_and_within_limits():
    cfg = PlannerConfig()
    pts = [[1, 2, 1.2], [3, 2, 1.2], [3, 3, 1.0], [1.5, 3.2, 1.4]]
    m = mission_from_arrays(pts, yaw_deg=[0, 0, 90, 200])
    ref = plan_reference(m, cfg)
    arrive = ref.arrival_times_s()
    np.testing.assert_allclose(ref.sample(arrive).pos, pts, atol=1e-9)
    np.testing.assert_allclose(np.degrees(ref.sample(arrive).yaw), [0, 0, 90, 200], atol=1e-6)
    t, s = _dense(ref)
    assert np.linalg.norm(s.vel, axis=1).max() <= cfg.max_speed_mps * cfg.speed_margin * 1.001
    assert np.linalg.norm(s.acc, axis=1).max() <= cfg.max_accel_mps2 * 1.001
    assert np.degrees(np.abs(s.yaw_rate)).max() <= cfg.max_yaw_rate_deg_s * 1.001
    # velocity and acceleration are the derivatives of position and velocity (no jumps)
    np.testing.assert_allclose(np.gradient(s.pos, t, axis=0)[2:-2], s.vel[2:-2], atol=2e-3)
    np.testing.assert_allclose(np.gradient(s.vel, t, axis=0)[2:-2], s.acc[2:-2], atol=5e-3)
    np.testing.assert_allclose(np.gradient(s.yaw, t)[2:-2], s.yaw_rate[2:-2], atol=2e-3)
    # at rest during the holds at both ends
    assert np.linalg.norm(s.vel[0]) == 0.0 and np.linalg.norm(ref.sample([ref.duration_s]).vel) < 1e-9


def test_faster_limit_gives_shorter_flight_same_path():
    m = mission_from_arrays([[1, 2, 1.2], [3, 2, 1.2], [3, 3, 1.0]])
    slow = plan_reference(m, PlannerConfig(max_speed_mps=0.5))
    fast = plan_reference(m, PlannerConfig(max_speed_mps=1.0, max_accel_mps2=8.0))
    assert fast.duration_s < slow.duration_s
    # retiming never changes the geometry: every point of the fast path lies on the slow one
    from scipy.spatial import cKDTree

    _, s_slow = _dense(slow, dt=0.0005)
    _, s_fast = _dense(fast)
    gap, _ = cKDTree(s_slow.pos).query(s_fast.pos)
    assert gap.max() < 1e-3
    _, s = _dense(slow)
    assert np.linalg.norm(s.vel, axis=1).max() == pytest.approx(0.5 * 0.95, rel=2e-3)


def test_repeated_waypoint_is_a_stop_and_turn():
    m = mission_from_arrays([[1, 2, 1.2], [2, 2, 1.2], [2, 2, 1.2], [2, 3, 1.2]], yaw_deg=[0, 0, 180, 180])
    ref = plan_reference(m, PlannerConfig())
    arrive = ref.arrival_times_s()
    during = np.linspace(arrive[1], arrive[2], 50)
    s = ref.sample(during)
    assert np.abs(s.vel).max() < 1e-9  # standing still while turning
    np.testing.assert_allclose(np.degrees(s.yaw[[0, -1]]), [0, 180], atol=1e-9)
    # 180 degrees at most 45 deg/s with a min-jerk profile (peak 1.875 x mean): >= 7.5 s
    assert arrive[2] - arrive[1] >= 1.875 * 180 / 45 - 1e-9


def test_clearance_errors_name_waypoint_or_segment(room_world):
    cfg = PlannerConfig()

    def check(points):
        m = mission_from_arrays(points, source="m.csv")
        check_mission_clearance(m, plan_reference(m, cfg), room_world, cfg)

    with pytest.raises(MissionError, match=r"waypoint 2 \(4\.50, 2\.00, 1\.20\) is not in the building's air"):
        check([[1, 2, 1.2], [4.5, 2.0, 1.2]])  # inside the column
    with pytest.raises(MissionError, match=r"waypoint 2 \(7\.00, 2\.00, 1\.20\) is not in the building's air"):
        check([[1, 2, 1.2], [7.0, 2.0, 1.2]])  # outside the room
    with pytest.raises(MissionError, match=r"waypoint 2 \(3\.00, 0\.20, 1\.20\) is 0\.200 m from the nearest surface"):
        check([[1, 2, 1.2], [3.0, 0.2, 1.2]])
    with pytest.raises(MissionError, match=r"between waypoints 1 and 2 leaves the building's air"):
        check([[3.5, 2.0, 1.2], [5.5, 2.0, 1.2]])  # straight through the column
    with pytest.raises(MissionError, match=r"between waypoints 2 and 3 comes within 0\.2\d\d m of a surface"):
        check([[1, 2, 1.2], [3.5, 1.55, 1.2], [5.5, 1.55, 1.2]])  # 0.25 m below the column
    # a path that keeps the clearance passes and reports its closest approach
    m = mission_from_arrays([[1, 2, 1.2], [3, 2, 1.2]])
    assert check_mission_clearance(m, plan_reference(m, cfg), room_world, cfg) == pytest.approx(1.0, abs=1e-6)
