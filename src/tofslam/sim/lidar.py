"""The dense LIDAR hemispheres of the thesis recording (section 3.3.2) and their ray casting.

Pattern (INTERFACES.md "Dense LIDAR pattern"): per hemisphere 64 elevation rings x 128
azimuths (height x width); azimuth column j at -180 + (j + 0.5) * 360/128 degrees; top ring i at
elevation +(i + 0.5) * 90/64 degrees, bottom ring i at -(i + 0.5) * 90/64 degrees. Frames
``lidar_top`` at (0, 0, +0.06) and ``lidar_bottom`` at (0, 0, -0.10) in base_link, identity
rotation. Every ray of a sweep is cast at one instant from the pose at that instant.

Casting: Embree (through the world's RayCaster) releases the GIL, so sweeps are cast in
batches on a thread pool while the caller streams finished clouds into the bag, in order. A
batch stacks several sweeps into one ``cast`` call (fewer Python round trips per ray).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

from tofslam.io.bag import TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP, DenseCloud, StaticTransform
from tofslam.sim.config import LidarConfig

RINGS = 64
AZIMUTHS = 128
FRAME_TOP = "lidar_top"
FRAME_BOTTOM = "lidar_bottom"
OFFSET_TOP_BASE = np.array([0.0, 0.0, 0.06])
OFFSET_BOTTOM_BASE = np.array([0.0, 0.0, -0.10])
#: (topic, frame, offset in base_link, hemisphere sign) in the order sweeps are written.
HEMISPHERES = (
    (TOPIC_LIDAR_TOP, FRAME_TOP, OFFSET_TOP_BASE, 1.0),
    (TOPIC_LIDAR_BOTTOM, FRAME_BOTTOM, OFFSET_BOTTOM_BASE, -1.0),
)
RAYS_PER_SWEEP = 2 * RINGS * AZIMUTHS


class RayCasterLike(Protocol):
    """``tofslam.world.RayCaster``: ranges of rays, +inf where nothing is hit within range."""

    def cast(self, origins_xyz: np.ndarray, directions_xyz: np.ndarray, max_range_m: float) -> np.ndarray: ...


def hemisphere_directions(sign: float) -> np.ndarray:
    """(64, 128, 3) float64 unit ray directions in the sensor frame; sign +1 top, -1 bottom."""
    az = np.radians(-180.0 + (np.arange(AZIMUTHS) + 0.5) * 360.0 / AZIMUTHS)
    el = sign * np.radians((np.arange(RINGS) + 0.5) * 90.0 / RINGS)
    ce, se = np.cos(el)[:, None], np.sin(el)[:, None]
    return np.stack(
        [ce * np.cos(az)[None, :], ce * np.sin(az)[None, :], np.broadcast_to(se, (RINGS, AZIMUTHS))], axis=-1
    )


def lidar_static_transforms() -> list[StaticTransform]:
    """base_link -> lidar_top / lidar_bottom (identity rotation)."""
    ident = np.array([1.0, 0.0, 0.0, 0.0])
    return [StaticTransform("base_link", frame, offset, ident) for _, frame, offset, _ in HEMISPHERES]


@dataclass(frozen=True)
class SweepPoses:
    """Poses of the base at the sweep instants.

    Attributes:
        stamps_ns: (S,) int64.
        positions_xyz: (S, 3) map frame, m.
        rotations: (S, 3, 3) R_map_base.
    """

    stamps_ns: np.ndarray
    positions_xyz: np.ndarray
    rotations: np.ndarray

    def __len__(self) -> int:
        return len(self.stamps_ns)


class DenseLidar:
    """Casts the two hemispheres for batches of poses.

    Args:
        raycaster: the world's ray caster.
        cfg: max range, range noise, rate, threads.
        seed: seeds the optional range noise; sweep k uses its own stream (seed, k), so results
            do not depend on how sweeps are spread over threads.
    """

    def __init__(self, raycaster: RayCasterLike, cfg: LidarConfig, seed: int) -> None:
        self.raycaster = raycaster
        self.cfg = cfg
        self.seed = int(seed)
        dirs = [hemisphere_directions(sign) for *_, sign in HEMISPHERES]
        self._dirs_sensor = np.ascontiguousarray(np.stack(dirs).reshape(RAYS_PER_SWEEP, 3))  # top, then bottom
        self._dirs_sensor32 = [d.astype(np.float32) for d in dirs]
        self._offsets_h = np.ascontiguousarray(np.stack([h[2] for h in HEMISPHERES]))  # (2, 3)

    def rays(self, positions_xyz: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame rays of a batch of sweeps.

        Args:
            positions_xyz: (B, 3) base positions. rotations: (B, 3, 3) R_map_base.

        Returns:
            origins (B * 16384, 3) and unit directions (B * 16384, 3), float32; sweep-major,
            top hemisphere rays before bottom ones, each row-major (ring, azimuth).
        """
        b = len(positions_xyz)
        origins = np.empty((b * RAYS_PER_SWEEP, 3), dtype=np.float32)
        dirs = np.empty((b * RAYS_PER_SWEEP, 3), dtype=np.float32)
        _world_rays(
            np.ascontiguousarray(positions_xyz, dtype=np.float64),
            np.ascontiguousarray(rotations, dtype=np.float64),
            self._dirs_sensor,
            self._offsets_h,
            origins,
            dirs,
        )
        return origins, dirs

    def cast_batch(self, first_index: int, poses: SweepPoses) -> list[tuple[str, DenseCloud]]:
        """Clouds of a batch of sweeps (top, bottom for each sweep, in time order)."""
        origins, dirs = self.rays(poses.positions_xyz, poses.rotations)
        ranges = np.asarray(self.raycaster.cast(origins, dirs, self.cfg.max_range_m), dtype=np.float32)
        ranges = ranges.reshape(len(poses), 2, RINGS, AZIMUTHS)
        out: list[tuple[str, DenseCloud]] = []
        for b in range(len(poses)):
            r = ranges[b]
            if self.cfg.range_noise_std_m > 0.0:
                rng = np.random.default_rng([self.seed, first_index + b])
                hit = np.isfinite(r)
                noisy = r + rng.standard_normal(r.shape).astype(np.float32) * np.float32(self.cfg.range_noise_std_m)
                r = np.where(hit, np.maximum(noisy, 0.0), r).astype(np.float32)
            for h, (topic, frame, _, _) in enumerate(HEMISPHERES):
                rh = r[h]
                reach = np.where(np.isfinite(rh), rh, np.float32(self.cfg.max_range_m))
                points = self._dirs_sensor32[h] * reach[..., None]
                out.append((topic, DenseCloud(int(poses.stamps_ns[b]), frame, points, rh)))
        return out

    def iter_clouds(self, poses: SweepPoses, progress=None) -> Iterator[tuple[str, DenseCloud]]:
        """All clouds of ``poses`` in time order, cast on ``cfg.workers`` threads.

        At most ``2 * workers`` batches are in flight, which bounds memory whatever the length.
        ``progress(done_sweeps, total_sweeps)`` is called after each batch.
        """
        bs = self.cfg.sweeps_per_batch
        starts = range(0, len(poses), bs)
        window = 2 * self.cfg.workers
        pending: deque = deque()
        done = 0
        with ThreadPoolExecutor(max_workers=self.cfg.workers, thread_name_prefix="lidar") as pool:
            it = iter(starts)
            for s in it:
                pending.append(pool.submit(self.cast_batch, s, _slice(poses, s, s + bs)))
                if len(pending) >= window:
                    break
            while pending:
                batch = pending.popleft().result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.append(pool.submit(self.cast_batch, nxt, _slice(poses, nxt, nxt + bs)))
                yield from batch
                done += len(batch) // 2
                if progress is not None:
                    progress(done, len(poses))


@njit(cache=True, nogil=True)
def _world_rays(positions, rotations, dirs_sensor, offsets, out_origins, out_dirs):  # pragma: no cover - numba
    """Rotate the fixed pattern into the map for each sweep (float64 maths, float32 output)."""
    n = dirs_sensor.shape[0]
    half = n // 2
    for b in range(positions.shape[0]):
        R = rotations[b]
        for h in range(2):
            ox = positions[b, 0] + R[0, 0] * offsets[h, 0] + R[0, 1] * offsets[h, 1] + R[0, 2] * offsets[h, 2]
            oy = positions[b, 1] + R[1, 0] * offsets[h, 0] + R[1, 1] * offsets[h, 1] + R[1, 2] * offsets[h, 2]
            oz = positions[b, 2] + R[2, 0] * offsets[h, 0] + R[2, 1] * offsets[h, 1] + R[2, 2] * offsets[h, 2]
            for i in range(h * half, (h + 1) * half):
                k = b * n + i
                d0, d1, d2 = dirs_sensor[i, 0], dirs_sensor[i, 1], dirs_sensor[i, 2]
                out_dirs[k, 0] = R[0, 0] * d0 + R[0, 1] * d1 + R[0, 2] * d2
                out_dirs[k, 1] = R[1, 0] * d0 + R[1, 1] * d1 + R[1, 2] * d2
                out_dirs[k, 2] = R[2, 0] * d0 + R[2, 1] * d1 + R[2, 2] * d2
                out_origins[k, 0] = ox
                out_origins[k, 1] = oy
                out_origins[k, 2] = oz


def _slice(poses: SweepPoses, a: int, b: int) -> SweepPoses:
    return SweepPoses(poses.stamps_ns[a:b], poses.positions_xyz[a:b], poses.rotations[a:b])
