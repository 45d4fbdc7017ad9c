"""What a recording looked like to the SLAM: sensor dropouts, invalid readings, IMU gaps, jitter.

These findings go into the run's log.txt so a user sees at once why a stretch was marked low
quality (a sensor that stopped, a burst of missing IMU samples) rather than a silently wrong pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class InputReport:
    """Findings about the inputs; ``lines`` is the human-readable log, ``values`` the numbers."""

    lines: list[str] = field(default_factory=list)
    values: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def warn(self, text: str) -> None:
        self.warnings.append(text)
        self.lines.append(f"WARNING: {text}")


def _s(ns: int, t0: int) -> str:
    return f"{(ns - t0) * 1e-9:.2f} s"


def analyse_imu(stamps_ns: np.ndarray, max_gap_s: float, t0: int, report: InputReport) -> None:
    dt = np.diff(stamps_ns).astype(np.float64) * 1e-9
    if len(dt) == 0:
        report.warn("IMU: a single sample only")
        return
    med = float(np.median(dt))
    jitter = float(np.std(dt[dt < 3 * med])) if np.any(dt < 3 * med) else 0.0
    report.values.update(imu_rate_hz=1.0 / med if med > 0 else float("nan"), imu_dt_jitter_ms=jitter * 1e3)
    report.lines.append(
        f"IMU: {len(stamps_ns)} samples at {1.0 / med:.1f} Hz (median), dt jitter {jitter * 1e3:.2f} ms (std)"
    )
    gaps = np.flatnonzero(dt > max_gap_s)
    report.values["imu_gaps"] = float(len(gaps))
    for i in gaps[:20]:
        report.warn(
            f"IMU gap of {dt[i]:.3f} s from {_s(int(stamps_ns[i]), t0)} to {_s(int(stamps_ns[i + 1]), t0)} "
            f"(~{int(round(dt[i] / med)) - 1} samples missing); scans across it are marked low quality"
        )
    if len(gaps) > 20:
        report.lines.append(f"... and {len(gaps) - 20} more IMU gaps")


def analyse_tof(tof, t0: int, t_end: int, report: InputReport) -> None:
    """Per-sensor coverage, invalid-status share, dropouts and header-stamp jitter."""
    n = len(tof)
    invalid = tof.status != 0
    share = float(np.mean(invalid)) if n else 0.0
    report.values["invalid_share"] = share
    report.lines.append(f"ToF: {n} zone readings from {len(np.unique(tof.sensor))} sensors, "
                        f"{share * 100:.1f} % with non-zero status (no valid target)")
    statuses, counts = np.unique(tof.status[invalid], return_counts=True)
    if len(statuses):
        report.lines.append("  invalid statuses: " + ", ".join(f"{int(s)}: {int(c)}" for s, c in zip(statuses, counts)))
    jitters = []
    for s in np.unique(tof.sensor).tolist():
        m = tof.sensor == s
        hs = np.unique(tof.header_stamps_ns[m])
        inv = float(np.mean(invalid[m]))
        if len(hs) < 3:
            report.lines.append(f"  sensor {s}: {len(hs)} read-out cycles only")
            continue
        per = np.diff(hs).astype(np.float64) * 1e-9
        med = float(np.median(per))
        normal = per[per < 2.5 * med]
        jit = float(np.std(normal)) if len(normal) else 0.0
        jitters.append(jit)
        report.lines.append(
            f"  sensor {s}: {len(hs)} cycles, period {med * 1e3:.0f} ms, jitter {jit * 1e3:.1f} ms, "
            f"{inv * 100:.1f} % invalid"
        )
        for i in np.flatnonzero(per > 3 * med)[:10]:
            report.warn(f"sensor {s} silent for {per[i]:.2f} s from {_s(int(hs[i]), t0)} to {_s(int(hs[i + 1]), t0)}")
        if (t_end - hs[-1]) * 1e-9 > 3 * med + 0.5:
            report.warn(f"sensor {s} stopped reporting at {_s(int(hs[-1]), t0)} "
                        f"({(t_end - hs[-1]) * 1e-9:.1f} s before the end)")
        if inv > 0.5:
            report.warn(f"sensor {s}: {inv * 100:.0f} % of its readings have no valid target")
    if jitters:
        report.values["tof_period_jitter_ms"] = float(np.max(jitters) * 1e3)
    t_rel = (tof.stamps_ns - tof.header_stamps_ns) * 1e-9
    if len(t_rel):
        report.lines.append(f"  zone time offsets t: {t_rel.min() * 1e3:.1f} .. {t_rel.max() * 1e3:.1f} ms from the header stamp")


@dataclass(frozen=True)
class HeadingDrift:
    """How far the pose graph turned the local trajectory's heading.

    Attributes:
        rate_rad_s: least-squares slope of (optimized - local) yaw over time. The local heading
            integrates the gyro minus the navigator's bias estimate, so a z-gyro bias it left
            unresolved turns the local heading at (true - estimated bias); where loop closures
            hold the optimized heading to the map, the correction changes at minus that.
        net_rad: the correction at the last node minus the one at the first.
        span_s: time from the first node to the last.
    """

    rate_rad_s: float
    net_rad: float
    span_s: float


def heading_drift(stamps_ns: np.ndarray, local_yaw: np.ndarray, optimized_yaw: np.ndarray) -> HeadingDrift | None:
    """The heading correction's trend over the nodes (None with fewer than three nodes or no time span)."""
    t = (np.asarray(stamps_ns, np.int64) - int(stamps_ns[0])) * 1e-9 if len(stamps_ns) else np.zeros(0)
    if len(t) < 3 or t[-1] <= 0:
        return None
    d = np.unwrap(np.asarray(optimized_yaw, np.float64) - np.asarray(local_yaw, np.float64))
    tc = t - t.mean()
    rate = float(tc @ (d - d.mean()) / (tc @ tc))
    return HeadingDrift(rate, float(d[-1] - d[0]), float(t[-1]))
