"""Quadrotor + controller: hover wobble, attitude from acceleration, mission tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tofslam.geometry import ypr_from_wxyz
from tofslam.sim.config import SimConfig
from tofslam.sim.flight import fly
from tofslam.sim.mission import mission_from_arrays
from tofslam.sim.planner import check_mission_clearance, plan_reference
from tofslam.sim.vehicle import GRAVITY_MPS2, build_model, rotor_geometry

CFG = SimConfig()


def _hover(disturbances: bool, seconds: float = 6.0, seed: int = 3):
    m = mission_from_arrays([[1.0, 2.0, 1.2], [1.5, 2.0, 1.2]])
    planner = CFG.planner.model_copy(update={"hold_start_s": seconds + 1.0})
    ref = plan_reference(m, planner)
    dist = CFG.disturbances.model_copy(update={"enabled": disturbances})
    return fly(ref, CFG.vehicle, CFG.controller, dist, CFG.physics_rate_hz, np.random.default_rng(seed), duration_s=seconds)


def test_allocation_matches_the_mujoco_model():
    # Unit thrust on each rotor alone: the wrench MuJoCo applies equals the allocation column.
    import mujoco

    geo = rotor_geometry(CFG.vehicle)
    model = build_model(CFG.vehicle, 1000.0)
    data = mujoco.MjData(model)
    for i in range(4):
        data.act[:] = 0.0
        data.act[i] = 1.0
        mujoco.mj_forward(model, data)
        force_torque = data.qfrc_actuator.copy()  # free joint: force (world), torque (body)
        np.testing.assert_allclose(force_torque[2], geo.allocation[0, i], atol=1e-9)
        np.testing.assert_allclose(force_torque[3:6], geo.allocation[1:, i], atol=1e-9)
    np.testing.assert_allclose(geo.allocation @ geo.mixer, np.eye(4), atol=1e-12)


def test_hover_without_disturbances_is_still():
    log = _hover(False)
    assert np.abs(log.positions_xyz - [1.0, 2.0, 1.2]).max() < 1e-9
    ypr = ypr_from_wxyz(log.quats_wxyz)
    assert np.abs(ypr[:, 1:]).max() < 1e-9
    np.testing.assert_allclose(log.motor_commands_n, CFG.vehicle.mass_kg * GRAVITY_MPS2 / 4, atol=1e-9)


def test_hover_with_disturbances_wobbles_a_little():
    log = _hover(True)
    tilt_deg = np.degrees(ypr_from_wxyz(log.quats_wxyz)[:, 1:])
    wobble_mm = 1000 * np.abs(log.positions_xyz - [1.0, 2.0, 1.2])
    # a fraction of a degree and a few millimetres: visible, never still, never large
    assert 0.02 < tilt_deg.std(axis=0).min() and np.abs(tilt_deg).max() < 1.5
    assert 0.3 < wobble_mm.std(axis=0).min() and wobble_mm.max() < 30.0
    # seeded: the same seed gives the same flight, another seed another one
    again = _hover(True)
    np.testing.assert_array_equal(again.positions_xyz, log.positions_xyz)
    other = _hover(True, seed=4)
    assert np.abs(other.positions_xyz - log.positions_xyz).max() > 1e-4


def test_roll_and_pitch_follow_horizontal_acceleration():
    # Fly 3 m along +x, then 3 m along +y, yaw fixed at 0, no disturbances.
    m = mission_from_arrays([[0.5, 0.5, 1.2], [3.5, 0.5, 1.2], [3.5, 0.5, 1.2], [3.5, 3.5, 1.2]])
    ref = plan_reference(m, CFG.planner)
    dist = CFG.disturbances.model_copy(update={"enabled": False})
    log = fly(ref, CFG.vehicle, CFG.controller, dist, CFG.physics_rate_hz, np.random.default_rng(0))
    ypr = ypr_from_wxyz(log.quats_wxyz)
    # Level flight: the thrust's horizontal part is m a + drag, its vertical part m g, so
    # pitch = atan((a_x + c v_x / m) / g) (nose down to speed up along +x, REP 103) and
    # roll = -atan((a_y + c v_y / m) / g).
    c = np.array(CFG.vehicle.linear_drag_n_s_m) / CFG.vehicle.mass_kg
    a = log.accelerations_xyz + c * log.velocities_xyz
    expected_pitch = np.arctan2(a[:, 0], GRAVITY_MPS2 + a[:, 2])
    expected_roll = -np.arctan2(a[:, 1], GRAVITY_MPS2 + a[:, 2])
    moving = np.linalg.norm(log.velocities_xyz, axis=1) > 0.05
    assert np.degrees(np.abs(ypr[moving, 1] - expected_pitch[moving])).max() < 0.3
    assert np.degrees(np.abs(ypr[moving, 2] - expected_roll[moving])).max() < 0.3
    # and the commanded (reference) acceleration drives it: same sign, magnitude ~ atan(a/g)
    ref_acc = np.interp(log.stamps_ns, log.control_stamps_ns, log.reference[:, 6])
    big = np.abs(ref_acc) > 0.3
    assert np.all(np.sign(ypr[big, 1]) == np.sign(ref_acc[big]))
    assert np.corrcoef(ypr[moving, 1], np.arctan(ref_acc[moving] / GRAVITY_MPS2))[0, 1] > 0.95
    assert math.degrees(ypr[:, 1].max()) > 3.0  # a real tilt, not a rounding error


def test_flight_reaches_every_waypoint_within_limits(room_world):
    pts = np.array([[1.0, 2.0, 1.2], [3.0, 1.0, 1.0], [3.5, 2.8, 1.4], [1.6, 3.0, 1.2], [1.0, 2.0, 1.2]])
    m = mission_from_arrays(pts, yaw_deg=[0, -30, 90, 180, 360])
    ref = plan_reference(m, CFG.planner)
    planned = check_mission_clearance(m, ref, room_world, CFG.planner)
    log = fly(ref, CFG.vehicle, CFG.controller, CFG.disturbances, CFG.physics_rate_hz, np.random.default_rng(1))
    gap = np.linalg.norm(log.positions_xyz[:, None, :] - pts[None], axis=2).min(axis=0)
    assert gap.max() < 0.05
    speed = np.linalg.norm(log.velocities_xyz, axis=1)
    assert speed.max() <= CFG.planner.max_speed_mps
    assert speed.max() > 0.8 * CFG.planner.max_speed_mps  # it does fly at the limit
    clearance = room_world.clearance_m(log.positions_xyz[::10])
    # the flown path stays within a few centimetres of the planned one, which keeps the clearance
    assert clearance.min() >= min(planned, CFG.planner.clearance_m) - 0.03
    yaw_end = np.degrees(np.unwrap(ypr_from_wxyz(log.quats_wxyz)[:, 0]))[-1]
    assert yaw_end == pytest.approx(360.0, abs=1.0)
