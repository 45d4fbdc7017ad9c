"""Emulation stage: a dense recording -> what an array of VL53L1X sensors would have reported.

The thesis's "rosbag filtering" (sections 3.4, 4.1) generalised: any layout
(:mod:`tofslam.sensors.layout`), any operating mode (:mod:`tofslam.sensors.modes`), two reading
models and two ray sources (:mod:`tofslam.sensors.readings`), and two timings:

* ``zones`` (default): single-shot read-out as on the real sensor (section 4.1): zones are
  measured one after another, each reading carrying its own time ``t`` within its cycle and
  taken from the drone's pose at that moment.
* ``thesis``: section 3.4.1: a sweep is used when at least the sampling time has passed since
  the last one used; all zones of the sensor come from that one instant (t = 0).

Output: a sparse recording folder per docs/dev/INTERFACES.md: ``bag/`` with /tof/points,
/imu, /ground_truth/pose and /tf_static (with the ``tof_NN`` frames added), ``layout.yaml``,
``config.yaml``, ``summary.json``, and ``world.ply``/``mission.csv``/``imu_bias.csv``/``vehicle.yaml`` copied
when present.

Inputs: our dense recordings, and the thesis's own Gazebo/PX4 ROS 1 bags (sensor_msgs/PointCloud
lidars + /gazebo/link_states), which are converted to a temporary dense recording first
(:mod:`tofslam.io.gazebo`).
"""

from __future__ import annotations

import functools
import json
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from tofslam.config import StrictModel, atomic_write_text, model_to_yaml
from tofslam.errors import BagError, ConfigError
from tofslam.io.gazebo import GazeboImportConfig

STATUS_NAMES = {0: "valid", 1: "sigma fail", 2: "signal fail", 4: "out of bounds", 7: "wraparound"}
NEAR_POINT_M = 0.5
"""Recording source with zone timing: the candidate sets' margin covers the sensor's motion
between sweep and read-out for points at least this far from it; dense returns nearer than
that (plus the mount-to-lidar offset) are tested against every zone, so readings stay exact."""
THESIS_NEAR_M = 0.3
"""Thesis timing: index sets cover returns from this lidar range on; nearer ones are tested
against every zone in their sweep (exact either way; keeps the up/down sensors' sets small)."""
PAIR_TOLERANCE_NS = 5_000_000
"""Clouds of different lidars within this of each other form one sweep."""


class EmulateConfig(StrictModel):
    """Settings of one emulation (written as the output's config.yaml).

    Attributes:
        layout: generator (ring:N, sphere-43, multiranger, tower) or layout YAML path.
        mode: operating mode for every sensor (None: the layout's).
        max_range_m: max distance: thesis model clamps to it, physical gives status 4 beyond.
        model: zone reading model, ``thesis`` or ``physical``.
        timing: ``zones`` (per-zone read-out times) or ``thesis`` (section 3.4.1).
        source: ``recording`` (dense rays), ``cast`` (world mesh), ``auto`` (cast when the
            recording folder has world.ply).
        seed: seed of the physical model's range noise.
        cycle_ms: override every sensor's cycle / sampling time (None: the mode's); at least
            5 ms, faster than any VL53L1X mode (1x1 at 18.5 ms runs at 56 Hz, section 4.1).
        cast_spacing_deg: angular spacing of the sub-zone rays of the cast source.
        cast_range_m: rays are cast this far.
        no_return_range_m: thesis model, cast source: a ray without a hit counts as a point
            this far along it (the dense lidar's max range).
        reflectance: target reflectance for the physical model (0.88: the datasheet's white
            target, which the measured figures refer to).
        dense_topics: the dense lidar topics of the recording.
        bag_format: ``ros2`` (bag/ folder, MCAP) or ``ros1`` (recording.bag).
        gazebo: settings for converting a Gazebo bag (tofslam.io.gazebo.GazeboImportConfig keys).
    """

    layout: str = "ring:13"
    mode: str | None = None
    max_range_m: float = Field(4.0, gt=0)
    model: Literal["thesis", "physical"] = "physical"
    timing: Literal["zones", "thesis"] = "zones"
    source: Literal["auto", "recording", "cast"] = "auto"
    seed: int = Field(0, ge=0)
    cycle_ms: float | None = Field(None, ge=5.0)
    cast_spacing_deg: float = Field(0.5, gt=0.01, le=10.0)
    cast_range_m: float = Field(8.0, gt=0)
    no_return_range_m: float = Field(4.0, gt=0)
    reflectance: float = Field(0.88, gt=0, le=1.0)
    dense_topics: list[str] = Field(default_factory=lambda: ["/lidar/top", "/lidar/bottom"], min_length=1)
    bag_format: Literal["ros2", "ros1"] = "ros2"
    gazebo: GazeboImportConfig | None = None


@dataclass
class EmulateResult:
    """What an emulation produced.

    Attributes:
        out_dir: the sparse recording folder.
        source, model, timing: what was used.
        sensors, zones: layout size.
        cycles: read-out cycles written (over all sensors).
        readings: zone readings written.
        messages: /tof/points messages.
        status_counts: VL53L1X status -> count.
        duration_s: time span covered.
        elapsed_s: wall time of the whole call; compute_s: of the zone readings alone.
        warnings: layout warnings and notes (e.g. Gazebo conversion, skipped sweeps).
    """

    out_dir: Path
    source: str
    model: str
    timing: str
    sensors: int
    zones: int
    cycles: int
    readings: int
    messages: int
    status_counts: dict[int, int]
    duration_s: float
    elapsed_s: float
    compute_s: float
    warnings: list[str] = field(default_factory=list)

    @property
    def readings_per_s(self) -> float:
        """Zone readings per second of wall time."""
        return self.readings / self.elapsed_s if self.elapsed_s > 0 else float("inf")


Progress = Callable[[str, int, int], None]


def is_gazebo_bag(topics: dict[str, tuple[str, int]], link_states_topic: str = "/gazebo/link_states") -> bool:
    """A Gazebo/PX4 bag: sensor_msgs/PointCloud lidars and gazebo_msgs/LinkStates."""
    has_cloud = any(t == "sensor_msgs/msg/PointCloud" for t, _ in topics.values())
    return has_cloud and link_states_topic in topics


def emulate(
    recording: Path,
    out: Path,
    config: EmulateConfig | None = None,
    force: bool = False,
    progress: Progress | None = None,
) -> EmulateResult:
    """Emulate a VL53L1X array over a dense recording; write a sparse recording folder.

    Args:
        recording: a dense recording folder or bag, or a Gazebo/PX4 ROS 1 bag.
        out: the sparse recording folder to create.
        config: settings (defaults: ring:13, the layout's modes, physical, zones, auto source).
        force: replace ``out`` if it exists.
        progress: ``progress(stage, done, total)`` callback.

    Returns:
        Counts of what was written.

    Raises:
        TofslamError subclasses: unknown layout/mode, layout errors, missing topics (naming the
        missing and existing ones), bad clouds (missing fields, NaN/inf), timestamps out of
        order, no world mesh for the cast source, existing output without ``force``.
    """
    from tofslam.io.bag import open_recording
    from tofslam.io.output import check_output_path
    from tofslam.sensors.layout import load_layout

    cfg = config or EmulateConfig()
    t_start = time.perf_counter()
    out = Path(out)
    check_output_path(out, force)
    layout = load_layout(cfg.layout, cfg.mode)  # fail fast on layout/mode errors
    warnings = list(layout.warnings)
    rec = open_recording(Path(recording))
    tmp_dense: Path | None = None
    try:
        if is_gazebo_bag(rec.topics, (cfg.gazebo or GazeboImportConfig()).link_states_topic):
            rec, tmp_dense = _convert_gazebo(rec, out, cfg, progress)
            warnings.append(f"converted Gazebo bag {Path(recording).name} to a temporary dense recording (tofslam.io.gazebo)")
        return _emulate(rec, out, cfg, layout, force, progress, warnings, t_start, Path(recording))
    finally:
        if tmp_dense is not None:
            shutil.rmtree(tmp_dense, ignore_errors=True)


def _convert_gazebo(rec, out: Path, cfg: EmulateConfig, progress: Progress | None):
    try:
        from tofslam.io.gazebo import convert_gazebo_bag
    except ImportError as exc:  # pragma: no cover - the module ships with tofslam
        raise BagError(f"{rec.bag_path}: a Gazebo bag needs tofslam.io.gazebo ({exc})") from None
    from tofslam.io.bag import open_recording

    gcfg = cfg.gazebo or GazeboImportConfig()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.gazebo.", dir=out.parent))
    dense = tmp / "dense"
    cb = (lambda d, t: progress("convert Gazebo bag", d, t)) if progress else None
    try:
        convert_gazebo_bag(rec.bag_path, dense, gcfg, force=False, progress=cb)
        return open_recording(dense), tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _emulate(rec, out, cfg, layout, force, progress, warnings, t_start, recording_arg) -> EmulateResult:
    from tofslam.io.bag import TOPIC_GROUND_TRUTH, TOPIC_IMU, TOPIC_TF_STATIC, RecordingWriter
    from tofslam.io.output import staged_output_dir
    from tofslam.sensors.readings import PoseInterpolator, build_zone_table

    source = cfg.source
    world_ply = rec.folder / "world.ply" if rec.folder is not None else None
    if source == "auto":
        source = "cast" if world_ply is not None and world_ply.is_file() else "recording"
    if source == "cast" and (world_ply is None or not world_ply.is_file()):
        raise ConfigError(
            f"{rec.bag_path}: source 'cast' needs the world mesh world.ply in the recording folder"
            f" ({rec.folder or 'bare bag, no folder'}); use --source recording"
        )
    needed = [TOPIC_IMU, TOPIC_GROUND_TRUTH]
    if source == "recording":
        needed = list(cfg.dense_topics) + needed + [TOPIC_TF_STATIC]
    rec.require(needed)
    gt = rec.ground_truth()
    if gt is None or len(gt) < 2:
        raise BagError(f"{rec.bag_path}: topic {TOPIC_GROUND_TRUTH} needs at least 2 poses")
    imu = rec.imu()
    tf = rec.tf_static() if rec.count(TOPIC_TF_STATIC) else {}
    clash = [s.frame for s in layout.sensors if s.frame in tf]
    if clash:
        raise BagError(f"{rec.bag_path}: /tf_static already has sensor frames {', '.join(clash[:5])} (a sparse recording?)")
    table = build_zone_table(layout, cfg.cast_spacing_deg)
    poses = PoseInterpolator(gt)
    rng = np.random.default_rng(cfg.seed)

    t_compute = time.perf_counter()
    if source == "cast":
        sched, res = _run_cast(rec, world_ply, layout, table, poses, rng, cfg, progress)
    else:
        sched, res, notes = _run_recording(rec, layout, table, poses, rng, cfg, tf, progress)
        warnings.extend(notes)
    compute_s = time.perf_counter() - t_compute
    if source == "recording" and cfg.model == "thesis" and len(sched):
        empty = int(np.count_nonzero(res.status == 2))
        if empty:
            warnings.append(
                f"{empty} zone readings ({100.0 * empty / len(sched):.1f} %) had no dense point in their cone and carry"
                " status 2 (the dense rays' spacing, and the lidars' offsets from the sensor mounts near walls, leave gaps)"
            )
    if len(sched) == 0:
        raise BagError(
            f"{rec.bag_path}: the recording is too short for one read-out cycle"
            f" ({gt.duration_s:.3f} s of ground truth)"
        )

    # Messages: one per cycle start, holding every sensor whose cycle starts then.
    order = np.lexsort((table.zone[sched.zone_id], table.sensor[sched.zone_id], sched.stamps_ns, sched.header_ns))
    header = sched.header_ns[order]
    t_s = ((sched.stamps_ns - sched.header_ns)[order] * 1e-9).astype(np.float32)
    pts = res.points_base[order].astype(np.float32)
    ranges = res.ranges_m[order].astype(np.float32)
    status = res.status[order]
    sensor = table.sensor[sched.zone_id][order].astype(np.uint16)
    zone = table.zone[sched.zone_id][order].astype(np.uint8)
    bounds = np.flatnonzero(np.diff(header)) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [len(header)]])

    transforms = list(tf.values()) + layout.static_transforms()
    with staged_output_dir(out, force) as tmp:
        bag_path = tmp / ("bag" if cfg.bag_format == "ros2" else "recording.bag")
        with RecordingWriter(bag_path, fmt=cfg.bag_format) as writer:
            writer.write_tf_static(int(gt.stamps_ns[0]), transforms)
            writer.write_imu(imu)
            writer.write_ground_truth(gt)
            for k, (a, b) in enumerate(zip(starts, stops)):
                writer.write_tof_points(int(header[a]), pts[a:b], ranges[a:b], sensor[a:b], zone[a:b], status[a:b], t_s[a:b])
                if progress is not None and (k % 64 == 0 or k == len(starts) - 1):
                    progress("write", k + 1, len(starts))
        if rec.folder is not None:
            for name in ("world.ply", "mission.csv", "imu_bias.csv", "vehicle.yaml"):
                src = rec.folder / name
                if src.is_file():
                    shutil.copyfile(src, tmp / name)
        atomic_write_text(tmp / "layout.yaml", layout.to_yaml())
        effective = cfg.model_copy(update={"source": source})
        atomic_write_text(tmp / "config.yaml", model_to_yaml(effective))
        counts = {int(k): int(v) for k, v in zip(*np.unique(status, return_counts=True))}
        cycles = int(len(np.unique(sched.cycle)))
        span = float((sched.stamps_ns.max() - sched.header_ns.min()) * 1e-9) if len(sched) else 0.0
        result = EmulateResult(
            out_dir=out,
            source=source,
            model=cfg.model,
            timing=cfg.timing,
            sensors=len(layout.sensors),
            zones=layout.zone_count,
            cycles=cycles,
            readings=int(len(sched)),
            messages=int(len(starts)),
            status_counts=counts,
            duration_s=span,
            elapsed_s=0.0,
            compute_s=compute_s,
            warnings=warnings,
        )
        summary = {
            "kind": "sparse recording (VL53L1X array emulated from a dense recording)",
            "input": str(Path(recording_arg).resolve()),
            "layout": layout.name,
            "source": source,
            "model": cfg.model,
            "timing": cfg.timing,
            "sensors": result.sensors,
            "zones": result.zones,
            "cycles": cycles,
            "readings": result.readings,
            "messages": result.messages,
            "status_counts": {STATUS_NAMES.get(k, str(k)): v for k, v in counts.items()},
            "duration_s": span,
            "modes": {s.name: s.mode.name or "custom" for s in layout.sensors},
            "warnings": warnings,
        }
        atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2) + "\n")
    result.elapsed_s = time.perf_counter() - t_start
    return result


# --------------------------------------------------------------------------------------------
# Sources
# --------------------------------------------------------------------------------------------


def _run_cast(rec, world_ply, layout, table, poses, rng, cfg, progress):
    from tofslam.sensors.readings import ReadingsOut, read_cast, thesis_schedule_clock, zone_schedule
    from tofslam.world import load_world

    world = load_world(world_ply)
    caster = world.raycaster()
    t0, t1 = poses.span
    if cfg.timing == "zones":
        sched = zone_schedule(layout, table, t0, t1, cfg.cycle_ms)
    else:
        sched = thesis_schedule_clock(layout, table, t0, t1, cfg.cycle_ms)
    n = len(sched)
    noise = rng.standard_normal(n)
    res = ReadingsOut.empty(n)
    batch = 8192
    for a in range(0, n, batch):
        sl = slice(a, min(n, a + batch))
        rot, pos = poses(sched.stamps_ns[sl])
        part = read_cast(
            caster, table, sched.zone_id[sl], rot, pos, noise[sl], cfg.model, cfg.reflectance, cfg.max_range_m,
            cfg.no_return_range_m if cfg.model == "thesis" else cfg.cast_range_m, cfg.no_return_range_m,
        )
        res.points_base[sl], res.ranges_m[sl], res.status[sl] = part.points_base, part.ranges_m, part.status
        if progress is not None:
            progress("zones", sl.stop, n)
    return sched, res


class _SweepStream:
    """Pairs the lidars' clouds into sweeps (one cloud per topic at about the same stamp)."""

    def __init__(self, rec, topics):
        self.rec = rec
        self.topics = list(topics)
        self.skipped = 0

    def __iter__(self):
        group: dict[str, object] = {}
        stamp = None
        for topic, cloud in self.rec.iter_dense_clouds(self.topics):
            if group and (topic in group or abs(cloud.stamp_ns - stamp) > PAIR_TOLERANCE_NS):
                yield from self._flush(group, stamp)
                group = {}
            if not group:
                stamp = cloud.stamp_ns
            group[topic] = cloud
        if group:
            yield from self._flush(group, stamp)

    def _flush(self, group, stamp):
        if len(group) == len(self.topics):
            yield stamp, [group[t] for t in self.topics]
        else:
            self.skipped += 1


def _stack_padded(clouds) -> tuple[np.ndarray, np.ndarray]:
    """(L, P_max, 3) points and (L, P_max) ranges of lidars with different ray counts
    (padding never indexed: the pattern's ray ids stay within each lidar's own rays)."""
    p_max = max(c.ranges_m.size for c in clouds)
    pts = np.zeros((len(clouds), p_max, 3), np.float32)
    rngs = np.full((len(clouds), p_max), np.inf, np.float32)
    for li, c in enumerate(clouds):
        pts[li, : c.ranges_m.size] = c.points_xyz.reshape(-1, 3)
        rngs[li, : c.ranges_m.size] = c.ranges_m.reshape(-1)
    return pts, rngs


class _Worker:
    """One background thread for the sweep kernels (they release the GIL), so reading and
    decoding the next sweep overlaps the readings of the last; at most one job waits."""

    def __init__(self) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="emulate")
        self._pending = None
        self._pending_slot = None

    def submit(self, fn, slot: int) -> None:
        """Run ``fn`` in the background; it reads sweep buffer ``slot`` until it finishes."""
        self.wait()
        self._pending = self._pool.submit(fn)
        self._pending_slot = slot

    def release(self, slot: int) -> None:
        """Wait until no job reads buffer ``slot`` (call before overwriting it)."""
        if self._pending is not None and self._pending_slot == slot:
            self.wait()

    def wait(self) -> None:
        if self._pending is not None:
            pending, self._pending, self._pending_slot = self._pending, None, None
            pending.result()  # re-raises a kernel error here

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _run_recording(rec, layout, table, poses, rng, cfg, tf, progress):
    worker = _Worker()
    try:
        return _run_recording_with(worker, rec, layout, table, poses, rng, cfg, tf, progress)
    finally:
        worker.close()


def _run_recording_with(worker, rec, layout, table, poses, rng, cfg, tf, progress):
    from tofslam.sensors.readings import (
        ReadingsOut,
        Schedule,
        ThesisKeeper,
        candidate_sets,
        dense_pattern,
        read_dense_sweep,
        zone_schedule,
    )

    topics = list(cfg.dense_topics)
    n_sweeps = min(rec.count(t) for t in topics)
    stream = _SweepStream(rec, topics)
    pattern = cand = None
    shapes = None
    notes: list[str] = []
    gt0, gt1 = poses.span
    zones_timing = cfg.timing == "zones"
    keeper = ThesisKeeper(layout, table, cfg.cycle_ms) if not zones_timing else None
    sched: Schedule | None = None
    noise = None
    res = None
    rot_all = pos_all = None
    parts: list[tuple[Schedule, ReadingsOut]] = []
    next_i = 0
    prev: tuple[int, np.ndarray, np.ndarray, int] | None = None
    last_stamp = None
    period_ns = None

    eye = np.eye(3)
    near_range = 0.0
    buffers = None

    def compute(stamp, pts, rngs, sl, zone_id, noise_part):
        if zones_timing:
            rs, ps = poses.at(stamp)
            return read_dense_sweep(
                pts, rngs, pattern, cand, table, zone_id, rs, ps, rot_all[sl], pos_all[sl], noise_part,
                cfg.model, cfg.reflectance, cfg.max_range_m, near_range,
            )
        # Thesis timing: every zone from the sweep's own instant (no relative motion).
        n = len(zone_id)
        return read_dense_sweep(
            pts, rngs, pattern, cand, table, zone_id, eye, np.zeros(3), np.broadcast_to(eye, (n, 3, 3)), np.zeros((n, 3)),
            noise_part, cfg.model, cfg.reflectance, cfg.max_range_m, near_range,
        )

    def store(sl, part):
        res.points_base[sl], res.ranges_m[sl], res.status[sl] = part.points_base, part.ranges_m, part.status

    def zones_job(sl, sweep):
        # Readings sched[sl] from ``sweep`` = (stamp, points, ranges); runs on the worker.
        store(sl, compute(sweep[0], sweep[1], sweep[2], sl, sched.zone_id[sl], noise[sl]))

    def thesis_job(stamp, pts, rngs, batch, draws, dst):
        src = compute(stamp, pts, rngs, None, batch.zone_id, draws)
        dst.points_base[:], dst.ranges_m[:], dst.status[:] = src.points_base, src.ranges_m, src.status

    done = 0
    for stamp, clouds in stream:
        done += 1
        if progress is not None and (done % 32 == 0 or done == n_sweeps):
            progress("sweeps", done, n_sweeps)
        if pattern is None:
            mats = []
            for topic, c in zip(topics, clouds):
                st = tf.get(c.frame_id)
                if st is None:
                    raise BagError(f"{rec.bag_path}: /tf_static has no transform to the frame '{c.frame_id}' of {topic} (frames: {', '.join(tf) or 'none'})")
                if st.parent != "base_link":
                    raise BagError(f"{rec.bag_path}: /tf_static: frame '{c.frame_id}' has parent '{st.parent}', expected base_link")
                mats.append(st.matrix())
            pattern = dense_pattern([c.points_xyz for c in clouds], mats)
            shapes = [c.ranges_m.shape for c in clouds]
            if zones_timing:
                if n_sweeps > 1:
                    period_ns = max(1, (gt1 - gt0) // max(1, n_sweeps - 1))
                else:
                    period_ns = 33_333_333
                v_max, w_max = poses.max_rates()
                half = 0.5 * period_ns * 1e-9
                margin = np.degrees(w_max * half + np.arcsin(min(1.0, v_max * half / NEAR_POINT_M))) + 0.1
                # A point nearer than NEAR_POINT_M to a mount has a lidar range below this;
                # such returns go through the per-sweep near pass.
                offsets = np.linalg.norm(table.mount[:, None, :] - pattern.lidar_trans[None, :, :], axis=-1)
                near_range = NEAR_POINT_M + float(offsets.max()) + v_max * half
                cand = candidate_sets(pattern, table, float(margin), near_range)
                sched = zone_schedule(layout, table, max(stamp, gt0), gt1, cfg.cycle_ms)
                noise = rng.standard_normal(len(sched))
                res = ReadingsOut.empty(len(sched))
                rot_all, pos_all = poses(sched.stamps_ns)
            else:
                near_range = THESIS_NEAR_M
                cand = candidate_sets(pattern, table, 0.01, near_range)
        elif [c.ranges_m.shape for c in clouds] != shapes:
            raise BagError(f"{rec.bag_path}: dense cloud at {stamp} ns has shape {[c.ranges_m.shape for c in clouds]}, expected {shapes}")
        # Three reused buffers (fresh 200 kB arrays per cloud cost page faults); the worker may
        # still read an older one while this one fills, hence release() before writing.
        slot = done % 3
        if buffers is None:
            buffers = [
                (np.empty((len(clouds), pattern.ray_index.size // len(clouds), 3), np.float32),
                 np.empty((len(clouds), pattern.ray_index.size // len(clouds)), np.float32))
                for _ in range(3)
            ] if len({c.ranges_m.size for c in clouds}) == 1 else None
        if buffers is not None:
            worker.release(slot)
            pts, rngs = buffers[slot]
            for li, c in enumerate(clouds):
                pts[li] = c.points_xyz.reshape(-1, 3)
                rngs[li] = c.ranges_m.reshape(-1)
        else:  # lidars of different sizes: padded stack
            pts, rngs = _stack_padded(clouds)
        if zones_timing:
            if prev is not None:
                mid = (prev[0] + stamp) // 2
                stop = int(np.searchsorted(sched.stamps_ns, mid, side="left"))
                if stop > next_i:
                    sl = slice(next_i, stop)
                    worker.submit(functools.partial(zones_job, sl, prev), prev[3])
                    next_i = stop
            prev = (stamp, pts, rngs, slot)
            last_stamp = stamp
        elif gt0 <= stamp <= gt1:
            batch = keeper.readings_at(stamp)
            if len(batch):
                part = ReadingsOut.empty(len(batch))
                parts.append((batch, part))
                worker.submit(functools.partial(thesis_job, stamp, pts, rngs, batch, rng.standard_normal(len(batch)), part), slot)
    worker.wait()
    if pattern is None:
        raise BagError(f"{rec.bag_path}: no complete dense sweep on {', '.join(topics)}")
    if stream.skipped:
        notes.append(f"{stream.skipped} incomplete sweep(s) (a lidar cloud missing) skipped")
    if zones_timing:
        # The last sweep serves readings up to half a period after it; later cycles are dropped whole.
        limit = last_stamp + (period_ns or 0) // 2
        stop = int(np.searchsorted(sched.stamps_ns, limit, side="right"))
        if stop > next_i:
            zones_job(slice(next_i, stop), prev)
        covered = np.zeros(len(sched), dtype=bool)
        covered[:stop] = True
        bad_cycles = np.unique(sched.cycle[~covered])
        keep = covered & ~np.isin(sched.cycle, bad_cycles)
        return sched.take(keep), ReadingsOut(res.points_base[keep], res.ranges_m[keep], res.status[keep]), notes
    if not parts:
        return Schedule(*(np.empty(0, dtype=np.int64) for _ in range(4))), ReadingsOut.empty(0), notes
    sched_all = Schedule(*(np.concatenate([getattr(p[0], f) for p in parts]) for f in ("zone_id", "stamps_ns", "header_ns", "cycle")))
    res_all = ReadingsOut(
        np.concatenate([p[1].points_base for p in parts]),
        np.concatenate([p[1].ranges_m for p in parts]),
        np.concatenate([p[1].status for p in parts]),
    )
    return sched_all, res_all, notes
