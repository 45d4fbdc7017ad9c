"""2D occupancy maps in the ROS map_server / nav2 format (PGM + YAML) plus a PNG.

Array convention (as nav_msgs/OccupancyGrid): ``probability[iy, ix]`` is the cell whose lower-left
corner is at ``origin_xy + (ix, iy) * resolution_m`` in the map frame, so row 0 is the lowest y.
Image files have row 0 at the top (max y), as map_server expects, so rows are flipped on the way
out and back in.

Pixel values (mode trinary, negate 0): occupied (probability > 0.65) = 0 (black),
free (probability < 0.196) = 254 (white), unknown (NaN or in between) = 205.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.config import atomic_write_text
from tofslam.errors import ConfigError
from tofslam.io.output import atomic_write_bytes

OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
PIXEL_OCCUPIED = 0
PIXEL_FREE = 254
PIXEL_UNKNOWN = 205


@dataclass(frozen=True)
class OccupancyMap:
    """A 2D occupancy grid.

    Attributes:
        probability: (H, W) float64 occupancy probability, NaN = unknown; [iy, ix], row 0 = min y.
        resolution_m: cell size, metres.
        origin_xy: (2,) float64, metres, map-frame position of the lower-left corner of cell [0, 0].
    """

    probability: np.ndarray
    resolution_m: float
    origin_xy: np.ndarray

    @property
    def extent_xy(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres, for ``imshow(..., origin="lower", extent=...)``."""
        h, w = self.probability.shape
        x0, y0 = float(self.origin_xy[0]), float(self.origin_xy[1])
        return x0, x0 + w * self.resolution_m, y0, y0 + h * self.resolution_m

    def cell_of(self, points_xy: np.ndarray) -> np.ndarray:
        """(N, 2) int (iy, ix) indices of the cells holding map-frame points (N, 2) metres."""
        p = np.atleast_2d(np.asarray(points_xy, dtype=np.float64))
        ij = np.floor((p - self.origin_xy) / self.resolution_m).astype(np.int64)
        return ij[:, ::-1]


def occupancy_to_pixels(probability: np.ndarray) -> np.ndarray:
    """(H, W) probability ([iy, ix], NaN unknown) -> (H, W) uint8 image rows, row 0 = top (max y)."""
    p = np.asarray(probability, dtype=np.float64)
    pixels = np.full(p.shape, PIXEL_UNKNOWN, dtype=np.uint8)
    with np.errstate(invalid="ignore"):
        pixels[p > OCCUPIED_THRESH] = PIXEL_OCCUPIED
        pixels[p < FREE_THRESH] = PIXEL_FREE
    return np.ascontiguousarray(pixels[::-1])


def write_occupancy_map(
    stem: Path, probability: np.ndarray, resolution_m: float, origin_xy: np.ndarray
) -> tuple[Path, Path, Path]:
    """Write ``stem.pgm``, ``stem.yaml`` (map_server / nav2) and ``stem.png``, each atomically.

    Args:
        stem: output path without suffix, e.g. ``RUN/map``.
        probability: (H, W) occupancy probability in [0, 1], NaN = unknown; [iy, ix], row 0 = min y.
        resolution_m: cell size, metres (> 0).
        origin_xy: (2,) metres, map-frame position of the lower-left corner of cell [0, 0].

    Returns:
        The (pgm, yaml, png) paths.

    Raises:
        ConfigError: not a 2D grid, probability outside [0, 1], bad resolution or origin.
    """
    from PIL import Image

    stem = Path(stem)
    p = np.asarray(probability, dtype=np.float64)
    if p.ndim != 2 or p.size == 0:
        raise ConfigError(f"{stem}: occupancy grid must be a non-empty 2D array, got shape {p.shape}")
    finite = p[np.isfinite(p)]
    if np.any(np.isinf(p)) or (finite.size and (finite.min() < 0.0 or finite.max() > 1.0)):
        raise ConfigError(f"{stem}: occupancy probabilities must lie in [0, 1] (NaN = unknown)")
    if not (np.isfinite(resolution_m) and resolution_m > 0):
        raise ConfigError(f"{stem}: map resolution_m must be a positive number, got {resolution_m}")
    origin = np.asarray(origin_xy, dtype=np.float64).reshape(-1)
    if origin.shape != (2,) or not np.all(np.isfinite(origin)):
        raise ConfigError(f"{stem}: map origin_xy must be two finite numbers, got {origin_xy!r}")

    pixels = occupancy_to_pixels(p)
    h, w = pixels.shape
    pgm = f"P5\n{w} {h}\n255\n".encode("ascii") + pixels.tobytes()
    pgm_path, yaml_path, png_path = (stem.with_name(stem.name + s) for s in (".pgm", ".yaml", ".png"))
    atomic_write_bytes(pgm_path, pgm)
    png = io.BytesIO()
    Image.fromarray(pixels).save(png, format="PNG")
    atomic_write_bytes(png_path, png.getvalue())
    # repr() of a float is the shortest text that reads back to the same value.
    yaml_text = (
        f"image: {pgm_path.name}\n"
        "mode: trinary\n"
        f"resolution: {float(resolution_m)!r}\n"
        f"origin: [{float(origin[0])!r}, {float(origin[1])!r}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n"
    )
    atomic_write_text(yaml_path, yaml_text)
    return pgm_path, yaml_path, png_path


def read_occupancy_map(yaml_path: Path) -> OccupancyMap:
    """Read a map_server YAML and its image (PGM, PNG, ...) into an :class:`OccupancyMap`.

    Modes trinary and scale are supported; cells between the thresholds are NaN (unknown) in
    trinary mode and keep their occupancy value in scale mode.

    Raises:
        ConfigError: unreadable or malformed YAML, missing key, missing image, unsupported mode.
    """
    from PIL import Image, UnidentifiedImageError

    from tofslam.config import read_yaml

    yaml_path = Path(yaml_path)
    data, _ = read_yaml(yaml_path)
    if not isinstance(data, dict):
        raise ConfigError(f"{yaml_path}: map YAML must be a mapping with image, resolution and origin")
    for key in ("image", "resolution", "origin"):
        if key not in data:
            raise ConfigError(f"{yaml_path}: key '{key}': required key missing")
    mode = str(data.get("mode", "trinary"))
    if mode not in ("trinary", "scale"):
        raise ConfigError(f"{yaml_path}: key 'mode': '{mode}' not supported (expected trinary or scale)")
    try:
        resolution = float(data["resolution"])
        origin = np.asarray(data["origin"], dtype=np.float64).reshape(-1)[:2]
        negate = int(data.get("negate", 0))
        occ_t = float(data.get("occupied_thresh", OCCUPIED_THRESH))
        free_t = float(data.get("free_thresh", FREE_THRESH))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{yaml_path}: malformed map value ({exc})") from None
    if origin.shape != (2,) or not (resolution > 0):
        raise ConfigError(f"{yaml_path}: key 'origin'/'resolution': expected [x, y, yaw] and a positive resolution")
    image_path = Path(str(data["image"]))
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    try:
        with Image.open(image_path) as img:
            values = np.asarray(img.convert("L"), dtype=np.float64)
    except (OSError, UnidentifiedImageError) as exc:
        raise ConfigError(f"{yaml_path}: key 'image': cannot read {image_path} ({exc})") from None
    occ = values / 255.0 if negate else (255.0 - values) / 255.0
    prob = np.where(occ > occ_t, 1.0, np.where(occ < free_t, 0.0, occ if mode == "scale" else np.nan))
    return OccupancyMap(np.ascontiguousarray(prob[::-1]), resolution, origin)


__all__ = [
    "FREE_THRESH",
    "OCCUPIED_THRESH",
    "OccupancyMap",
    "occupancy_to_pixels",
    "read_occupancy_map",
    "write_occupancy_map",
]
