"""Bag throughput: write and read 300 dense clouds (64 x 128, x y z range float32) per format.

Run: .venv/bin/python benchmarks/bench_bag.py [--clouds N] [--dir DIR]

Prints, for ROS 2 MCAP and ROS 1: write and read time, MB/s, clouds/s, and what that means for
the 144 s thesis flight (8640 clouds, 1.1 GB); plus IMU / ground-truth message rates and the cost
of serializing one cloud next to a plain numpy copy of the same bytes.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from tofslam.threads import one_blas_thread

one_blas_thread()  # as the tofslam command does, before numpy loads

import numpy as np  # noqa: E402

from tofslam.geometry import Trajectory
from tofslam.io.bag import (
    TOPIC_LIDAR_BOTTOM,
    TOPIC_LIDAR_TOP,
    DenseCloud,
    ImuSamples,
    RecordingWriter,
    StaticTransform,
    open_recording,
)

H, W = 64, 128
FLIGHT_CLOUDS = 2 * 30 * 144  # two hemispheres at 30 Hz for 144 s


POOL = 32  # distinct point sets, cycled, so the benchmark itself holds little memory


def make_clouds(n: int, seed: int = 0) -> list[DenseCloud]:
    rng = np.random.default_rng(seed)
    pool = []
    for _ in range(min(n, POOL)):
        pts = rng.normal(size=(H, W, 3)).astype(np.float32)
        r = np.linalg.norm(pts, axis=2).astype(np.float32)
        r[::7, ::5] = np.inf
        pool.append((pts, r))
    return [
        DenseCloud(1_000_000_000 + (i // 2) * 33_333_333, "lidar_top" if i % 2 == 0 else "lidar_bottom", *pool[i % len(pool)])
        for i in range(n)
    ]


def bench_format(fmt: str, clouds: list[DenseCloud], root: Path) -> None:
    root.mkdir(parents=True, exist_ok=True)
    path = root / (f"bag_{fmt}" if fmt == "ros2" else f"rec_{fmt}.bag")
    mb = len(clouds) * H * W * 16 / 1e6
    t0 = time.perf_counter()
    with RecordingWriter(path, fmt=fmt) as w:
        w.write_tf_static(0, [StaticTransform("base_link", "lidar_top", [0, 0, 0.06], [1, 0, 0, 0])])
        for i, c in enumerate(clouds):
            w.write_dense_cloud(TOPIC_LIDAR_TOP if i % 2 == 0 else TOPIC_LIDAR_BOTTOM, c)
    t_write = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in ([path] if path.is_file() else path.rglob("*")))

    rec = open_recording(path)
    t0 = time.perf_counter()
    n = 0
    checksum = 0.0
    for _, c in rec.iter_dense_clouds():
        n += 1
        checksum += float(c.points_xyz[0, 0, 0])
    t_read = time.perf_counter() - t0
    assert n == len(clouds)
    print(
        f"{fmt:5s} write {len(clouds)} clouds {t_write:6.3f} s  {mb / t_write:7.0f} MB/s  {len(clouds) / t_write:7.0f} clouds/s"
        f"  -> 144 s flight {FLIGHT_CLOUDS / len(clouds) * t_write:5.2f} s   (file {size / 1e6:.1f} MB)"
    )
    print(
        f"{fmt:5s} read  {n} clouds {t_read:6.3f} s  {mb / t_read:7.0f} MB/s  {n / t_read:7.0f} clouds/s"
        f"  -> 144 s flight {FLIGHT_CLOUDS / n * t_read:5.2f} s"
    )


def bench_small_messages(root: Path) -> None:
    rng = np.random.default_rng(1)
    n_imu, n_gt = 7200, 14400  # 50 Hz IMU and 100 Hz ground truth over 144 s
    imu = ImuSamples(np.arange(n_imu, dtype=np.int64) * 20_000_000 + 1, rng.normal(size=(n_imu, 3)), rng.normal(size=(n_imu, 3)))
    gt = Trajectory(np.arange(n_gt, dtype=np.int64) * 10_000_000 + 1, rng.normal(size=(n_gt, 3)), np.tile([1.0, 0, 0, 0], (n_gt, 1)))
    with RecordingWriter(root / "small") as w:
        t1 = time.perf_counter()
        w.write_imu(imu)
        t2 = time.perf_counter()
        w.write_ground_truth(gt)
        t3 = time.perf_counter()
    rec = open_recording(root / "small")
    t4 = time.perf_counter()
    rec.imu()
    t5 = time.perf_counter()
    rec.ground_truth()
    t6 = time.perf_counter()
    print(f"imu   write {n_imu} msgs {t2 - t1:6.3f} s ({n_imu / (t2 - t1):7.0f} msg/s), read {t5 - t4:6.3f} s ({n_imu / (t5 - t4):7.0f} msg/s)")
    print(f"gt    write {n_gt} msgs {t3 - t2:6.3f} s ({n_gt / (t3 - t2):7.0f} msg/s), read {t6 - t5:6.3f} s ({n_gt / (t6 - t5):7.0f} msg/s)")


def bench_serialize(cloud: DenseCloud) -> None:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    buf = np.empty((H, W, 4), dtype="<f4")
    fields = [T["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    fields.append(T["sensor_msgs/msg/PointField"](name="range", offset=12, datatype=7, count=1))
    reps = 200
    t0 = time.perf_counter()
    for _ in range(reps):
        buf[..., :3] = cloud.points_xyz
        buf[..., 3] = cloud.ranges_m
        msg = T["sensor_msgs/msg/PointCloud2"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="lidar_top"),
            height=H, width=W, fields=fields, is_bigendian=False, point_step=16, row_step=16 * W,
            data=buf.reshape(-1).view(np.uint8), is_dense=False,
        )
        store.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2")
    t_ser = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    for _ in range(reps):
        bytearray(buf.tobytes())
    t_copy = (time.perf_counter() - t0) / reps
    print(f"serialize one cloud (pack + CDR) {t_ser * 1e6:6.0f} us; plain copy of its 131 kB {t_copy * 1e6:6.0f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clouds", type=int, default=300)
    ap.add_argument("--dir", type=Path, default=None, help="where to write the bags (default: a temp folder beside the repo)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench_bag_", dir=args.dir or Path(__file__).resolve().parent))
    try:
        clouds = make_clouds(args.clouds)
        bench_format("ros2", clouds[:2], root / "warmup")  # imports and rosbags' generated serializers
        bench_format("ros1", clouds[:2], root / "warmup")
        print("-" * 100)
        print(f"{args.clouds} dense clouds of {H} x {W} points, {args.clouds * H * W * 16 / 1e6:.1f} MB of point data")
        for fmt in ("ros2", "ros1"):
            bench_format(fmt, clouds, root)
        bench_small_messages(root)
        bench_serialize(clouds[0])
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
