"""VL53L1X operating modes: distance preset + timing budget + zoning, and what they deliver.

An operating mode (thesis section 3.1.1) is three settings: the distance preset (short,
medium, long), the timing budget (ms per ranging, 18.5 ms to 1 s) and the zoning (1x1 .. 4x4
or a list of ROIs). What a mode delivers - its read-out cycle time, how far it ranges
reliably, its noise - was measured in thesis section 4.1; those measurements are kept here as
data (:data:`THESIS_MEASUREMENTS`), the named presets carry them, and every other combination
follows rules fitted to them (the fits are computed from the table, not typed in):

* Cycle time (section 4.1.1: "directly proportional to the number of ROIs in a scan and the
  timing budget", independent of the preset; single-shot mode). A pure ``k * zones * budget``
  fit misses the short-budget measurements by up to 20 % (the per-zone trigger and read-out
  overhead does not shrink with the budget), so the rule is proportional to the zone count and
  affine in the budget: ``cycle = zones * (overhead_ms + slope * budget_ms)``, least squares
  over the four measured cycles (4x4/3x3 at 33 ms, 4x4/1x1 at 18.5 ms); see :func:`cycle_fit`.
* Reach (the distance up to which a white target filling the zone reads correctly): per preset
  a power law in the collected light, ``reach = reach_1x1 * (area * budget / budget_1x1) ** gamma``,
  ``gamma`` fitted in log space to the preset's measurements; capped at the preset's limit.
* Limit (beyond it no valid target for the reference target): long and medium use the
  datasheet reach (4 m, 3 m); short is a hard cut at its reach (section 4.1.3: "above 2 m no
  ranges were successful").
* Range bias beyond the reach (sections 4.1.2, 4.2.4: 4x4 and 3x3 report 2.75 m at a true 3 m,
  2x2 is 16 cm off at 3.5 m): ``-b * (S_reach / S - 1) * r`` with S the zone's signal; ``b``
  fitted by least squares to those three points (direction assumed short, as at 3 m).
* Range noise: photon statistics, ``sigma = c / sqrt(S * budget_ms)``; ``c`` per preset from
  the measured std (long: 9 mm at 4 m for 1x1 at 140 ms; short: 7 mm at 2 m for 1x1 at
  18.5 ms; medium has no measurement and uses long's).

Here ``S`` is the zone's relative signal: sum over its returns of ``reflectance * cos(incidence)
* solid_angle / r^2``, divided by the solid angle of the full array; a reference target
(reflectance 0.88, the datasheet's white target) filling a zone of area fraction ``A`` at range
``r`` gives ``S = 0.88 * A / r^2``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from tofslam.config import StrictModel, load_yaml_model
from tofslam.errors import SensorError
from tofslam.sensors.vl53l1x import Roi, Zone, roi_zone, thesis_zones

DistancePreset = Literal["short", "medium", "long"]

DATASHEET_REACH_M: dict[str, float] = {"short": 1.3, "medium": 3.0, "long": 4.0}
"""Maximum distance per distance preset from the datasheet (thesis section 3.1.1)."""

MIN_BUDGET_MS: dict[str, float] = {"short": 18.5, "medium": 33.0, "long": 33.0}
"""Smallest timing budget per preset (section 4.1.1: 18.5 ms short only, 33 ms long)."""
MAX_BUDGET_MS = 1000.0
"""Largest timing budget (section 4.1.1)."""

REFERENCE_REFLECTANCE = 0.88
"""Reflectance of the datasheet's white target; the measured figures refer to it."""

DEFAULT_SIGMA_LIMIT_M = 0.09
"""Sigma above which a reading gets status 1 (the ULD's default sigma threshold, 90 mm)."""


@dataclass(frozen=True)
class Measurement:
    """One measured operating mode of thesis section 4.1 (None = not measured).

    Attributes:
        name: preset name.
        zones: number of zones (n * n).
        timing_budget_ms: timing budget.
        preset: distance preset.
        cycle_ms: measured read-out cycle (sampling time) of all zones.
        thesis_sampling_ms: the sampling time the thesis's filter used for this mode.
        reach_m: farthest distance measured correctly.
        std_m, std_at_m: measured range standard deviation and the distance it refers to.
        bias_true_m, bias_reported_m: a measured deviation beyond the reach.
        hard_limit: no valid reading at all beyond the reach (short preset, section 4.1.3).
        section: where in the thesis the figures come from.
        note: the thesis's words.
    """

    name: str
    zones: int
    timing_budget_ms: float
    preset: str
    cycle_ms: float | None = None
    thesis_sampling_ms: float | None = None
    reach_m: float | None = None
    std_m: float | None = None
    std_at_m: float | None = None
    bias_true_m: float | None = None
    bias_reported_m: float | None = None
    hard_limit: bool = False
    section: str = ""
    note: str = ""


THESIS_MEASUREMENTS: tuple[Measurement, ...] = (
    Measurement(
        "4x4-33ms-long", 16, 33.0, "long", cycle_ms=390.0, thesis_sampling_ms=400.0, reach_m=2.5,
        bias_true_m=3.0, bias_reported_m=2.75, section="4.1.2, 4.1.3, 4.2.4",
        note="scan 390 ms (filter used 400 ms); reliable to 2.5 m; reports 2.75 m at a true 3 m",
    ),
    Measurement(
        "3x3-33ms-long", 9, 33.0, "long", cycle_ms=220.0, thesis_sampling_ms=220.0, reach_m=2.5,
        bias_true_m=3.0, bias_reported_m=2.75, section="4.1.2, 4.2.2, 4.2.4",
        note="scan 220 ms; reliable to 2.5 m; about 25 cm short at 3 m",
    ),
    Measurement(
        "2x2-70ms-long", 4, 70.0, "long", reach_m=3.0, bias_true_m=3.5, bias_reported_m=3.34,
        section="4.1.2", note="accurate at 3 m, 16 cm off at 3.5 m",
    ),
    Measurement(
        "1x1-140ms-long", 1, 140.0, "long", reach_m=4.0, std_m=0.009, std_at_m=4.0,
        section="4.1.2", note="ranges farthest (4 m) with 9 mm standard deviation",
    ),
    Measurement(
        "1x1-18.5ms-short", 1, 18.5, "short", cycle_ms=1000.0 / 56.0, reach_m=2.0, std_m=0.007, std_at_m=2.0,
        hard_limit=True, section="4.1.3",
        note="56 Hz in single-shot mode; to 2 m with 7 mm std; 0 (no target) beyond 2 m",
    ),
    Measurement(
        "4x4-18.5ms-short", 16, 18.5, "short", cycle_ms=265.0, reach_m=1.0, hard_limit=True,
        section="4.1.3", note="scan 265 ms with about 1 m reach",
    ),
)

_EXTRA_PRESETS: tuple[tuple[str, int, float, str], ...] = (
    # Named for convenience; their figures follow the rules (no direct measurement).
    ("2x2-18.5ms-short", 4, 18.5, "short"),
    ("3x3-18.5ms-short", 9, 18.5, "short"),
    ("1x1-33ms-long", 1, 33.0, "long"),
    ("4x4-140ms-long", 16, 140.0, "long"),
)

_PATTERN = re.compile(r"^([1-4])x\1-(\d+(?:\.\d+)?)ms-(short|medium|long)$")


def _measured(name: str) -> Measurement | None:
    return next((m for m in THESIS_MEASUREMENTS if m.name == name), None)


@lru_cache(maxsize=1)
def cycle_fit() -> tuple[float, float]:
    """(overhead_ms, slope): least-squares fit of cycle / zones = overhead + slope * budget."""
    rows = [(m.timing_budget_ms, m.cycle_ms / m.zones, m.zones) for m in THESIS_MEASUREMENTS if m.cycle_ms]
    budget = np.array([r[0] for r in rows])
    per_zone = np.array([r[1] for r in rows])
    # Weight each measurement by its zone count: the cycle, not the per-zone time, was measured.
    w = np.sqrt(np.array([r[2] for r in rows], dtype=float))
    a = np.column_stack([np.ones_like(budget), budget]) * w[:, None]
    (overhead, slope), *_ = np.linalg.lstsq(a, per_zone * w, rcond=None)
    return float(overhead), float(slope)


def _reference_1x1(preset: str) -> Measurement:
    """The preset's measured 1x1 mode (medium borrows long's, scaled to its datasheet reach)."""
    name = {"long": "1x1-140ms-long", "short": "1x1-18.5ms-short", "medium": "1x1-140ms-long"}[preset]
    m = _measured(name)
    assert m is not None
    return m


@lru_cache(maxsize=4)
def reach_fit(preset: str) -> tuple[float, float, float]:
    """(reach_ref_m, budget_ref_ms, gamma) of the preset's reach power law (see module doc)."""
    ref = _reference_1x1("long" if preset == "medium" else preset)
    fit_preset = "long" if preset == "medium" else preset
    xs, ys = [], []
    for m in THESIS_MEASUREMENTS:
        if m.preset == fit_preset and m.reach_m and m is not ref:
            xs.append(np.log((m.timing_budget_ms / m.zones) / ref.timing_budget_ms))
            ys.append(np.log(m.reach_m / ref.reach_m))
    x, y = np.array(xs), np.array(ys)
    gamma = float(x @ y / (x @ x))
    reach_ref = ref.reach_m if preset != "medium" else DATASHEET_REACH_M["medium"]
    return float(reach_ref), ref.timing_budget_ms, gamma


@lru_cache(maxsize=1)
def bias_fit() -> float:
    """b of the beyond-reach bias ``-b (S_reach/S - 1) r``, least squares over the measured points."""
    xs, ys = [], []
    for m in THESIS_MEASUREMENTS:
        if m.bias_true_m is not None and m.reach_m:
            r = m.bias_true_m
            xs.append(((r / m.reach_m) ** 2 - 1.0) * r)
            ys.append(r - m.bias_reported_m)
    x, y = np.array(xs), np.array(ys)
    return float(x @ y / (x @ x))


@lru_cache(maxsize=4)
def noise_fit(preset: str) -> float:
    """c (m * sqrt(ms)) of ``sigma = c / sqrt(S * budget_ms)`` from the preset's measured std."""
    ref = _reference_1x1("long" if preset == "medium" else preset)
    signal = REFERENCE_REFLECTANCE * (1.0 / ref.zones) / ref.std_at_m**2
    return float(ref.std_m * np.sqrt(signal * ref.timing_budget_ms))


@dataclass(frozen=True)
class ModeFigures:
    """What an operating mode delivers (measured where the thesis measured it, else by rule).

    Attributes:
        cycle_ms: time to measure all zones once (one read-out cycle).
        slot_ms: time per zone (cycle / zones); zone k is read at (k + 0.5) * slot_ms.
        thesis_sampling_ms: sampling time for ``--timing thesis`` (what the thesis used).
        reach_m: correct readings up to here for the reference target filling each zone.
        limit_m: beyond this, no valid target (reference target).
        noise_c: range noise constant, sigma = noise_c / sqrt(S * budget_ms).
        bias_b: beyond-reach bias coefficient.
        sigma_limit_m: sigma above which the reading gets status 1.
        measured: which figures come from a measurement (the rest follow the rules).
    """

    cycle_ms: float
    slot_ms: float
    thesis_sampling_ms: float
    reach_m: float
    limit_m: float
    noise_c: float
    bias_b: float
    sigma_limit_m: float
    measured: tuple[str, ...]


class OperatingMode(StrictModel):
    """One VL53L1X operating mode (thesis section 3.1.1).

    Exactly one of ``zoning`` (thesis n x n zones) and ``rois`` (explicit ROIs, measured in
    list order) is given. Figure fields left at None take the measured value for a thesis
    preset, else the rule (module docstring).
    """

    name: str = ""
    distance_preset: DistancePreset
    timing_budget_ms: float = Field(ge=18.5, le=MAX_BUDGET_MS)
    zoning: int | None = Field(None, ge=1, le=4)
    rois: list[Roi] | None = None
    cycle_ms: float | None = Field(None, gt=0)
    reach_m: float | None = Field(None, gt=0)
    limit_m: float | None = Field(None, gt=0)
    sigma_limit_m: float = Field(DEFAULT_SIGMA_LIMIT_M, gt=0)
    section: str = ""
    note: str = ""

    @model_validator(mode="after")
    def _check(self) -> OperatingMode:
        if (self.zoning is None) == (self.rois is None):
            raise ValueError("give exactly one of 'zoning' (1..4) and 'rois'")
        if self.rois is not None and not 1 <= len(self.rois) <= 16:
            raise ValueError(f"'rois' must list 1..16 ROIs, got {len(self.rois)}")
        low = MIN_BUDGET_MS[self.distance_preset]
        if self.timing_budget_ms < low:
            raise ValueError(
                f"timing_budget_ms {self.timing_budget_ms} below the {self.distance_preset} preset's minimum {low} ms"
            )
        return self

    @property
    def zones(self) -> list[Zone]:
        """The zones in measurement order."""
        if self.zoning is not None:
            return thesis_zones(self.zoning)
        return [roi_zone(r, k) for k, r in enumerate(self.rois or [])]

    @property
    def zone_count(self) -> int:
        return self.zoning**2 if self.zoning is not None else len(self.rois or [])

    def figures(self) -> ModeFigures:
        """The mode's cycle, reach, limit and noise figures (measured or by rule)."""
        measured = _measured(self.name) if self.name else None
        if measured is not None and not (
            measured.zones == self.zone_count
            and measured.timing_budget_ms == self.timing_budget_ms
            and measured.preset == self.distance_preset
        ):
            measured = None  # a user mode that merely reuses a preset's name
        used: list[str] = []
        n = self.zone_count
        if self.cycle_ms is not None:
            cycle = self.cycle_ms
            used.append("cycle_ms (given)")
        elif measured is not None and measured.cycle_ms is not None:
            cycle = measured.cycle_ms
            used.append("cycle_ms")
        else:
            overhead, slope = cycle_fit()
            cycle = n * (overhead + slope * self.timing_budget_ms)
        thesis_sampling = measured.thesis_sampling_ms if measured and measured.thesis_sampling_ms else cycle
        area = float(np.mean([z.area_fraction for z in self.zones]))
        datasheet = DATASHEET_REACH_M[self.distance_preset]
        if self.reach_m is not None:
            reach = self.reach_m
            used.append("reach_m (given)")
        elif measured is not None and measured.reach_m is not None:
            reach = measured.reach_m
            used.append("reach_m")
        else:
            reach_ref, budget_ref, gamma = reach_fit(self.distance_preset)
            reach = reach_ref * (area * self.timing_budget_ms / budget_ref) ** gamma
        hard = self.distance_preset == "short"
        if self.limit_m is not None:
            limit = self.limit_m
        else:
            limit = reach if hard else datasheet
        if not hard:
            reach = min(reach, limit)
        return ModeFigures(
            cycle_ms=float(cycle),
            slot_ms=float(cycle / n),
            thesis_sampling_ms=float(thesis_sampling),
            reach_m=float(reach),
            limit_m=float(max(limit, reach)),
            noise_c=noise_fit(self.distance_preset),
            bias_b=0.0 if hard else bias_fit(),
            sigma_limit_m=self.sigma_limit_m,
            measured=tuple(used),
        )


def _preset_mode(name: str, zones: int, budget: float, preset: str, section: str = "", note: str = "") -> OperatingMode:
    return OperatingMode(
        name=name, distance_preset=preset, timing_budget_ms=budget, zoning=int(round(np.sqrt(zones))),
        section=section, note=note,
    )


@lru_cache(maxsize=1)
def presets() -> dict[str, OperatingMode]:
    """The named presets: the thesis's measured modes, then a few rule-based conveniences."""
    out = {m.name: _preset_mode(m.name, m.zones, m.timing_budget_ms, m.preset, m.section, m.note) for m in THESIS_MEASUREMENTS}
    for name, zones, budget, preset in _EXTRA_PRESETS:
        out[name] = _preset_mode(name, zones, budget, preset, note="figures by rule (not measured)")
    return out


def resolve_mode(spec: str | OperatingMode | dict) -> OperatingMode:
    """A mode from a preset name, a ``NxN-<budget>ms-<preset>`` name, a YAML file or a dict.

    Raises:
        SensorError: unknown name (lists the presets), invalid file or values.
    """
    if isinstance(spec, OperatingMode):
        return spec
    if isinstance(spec, dict):
        try:
            return OperatingMode.model_validate(spec)
        except Exception as exc:  # pydantic ValidationError -> one line
            from pydantic import ValidationError

            from tofslam.config import format_validation_error

            if isinstance(exc, ValidationError):
                raise SensorError(format_validation_error(exc, "mode")) from None
            raise
    name = str(spec).strip()
    table = presets()
    if name in table:
        return table[name]
    match = _PATTERN.match(name)
    if match:
        n, budget, preset = int(match.group(1)), float(match.group(2)), match.group(3)
        try:
            return OperatingMode(name=name, distance_preset=preset, timing_budget_ms=budget, zoning=n)
        except Exception as exc:
            raise SensorError(f"mode '{name}': {_first_error(exc)}") from None
    if name.endswith((".yaml", ".yml")):
        from tofslam.errors import ConfigError

        try:
            return load_yaml_model(OperatingMode, Path(name))
        except ConfigError as exc:
            raise SensorError(str(exc)) from None
    raise SensorError(
        f"unknown operating mode '{name}' (expected a preset: {', '.join(table)}; "
        "or NxN-<budget>ms-<short|medium|long>, e.g. 3x3-50ms-long; or a mode YAML file)"
    )


def _first_error(exc: Exception) -> str:
    from pydantic import ValidationError

    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        return str(err["msg"]).removeprefix("Value error, ")
    return str(exc)
