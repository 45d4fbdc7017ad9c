"""VL53L1X geometry: the 27 degree field of view, the 16 x 16 SPAD array and its zones.

Sensor frame (``tof_NN``): x along the optical axis, y to the sensor's left, z up (as for
sensor_msgs/Range). SPAD columns run along y, rows along z. A zone is one region of interest
(ROI) on the array: it sees a cone (an elliptical cone for a non-square ROI) around its own
axis.

Angles on the array: one SPAD spans ``27/16`` degrees (the 27 degree field of view over 16
SPADs, thesis section 2.5). A zone's axis is given by a horizontal angle ``a`` (about the
sensor's z, positive toward +y) and a vertical angle ``b`` (positive toward +z); its direction
is ``(cos b cos a, cos b sin a, sin b)`` and its frame is ``Rz(a) @ Ry(-b)``.

Thesis zoning (section 3.1.1, figure 3.3, section 3.4.2): for n = 1..4, n x n non-overlapping
zones evenly placed on the array; zone (i, j) (column i along y, row j along z) has its axis
at ``((i + 0.5)/n - 0.5) * 27`` degrees horizontally and ``((j + 0.5)/n - 0.5) * 27`` degrees
vertically and a cone half-angle of ``13.5/n`` degrees. Zones are numbered row by row from the
bottom: ``zone = j * n + i``, which is also the order they are measured in a cycle.

Any ROI the real sensor accepts (4..16 SPADs per side, on whole SPADs) is a :class:`Roi`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from tofslam.config import StrictModel

FOV_DEG = 27.0
"""Full opening angle of the receiver (datasheet; thesis section 2.5)."""
SPADS_PER_SIDE = 16
"""The SPAD array is 16 x 16."""
SPAD_PITCH_DEG = FOV_DEG / SPADS_PER_SIDE
"""Angular pitch of one SPAD: 27/16 = 1.6875 degrees."""
MIN_ROI_SPADS = 4
"""Smallest ROI side the sensor accepts (ST UM2555: 4 x 4)."""


class Roi(StrictModel):
    """A region of interest on the SPAD array, on whole SPADs, as the sensor accepts it.

    Attributes:
        width_spads: columns (along the sensor's y), 4..16.
        height_spads: rows (along z), 4..16.
        first_col_spad: index of the ROI's first column, 0 = the sensor's rightmost (-y).
        first_row_spad: index of the ROI's first row, 0 = the bottom row (-z).
    """

    width_spads: int = Field(ge=MIN_ROI_SPADS, le=SPADS_PER_SIDE)
    height_spads: int = Field(ge=MIN_ROI_SPADS, le=SPADS_PER_SIDE)
    first_col_spad: int = Field(ge=0, le=SPADS_PER_SIDE - MIN_ROI_SPADS)
    first_row_spad: int = Field(ge=0, le=SPADS_PER_SIDE - MIN_ROI_SPADS)

    @model_validator(mode="after")
    def _fits(self) -> Roi:
        if self.first_col_spad + self.width_spads > SPADS_PER_SIDE:
            raise ValueError(
                f"ROI columns {self.first_col_spad}..{self.first_col_spad + self.width_spads - 1} exceed the 16-SPAD array"
            )
        if self.first_row_spad + self.height_spads > SPADS_PER_SIDE:
            raise ValueError(
                f"ROI rows {self.first_row_spad}..{self.first_row_spad + self.height_spads - 1} exceed the 16-SPAD array"
            )
        return self


@dataclass(frozen=True)
class Zone:
    """One zone of a sensor, in the sensor frame.

    Attributes:
        index: zone number within the sensor (0-based, measurement order).
        h_angle_deg: horizontal angle of the axis (toward +y).
        v_angle_deg: vertical angle of the axis (toward +z).
        half_angle_h_deg: half opening along y; equals half_angle_v_deg for a circular cone.
        half_angle_v_deg: half opening along z.
        area_fraction: share of the full 16 x 16 array the zone uses (signal scales with it).
    """

    index: int
    h_angle_deg: float
    v_angle_deg: float
    half_angle_h_deg: float
    half_angle_v_deg: float
    area_fraction: float

    @property
    def axis_sensor(self) -> np.ndarray:
        """(3,) unit axis in the sensor frame."""
        return self.rotation_sensor_zone[:, 0].copy()

    @property
    def rotation_sensor_zone(self) -> np.ndarray:
        """(3, 3) R_sensor_zone = Rz(a) @ Ry(-b): zone x = axis, zone y/z close to sensor y/z."""
        return zone_rotation(self.h_angle_deg, self.v_angle_deg)


def zone_rotation(h_angle_deg: float, v_angle_deg: float) -> np.ndarray:
    """(3, 3) rotation from a zone frame to the sensor frame (see module docstring)."""
    a, b = np.radians(h_angle_deg), np.radians(v_angle_deg)
    rz = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    # Ry(-b): rotating x toward +z by b.
    ry = np.array([[np.cos(b), 0.0, -np.sin(b)], [0.0, 1.0, 0.0], [np.sin(b), 0.0, np.cos(b)]])
    return rz @ ry


def thesis_zones(n: int) -> list[Zone]:
    """The thesis's n x n zoning (section 3.1.1), n = 1..4, in measurement order.

    Raises:
        ValueError: n outside 1..4.
    """
    if n not in (1, 2, 3, 4):
        raise ValueError(f"thesis zoning n must be 1..4, got {n}")
    half = FOV_DEG / 2.0 / n
    zones = []
    for j in range(n):
        for i in range(n):
            zones.append(
                Zone(
                    index=j * n + i,
                    h_angle_deg=((i + 0.5) / n - 0.5) * FOV_DEG,
                    v_angle_deg=((j + 0.5) / n - 0.5) * FOV_DEG,
                    half_angle_h_deg=half,
                    half_angle_v_deg=half,
                    area_fraction=1.0 / (n * n),
                )
            )
    return zones


def roi_zone(roi: Roi, index: int) -> Zone:
    """The zone an ROI sees: axis at its optical centre, half-angles from its size."""
    centre_col = roi.first_col_spad + roi.width_spads / 2.0
    centre_row = roi.first_row_spad + roi.height_spads / 2.0
    return Zone(
        index=index,
        h_angle_deg=(centre_col - SPADS_PER_SIDE / 2.0) * SPAD_PITCH_DEG,
        v_angle_deg=(centre_row - SPADS_PER_SIDE / 2.0) * SPAD_PITCH_DEG,
        half_angle_h_deg=roi.width_spads * SPAD_PITCH_DEG / 2.0,
        half_angle_v_deg=roi.height_spads * SPAD_PITCH_DEG / 2.0,
        area_fraction=roi.width_spads * roi.height_spads / SPADS_PER_SIDE**2,
    )


def zone_contains(points_zone: np.ndarray, half_angle_h_deg: float, half_angle_v_deg: float) -> np.ndarray:
    """(N,) bool: which vectors (N, 3) in a zone frame lie strictly inside its cone.

    A circular cone (equal half-angles) is the thesis's test, angle to the axis below the
    half-angle (eq. 3.3); an elliptical one is its tangent-plane generalisation.
    """
    v = np.asarray(points_zone, dtype=np.float64)
    x = v[:, 0]
    th, tv = np.tan(np.radians(half_angle_h_deg)), np.tan(np.radians(half_angle_v_deg))
    with np.errstate(divide="ignore", invalid="ignore"):
        q = (v[:, 1] / th) ** 2 + (v[:, 2] / tv) ** 2
        return (x > 0.0) & (q < x * x)


@dataclass(frozen=True)
class ZoneSamples:
    """A fine, regular sampling of one zone's cone for direct ray casting.

    Attributes:
        dirs_zone: (K, 3) float64 unit directions in the zone frame.
        solid_angle_sr: (K,) float64, solid angle each direction stands for.
        neighbours: (K, 4) int64 indices of the left, right, lower, upper grid neighbour
            (-1 outside the cone), used to estimate the surface normal from the hits.
    """

    dirs_zone: np.ndarray
    solid_angle_sr: np.ndarray
    neighbours: np.ndarray


def sample_zone(half_angle_h_deg: float, half_angle_v_deg: float, spacing_deg: float, min_per_side: int = 7) -> ZoneSamples:
    """Sample a zone's cone on a square grid in its tangent plane (x = 1).

    The grid has at least ``min_per_side`` cells across each axis and cells about
    ``spacing_deg`` wide; a cell is kept when its centre lies inside the cone. Each cell's
    solid angle is ``du dv / (1 + u^2 + v^2)^(3/2)``.
    """
    th, tv = np.tan(np.radians(half_angle_h_deg)), np.tan(np.radians(half_angle_v_deg))
    n_h = max(min_per_side, int(np.ceil(2.0 * half_angle_h_deg / spacing_deg)))
    n_v = max(min_per_side, int(np.ceil(2.0 * half_angle_v_deg / spacing_deg)))
    du, dv = 2.0 * th / n_h, 2.0 * tv / n_v
    u = (np.arange(n_h) + 0.5) * du - th
    v = (np.arange(n_v) + 0.5) * dv - tv
    uu, vv = np.meshgrid(u, v)  # (n_v, n_h): rows along z, columns along y
    inside = (uu / th) ** 2 + (vv / tv) ** 2 < 1.0
    idx = -np.ones(inside.shape, dtype=np.int64)
    idx[inside] = np.arange(int(inside.sum()))
    padded = np.pad(idx, 1, constant_values=-1)
    rows, cols = np.nonzero(inside)
    neighbours = np.column_stack(
        [padded[rows + 1, cols], padded[rows + 1, cols + 2], padded[rows, cols + 1], padded[rows + 2, cols + 1]]
    )
    d = np.column_stack([np.ones(len(rows)), uu[inside], vv[inside]])
    norm = np.linalg.norm(d, axis=1)
    return ZoneSamples(d / norm[:, None], du * dv / norm**3, neighbours)
