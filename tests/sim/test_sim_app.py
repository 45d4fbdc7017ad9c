"""simulate() end to end: the recording folder, bag round trip, re-cast sweeps, determinism."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from tofslam.config import load_yaml_model
from tofslam.errors import MissionError
from tofslam.geometry import rotation_from_wxyz
from tofslam.io.bag import TOPIC_GROUND_TRUTH, TOPIC_IMU, TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP, open_recording
from tofslam.sim import SimConfig, mission_from_arrays, simulate
from tofslam.sim.config import LidarConfig
from tofslam.sim.imu import true_imu
from tofslam.sim.lidar import DenseLidar
from tofslam.sim.vehicle import GRAVITY_MPS2
from tofslam.world import RayCaster

MISSION = [[1.0, 2.0, 1.2], [2.5, 1.5, 1.1], [3.2, 2.8, 1.3]]


def _run(room_world, out, seed=0, **update):
    cfg = SimConfig(world="room", seed=seed, duration_s=2.0, planner=dict(hold_start_s=0.3, hold_end_s=0.3), **update)
    return simulate(cfg, out, world=room_world, mission=mission_from_arrays(MISSION, source="test mission"), plot=False)


@pytest.fixture(scope="module")
def noise_free(room_world, tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "rec"
    return _run(room_world, out, disturbances=dict(enabled=False), imu=dict(noise=False, rate_hz=1000.0))


def test_recording_folder_and_bag_round_trip(noise_free):
    res = noise_free
    names = {p.name for p in res.out_dir.iterdir()}
    assert names == {"bag", "world.ply", "mission.csv", "config.yaml", "vehicle.yaml", "summary.json"}
    # The rotor drag the SLAM's navigator reads: horizontal linear drag / mass of the default vehicle.
    from tofslam.sim.vehicle import read_rotor_drag

    assert read_rotor_drag(res.out_dir / "vehicle.yaml") == pytest.approx(0.2 / 1.5, rel=1e-5)
    rec = open_recording(res.out_dir)
    assert rec.folder == res.out_dir
    counts = {t: n for t, (_, n) in rec.topics.items()}
    assert counts == res.message_counts
    # 2.0 s: IMU 1 kHz -> 2001, ground truth 200 Hz -> 401, LIDAR 30 Hz -> 61 per hemisphere
    assert counts[TOPIC_IMU] == 2001 and counts[TOPIC_GROUND_TRUTH] == 401
    assert counts[TOPIC_LIDAR_TOP] == counts[TOPIC_LIDAR_BOTTOM] == 61
    gt = rec.ground_truth()
    truth = res.flight.trajectory(step=5)
    np.testing.assert_array_equal(gt.stamps_ns, truth.stamps_ns)
    np.testing.assert_allclose(gt.positions_xyz, truth.positions_xyz, atol=1e-12)
    imu = rec.imu()
    stamps, gyro, accel = true_imu(res.flight, 1000.0)
    np.testing.assert_array_equal(imu.stamps_ns, stamps)
    np.testing.assert_allclose(imu.angular_velocity_xyz, gyro, atol=1e-12)
    np.testing.assert_allclose(imu.linear_acceleration_xyz, accel, atol=1e-12)
    tf = rec.tf_static()
    np.testing.assert_allclose(tf["lidar_top"].translation_xyz, [0, 0, 0.06])
    np.testing.assert_allclose(tf["lidar_bottom"].translation_xyz, [0, 0, -0.10])
    assert tf["lidar_top"].parent == "base_link" and "imu" in tf
    cfg = load_yaml_model(SimConfig, res.out_dir / "config.yaml")
    assert cfg.imu.noise is False and cfg.disturbances.enabled is False and cfg.seed == 0
    summary = json.loads((res.out_dir / "summary.json").read_text())
    assert summary["message_counts"] == res.message_counts
    assert summary["duration_s"] == pytest.approx(2.0)
    np.testing.assert_allclose(np.loadtxt(res.out_dir / "mission.csv", delimiter=",", skiprows=1, usecols=(0, 1, 2)), MISSION)


def test_recorded_imu_integrates_to_recorded_ground_truth(noise_free):
    """Strapdown integration of the bag's noise-free IMU (rotate the specific force by the
    attitude, add gravity, integrate twice) from the true initial state follows the bag's
    ground truth over the flight's moving part."""
    res = noise_free
    rec = open_recording(res.out_dir)
    imu, gt = rec.imu(), rec.ground_truth()
    i0 = int(np.argmax(np.linalg.norm(res.flight.velocities_xyz, axis=1) > 0.3))
    dt = 1e-3
    R = rotation_from_wxyz(res.flight.quats_wxyz[i0])
    p, v = res.flight.positions_xyz[i0].copy(), res.flight.velocities_xyz[i0].copy()
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    est_p, est_R, stamps = [], [], []
    for k in range(i0, len(imu) - 1):
        a0 = R.apply(imu.linear_acceleration_xyz[k]) + g
        R_next = R * Rotation.from_rotvec(0.5 * (imu.angular_velocity_xyz[k] + imu.angular_velocity_xyz[k + 1]) * dt)
        a1 = R_next.apply(imu.linear_acceleration_xyz[k + 1]) + g
        p = p + v * dt + (2 * a0 + a1) / 6 * dt * dt
        v = v + 0.5 * (a0 + a1) * dt
        R = R_next
        est_p.append(p)
        est_R.append(R.as_quat())
        stamps.append(imu.stamps_ns[k + 1])
    stamps = np.array(stamps)
    on_gt = np.isin(stamps, gt.stamps_ns)
    truth = gt.interpolate(stamps[on_gt])
    pos_err = np.linalg.norm(np.array(est_p)[on_gt] - truth.positions_xyz, axis=1)
    att_err = np.degrees((truth.rotations.inv() * Rotation.from_quat(np.array(est_R)[on_gt])).magnitude())
    assert (stamps[-1] - stamps[0]) * 1e-9 > 1.0 and np.ptp(truth.positions_xyz[:, 0]) > 0.5
    assert pos_err.max() < 1e-3 and att_err.max() < 0.05


def test_recorded_sweeps_equal_rays_recast_from_ground_truth(noise_free):
    """Every ray of a recorded sweep equals the ray cast again from the ground-truth pose at the
    sweep's stamp into the exported world.ply (sweeps on ground-truth stamps: every third)."""
    res = noise_free
    rec = open_recording(res.out_dir)
    gt = rec.ground_truth()
    mesh = trimesh.load(res.out_dir / "world.ply", process=False)
    lidar = DenseLidar(RayCaster(np.asarray(mesh.vertices), np.asarray(mesh.faces), threads=1), LidarConfig(), 0)
    on_gt = set(gt.stamps_ns.tolist())
    checked = 0
    clouds = {}
    for topic, cloud in rec.iter_dense_clouds():
        clouds.setdefault(cloud.stamp_ns, {})[topic] = cloud
    for stamp, pair in clouds.items():
        if stamp not in on_gt:
            continue
        pose = gt.interpolate(np.array([stamp]))
        origins, dirs = lidar.rays(pose.positions_xyz, pose.rotations.as_matrix())
        ranges = lidar.raycaster.cast(origins, dirs, 4.0).reshape(2, 64, 128)
        np.testing.assert_allclose(pair[TOPIC_LIDAR_TOP].ranges_m, ranges[0], rtol=0, atol=1e-5)
        np.testing.assert_allclose(pair[TOPIC_LIDAR_BOTTOM].ranges_m, ranges[1], rtol=0, atol=1e-5)
        checked += 1
    assert checked == 21  # stamps 0, 0.1, ..., 2.0 s
    # the ceiling (1.2 + 0.06 below z = 2.5 in this room) is in every top sweep's zenith rays
    top0 = clouds[0][TOPIC_LIDAR_TOP].ranges_m
    assert np.all(np.abs(top0[-1] - (2.5 - 1.26) / np.sin(np.radians(89.296875))) < 1e-4)


def test_same_seed_same_content_other_seed_other_noise(room_world, tmp_path):
    a = _run(room_world, tmp_path / "a", seed=11)
    b = _run(room_world, tmp_path / "b", seed=11)
    c = _run(room_world, tmp_path / "c", seed=12)
    ra, rb, rc = (open_recording(r.out_dir) for r in (a, b, c))
    np.testing.assert_array_equal(ra.imu().linear_acceleration_xyz, rb.imu().linear_acceleration_xyz)
    np.testing.assert_array_equal(ra.ground_truth().positions_xyz, rb.ground_truth().positions_xyz)
    for (ta, ca), (tb, cb) in zip(ra.iter_dense_clouds(), rb.iter_dense_clouds(), strict=True):
        assert ta == tb and ca.stamp_ns == cb.stamp_ns
        np.testing.assert_array_equal(ca.ranges_m, cb.ranges_m)
        np.testing.assert_array_equal(ca.points_xyz, cb.points_xyz)
    assert (a.out_dir / "bag" / "bag.mcap").read_bytes() == (b.out_dir / "bag" / "bag.mcap").read_bytes()
    assert np.abs(ra.imu().angular_velocity_xyz - rc.imu().angular_velocity_xyz).max() > 1e-4
    assert np.abs(ra.ground_truth().positions_xyz - rc.ground_truth().positions_xyz).max() > 1e-5


def test_flight_pushed_into_the_clearance_is_refused(room_world, tmp_path):
    """The flown path is checked too: strong gusts on a path planned 0.35 m from the wall, with
    no tolerance for tracking error, make the body come closer than allowed."""
    cfg = SimConfig(
        world="room",
        planner=dict(hold_start_s=0.3, hold_end_s=0.3, flown_clearance_tolerance_m=0.0, clearance_m=0.3),
        disturbances=dict(wind_std_mps=4.0, wind_time_constant_s=0.5),
    )
    mission = mission_from_arrays([[1.0, 0.35, 1.2], [5.0, 0.35, 1.2]], source="hug.csv")
    with pytest.raises(MissionError, match=r"hug\.csv: the flown path came within 0\.2\d\d m of a surface at t = "):
        simulate(cfg, tmp_path / "rec", world=room_world, mission=mission, plot=False)
    assert list(tmp_path.iterdir()) == []
