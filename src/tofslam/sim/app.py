"""``simulate``: fly a mission through a world and write the dense recording folder.

Order of work (what makes a 144 s flight take seconds): plan the reference and refuse unsafe
missions before anything is written; fly the whole dynamics first (about a second); derive the
IMU and ground truth from the flown states; then cast the LIDAR sweeps on a thread pool while
this thread streams the clouds into the bag in time order (the bag writer does its file I/O on
a thread of its own). The folder appears only when everything succeeded
(:func:`tofslam.io.output.staged_output_dir`).

Recording folder (INTERFACES.md): ``bag/`` (ROS 2 MCAP) or ``recording.bag`` (ROS 1),
``world.ply``, ``mission.csv``, ``config.yaml`` (effective), ``vehicle.yaml`` (the rotor drag the
SLAM's navigator uses), ``summary.json``, ``trajectory.png``.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tofslam.config import atomic_write_text, model_to_yaml
from tofslam.errors import MissionError
from tofslam.sim.config import SimConfig
from tofslam.sim.flight import FlightLog, fly, stamps_for
from tofslam.sim.mission import Mission, load_mission
from tofslam.sim.planner import ReferenceTrajectory, check_mission_clearance, plan_reference
from tofslam.sim.vehicle import vehicle_yaml

if TYPE_CHECKING:
    from tofslam.sim.imu import ImuBiasTrack

#: ``progress(stage, done, total)`` with stage one of "fly", "lidar".
ProgressFn = Callable[[str, float, float], None]


@dataclass(frozen=True)
class SimResult:
    """What a simulation produced.

    Attributes:
        out_dir: the recording folder.
        bag_path: the bag inside it.
        config: effective configuration.
        world_name: name of the world flown.
        mission: the waypoints flown.
        duration_s: recorded duration.
        distance_m: length of the flown path.
        max_speed_mps: highest flown speed.
        roll_range_deg, pitch_range_deg: (min, max) of the flown attitude.
        min_clearance_m: closest the flown body came to a surface.
        planned_min_clearance_m: closest the reference path comes to a surface.
        message_counts: topic -> messages written.
        rays_cast: LIDAR rays cast.
        timings_s: wall time per stage.
        flight: the flown states (physics rate).
        reference: the planned reference.
    """

    out_dir: Path
    bag_path: Path
    config: SimConfig
    world_name: str
    mission: Mission
    duration_s: float
    distance_m: float
    max_speed_mps: float
    roll_range_deg: tuple[float, float]
    pitch_range_deg: tuple[float, float]
    min_clearance_m: float
    planned_min_clearance_m: float
    message_counts: dict[str, int]
    rays_cast: int
    timings_s: dict[str, float] = field(default_factory=dict)
    flight: FlightLog | None = None
    reference: ReferenceTrajectory | None = None

    def summary(self) -> dict:
        """JSON-ready summary (written as summary.json)."""
        return {
            "world": self.world_name,
            "mission": self.mission.source,
            "waypoints": len(self.mission),
            "seed": self.config.seed,
            "format": self.config.format,
            "duration_s": round(self.duration_s, 6),
            "distance_m": round(self.distance_m, 4),
            "max_speed_mps": round(self.max_speed_mps, 4),
            "speed_limit_mps": self.config.planner.max_speed_mps,
            "roll_range_deg": [round(v, 4) for v in self.roll_range_deg],
            "pitch_range_deg": [round(v, 4) for v in self.pitch_range_deg],
            "min_clearance_m": round(self.min_clearance_m, 4),
            "planned_min_clearance_m": round(self.planned_min_clearance_m, 4),
            "message_counts": dict(self.message_counts),
            "rays_cast": self.rays_cast,
            "disturbances": self.config.disturbances.enabled,
            "imu_noise": self.config.imu.noise,
        }


def resolve_mission(config: SimConfig, world) -> Mission:
    """The mission to fly: the config's CSV, or the world's built-in one.

    Raises:
        MissionError: no mission given for a world without a built-in one, or a bad file.
    """
    if config.mission is not None:
        return load_mission(Path(config.mission))
    if world.builtin_mission is None:
        raise MissionError(f"world '{world.name}' has no built-in mission: give one with --mission FILE.csv")
    mission = load_mission(Path(world.builtin_mission))
    return Mission(mission.positions_xyz, mission.yaw_deg, mission.speed_mps, mission.lines, f"built-in mission of {world.name}")


def prepare(config: SimConfig, world=None, mission: Mission | None = None):
    """Load the world and mission, plan the reference and check its clearance.

    Returns:
        (world, mission, reference, planned minimum clearance).

    Raises:
        WorldError, MissionError: unknown world, bad or unsafe mission.
    """
    from tofslam.world import load_world

    if world is None:
        world = load_world(config.world)
    if mission is None:
        mission = resolve_mission(config, world)
    reference = plan_reference(mission, config.planner)
    planned = check_mission_clearance(mission, reference, world, config.planner)
    return world, mission, reference, planned


def simulate(
    config: SimConfig,
    out: Path,
    force: bool = False,
    *,
    world=None,
    mission: Mission | None = None,
    progress: ProgressFn | None = None,
    plot: bool = True,
) -> SimResult:
    """Simulate a flight and write its recording folder.

    Args:
        config: everything that defines the recording (see :class:`SimConfig`).
        out: recording folder to create.
        force: replace ``out`` if it exists.
        world: an already loaded ``tofslam.world.World`` (default: load ``config.world``).
        mission: waypoints to fly (default: ``config.mission`` or the world's built-in one).
        progress: optional ``progress(stage, done, total)`` callback.
        plot: write trajectory.png.

    Returns:
        The result with the summary figures, the flight log and the reference.

    Raises:
        OutputExistsError: ``out`` exists and not ``force`` (checked before any work).
        WorldError, MissionError, ConfigError: bad input; nothing is written.
    """
    from tofslam.geometry import ypr_from_wxyz
    from tofslam.io.bag import RecordingWriter, StaticTransform
    from tofslam.io.output import check_output_path, staged_output_dir
    from tofslam.sim.imu import simulate_imu_and_bias
    from tofslam.sim.lidar import DenseLidar, SweepPoses, lidar_static_transforms

    out = Path(out)
    check_output_path(out, force)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    world, mission, reference, planned_clearance = prepare(config, world, mission)
    timings["plan_s"] = time.perf_counter() - t0

    # One seed, three independent streams (numpy's SeedSequence): disturbances, IMU noise, and
    # LIDAR range noise, so switching one of them off does not change the others.
    seeds = np.random.SeedSequence(config.seed).spawn(3)
    rng_dist, rng_imu = np.random.default_rng(seeds[0]), np.random.default_rng(seeds[1])
    lidar_seed = int(seeds[2].generate_state(1)[0])

    t = time.perf_counter()
    fly_progress = None if progress is None else (lambda d, n: progress("fly", d, n))
    log = fly(
        reference,
        config.vehicle,
        config.controller,
        config.disturbances,
        config.physics_rate_hz,
        rng_dist,
        duration_s=config.duration_s,
        progress=fly_progress,
    )
    timings["dynamics_s"] = time.perf_counter() - t
    t = time.perf_counter()
    min_clearance = _check_flown_clearance(log, world, config, mission)
    timings["flown_check_s"] = time.perf_counter() - t
    t = time.perf_counter()

    imu, imu_bias = simulate_imu_and_bias(log, config.imu, rng_imu)
    gt_step = int(round(config.physics_rate_hz / config.ground_truth_rate_hz))
    ground_truth = log.trajectory(step=gt_step)
    fine = log.trajectory()
    end_ns = int(log.stamps_ns[-1])
    n_sweeps = int(end_ns * config.lidar.rate_hz // 1_000_000_000) + 1 if config.lidar.enabled else 0
    sweep_stamps = stamps_for(n_sweeps, config.lidar.rate_hz)
    sweep_stamps = sweep_stamps[sweep_stamps <= end_ns]
    if len(sweep_stamps):
        at = fine.interpolate(sweep_stamps)  # 1 ms apart: linear/slerp error is far below a micrometre
        poses = SweepPoses(at.stamps_ns, at.positions_xyz, at.rotations.as_matrix())
    else:
        poses = SweepPoses(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3, 3)))

    transforms = list(lidar_static_transforms()) if config.lidar.enabled else []
    if config.imu.frame_id != "base_link":
        transforms.insert(0, StaticTransform("base_link", config.imu.frame_id, np.zeros(3), np.array([1.0, 0, 0, 0])))

    ypr = np.degrees(ypr_from_wxyz(log.quats_wxyz))
    speed = np.linalg.norm(log.velocities_xyz, axis=1)
    distance = float(np.linalg.norm(np.diff(log.positions_xyz, axis=0), axis=1).sum())
    effective = config.model_copy(update={"mission": str(Path(config.mission).resolve()) if config.mission else None})

    timings["sensor_prep_s"] = time.perf_counter() - t
    t = time.perf_counter()
    with staged_output_dir(out, force) as tmp:
        # The side files (mesh, mission, config, plot) are written on a thread of their own while
        # this thread streams the bag: it waits on the bag's I/O queue often enough to share.
        side = _SideFiles(tmp, world, mission, effective, log, plot, imu_bias)
        side.start()
        try:
            bag_name = "bag" if config.format == "ros2" else "recording.bag"
            with RecordingWriter(tmp / bag_name, config.format) as writer:
                if transforms:
                    writer.write_tf_static(0, transforms)
                # IMU and ground truth go in between the clouds, up to each cloud's stamp: this
                # thread's Python work then overlaps the casting threads instead of preceding them.
                streams = _TimedStreams(writer, imu, ground_truth)
                if len(poses):
                    lidar = DenseLidar(_single_thread_caster(world), config.lidar, lidar_seed)
                    lidar_progress = None if progress is None else (lambda d, n: progress("lidar", d, n))
                    for topic, cloud in lidar.iter_clouds(poses, progress=lidar_progress):
                        if cloud.stamp_ns >= streams.next_flush_ns:
                            streams.write_until(cloud.stamp_ns)
                        writer.write_dense_cloud(topic, cloud)
                streams.write_until(None)
                counts = dict(writer.counts)
        finally:
            side.join()  # never leave the folder while the thread still writes into it
        side.raise_error()
        timings["lidar_and_bag_s"] = time.perf_counter() - t
        result = SimResult(
            out_dir=out,
            bag_path=out / bag_name,
            config=effective,
            world_name=world.name,
            mission=mission,
            duration_s=float(log.stamps_ns[-1] - log.stamps_ns[0]) * 1e-9,
            distance_m=distance,
            max_speed_mps=float(speed.max()),
            roll_range_deg=(float(ypr[:, 2].min()), float(ypr[:, 2].max())),
            pitch_range_deg=(float(ypr[:, 1].min()), float(ypr[:, 1].max())),
            min_clearance_m=min_clearance,
            planned_min_clearance_m=planned_clearance,
            message_counts=counts,
            rays_cast=len(poses) * 2 * 64 * 128,
            timings_s=timings,
            flight=log,
            reference=reference,
        )
        timings["total_s"] = time.perf_counter() - t0
        summary = result.summary() | {"timings_s": {k: round(v, 3) for k, v in timings.items()}}
        atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2) + "\n")
    return result


class _SideFiles(threading.Thread):
    """world.ply, mission.csv, config.yaml, vehicle.yaml, imu_bias.csv (with IMU noise) and trajectory.png, off the
    main thread."""

    def __init__(self, folder: Path, world, mission: Mission, config: SimConfig, log: FlightLog, plot: bool,
                 imu_bias: ImuBiasTrack | None = None) -> None:
        super().__init__(name="sim-side-files", daemon=True)
        self.args = (folder, world, mission, config, log, plot, imu_bias)
        self.error: BaseException | None = None

    def run(self) -> None:
        folder, world, mission, config, log, plot, imu_bias = self.args
        try:
            world.export(folder / "world.ply")
            atomic_write_text(folder / "mission.csv", mission.to_csv())
            atomic_write_text(folder / "config.yaml", model_to_yaml(config))
            atomic_write_text(folder / "vehicle.yaml", vehicle_yaml(config.vehicle))
            if imu_bias is not None:  # the biases in the IMU readings, to check an estimator's against
                atomic_write_text(folder / "imu_bias.csv", imu_bias.to_csv())
            if plot:
                from tofslam.sim.plot import plot_trajectory

                plot_trajectory(folder / "trajectory.png", world, log, mission, title=f"{world.name}: {mission.source}")
        except BaseException as exc:  # noqa: BLE001 - re-raised on the calling thread by raise_error()
            self.error = exc

    def raise_error(self) -> None:
        """Re-raise on the calling thread what went wrong on this one (after join())."""
        if self.error is not None:
            raise self.error


class _TimedStreams:
    """Writes the IMU samples and ground-truth poses in pieces (about a second each), in time order."""

    FLUSH_NS = 1_000_000_000

    def __init__(self, writer, imu, ground_truth) -> None:
        self.writer = writer
        self.imu = imu
        self.gt = ground_truth
        self.i_imu = 0
        self.i_gt = 0
        self.next_flush_ns = 0

    def write_until(self, stamp_ns: int | None) -> None:
        """Write everything stamped at or before ``stamp_ns`` (None: everything left)."""
        if stamp_ns is not None:
            self.next_flush_ns = stamp_ns + self.FLUSH_NS
        from tofslam.geometry import Trajectory
        from tofslam.io.bag import ImuSamples

        imu, gt = self.imu, self.gt
        j = len(imu) if stamp_ns is None else int(np.searchsorted(imu.stamps_ns, stamp_ns, side="right"))
        if j > self.i_imu:
            s = slice(self.i_imu, j)
            self.writer.write_imu(
                ImuSamples(
                    imu.stamps_ns[s],
                    imu.angular_velocity_xyz[s],
                    imu.linear_acceleration_xyz[s],
                    None if imu.orientation_wxyz is None else imu.orientation_wxyz[s],
                    imu.frame_id,
                    imu.angular_velocity_covariance,
                    imu.linear_acceleration_covariance,
                )
            )
            self.i_imu = j
        j = len(gt) if stamp_ns is None else int(np.searchsorted(gt.stamps_ns, stamp_ns, side="right"))
        if j > self.i_gt:
            s = slice(self.i_gt, j)
            self.writer.write_ground_truth(Trajectory(gt.stamps_ns[s], gt.positions_xyz[s], gt.quats_wxyz[s]))
            self.i_gt = j


def _single_thread_caster(world):
    """A caster for the LIDAR's own worker threads: the world's Embree scene, one thread per call.

    The LIDAR already keeps both cores busy with one batch of sweeps per thread; the world's
    default caster would also split every batch over its own pool, and the two pools fight
    (measured: 5.9 M rays/s end to end with the shared caster, 11.6 M with this one). An
    Embree scene answers concurrent queries from several threads, so one caster serves all.
    """
    from tofslam.world import RayCaster

    return RayCaster(world.vertices, world.faces, threads=1)


def _check_flown_clearance(log: FlightLog, world, config: SimConfig, mission: Mission) -> float:
    """Closest approach of the flown body to a surface; refuse a flight that hit the building.

    The reference keeps ``planner.clearance_m``; tracking error and gusts may eat into it by up
    to ``planner.flown_clearance_tolerance_m``.

    Raises:
        MissionError: the flown body left the building's air or came closer than allowed.
    """
    # samples at most path_check_step_m apart along the flown path
    v_max = float(np.linalg.norm(log.velocities_xyz, axis=1).max())
    step = max(1, int(config.planner.path_check_step_m * config.physics_rate_hz / max(v_max, 1e-6)))
    idx = np.unique(np.append(np.arange(0, len(log), step), len(log) - 1))
    pts = log.positions_xyz[idx]
    stamps = log.stamps_ns[idx]
    free = np.asarray(world.is_free(pts), dtype=bool)
    clear = np.where(free, np.asarray(world.clearance_m(pts), dtype=np.float64), -1.0)
    k = int(np.argmin(clear))
    limit = config.planner.clearance_m - config.planner.flown_clearance_tolerance_m
    if clear[k] < limit:
        x, y, z = pts[k]
        what = "left the building's air" if clear[k] < 0 else f"came within {clear[k]:.3f} m of a surface"
        raise MissionError(
            f"{mission.source}: the flown path {what} at t = {stamps[k] * 1e-9:.2f} s ({x:.2f}, {y:.2f}, {z:.2f}); "
            f"allowed {max(limit, 0.0):.3f} m (planner.clearance_m {config.planner.clearance_m:g} minus "
            f"flown_clearance_tolerance_m {config.planner.flown_clearance_tolerance_m:g}); lower the speed or add waypoints"
        )
    return float(clear[k]) if math.isfinite(clear[k]) else float("inf")
