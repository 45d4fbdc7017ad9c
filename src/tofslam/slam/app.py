"""The slam stage: a recording in, a run folder out (``run_slam``).

Reads the IMU and either the sparse ``/tof/points`` readings or the dense LIDAR clouds, picks
the sensor-mode family's defaults, runs :class:`tofslam.slam.slam2d.Slam2D` and writes the run
folder of ARCHITECTURE.md: trajectory.tum, map.pgm/yaml/png, config.yaml, layout.yaml,
recording.txt, log.txt, quality.csv, matches.csv, closures.csv, and (when the recording has ground truth) the evaluation.
"""

from __future__ import annotations

import csv
import io
import math
import shutil
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tofslam.config import atomic_write_text, model_to_yaml
from tofslam.errors import SlamError, TofslamError
from tofslam.geometry import Trajectory
from tofslam.io.tum import format_stamp_s
from tofslam.slam.config import SlamConfig, load_user_config, resolve_config
from tofslam.slam.diagnostics import InputReport, analyse_imu, analyse_tof, heading_drift
from tofslam.slam.imu import rest_gyro_bias, run_attitude_filter
from tofslam.slam.ins import STATE_COLUMNS, InertialNavigator, InsNoise
from tofslam.slam.local_builder import compose, wrap_angle
from tofslam.sensors.kernels import STATUS_SIGMA_FAIL
from tofslam.slam.readings import (
    RangeRays,
    dense_cloud_rays,
    estimate_reach,
    iter_cycles,
    mode_reaches,
    sigma_fail_dropped,
    tof_rays,
)
from tofslam.slam.slam2d import Slam2D, SlamOutput

Progress = Callable[[float], None]


@dataclass(frozen=True)
class SlamResult:
    """Outcome of a SLAM run.

    Attributes:
        run_dir: the run folder (None when no output was requested).
        family: the config family used.
        config: the effective config.
        output: the core's output (trajectory, map, nodes).
        flight_duration_s: span of the data processed; processing_s: wall time of the SLAM itself
            (reading the bag excluded); realtime_factor: flight_duration_s / processing_s.
        low_quality_share, degenerate_share: shares of nodes flagged.
        report: what the inputs looked like (log.txt).
        metrics: the evaluation result when the recording had ground truth, else None.
    """

    run_dir: Path | None
    family: str
    config: SlamConfig
    output: SlamOutput
    flight_duration_s: float
    processing_s: float
    read_s: float
    realtime_factor: float
    low_quality_share: float
    degenerate_share: float
    report: InputReport
    metrics: Any = None
    files: dict[str, str] = field(default_factory=dict)

    @property
    def trajectory(self) -> Trajectory:
        return self.output.trajectory


def _detect_family_tof(tof) -> str:
    zones = int(tof.zone.max()) + 1 if len(tof) else 1
    return "multizone" if zones >= 9 else "sparse"


def _config_for(config, family: str) -> SlamConfig:
    if config is None:
        return resolve_config(None, family)
    if isinstance(config, SlamConfig):
        if config.family != "auto":
            return config
        return resolve_config(config.model_dump(mode="json", exclude_defaults=True), family)
    if isinstance(config, dict):
        return resolve_config(config, family)
    data, source, lines = load_user_config(Path(config))
    return resolve_config(data, family, source, lines)


class _Inputs:
    """Uniform access to a bag recording or an in-memory synthetic flight."""

    def __init__(self, recording) -> None:
        from tofslam.slam.synthetic import SyntheticFlight

        self.synthetic = isinstance(recording, SyntheticFlight)
        if self.synthetic:
            self.rec = recording
            self.source = "synthetic flight (in memory)"
            self.folder = None
            return
        from tofslam.io.bag import Recording, open_recording

        self.rec = recording if isinstance(recording, Recording) else open_recording(Path(recording))
        self.folder = self.rec.folder
        self.source = str((self.rec.folder or self.rec.bag_path).resolve())

    def has_imu(self) -> bool:
        if self.synthetic:
            return self.rec.imu is not None and len(self.rec.imu) > 0
        from tofslam.io.bag import TOPIC_IMU

        return self.rec.count(TOPIC_IMU) > 0

    def imu(self):
        return self.rec.imu if self.synthetic else self.rec.imu()

    def has_tof(self) -> bool:
        if self.synthetic:
            return self.rec.tof is not None
        from tofslam.io.bag import TOPIC_TOF

        return self.rec.count(TOPIC_TOF) > 0

    def has_dense(self) -> bool:
        if self.synthetic:
            return self.rec.dense is not None
        from tofslam.io.bag import TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP

        return self.rec.count(TOPIC_LIDAR_TOP) > 0 or self.rec.count(TOPIC_LIDAR_BOTTOM) > 0

    def dense_topics_and_count(self) -> tuple[list[str], int]:
        if self.synthetic:
            return sorted({t for t, _ in self.rec.dense}), len(self.rec.dense)
        from tofslam.io.bag import TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP

        topics = [t for t in (TOPIC_LIDAR_TOP, TOPIC_LIDAR_BOTTOM) if self.rec.count(t) > 0]
        return topics, sum(self.rec.count(t) for t in topics)

    def iter_dense(self, topics):
        return iter(self.rec.dense) if self.synthetic else self.rec.iter_dense_clouds(topics)

    def tof(self):
        return self.rec.tof if self.synthetic else self.rec.tof_points()

    def tf_static(self) -> dict:
        return self.rec.tf_static if self.synthetic else self.rec.tf_static()

    def beside(self, name: str) -> Path | None:
        """A file saved beside the recording by an earlier stage, or None (no folder, no file)."""
        if self.folder is None:  # a synthetic flight, or a bare bag path
            return None
        path = Path(self.folder) / name
        return path if path.is_file() else None

    def layout(self, report: InputReport):
        """The sensor layout saved beside the recording (``layout.yaml``), or None."""
        from tofslam.errors import TofslamError
        from tofslam.sensors.layout import load_layout

        path = self.beside("layout.yaml")
        if path is None:
            return None
        try:
            return load_layout(path)
        except TofslamError as exc:
            report.warn(f"{path}: not used ({exc})")
            return None

    def reading_model(self) -> str | None:
        """The zone reading model of the emulation that wrote the recording (its ``config.yaml``),
        or None (no emulation settings beside it: real hardware, a bare bag, a synthetic flight)."""
        from tofslam.config import load_yaml_model
        from tofslam.emulate import EmulateConfig
        from tofslam.errors import TofslamError

        path = self.beside("config.yaml")
        if path is None:
            return None
        try:
            return load_yaml_model(EmulateConfig, path).model
        except TofslamError:  # another stage's config.yaml (a simulated flight's): not an emulation
            return None

    def ground_truth(self) -> Trajectory | None:
        return self.rec.ground_truth if self.synthetic else self.rec.ground_truth()

    def topics_text(self) -> str:
        if self.synthetic:
            return "synthetic"
        return ", ".join(sorted(self.rec.topics)) or "none"


def _rotor_drag(inp: _Inputs, cfg: SlamConfig, report: InputReport) -> float | None:
    """The drag coefficient for rotor-drag aiding: the config's, else vehicle.yaml's, else None (off)."""
    c = cfg.imu
    if not c.rotor_drag:
        return None
    if c.rotor_drag_per_s is not None:
        report.lines.append(f"rotor drag {c.rotor_drag_per_s:.3g} 1/s (imu.rotor_drag_per_s)")
        return c.rotor_drag_per_s
    path = inp.beside("vehicle.yaml")
    if path is None:
        report.lines.append("rotor drag aiding off: no imu.rotor_drag_per_s and no vehicle.yaml beside the recording")
        return None
    from tofslam.errors import TofslamError
    from tofslam.sim.vehicle import read_rotor_drag

    try:
        mu = read_rotor_drag(path)
    except TofslamError as exc:
        report.warn(f"{path}: not used, rotor drag aiding off ({exc})")
        return None
    report.lines.append(f"rotor drag {mu:.3g} 1/s ({path.name})")
    return mu


def _navigator(imu, cfg: SlamConfig, report: InputReport, drag_per_s: float | None = None) -> InertialNavigator:
    c = cfg.imu
    gyro_n, accel_n = c.gyro_noise_density_rad_s_sqrt_hz, c.accel_noise_density_m_s2_sqrt_hz
    if c.use_message_covariance and len(imu) > 1:
        rate = (len(imu) - 1) / max((imu.stamps_ns[-1] - imu.stamps_ns[0]) * 1e-9, 1e-9)
        # Message covariance = density^2 x rate (discrete white noise); zero means unknown.
        for name, cov in (("gyro", imu.angular_velocity_covariance), ("accel", imu.linear_acceleration_covariance)):
            if cov is not None and float(np.trace(cov)) > 0:
                density = math.sqrt(float(np.trace(cov)) / 3.0 / rate)
                if name == "gyro":
                    gyro_n = density
                else:
                    accel_n = density
                report.lines.append(f"{name} noise density {density:.3g} from the IMU messages' covariance")
    noise = InsNoise(
        gyro_noise=gyro_n, gyro_bias_walk=c.gyro_bias_walk_rad_s2_sqrt_hz, accel_noise=accel_n,
        accel_bias_walk=c.accel_bias_walk_m_s3_sqrt_hz, initial_velocity_sigma=c.initial_velocity_sigma_mps,
        initial_tilt_sigma=math.radians(c.initial_tilt_sigma_deg), initial_gyro_bias_sigma=c.initial_gyro_bias_sigma_rad_s,
        initial_accel_bias_sigma=c.initial_accel_bias_sigma_mps2, gap_accel_sigma=c.gap_accel_sigma_mps2,
        gap_rate_sigma=c.gap_rate_sigma_rad_s, vertical_velocity_sigma=c.vertical_velocity_sigma_mps,
        rotor_drag_per_s=drag_per_s, rotor_drag_sigma=c.rotor_drag_sigma_mps2, rotor_drag_window_s=c.rotor_drag_window_s,
        map_yaw_sigma=math.radians(c.map_yaw_sigma_deg), map_yaw_time_s=c.map_yaw_time_s,
        wind_sigma=c.wind_sigma_mps or 0.0, wind_time_s=c.wind_time_s, level_ties_accel_bias=c.level_ties_accel_bias,
    )
    return InertialNavigator(imu.stamps_ns, imu.angular_velocity_xyz, imu.linear_acceleration_xyz, noise, c.max_gap_s,
                             c.level_window_s)


def _attitude(imu, cfg: SlamConfig, report: InputReport, inp: _Inputs):
    c = cfg.imu
    if c.estimator == "ins":
        return _navigator(imu, cfg, report, _rotor_drag(inp, cfg, report))
    bias = rest_gyro_bias(imu.stamps_ns, imu.angular_velocity_xyz, imu.linear_acceleration_xyz, c.rest_bias_window_s,
                          c.rest_max_rate_rad_s, c.rest_max_accel_std_mps2)
    if bias is not None:
        report.lines.append(f"gyro bias at rest (first {c.rest_bias_window_s:g} s): "
                            + ", ".join(f"{b:.5f}" for b in bias) + " rad/s, subtracted")
    elif c.rest_bias_window_s > 0:
        report.lines.append(f"the drone was not at rest in the first {c.rest_bias_window_s:g} s: gyro bias not estimated")
    return run_attitude_filter(imu.stamps_ns, imu.angular_velocity_xyz, imu.linear_acceleration_xyz,
                               c.gravity_time_constant_s, c.max_accel_deviation_ratio, c.max_gap_s, bias)


def _compile_apart(family: str, report: InputReport) -> None:
    from tofslam.slam.warmup import ensure_compiled

    if ensure_compiled(family):
        report.lines.append(f"compiled the {family} family's kernels in a child process first (their cache was cold)")


def _run_sparse(inp: _Inputs, config, report: InputReport, progress: Progress | None, live=None, compile_apart=False):
    t_read = time.perf_counter()
    tof = inp.tof()
    imu = inp.imu()
    tf = inp.tf_static()
    read_s = time.perf_counter() - t_read
    if len(tof) == 0:
        raise SlamError(f"{inp.source}: /tof/points holds no zone readings")
    family = _detect_family_tof(tof)
    cfg = _config_for(config, family)
    if compile_apart:
        _compile_apart(cfg.family, report)
    t_start = time.perf_counter()
    t0 = int(min(tof.stamps_ns[0], imu.stamps_ns[0]))
    t_end = int(max(tof.stamps_ns[-1], imu.stamps_ns[-1]))
    analyse_imu(imu.stamps_ns, cfg.imu.max_gap_s, t0, report)
    analyse_tof(tof, t0, t_end, report)
    reach = estimate_reach(tof.ranges_m, tof.status == 0, cfg.filter.free_space_reach_m, cfg.filter.max_hit_range_m,
                           cfg.filter.drop_reach_smear_m)
    report.lines.append(
        f"no-target readings add free space to {reach.reach_m:.3f} m; valid readings at or beyond "
        f"{reach.max_hit_range_m:.3f} m count as no target ({reach.clamped_share * 100:.1f} % of valid readings sit at "
        f"the largest range)"
    )
    if np.isfinite(reach.smear_from_m):
        report.lines.append(
            f"valid readings from {reach.smear_from_m:.2f} m on are dropped ({reach.smear_share * 100:.1f} % of valid "
            f"readings): the last {cfg.filter.drop_reach_smear_m:.2f} m below the largest holds {reach.smear_ratio:.1f}x "
            f"the readings of the band before it, a smear of zone cones averaging across the reach"
        )
    elif cfg.filter.drop_reach_smear_m is not None and np.isfinite(reach.smear_ratio):
        report.lines.append(f"no smear toward the reach (the last {cfg.filter.drop_reach_smear_m:.2f} m holds "
                            f"{reach.smear_ratio:.2f}x the readings of the band before it)")
    sensor_limits = None
    if cfg.filter.cut_at_mode_reach:
        if inp.reading_model() == "thesis":
            # The thesis's reading model is exact up to the max distance: nothing to cut (and the
            # layout is not read).
            report.lines.append("readings emulated with the thesis model (config.yaml beside the recording): exact up to "
                                "their max range, so readings beyond the mode's reach are kept as hits")
        elif (layout := inp.layout(report)) is not None:
            share = cfg.filter.mode_reach_hit_share
            sensor_limits = mode_reaches(layout, share)
            text = ", ".join(f"{v:.2f} m" for v in sorted(set(sensor_limits.values())))
            report.lines.append(f"valid readings at or beyond {share:g} of the mode's reach ({text}, layout.yaml) count "
                                f"as no target")
        else:
            report.lines.append("no usable layout.yaml beside the recording: readings beyond the modes' reach are kept as hits")
    if cfg.filter.sigma_fail_hits:
        n_sf = int(np.sum((tof.status == STATUS_SIGMA_FAIL) & np.isfinite(tof.ranges_m)))
        report.lines.append(f"{n_sf} readings of status 1 (sigma fail) with a range are hits (filter.sigma_fail_hits)")
        if (share := cfg.filter.sigma_fail_reach_share) is not None:
            n_far = sigma_fail_dropped(tof, reach, sensor_limits, share)
            report.lines.append(f"  but {n_far} of them, at or beyond {share:g} of their sensor's hit limit, are dropped "
                                f"(filter.sigma_fail_reach_share)")
    rays, missing = tof_rays(tof, tf, reach, cfg.filter.min_range_m, sensor_limits, cfg.filter.sigma_fail_hits,
                              cfg.filter.sigma_fail_reach_share)
    if missing:
        report.warn(f"no tf_static frame tof_NN for sensors {missing}: their mount point is taken as base_link's origin")
    n_hits = int(rays.is_hit.sum())
    if n_hits == 0:
        raise SlamError(f"{inp.source}: no valid range readings (every reading has no target or is out of range)")
    track = _attitude(imu, cfg, report, inp)
    inside = (rays.stamps_ns >= imu.stamps_ns[0]) & (rays.stamps_ns <= imu.stamps_ns[-1])
    if not np.all(inside):
        report.warn(f"{int(np.sum(~inside))} readings outside the IMU's time span were skipped")
        rays = rays.take(inside)
    n_zones = int(tof.zone.max()) + 1
    side = int(round(n_zones**0.5))
    slam = Slam2D(cfg, track, side if side * side == n_zones else None)
    # Cycles are cut lazily: a list of every cycle's copy doubled the run's memory (112 MB on a
    # 13-sensor 4x4 30 Hz flight).
    n_cycles = len(np.unique(rays.cycle_ns))
    for i, cyc in enumerate(iter_cycles(rays)):
        node = slam.add_cycle(cyc)
        if live is not None and node is not None:
            live.on_node(slam, node)
        if progress is not None and i % 50 == 0:
            progress(i / max(n_cycles, 1))
    out = slam.finish()
    if progress is not None:
        progress(1.0)
    span = (rays.stamps_ns[-1] - rays.stamps_ns[0]) * 1e-9 if len(rays) else 0.0
    return cfg, out, float(span), time.perf_counter() - t_start, read_s


def _run_dense(inp: _Inputs, config, report: InputReport, progress: Progress | None, live=None, compile_apart=False):
    cfg = _config_for(config, "dense")
    if compile_apart:
        _compile_apart(cfg.family, report)
    t_read = time.perf_counter()
    imu = inp.imu()
    tf = inp.tf_static()
    read_s = time.perf_counter() - t_read
    analyse_imu(imu.stamps_ns, cfg.imu.max_gap_s, int(imu.stamps_ns[0]), report)
    track = _attitude(imu, cfg, report, inp)
    topics, total = inp.dense_topics_and_count()
    frames: dict[str, np.ndarray] = {}
    slam = Slam2D(cfg, track)
    pending: list[RangeRays] = []
    pending_stamp = None
    reach = cfg.filter.free_space_reach_m
    first_ns = last_ns = None
    n_hits = 0
    processing = 0.0
    t_io = time.perf_counter()
    for i, (_topic, cloud) in enumerate(inp.iter_dense(topics)):
        t_c = time.perf_counter()
        read_s += t_c - t_io
        if cloud.stamp_ns < imu.stamps_ns[0] or cloud.stamp_ns > imu.stamps_ns[-1]:
            t_io = time.perf_counter()
            continue
        if cloud.frame_id not in frames:
            st = tf.get(cloud.frame_id)
            if st is None:
                report.warn(f"no tf_static frame for {cloud.frame_id}: taken as base_link")
                frames[cloud.frame_id] = np.eye(4)
            else:
                frames[cloud.frame_id] = st.matrix()
        if reach is None:
            # The reach of the LIDAR: where rays without a return are put (Gazebo convention).
            no_ret = ~np.isfinite(cloud.ranges_m)
            if np.any(no_ret):
                reach = float(np.median(np.linalg.norm(cloud.points_xyz[no_ret], axis=-1)))
            else:
                reach = float(np.nanmax(cloud.ranges_m)) + 1e-3
            report.lines.append(f"dense LIDAR reach {reach:.2f} m")
        max_hit = min(reach, cfg.filter.max_hit_range_m or np.inf)
        tilt = track.tilt_at(np.array([cloud.stamp_ns]))[0]
        rays = dense_cloud_rays(cloud, frames[cloud.frame_id], tilt, cfg.filter.min_z_m, cfg.filter.max_z_m,
                                cfg.filter.min_range_m, max_hit)
        n_hits += int(rays.is_hit.sum())
        first_ns = cloud.stamp_ns if first_ns is None else first_ns
        last_ns = cloud.stamp_ns
        if pending_stamp is not None and cloud.stamp_ns != pending_stamp and pending:
            node = slam.add_cycle(RangeRays.concatenate(pending))
            if live is not None and node is not None:
                live.on_node(slam, node)
            pending = []
        pending.append(rays)
        pending_stamp = cloud.stamp_ns
        if progress is not None and i % 100 == 0:
            progress(i / max(total, 1))
        t_io = time.perf_counter()
        processing += t_io - t_c
    t_c = time.perf_counter()
    if pending:
        slam.add_cycle(RangeRays.concatenate(pending))
    if n_hits == 0:
        raise SlamError(f"{inp.source}: no LIDAR ray hit anything within the z band and range limits")
    out = slam.finish()
    processing += time.perf_counter() - t_c
    if progress is not None:
        progress(1.0)
    span = (last_ns - first_ns) * 1e-9 if first_ns is not None else 0.0
    return cfg, out, float(span), processing, read_s


def _quality_csv(out: SlamOutput) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", "x", "y", "yaw", "score", "degeneracy_ratio", "degenerate", "low_quality", "flags",
                "correlative", "n_hits", "n_free", "map_conflict", *STATE_COLUMNS])
    blank = [""] * len(STATE_COLUMNS)
    for n, p in zip(out.nodes, out.poses_xy_yaw):
        nav = blank if n.navigator is None else [f"{v:.6g}" for v in n.navigator]
        w.writerow([
            format_stamp_s(n.stamp_ns), f"{p[0]:.4f}", f"{p[1]:.4f}", f"{p[2]:.5f}",
            "" if np.isnan(n.score) else f"{n.score:.4f}",
            "" if np.isnan(n.degeneracy_ratio) else f"{n.degeneracy_ratio:.4f}",
            int(n.degenerate), int(n.low_quality), "|".join(n.flags), int(n.used_correlative),
            len(n.scan.hits_xy), len(n.scan.free_ends_xy), "" if np.isnan(n.map_conflict) else f"{n.map_conflict:.3f}", *nav,
        ])
    return buf.getvalue()


MATCH_COLUMNS = ["t", "node", "local_x", "local_y", "local_yaw", "match_x", "match_y", "match_yaw",
                 "match_var_x", "match_cov_xy", "match_var_y", "match_var_yaw", "pred_x", "pred_y", "pred_yaw",
                 "pred_var_x", "pred_cov_xy", "pred_var_y", "pred_var_yaw", "n_points", "degenerate", "flags"]


def _matches_csv(out: SlamOutput) -> str:
    """One row per matched node, local frame: the match as fused and the navigator's prediction."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(MATCH_COLUMNS)
    for n in out.nodes:
        m = n.match
        if m is None:
            continue
        C, P = m.covariance, m.prediction_covariance
        pred = ([""] * 7 if m.prediction is None else
                [*(f"{v:.6f}" for v in m.prediction), *(f"{v:.6g}" for v in (P[0, 0], P[0, 1], P[1, 1], P[2, 2]))])
        w.writerow([
            format_stamp_s(n.stamp_ns), n.index,
            *(f"{v:.6f}" for v in n.pose_local), *(f"{v:.6f}" for v in m.pose),
            *(f"{v:.6g}" for v in (C[0, 0], C[0, 1], C[1, 1], C[2, 2])), *pred,
            m.n_points, int(n.degenerate), "|".join(n.flags),
        ])
    return buf.getvalue()


CLOSURE_COLUMNS = ["t", "node", "submap", "submap_first_node", "submap_last_node", "origin_x", "origin_y",
                   "origin_yaw", "rel_x", "rel_y", "rel_yaw", "correction_m", "correction_yaw_deg", "score",
                   "residual_m", "accepted", "weak_dir_deg", "weak_sigma_m", "left_out"]


def _closures_csv(out: SlamOutput) -> str:
    """One row per loop closure in the final graph: the node's pose in the submap's frame as matched
    (the frame is the local one moved to the submap's origin), how far that moves the node from its
    local pose (the correction the closure asks for), what the optimized graph made of it, and with
    ``loop_closure.weak_direction_from`` the direction its match constrained least (degrees, submap
    frame) and its sigma along it; ``left_out`` 1 when its stretch's consensus left it out of the
    last optimization (``loop_closure.final_consensus_m``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CLOSURE_COLUMNS)
    for c in out.closures:
        n = out.nodes[c.node]
        implied = compose(c.submap_origin, c.relative_pose)
        w.writerow([
            format_stamp_s(n.stamp_ns), c.node, c.submap, c.submap_first_node, c.submap_last_node,
            *(f"{v:.6f}" for v in c.submap_origin), *(f"{v:.6f}" for v in c.relative_pose),
            f"{math.hypot(*(implied[:2] - n.pose_local[:2])):.4f}",
            f"{math.degrees(wrap_angle(float(implied[2] - n.pose_local[2]))):.4f}",
            f"{c.score:.4f}", f"{c.residual_m:.4f}", int(c.accepted),
            *(("", "") if c.weak_direction is None or c.weak_sigma_m is None else
              (f"{math.degrees(math.atan2(c.weak_direction[1], c.weak_direction[0])):.2f}", f"{c.weak_sigma_m:.4f}")),
            int(c.left_out),
        ])
    return buf.getvalue()


def _low_quality_stretches(out: SlamOutput, t0: int) -> list[str]:
    lines = []
    flags = np.array([n.low_quality for n in out.nodes])
    stamps = np.array([n.stamp_ns for n in out.nodes])
    i = 0
    while i < len(flags):
        if flags[i]:
            j = i
            while j + 1 < len(flags) and flags[j + 1]:
                j += 1
            reasons = sorted({f for n in out.nodes[i : j + 1] for f in n.flags})
            lines.append(f"low tracking quality {(stamps[i] - t0) * 1e-9:.2f}-{(stamps[j] - t0) * 1e-9:.2f} s "
                         f"({j - i + 1} nodes: {', '.join(reasons)})")
            i = j + 1
        else:
            i += 1
    return lines


def run_slam(
    recording,
    config: SlamConfig | Path | dict | None = None,
    out_dir: Path | None = None,
    force: bool = False,
    progress: Progress | None = None,
    evaluate_ground_truth: bool = True,
    dim: str = "2d",
    live: str | None = None,
    compile_apart: bool = False,
) -> SlamResult:
    """Run the 2D SLAM on a recording and (if ``out_dir``) write a run folder.

    Args:
        recording: recording folder or bag path, an open :class:`tofslam.io.bag.Recording`, or a
            :class:`tofslam.slam.synthetic.SyntheticFlight`.
        config: a SlamConfig, a YAML path or a dict of the keys to change (merged over the
            family's defaults), or None for the defaults of the family found in the recording.
        out_dir: run folder to create (written under a temporary name, renamed at the end).
        force: replace an existing run folder.
        progress: called with the share of the input processed (0..1).
        evaluate_ground_truth: evaluate at once when the recording has ground truth.
        dim: "2d" (only 2D is implemented).
        live: stream the run to rerun: ``spawn`` (open the viewer), a ``.rrd`` path to save, or a
            viewer URL (:mod:`tofslam.slam.live`; needs rerun-sdk).
        compile_apart: when the numba kernels of the run's family are not cached yet, compile
            them first in a child process (:mod:`tofslam.slam.warmup`), so this process does not
            carry the compiler's memory (the commands set it; a library call compiles in place).

    Raises:
        SlamError: no IMU, no range data, no valid reading; 3D requested.
        ConfigError: invalid config. BagError: unreadable recording. OutputExistsError.
    """
    if dim != "2d":
        raise SlamError(
            f"--dim {dim}: 3D SLAM is not implemented yet (use --dim 2d)" if dim.lower() == "3d"
            else f"--dim '{dim}': expected 2d or 3d")
    if out_dir is not None:
        from tofslam.io.output import check_output_path

        check_output_path(Path(out_dir), force)
    live_view = None
    if live is not None:
        from tofslam.slam.live import RerunLive

        live_view = RerunLive(str(live))  # checks the target and the SDK before any work
    inp = _Inputs(recording)
    if not inp.has_imu():
        raise SlamError(f"{inp.source}: no IMU data on /imu (topics: {inp.topics_text()}); the 2D SLAM needs the IMU")
    report = InputReport()
    report.lines.append(f"recording: {inp.source}")
    if not (inp.has_tof() or inp.has_dense()):
        raise SlamError(f"{inp.source}: no range data (/tof/points or /lidar/top, /lidar/bottom); topics: {inp.topics_text()}")
    if live_view is not None:
        live_view.start()
    try:
        if inp.has_tof():
            cfg, out, span, proc_s, read_s = _run_sparse(inp, config, report, progress, live_view, compile_apart)
            kind = "sparse (/tof/points)"
        else:
            cfg, out, span, proc_s, read_s = _run_dense(inp, config, report, progress, live_view, compile_apart)
            kind = "dense (/lidar/top, /lidar/bottom)"
    except BaseException:
        if live_view is not None:
            live_view.abort()
        raise
    if live_view is not None:
        live_view.finish(out)
    nodes = out.nodes
    low = float(np.mean([n.low_quality for n in nodes]))
    deg = float(np.mean([n.degenerate for n in nodes]))
    t0 = int(nodes[0].stamp_ns)
    report.lines.insert(1, f"input: {kind}; config family: {cfg.family}")
    report.lines.append(
        f"SLAM: {len(nodes)} nodes, {out.n_submaps} submaps, {out.n_loop_closures} loop closures "
        f"from {out.n_searches} searches, {out.n_optimizations} optimizations"
        + (f"; {n_left} closures of untied stretches left out of the last optimization (they disagree with "
           f"their stretch's consensus)" if (n_left := sum(c.left_out for c in out.closures)) else "")
    )
    unverified = float(np.mean([n.flags == ["unverified"] for n in nodes]))
    conflicts = int(sum("map_conflict" in n.flags for n in nodes))
    open_drift = int(sum("open_drift" in n.flags for n in nodes))
    thin = float(np.mean([n.flags == ["thin"] for n in nodes]))
    report.lines.append(f"nodes low quality: {low * 100:.1f} % ({unverified * 100:.1f} % only 'unverified': after a "
                        f"low-quality stretch or a map conflict, not yet tied back to the earlier map; {thin * 100:.1f} % "
                        f"only 'thin': after a stretch of matches on few hits), degenerate "
                        f"(corridor-like): {deg * 100:.1f} %; {conflicts} nodes in conflict with an older submap; "
                        f"{open_drift} nodes far along open directions since the last anchor ('open_drift')")
    _report_heading(out, report)
    report.lines.extend(_low_quality_stretches(out, t0))
    rtf = span / proc_s if proc_s > 0 else float("inf")
    report.lines.append(f"processed {span:.1f} s of data in {proc_s:.2f} s ({rtf:.1f}x real time; reading {read_s:.2f} s)")
    result = SlamResult(None, cfg.family, cfg, out, span, proc_s, read_s, rtf, low, deg, report)
    if out_dir is None:
        return result
    return _write_run(result, inp, Path(out_dir), force, evaluate_ground_truth)


def _report_heading(out: SlamOutput, report: InputReport) -> None:
    """Log the heading the loop closures had to correct, against the navigator's z-gyro-bias sigma.

    With a navigator it also logs the flight's z-gyro bias as the run measured it: the navigator's
    mean estimate plus the bias it missed (minus the fitted rate), for a gyro calibration. Measured
    against the simulator's mean bias (the 14 multizone rows): 0.86e-4 rad/s RMS on office-c's 25
    runs and 0.75e-4 on thesis-2d-physical's 42, where the navigator's mean estimate alone was 6.7e-4
    and 4.3e-4 off (the simulator's turn-on bias: 8.7e-4).
    """
    nodes = out.nodes
    drift = heading_drift(np.array([n.stamp_ns for n in nodes], np.int64), np.array([n.pose_local[2] for n in nodes]),
                          out.poses_xy_yaw[:, 2])
    if drift is None:
        return
    report.values.update(heading_drift_deg_s=math.degrees(drift.rate_rad_s), heading_correction_deg=math.degrees(drift.net_rad))
    line = (f"heading: the pose graph turned the local trajectory by {math.degrees(drift.net_rad):+.1f} deg over "
            f"{drift.span_s:.0f} s ({math.degrees(drift.rate_rad_s):+.4f} deg/s fitted)")
    nav = nodes[-1].navigator
    if nav is None:
        report.lines.append(line)
        return
    sd = float(nav[STATE_COLUMNS.index("sd_gyro_bias_z_rad_s")])
    ratio = abs(drift.rate_rad_s) / sd if sd > 0 else float("inf")
    k = STATE_COLUMNS.index("gyro_bias_z_rad_s")
    est = float(np.mean([n.navigator[k] for n in nodes if n.navigator is not None]))
    flight_bias = est - drift.rate_rad_s
    report.values["z_gyro_bias_rad_s"] = flight_bias
    report.lines.append(line + f"; as a z-gyro bias the navigator missed, {ratio:.1f} times its stated sigma ({sd:.2g} rad/s)")
    report.lines.append(f"z-gyro bias over the flight: {flight_bias:+.2e} rad/s (the navigator's mean estimate {est:+.2e} "
                        f"plus the bias it missed)")
    if ratio > 3.0:
        report.warn(f"the local heading drifted at {math.degrees(drift.rate_rad_s):+.4f} deg/s against the loop closures, "
                    f"{ratio:.0f} sigma of the navigator's z-gyro bias: its bias estimate was off, and the local maps "
                    "turned with it until loop closures turned them back")


def _write_run(result: SlamResult, inp: _Inputs, out_dir: Path, force: bool, evaluate_ground_truth: bool) -> SlamResult:
    from tofslam.io.output import staged_output_dir

    files: dict[str, str] = {}
    metrics = None
    out = result.output
    with staged_output_dir(out_dir, force) as tmp:
        from tofslam.io.maps import write_occupancy_map
        from tofslam.io.tum import write_tum

        write_tum(tmp / "trajectory.tum", out.trajectory)

        write_occupancy_map(tmp / "map", out.map_probability, out.map_resolution_m, out.map_origin_xy)
        atomic_write_text(tmp / "config.yaml", model_to_yaml(result.config))
        if (saved_layout := inp.beside("layout.yaml")) is not None:
            shutil.copyfile(saved_layout, tmp / "layout.yaml")
        atomic_write_text(tmp / "recording.txt", inp.source + "\n")
        atomic_write_text(tmp / "quality.csv", _quality_csv(out))
        atomic_write_text(tmp / "matches.csv", _matches_csv(out))
        atomic_write_text(tmp / "closures.csv", _closures_csv(out))
        gt = inp.ground_truth() if evaluate_ground_truth else None
        log_lines = list(result.report.lines)
        atomic_write_text(tmp / "log.txt", "\n".join(log_lines) + "\n")
    # Evaluate the finished run folder (so metrics.json names the real folder); evaluate writes
    # its own files atomically, and the SLAM outputs are already complete if it fails.
    if gt is not None:
        metrics, lines = _evaluate_into(out_dir, gt)
        log_lines.extend(lines)
        atomic_write_text(out_dir / "log.txt", "\n".join(log_lines) + "\n")
    files = {p.name: str(out_dir / p.name) for p in sorted(out_dir.iterdir())}
    return SlamResult(out_dir, result.family, result.config, out, result.flight_duration_s, result.processing_s,
                      result.read_s, result.realtime_factor, result.low_quality_share, result.degenerate_share,
                      result.report, metrics, files)


def _evaluate_into(run_dir: Path, gt: Trajectory) -> tuple[Any, list[str]]:
    """Evaluate ``run_dir`` against ``gt`` with tofslam.evaluate: (result or None, log lines)."""
    try:
        from tofslam.evaluate import evaluate
    except ImportError:
        return None, ["ground truth present but tofslam.evaluate is not available: not evaluated"]
    try:
        metrics = evaluate(run_dir, ground_truth=gt, dim="2d")
    except TofslamError as exc:
        return None, [f"evaluation failed: {exc}"]
    th = metrics.thesis
    ate = metrics.standard.ate_se3_m
    ate_txt = f"{ate.rmse * 100:.1f} cm" if ate is not None else "n/a"
    return metrics, [
        f"evaluation: thesis cumulated RMS {th.cumulated_rms_error_m * 100:.1f} cm "
        f"(x {th.rms_error_x_m * 100:.1f}, y {th.rms_error_y_m * 100:.1f}); ATE {ate_txt}"
    ]


def peak_memory_of(fn: Callable[[], Any]) -> tuple[Any, float]:
    """Run ``fn`` under tracemalloc; return (its result, peak traced MB)."""
    tracemalloc.start()
    try:
        value = fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return value, peak / 1e6
