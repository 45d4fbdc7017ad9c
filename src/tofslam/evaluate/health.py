"""Tracking health: the figures an RMS hides (the thesis's 1.4 m excursion under a 43 cm RMS, section 4.2.1.5).

The error series is the thesis-compensated position error at the estimate's stamps. Time is
attributed to samples by the midpoint rule: each pose owns half of the interval to each
neighbour, so N poses at spacing dt inside an excursion count as N * dt seconds; an interval
longer than ``gap_factor`` times the median spacing is a gap in the estimate and only its
median-spacing share is owned by the poses beside it (nobody tracked the rest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pydantic import Field

from tofslam.config import StrictModel


class HealthConfig(StrictModel):
    """Thresholds of the tracking-health figures (defaults from issue 4)."""

    stretch_error_m: float = Field(0.5, gt=0.0, description="an error above this starts a bad stretch")
    tracked_error_m: float = Field(0.3, gt=0.0, description="an error below this counts as tracked")
    lost_error_m: float = Field(1.0, gt=0.0, description="a stretch above this error ...")
    lost_duration_s: float = Field(2.0, ge=0.0, description="... lasting longer than this means lost")
    gap_factor: float = Field(3.0, gt=1.0, description="an estimate interval longer than this times the median spacing is a gap")


@dataclass(frozen=True)
class Stretch:
    """A run of consecutive poses above an error threshold.

    Attributes:
        start_s, end_s: first / last pose of the run, seconds since the ground truth's start.
        duration_s: the time the run's poses own (midpoint rule), seconds.
        peak_error_m: largest error in the run, metres.
    """

    start_s: float
    end_s: float
    duration_s: float
    peak_error_m: float


@dataclass(frozen=True)
class Gap:
    """An interval without estimated poses, seconds since the ground truth's start."""

    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class TrackingHealth:
    """Health figures of one run.

    Attributes:
        error_basis: which error the figures use (always the thesis-compensated position error).
        longest_stretch_above_s: longest run above ``stretch_error_m``, seconds (0 if none).
        longest_stretch: that run, or None.
        tracked_share: share of the ground-truth flight time owned by poses with error below
            ``tracked_error_m`` (0..1).
        lost: True if a run above ``lost_error_m`` lasts longer than ``lost_duration_s``.
        lost_stretches: those runs.
        max_error_m, max_error_at_s: peak error and when, seconds since the ground truth's start.
        gaps: intervals between poses longer than gap_factor x median spacing.
        longest_gap_s: longest of them (0 if none), seconds.
        median_spacing_s: median interval between estimated poses, seconds.
        start_delay_s: first estimated pose after the ground truth's start, seconds.
        end_shortfall_s: ground truth's end after the last estimated pose, seconds.
        thresholds: the HealthConfig used.
    """

    error_basis: str
    longest_stretch_above_s: float
    longest_stretch: Stretch | None
    tracked_share: float
    lost: bool
    lost_stretches: list[Stretch]
    max_error_m: float
    max_error_at_s: float
    gaps: list[Gap]
    longest_gap_s: float
    median_spacing_s: float
    start_delay_s: float
    end_shortfall_s: float
    thresholds: dict


def owned_durations_s(stamps_ns: np.ndarray, gap_factor: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Time each pose owns under the midpoint rule, with gaps cut to the median spacing.

    Args:
        stamps_ns: (N,) increasing stamps.
        gap_factor: an interval longer than this times the median spacing is a gap.

    Returns:
        (owned (N,) seconds, is_gap (N-1,) bool per interval, median spacing in seconds).
    """
    t = np.asarray(stamps_ns, dtype=np.int64)
    dt = np.diff(t).astype(np.float64) * 1e-9
    if len(dt) == 0:
        return np.zeros(len(t)), np.zeros(0, dtype=bool), 0.0
    median = float(np.median(dt))
    is_gap = dt > gap_factor * median
    share = np.where(is_gap, median, dt) * 0.5
    owned = np.zeros(len(t))
    owned[:-1] += share
    owned[1:] += share
    return owned, is_gap, median


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index pairs of the runs of True in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _stretches(mask, t_s, owned, error_m) -> list[Stretch]:
    return [
        Stretch(
            start_s=float(t_s[a]),
            end_s=float(t_s[b]),
            duration_s=float(owned[a : b + 1].sum()),
            peak_error_m=float(error_m[a : b + 1].max()),
        )
        for a, b in _runs(mask)
    ]


def tracking_health(
    stamps_ns: np.ndarray,
    error_m: np.ndarray,
    flight_span_ns: tuple[int, int],
    config: HealthConfig | None = None,
    error_basis: str = "thesis-compensated position error (section 3.6.2)",
) -> TrackingHealth:
    """Health figures from a per-pose position error series.

    Args:
        stamps_ns: (N,) estimate stamps inside the flight span.
        error_m: (N,) thesis-compensated position error, metres.
        flight_span_ns: (start, end) of the ground-truth flight, the denominator of the tracked share.
        config: thresholds; defaults per issue 4.
        error_basis: what ``error_m`` is, recorded in the result.
    """
    cfg = config or HealthConfig()
    t = np.asarray(stamps_ns, dtype=np.int64)
    err = np.asarray(error_m, dtype=np.float64)
    start_ns, end_ns = int(flight_span_ns[0]), int(flight_span_ns[1])
    t_s = (t - start_ns).astype(np.float64) * 1e-9
    owned, is_gap, median = owned_durations_s(t, cfg.gap_factor)
    flight_s = (end_ns - start_ns) * 1e-9

    above = _stretches(err > cfg.stretch_error_m, t_s, owned, err)
    longest = max(above, key=lambda s: s.duration_s) if above else None
    lost_runs = [s for s in _stretches(err > cfg.lost_error_m, t_s, owned, err) if s.duration_s > cfg.lost_duration_s]
    gaps = [Gap(float(t_s[i]), float(t_s[i + 1])) for i in np.flatnonzero(is_gap)]
    i_max = int(np.argmax(err))
    return TrackingHealth(
        error_basis=error_basis,
        longest_stretch_above_s=longest.duration_s if longest else 0.0,
        longest_stretch=longest,
        tracked_share=float(owned[err < cfg.tracked_error_m].sum() / flight_s) if flight_s > 0 else 0.0,
        lost=bool(lost_runs),
        lost_stretches=lost_runs,
        max_error_m=float(err[i_max]),
        max_error_at_s=float(t_s[i_max]),
        gaps=gaps,
        longest_gap_s=max((g.duration_s for g in gaps), default=0.0),
        median_spacing_s=median,
        start_delay_s=float(t_s[0]),
        end_shortfall_s=float((end_ns - int(t[-1])) * 1e-9),
        thresholds=cfg.model_dump(),
    )
