"""Gazebo/PX4 ROS 1 bags (PointCloud v1, LinkStates, Imu) converted to a dense recording."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tofslam.errors import BagError, OutputExistsError
from tofslam.io.bag import TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP, open_recording
from tofslam.io.gazebo import LINK_STATES_MSG, GazeboImportConfig, GazeboLidarConfig, convert_gazebo_bag

ROWS, COLS = 4, 6
T0 = 500_000_000_000  # sim time 500 s
DT_CLOUD = 33_000_000


def small_config(**kw) -> GazeboImportConfig:
    top = GazeboLidarConfig(topic="/gz/top", frame_id="lidar_top", translation_xyz_m=(0.0, 0.0, 0.06), rows=ROWS, columns=COLS,
                            first_row_elevation_deg=10.0, last_row_elevation_deg=70.0,
                            first_column_azimuth_deg=-150.0, last_column_azimuth_deg=150.0)
    bottom = top.model_copy(update=dict(topic="/gz/bottom", frame_id="lidar_bottom", translation_xyz_m=(0.0, 0.0, -0.10),
                                        first_row_elevation_deg=-10.0, last_row_elevation_deg=-70.0))
    return GazeboImportConfig(lidar_top=top, lidar_bottom=bottom, **kw)


def store():
    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg(LINK_STATES_MSG, "gazebo_msgs/msg/LinkStates"))
    return ts


def gazebo_points(lidar: GazeboLidarConfig, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Gazebo-style points (row-major) and the expected ranges (+inf = no return)."""
    d = lidar.ray_directions()
    ranges = 1.0 + 0.1 * np.arange(ROWS * COLS).reshape(ROWS, COLS) / 7.0 + 0.01 * k
    ranges[0, 0] = 4.0        # Gazebo's clamped no-hit: at max range
    ranges[1, 2] = 3.9995     # within the tolerance of max range: no return too
    pts = d * ranges[..., None]
    pts[2, 3] = np.inf        # another plugin's no-hit: infinite coordinates
    expected = ranges.copy()
    expected[0, 0] = expected[1, 2] = expected[2, 3] = np.inf
    return pts.reshape(-1, 3).astype(np.float32), expected


def header(T, seq: int, stamp: int, frame: str):
    return T["std_msgs/msg/Header"](seq=seq, stamp=T["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9),
                                    frame_id=frame)


def pointcloud(T, seq: int, stamp: int, pts: np.ndarray):
    P32 = T["geometry_msgs/msg/Point32"]
    ch = T["sensor_msgs/msg/ChannelFloat32"](name="intensity", values=np.zeros(len(pts), dtype=np.float32))
    return T["sensor_msgs/msg/PointCloud"](header=header(T, seq, stamp, "lidar_link"),
                                           points=[P32(*map(float, p)) for p in pts], channels=[ch])


def pose(T, xyz, qxyzw):
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](*xyz),
                                       orientation=T["geometry_msgs/msg/Quaternion"](*qxyzw))


def write_gazebo_bag(path: Path, cfg: GazeboImportConfig, *, n_clouds=3, link="iris::base_link", cloud_points=None,
                     nan_pose_at=None, imu_back_at=None, skip_topics=()) -> dict:
    ts = store()
    T = ts.types
    twist0 = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](0, 0, 0), angular=T["geometry_msgs/msg/Vector3"](0, 0, 0))
    events = []  # (log time, topic, msgtype, message)
    expect = {"top": [], "bottom": [], "gt": [], "imu": []}
    for k in range(n_clouds):
        stamp = T0 + k * DT_CLOUD
        for key, lc in (("top", cfg.lidar_top), ("bottom", cfg.lidar_bottom)):
            pts, rng = gazebo_points(lc, k)
            if cloud_points is not None:
                pts = pts[:cloud_points]
            events.append((stamp + 2_000_000, lc.topic, "sensor_msgs/msg/PointCloud", pointcloud(T, k, stamp, pts)))
            expect[key].append((stamp, pts, rng))
    for k in range(12):
        log = T0 + k * 10_000_000 + 500_000
        xyz = (0.1 * k, -0.05 * k, 1.0 + 0.01 * k)
        yaw = 0.05 * k
        q = (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))
        if nan_pose_at == k:
            xyz = (np.nan, 0.0, 1.0)
        names = ["ground_plane::link", link, "iris::rotor_0"]
        poses = [pose(T, (0, 0, 0), (0, 0, 0, 1)), pose(T, xyz, q), pose(T, (9, 9, 9), (0, 0, 0, 1))]
        msg = T["gazebo_msgs/msg/LinkStates"](name=names, pose=poses, twist=[twist0] * 3)
        events.append((log, cfg.link_states_topic, "gazebo_msgs/msg/LinkStates", msg))
        expect["gt"].append((log, xyz, q))
    for k in range(6):
        stamp = T0 + k * 20_000_000
        if imu_back_at == k:
            stamp = T0 - 1_000
        V = T["geometry_msgs/msg/Vector3"]
        gyro, acc = (0.01 * k, -0.02, 0.03), (0.1, 0.2 * k, 9.81)
        q = (0.0, 0.0, np.sin(0.01 * k), np.cos(0.01 * k))
        msg = T["sensor_msgs/msg/Imu"](header=header(T, k, stamp, "base_link"), orientation=T["geometry_msgs/msg/Quaternion"](*q),
                                       orientation_covariance=np.zeros(9), angular_velocity=V(*gyro),
                                       angular_velocity_covariance=np.zeros(9), linear_acceleration=V(*acc),
                                       linear_acceleration_covariance=np.zeros(9))
        events.append((stamp + 1_000_000 if imu_back_at != k else T0 + k * 20_000_000 + 1_000_000, cfg.imu_topic,
                       "sensor_msgs/msg/Imu", msg))
        expect["imu"].append((stamp, gyro, acc, q))
    events.sort(key=lambda e: e[0])
    with Writer(path) as w:
        conns = {}
        for log, topic, msgtype, msg in events:
            if topic in skip_topics:
                continue
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            w.write(conns[topic], log, ts.serialize_ros1(msg, msgtype))
    return expect


def test_conversion_gives_dense_clouds_ground_truth_and_imu(tmp_path: Path) -> None:
    cfg = small_config()
    expect = write_gazebo_bag(tmp_path / "flight.bag", cfg)
    calls = []
    res = convert_gazebo_bag(tmp_path / "flight.bag", tmp_path / "rec", cfg, progress=lambda d, t: calls.append((d, t)))
    assert res.counts == {"/lidar/top": 3, "/lidar/bottom": 3, "/imu": 6, "/ground_truth/pose": 12, "/tf_static": 1}
    assert calls[-1] == (3 + 3 + 12 + 6, 24)
    assert res.no_return_fraction == pytest.approx(3 / (ROWS * COLS))

    rec = open_recording(tmp_path / "rec")
    assert rec.folder == tmp_path / "rec" and rec.bag_path == tmp_path / "rec" / "bag"
    clouds = list(rec.iter_dense_clouds())
    assert [t for t, _ in clouds] == [TOPIC_LIDAR_TOP, TOPIC_LIDAR_BOTTOM] * 3
    for i, (topic, cloud) in enumerate(clouds):
        stamp, pts, ranges = expect["top" if topic == TOPIC_LIDAR_TOP else "bottom"][i // 2]
        lc = cfg.lidar_top if topic == TOPIC_LIDAR_TOP else cfg.lidar_bottom
        assert cloud.stamp_ns == stamp and cloud.frame_id == lc.frame_id
        assert cloud.ranges_m.shape == (ROWS, COLS)
        np.testing.assert_allclose(cloud.ranges_m, ranges, rtol=2e-7)
        assert np.isposinf(cloud.ranges_m[0, 0]) and np.isposinf(cloud.ranges_m[1, 2]) and np.isposinf(cloud.ranges_m[2, 3])
        # hits keep Gazebo's point; no-returns sit at max range along their ray
        hit = np.isfinite(ranges)
        np.testing.assert_array_equal(cloud.points_xyz[hit], pts.reshape(ROWS, COLS, 3)[hit])
        dirs = lc.ray_directions()
        np.testing.assert_allclose(cloud.points_xyz[~hit], 4.0 * dirs[~hit], atol=2e-6)

    gt = rec.ground_truth()
    np.testing.assert_array_equal(gt.stamps_ns, [g[0] for g in expect["gt"]])
    np.testing.assert_allclose(gt.positions_xyz, [g[1] for g in expect["gt"]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(gt.quats_wxyz, [[q[3], q[0], q[1], q[2]] for _, _, q in expect["gt"]], atol=1e-15)

    imu = rec.imu()
    np.testing.assert_array_equal(imu.stamps_ns, [m[0] for m in expect["imu"]])
    np.testing.assert_array_equal(imu.angular_velocity_xyz, [m[1] for m in expect["imu"]])
    np.testing.assert_array_equal(imu.linear_acceleration_xyz, [m[2] for m in expect["imu"]])
    np.testing.assert_allclose(imu.orientation_wxyz, [[q[3], q[0], q[1], q[2]] for *_, q in expect["imu"]], atol=1e-15)
    assert imu.frame_id == "imu"

    tfs = rec.tf_static()
    np.testing.assert_array_equal(tfs["lidar_top"].translation_xyz, [0, 0, 0.06])
    np.testing.assert_array_equal(tfs["lidar_bottom"].translation_xyz, [0, 0, -0.10])
    assert tfs["imu"].parent == "base_link"
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["counts"]["/ground_truth/pose"] == 12
    assert "link_name: iris::base_link" in (tmp_path / "rec" / "config.yaml").read_text()

    with pytest.raises(OutputExistsError):
        convert_gazebo_bag(tmp_path / "flight.bag", tmp_path / "rec", cfg)


def test_missing_topics_named_with_existing(tmp_path: Path) -> None:
    cfg = small_config()
    write_gazebo_bag(tmp_path / "f.bag", cfg, skip_topics=("/gz/bottom", "/mavros/imu/data"))
    with pytest.raises(BagError, match=r"missing topics /gz/bottom, /mavros/imu/data \(bag has: /gazebo/link_states \(LinkStates\), /gz/top \(PointCloud\)\)"):
        convert_gazebo_bag(tmp_path / "f.bag", tmp_path / "rec", cfg)
    assert not (tmp_path / "rec").exists()


def test_missing_link_lists_names(tmp_path: Path) -> None:
    cfg = small_config()
    write_gazebo_bag(tmp_path / "f.bag", cfg, link="typhoon::base_link")
    with pytest.raises(BagError, match=r"link 'iris::base_link' not in message 0 \(links: ground_plane::link, typhoon::base_link, iris::rotor_0\)"):
        convert_gazebo_bag(tmp_path / "f.bag", tmp_path / "rec", cfg)
    assert list(tmp_path.iterdir()) == [tmp_path / "f.bag"]
    res = convert_gazebo_bag(tmp_path / "f.bag", tmp_path / "rec", small_config(link_name="typhoon::base_link"))
    assert res.counts["/ground_truth/pose"] == 12


def test_wrong_point_count(tmp_path: Path) -> None:
    cfg = small_config()
    write_gazebo_bag(tmp_path / "f.bag", cfg, cloud_points=20)
    with pytest.raises(BagError, match=r"/gz/top: message 0 has 20 points, expected 4 x 6 = 24"):
        convert_gazebo_bag(tmp_path / "f.bag", tmp_path / "rec", cfg)


def test_nan_pose_and_imu_out_of_order(tmp_path: Path) -> None:
    cfg = small_config()
    write_gazebo_bag(tmp_path / "a.bag", cfg, nan_pose_at=5)
    with pytest.raises(BagError, match="NaN or infinite pose in message 5"):
        convert_gazebo_bag(tmp_path / "a.bag", tmp_path / "rec", cfg)
    write_gazebo_bag(tmp_path / "b.bag", cfg, imu_back_at=3)
    with pytest.raises(BagError, match=r"/mavros/imu/data: timestamps out of order at message 3"):
        convert_gazebo_bag(tmp_path / "b.bag", tmp_path / "rec", cfg)
    assert not (tmp_path / "rec").exists()


def test_header_far_from_bag_time_needs_time_source_bag(tmp_path: Path) -> None:
    cfg = small_config(max_header_lag_s=0.001)  # clouds are logged 2 ms after their stamp
    write_gazebo_bag(tmp_path / "f.bag", cfg)
    with pytest.raises(BagError, match="set time_source: bag"):
        convert_gazebo_bag(tmp_path / "f.bag", tmp_path / "rec", cfg)
    res = convert_gazebo_bag(tmp_path / "f.bag", tmp_path / "rec", small_config(time_source="bag"))
    clouds = list(open_recording(tmp_path / "rec").iter_dense_clouds([TOPIC_LIDAR_TOP]))
    assert clouds[0][1].stamp_ns == T0 + 2_000_000 and res.counts["/lidar/top"] == 3


def test_cli_convert_gazebo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tofslam.cli import main
    from tofslam.config import model_to_yaml

    cfg = small_config()
    write_gazebo_bag(tmp_path / "f.bag", cfg)
    (tmp_path / "gz.yaml").write_text(model_to_yaml(cfg))
    argv = ["convert", "gazebo", str(tmp_path / "f.bag"), "--out", str(tmp_path / "rec"), "--config", str(tmp_path / "gz.yaml")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "/ground_truth/pose" in out and "12" in out
    assert open_recording(tmp_path / "rec").count("/lidar/bottom") == 3
    assert main(argv) == 2  # exists without --force
    assert "output path exists" in capsys.readouterr().err
    assert main(argv + ["--force"]) == 0
    # defaults do not fit this bag: its lidar topics are not the default ones
    assert main(["convert", "gazebo", str(tmp_path / "f.bag"), "--out", str(tmp_path / "rec2")]) == 2
    assert "missing topics /lidar_top/points, /lidar_bottom/points" in capsys.readouterr().err
    (tmp_path / "typo.yaml").write_text("link_nme: iris::base_link\n")
    assert main(["convert", "gazebo", str(tmp_path / "f.bag"), "--out", str(tmp_path / "rec3"), "--config", str(tmp_path / "typo.yaml")]) == 2
    assert "key 'link_nme' (line 1): unknown key" in capsys.readouterr().err
