"""The evaluate stage: a run folder + ground truth -> metrics.json, plots and a one-page report.

``evaluate(run_dir, ground_truth)`` pairs the run's ``trajectory.tum`` with the ground truth at
the estimate's stamps and computes three families of figures, all on the same pose pairs:

- the thesis's metric (section 3.6, eq. 3.11-3.13): RMS error per axis after first-pose offset
  compensation, and their sum, the "cumulated RMS error";
- the literature's ATE / RPE through evo (SE(3) Umeyama and origin alignment);
- tracking health on the thesis-compensated position error (longest bad stretch, tracked
  share, gaps, lost).

``compare(run_dirs, out)`` puts evaluated runs side by side (Markdown + CSV table, one overlay plot).
"""

from __future__ import annotations

import csv
import io
import json
import sys
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from tofslam.config import StrictModel, atomic_write_text
from tofslam.errors import EvaluationError, TofslamError
from tofslam.evaluate.ground_truth import load_ground_truth, pair_with_ground_truth
from tofslam.evaluate.health import HealthConfig, TrackingHealth, tracking_health
from tofslam.evaluate.standard import StandardMetrics, standard_metrics
from tofslam.evaluate.thesis import ThesisMetric, axes_for_dim, thesis_metric
from tofslam.geometry import Trajectory

METRICS_FILE = "metrics.json"
REPORT_FILE = "report.md"
TRAJECTORY_PLOT = "trajectory.png"
ERRORS_PLOT = "errors.png"
MAP_PLOT = "map_trajectories.png"
MATCHED_GROUND_TRUTH = "ground_truth_matched.tum"
COMPENSATED_ESTIMATE = "trajectory_compensated.tum"

ASSOCIATION_NOTE = (
    "ground truth interpolated (linear position, slerp rotation) at the estimate's timestamps; "
    "the thesis down-sampled the ground truth to the estimate's size (section 3.6.1)"
)
COMPENSATION_NOTE = (
    "thesis metric: first-pose position offset subtracted and first-pose yaw difference rotated out "
    "(eq. 3.11-3.12, no roll/pitch), RMS per axis (eq. 3.13), cumulated RMS error = sum of the per-axis RMS"
)


class EvaluationConfig(StrictModel):
    """Settings of ``evaluate`` (YAML via ``tofslam evaluate --config``)."""

    association_max_diff_s: float = Field(
        0.1, gt=0.0, description="compare an estimated pose only if a ground-truth sample lies this close in time"
    )
    health: HealthConfig = Field(default_factory=HealthConfig)


@dataclass(frozen=True)
class YawError:
    """Yaw of the compensated estimate minus the true yaw, degrees (wrapped to +-180)."""

    rms_deg: float
    mean_abs_deg: float
    max_abs_deg: float


@dataclass(frozen=True)
class EvaluationSeries:
    """Per-pose data behind the figures (kept out of metrics.json; in the TUM files instead)."""

    t_s: np.ndarray
    estimate: Trajectory
    estimate_compensated: Trajectory
    ground_truth: Trajectory
    errors_xyz_m: np.ndarray
    error_norm_m: np.ndarray
    ground_truth_in_estimate_frame_xyz: np.ndarray


@dataclass(frozen=True)
class EvaluationResult:
    """Everything ``evaluate`` measured about one run (``to_dict`` is what metrics.json holds).

    Attributes:
        run_dir: the run folder (as given).
        label: the run's name in titles and tables (default: the folder's name).
        estimate_source / ground_truth_source: the files read.
        dim: "2d" or "3d"; dim_reason says how it was chosen.
        n_poses_estimate: poses in trajectory.tum.
        n_poses_compared: poses inside the ground truth's span (the pairs every figure uses).
        n_poses_outside_ground_truth: estimated poses outside that span (not compared).
        n_poses_in_ground_truth_gaps: estimated poses with no ground-truth sample within
            ``association_max_diff_s`` (not compared).
        estimate_span_s / ground_truth_span_s: [first, last] stamp, seconds (absolute).
        thesis: section 3.6's figures.
        standard: evo's ATE / RPE.
        yaw_error: yaw after thesis compensation vs truth.
        health: tracking health on the thesis-compensated position error.
        notes: how the figures were obtained.
        config: the EvaluationConfig used.
        files: output kind -> file name inside the run folder (relative, so it stays valid
            when the folder is moved or renamed into place).
        series: per-pose arrays for plots (not serialized).
    """

    run_dir: str
    label: str
    estimate_source: str
    ground_truth_source: str
    dim: str
    dim_reason: str
    n_poses_estimate: int
    n_poses_compared: int
    n_poses_outside_ground_truth: int
    n_poses_in_ground_truth_gaps: int
    estimate_span_s: list[float]
    ground_truth_span_s: list[float]
    thesis: ThesisMetric
    standard: StandardMetrics
    yaw_error: YawError
    health: TrackingHealth
    notes: list[str]
    config: dict = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    series: EvaluationSeries | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready nested dict (no per-pose arrays)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in fields(self) if f.name != "series"}


def _jsonable(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        out = {f.name: _jsonable(getattr(value, f.name)) for f in fields(value)}
        for name in ("duration_s",):  # derived properties worth keeping (Gap)
            if hasattr(type(value), name) and isinstance(getattr(type(value), name), property):
                out[name] = _jsonable(getattr(value, name))
        return out
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def resolve_dim(dim: str, run_dir: Path, estimate: Trajectory) -> tuple[str, str]:
    """Pick 2D or 3D: as given, else by the run's map (map.ply = 3D, map.yaml = 2D), else by the estimate's z.

    Raises:
        EvaluationError: ``dim`` is not 2d, 3d or auto.
    """
    if dim in ("2d", "3d"):
        return dim, "given"
    if dim != "auto":
        raise EvaluationError(f"dim '{dim}': expected 2d, 3d or auto")
    if (run_dir / "map.ply").is_file():
        return "3d", "run has map.ply (3D SLAM)"
    if (run_dir / "map.yaml").is_file():
        return "2d", "run has map.yaml (2D SLAM)"
    z_span = float(np.ptp(estimate.positions_xyz[:, 2])) if len(estimate) else 0.0
    if z_span < 1e-6:
        return "2d", "estimate has constant z"
    return "3d", f"estimate z varies by {z_span:.3f} m"


def _load_estimate(run_dir: Path) -> tuple[Path, Trajectory]:
    from tofslam.io.tum import read_tum

    if not run_dir.is_dir():
        raise EvaluationError(f"{run_dir}: run folder not found (expected a folder holding trajectory.tum)")
    path = run_dir / "trajectory.tum"
    if not path.is_file():
        raise EvaluationError(f"{path}: missing (a run folder written by 'tofslam slam' holds trajectory.tum)")
    return path, read_tum(path)


def default_ground_truth(run_dir: Path) -> Path:
    """The recording named in RUN/recording.txt (written by slam).

    Raises:
        EvaluationError: no recording.txt, or it is empty.
    """
    ref = Path(run_dir) / "recording.txt"
    if not ref.is_file():
        raise EvaluationError(f"{ref}: missing; give the ground truth with --ground-truth RECORDING_OR_TUM")
    try:
        text = ref.read_text(encoding="utf-8").strip()
    except UnicodeDecodeError:
        raise EvaluationError(f"{ref}: not UTF-8 text, expected the recording's path") from None
    if not text:
        raise EvaluationError(f"{ref}: empty; give the ground truth with --ground-truth RECORDING_OR_TUM")
    return Path(text.splitlines()[0].strip())


def evaluate(
    run_dir: Path,
    ground_truth: Path | Trajectory | None = None,
    dim: str = "auto",
    config: EvaluationConfig | None = None,
    write: bool = True,
    label: str | None = None,
    ground_truth_label: str | None = None,
) -> EvaluationResult:
    """Evaluate a SLAM run against ground truth and write metrics.json, plots and report.md into it.

    Args:
        run_dir: run folder holding trajectory.tum (and maybe map.yaml/map.ply, config.yaml, layout.yaml).
        ground_truth: recording folder, bag, TUM file, or a Trajectory; None = the recording
            named in run_dir/recording.txt.
        dim: "2d", "3d" or "auto" (see :func:`resolve_dim`).
        config: association tolerance and tracking-health thresholds (defaults per issue 4).
        write: write the output files (False: compute only).
        label: the run's name in plot titles and the report (default: run_dir's name; pass the
            final name when evaluating inside a staged temporary folder).
        ground_truth_label: how to name a ground truth given as a Trajectory (e.g. its recording).

    Returns:
        EvaluationResult; its ``files`` names what was written.

    Raises:
        EvaluationError, TrajectoryError, BagError: missing/malformed inputs, no time overlap,
            a recording without ground-truth poses.
    """
    run_dir = Path(run_dir)
    est_path, estimate = _load_estimate(run_dir)
    if isinstance(ground_truth, Trajectory):
        gt, gt_name = ground_truth, ground_truth_label or "ground truth (given as a trajectory)"
    else:
        gt_path = Path(ground_truth) if ground_truth is not None else default_ground_truth(run_dir)
        gt, gt_name = load_ground_truth(gt_path), str(gt_path)
    dim, dim_reason = resolve_dim(dim, run_dir, estimate)
    config = config or EvaluationConfig()
    cfg = config.health

    pairs = pair_with_ground_truth(estimate, gt, str(est_path), gt_name, max_diff_s=config.association_max_diff_s)
    thesis = thesis_metric(pairs.estimate, pairs.ground_truth, dim)
    standard = standard_metrics(pairs.estimate, pairs.ground_truth, dim)
    axes_txt = "+".join(axes_for_dim(dim))
    health = tracking_health(
        pairs.estimate.stamps_ns,
        thesis.error_norm_m,
        (int(gt.stamps_ns[0]), int(gt.stamps_ns[-1])),
        cfg,
        error_basis=f"thesis-compensated position error, norm over {axes_txt} (section 3.6.2)",
    )
    yaw_deg = np.degrees(np.abs(thesis.yaw_error_rad))
    result = EvaluationResult(
        run_dir=str(run_dir),
        label=label or run_dir.resolve().name,
        estimate_source=str(est_path),
        ground_truth_source=gt_name,
        dim=dim,
        dim_reason=dim_reason,
        n_poses_estimate=len(estimate),
        n_poses_compared=len(pairs.estimate),
        n_poses_outside_ground_truth=pairs.n_outside,
        n_poses_in_ground_truth_gaps=pairs.n_in_ground_truth_gaps,
        estimate_span_s=[float(estimate.stamps_ns[0]) * 1e-9, float(estimate.stamps_ns[-1]) * 1e-9],
        ground_truth_span_s=[float(gt.stamps_ns[0]) * 1e-9, float(gt.stamps_ns[-1]) * 1e-9],
        thesis=thesis.metric,
        standard=standard,
        yaw_error=YawError(
            rms_deg=float(np.sqrt(np.mean(yaw_deg**2))),
            mean_abs_deg=float(np.mean(yaw_deg)),
            max_abs_deg=float(np.max(yaw_deg)),
        ),
        health=health,
        notes=[
            f"{ASSOCIATION_NOTE}; an estimated pose is compared only if a ground-truth sample lies within "
            f"{config.association_max_diff_s:g} s of it",
            COMPENSATION_NOTE,
            f"ATE/RPE by evo on the same pose pairs{' projected onto the XY plane' if dim == '2d' else ''}; "
            "RPE per second on a 1 s grid of interpolated poses; yaw error = yaw of the thesis-compensated "
            "estimate minus the true yaw",
            f"health figures use the {health.error_basis}",
        ],
        config=config.model_dump(),
        series=EvaluationSeries(
            t_s=(pairs.estimate.stamps_ns - gt.stamps_ns[0]).astype(np.float64) * 1e-9,
            estimate=pairs.estimate,
            estimate_compensated=thesis.estimate_compensated,
            ground_truth=pairs.ground_truth,
            errors_xyz_m=thesis.errors_xyz_m,
            error_norm_m=thesis.error_norm_m,
            ground_truth_in_estimate_frame_xyz=thesis.compensation.ground_truth_to_estimate_frame(
                pairs.ground_truth.positions_xyz
            ),
        ),
    )
    if write:
        result = _write_outputs(result, run_dir, cfg)
    return result


def _write_outputs(result: EvaluationResult, run_dir: Path, cfg: HealthConfig) -> EvaluationResult:
    """TUM pairs, PNGs, report.md, and metrics.json last (its presence = evaluation complete)."""
    from dataclasses import replace

    from tofslam.evaluate import plots
    from tofslam.evaluate.mapview import read_point_map
    from tofslam.evaluate.report import read_setup, render_report
    from tofslam.io.maps import read_occupancy_map
    from tofslam.io.tum import write_tum

    s = result.series
    assert s is not None
    setup = read_setup(run_dir)  # read first: a malformed config fails before anything is written
    map_image = read_occupancy_map(run_dir / "map.yaml") if (run_dir / "map.yaml").is_file() else None
    map_points = read_point_map(run_dir / "map.ply") if (run_dir / "map.ply").is_file() else None
    title = result.label
    files: dict[str, str] = {
        "ground_truth_matched": MATCHED_GROUND_TRUTH,
        "estimate_compensated": COMPENSATED_ESTIMATE,
        "trajectory_plot": TRAJECTORY_PLOT,
        "errors_plot": ERRORS_PLOT,
        "map_plot": MAP_PLOT,
        "report": REPORT_FILE,
        "metrics": METRICS_FILE,
    }

    write_tum(run_dir / MATCHED_GROUND_TRUTH, s.ground_truth)
    write_tum(run_dir / COMPENSATED_ESTIMATE, s.estimate_compensated)

    plots.plot_trajectories(run_dir / TRAJECTORY_PLOT, s.ground_truth.positions_xyz, s.estimate_compensated.positions_xyz, result.dim, title)
    bands = plots.ErrorBands(
        thresholds_m={"tracked <": cfg.tracked_error_m, "stretch >": cfg.stretch_error_m, "lost >": cfg.lost_error_m},
        shaded_s=[(st.start_s, st.end_s) for st in result.health.lost_stretches],
    )
    plots.plot_errors(run_dir / ERRORS_PLOT, s.t_s, s.errors_xyz_m, s.error_norm_m, result.dim, bands, title)
    plots.plot_map(run_dir / MAP_PLOT, s.estimate.positions_xyz, s.ground_truth_in_estimate_frame_xyz, map_image, map_points, title)
    result = replace(result, files=files)

    atomic_write_text(run_dir / REPORT_FILE, render_report(result, setup, has_map=map_image is not None or map_points is not None))
    atomic_write_text(run_dir / METRICS_FILE, json.dumps(result.to_dict(), indent=2) + "\n")
    return result


# --------------------------------------------------------------------------------------------
# Summary rows shared by the CLI table, the report and the comparison (from the to_dict form)
# --------------------------------------------------------------------------------------------


def _get(d: dict, path: str) -> Any:
    for key in path.split("."):
        if not isinstance(d, dict) or key not in d or d[key] is None:
            return None
        d = d[key]
    return d


def _fmt(value: Any, scale: float = 1.0, digits: int = 2, suffix: str = "") -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value * scale:.{digits}f}{suffix}"


# (label, key path in to_dict, scale, digits); the thesis's figures named and scaled (cm) as its
# Tables 4.1 and 4.2 print them, so rows compare directly.
SUMMARY_FIELDS: list[tuple[str, str, float, int]] = [
    ("RMS error on x axis [cm]", "thesis.rms_error_x_m", 100.0, 2),
    ("RMS error on y axis [cm]", "thesis.rms_error_y_m", 100.0, 2),
    ("RMS error on z axis [cm]", "thesis.rms_error_z_m", 100.0, 2),
    ("Cumulated RMS error [cm]", "thesis.cumulated_rms_error_m", 100.0, 2),
    ("ATE RMSE, SE(3) aligned [m]", "standard.ate_se3_m.rmse", 1.0, 3),
    ("ATE mean, SE(3) aligned [m]", "standard.ate_se3_m.mean", 1.0, 3),
    ("ATE median, SE(3) aligned [m]", "standard.ate_se3_m.median", 1.0, 3),
    ("ATE max, SE(3) aligned [m]", "standard.ate_se3_m.max", 1.0, 3),
    ("ATE RMSE, origin aligned [m]", "standard.ate_origin_m.rmse", 1.0, 3),
    ("ATE max, origin aligned [m]", "standard.ate_origin_m.max", 1.0, 3),
    ("RPE per 1 m, translation RMSE [m]", "standard.rpe_per_m_translation_m.rmse", 1.0, 3),
    ("RPE per 1 m, rotation RMSE [deg]", "standard.rpe_per_m_rotation_deg.rmse", 1.0, 2),
    ("RPE per 1 s, translation RMSE [m]", "standard.rpe_per_s_translation_m.rmse", 1.0, 3),
    ("RPE per 1 s, rotation RMSE [deg]", "standard.rpe_per_s_rotation_deg.rmse", 1.0, 2),
    ("Yaw error RMS [deg]", "yaw_error.rms_deg", 1.0, 2),
    ("Yaw error max [deg]", "yaw_error.max_abs_deg", 1.0, 2),
    ("Max position error [m]", "health.max_error_m", 1.0, 3),
    ("Longest stretch above 0.5 m [s]", "health.longest_stretch_above_s", 1.0, 2),
    ("Tracked share, error < 0.3 m [%]", "health.tracked_share", 100.0, 1),
    ("Lost (> 1 m for > 2 s)", "health.lost", 1.0, 0),
    ("Gaps in the estimate", "health.gaps", 1.0, 0),
    ("Longest gap [s]", "health.longest_gap_s", 1.0, 2),
    ("Poses compared", "n_poses_compared", 1.0, 0),
]


def _threshold_label(label: str, metrics: dict) -> str:
    """Put the run's actual thresholds into the health labels."""
    th = _get(metrics, "health.thresholds") or {}
    if label.startswith("Longest stretch above") and "stretch_error_m" in th:
        return f"Longest stretch above {th['stretch_error_m']:g} m [s]"
    if label.startswith("Tracked share") and "tracked_error_m" in th:
        return f"Tracked share, error < {th['tracked_error_m']:g} m [%]"
    if label.startswith("Lost") and "lost_error_m" in th:
        return f"Lost (> {th['lost_error_m']:g} m for > {th['lost_duration_s']:g} s)"
    return label


def summary_rows(metrics: dict) -> list[tuple[str, str]]:
    """(label, formatted value) rows of a metrics dict (the to_dict / metrics.json form)."""
    rows = []
    for label, path, scale, digits in SUMMARY_FIELDS:
        value = _get(metrics, path)
        if path == "thesis.rms_error_z_m" and metrics.get("dim") != "3d":
            continue
        if path == "health.gaps":
            value = len(value) if isinstance(value, list) else None
            rows.append((label, "-" if value is None else str(value)))
            continue
        if isinstance(value, int) and not isinstance(value, bool) and digits == 0:
            rows.append((label, str(value)))
            continue
        rows.append((_threshold_label(label, metrics), _fmt(value, scale, digits)))
    return rows


# --------------------------------------------------------------------------------------------
# compare
# --------------------------------------------------------------------------------------------

# CSV columns: (header, key path) in SI units, one row per run.
CSV_FIELDS: list[tuple[str, str]] = [
    ("dim", "dim"),
    ("rms_error_x_m", "thesis.rms_error_x_m"),
    ("rms_error_y_m", "thesis.rms_error_y_m"),
    ("rms_error_z_m", "thesis.rms_error_z_m"),
    ("cumulated_rms_error_m", "thesis.cumulated_rms_error_m"),
    ("ate_se3_rmse_m", "standard.ate_se3_m.rmse"),
    ("ate_se3_max_m", "standard.ate_se3_m.max"),
    ("ate_origin_rmse_m", "standard.ate_origin_m.rmse"),
    ("rpe_per_m_translation_rmse_m", "standard.rpe_per_m_translation_m.rmse"),
    ("rpe_per_m_rotation_rmse_deg", "standard.rpe_per_m_rotation_deg.rmse"),
    ("rpe_per_s_translation_rmse_m", "standard.rpe_per_s_translation_m.rmse"),
    ("rpe_per_s_rotation_rmse_deg", "standard.rpe_per_s_rotation_deg.rmse"),
    ("yaw_error_rms_deg", "yaw_error.rms_deg"),
    ("max_error_m", "health.max_error_m"),
    ("longest_stretch_above_s", "health.longest_stretch_above_s"),
    ("tracked_share", "health.tracked_share"),
    ("lost", "health.lost"),
    ("longest_gap_s", "health.longest_gap_s"),
    ("n_poses_compared", "n_poses_compared"),
]


@dataclass(frozen=True)
class ComparisonResult:
    """What ``compare`` produced.

    Attributes:
        names: run labels, in the order given.
        metrics: each run's metrics.json content.
        out_dir: folder holding comparison.md, comparison.csv, comparison.png.
    """

    names: list[str]
    metrics: list[dict]
    out_dir: Path

    @property
    def files(self) -> dict[str, Path]:
        return {k: self.out_dir / f"comparison.{k}" for k in ("md", "csv", "png")}


def _run_names(run_dirs: list[Path]) -> list[str]:
    names = [p.resolve().name for p in run_dirs]
    if len(set(names)) == len(names):
        return names
    return [f"{p.resolve().parent.name}/{p.resolve().name}" if names.count(p.resolve().name) > 1 else p.resolve().name for p in run_dirs]


def run_folders(paths: list[Path]) -> list[Path]:
    """Run folders named by ``paths``: each a run folder, or a study folder whose ``runs/*`` are taken.

    Raises:
        EvaluationError: a path is not a folder.
    """
    out: list[Path] = []
    for d in paths:
        d = Path(d)
        if not d.is_dir():
            raise EvaluationError(f"{d}: not a folder (expected a run folder or a study folder)")
        out += sorted(p for p in (d / "runs").iterdir() if p.is_dir()) if (d / "runs").is_dir() else [d]
    return out


def analysed_runs(runs: list[Path], analyse):
    """Yield ``(run, analyse(run))`` for each run folder, in order; a run that ``analyse`` refuses
    (a :class:`~tofslam.errors.TofslamError`: missing files, no ground truth) is printed as skipped."""
    for run in runs:
        try:
            result = analyse(run)
        except TofslamError as exc:
            print(f"{run.name}: skipped: {exc}")
            continue
        yield run, result


def analyse_run_dirs(paths: list[Path], analyse, needs: str) -> list[tuple[Path, Any]] | None:
    """``(run, analyse(run))`` for every run folder named by ``paths`` (:func:`run_folders`; a run
    that ``analyse`` refuses is printed as skipped), for the benchmark scripts. None, after a one-line
    error on stderr, when a path is not a folder or no run could be analysed (``needs``: what a run
    must have, for that error)."""
    try:
        runs = run_folders(paths)
    except EvaluationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return None
    done = list(analysed_runs(runs, analyse))
    if not done:
        print(f"error: no run with {needs} found", file=sys.stderr)
        return None
    return done


def load_metrics(run_dir: Path) -> dict:
    """A run's metrics.json.

    Raises:
        EvaluationError: missing (run not evaluated yet) or not valid JSON.
    """
    path = Path(run_dir) / METRICS_FILE
    if not path.is_file():
        raise EvaluationError(f"{path}: missing; run 'tofslam evaluate {run_dir} --ground-truth ...' first")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise EvaluationError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except UnicodeDecodeError:
        raise EvaluationError(f"{path}: not UTF-8 text, expected JSON") from None
    if not isinstance(data, dict) or "thesis" not in data:
        raise EvaluationError(f"{path}: not an evaluation result (no 'thesis' section)")
    return data


def comparison_rows(metrics: list[dict]) -> list[tuple[str, list[str]]]:
    """(label, one formatted value per run) rows; a figure a run lacks (z in 2D) shows as '-'."""
    per_run = [dict(summary_rows(m)) for m in metrics]
    labels = list(dict.fromkeys(label for m in metrics for label, _ in summary_rows(m)))
    return [(label, [r.get(label, "-") for r in per_run]) for label in labels]


def comparison_markdown(names: list[str], metrics: list[dict]) -> str:
    """Metrics as rows, runs as columns."""
    lines = ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for label, values in comparison_rows(metrics):
        lines.append(f"| {label} | " + " | ".join(values) + " |")
    return "\n".join(lines) + "\n"


def comparison_csv(names: list[str], metrics: list[dict]) -> str:
    """One row per run, SI units."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["run", "run_dir"] + [h for h, _ in CSV_FIELDS])
    for name, m in zip(names, metrics):
        row = [name, m.get("run_dir", "")]
        for _, path in CSV_FIELDS:
            v = _get(m, path)
            row.append("" if v is None else v)
        writer.writerow(row)
    return buf.getvalue()


def compare(run_dirs: list[Path], out: Path, force: bool = False) -> ComparisonResult:
    """Put evaluated runs side by side: comparison.md, comparison.csv, comparison.png in ``out``.

    Args:
        run_dirs: run folders already evaluated (each holds metrics.json and the matched TUMs).
        out: output folder (written whole or not at all).
        force: replace an existing ``out``.

    Raises:
        EvaluationError: no runs, a run not evaluated yet.
        OutputExistsError: ``out`` exists and not ``force``.
    """
    from tofslam.evaluate import plots
    from tofslam.io.output import check_output_path, staged_output_dir
    from tofslam.io.tum import read_tum

    run_dirs = [Path(p) for p in run_dirs]
    if not run_dirs:
        raise EvaluationError("compare: no run folders given")
    check_output_path(Path(out), force)
    metrics = [load_metrics(p) for p in run_dirs]
    names = _run_names(run_dirs)
    overlay = []
    for name, run_dir, m in zip(names, run_dirs, metrics):
        est = read_tum(run_dir / COMPENSATED_ESTIMATE)
        gt = read_tum(run_dir / MATCHED_GROUND_TRUTH)
        if not np.array_equal(est.stamps_ns, gt.stamps_ns):
            raise EvaluationError(f"{run_dir}: {COMPENSATED_ESTIMATE} and {MATCHED_GROUND_TRUTH} differ in stamps; re-run evaluate")
        n_axes = 3 if m.get("dim") == "3d" else 2
        gt_t0_ns = int(round(float(m["ground_truth_span_s"][0]) * 1e9))
        overlay.append(
            plots.OverlayRun(
                name=name,
                t_s=(est.stamps_ns - gt_t0_ns).astype(np.float64) * 1e-9,
                estimate_xyz=est.positions_xyz,
                ground_truth_xyz=gt.positions_xyz,
                error_m=np.linalg.norm((est.positions_xyz - gt.positions_xyz)[:, :n_axes], axis=1),
            )
        )
    header = "# Comparison of " + ", ".join(names) + "\n\n"
    note = (
        "\nNotes: " + COMPENSATION_NOTE + "; " + ASSOCIATION_NOTE + ".\n\n"
        "![overlay](comparison.png)\n"
    )
    with staged_output_dir(Path(out), force=force) as tmp:
        atomic_write_text(tmp / "comparison.md", header + comparison_markdown(names, metrics) + note)
        atomic_write_text(tmp / "comparison.csv", comparison_csv(names, metrics))
        plots.plot_overlay(tmp / "comparison.png", overlay)
    return ComparisonResult(names=names, metrics=metrics, out_dir=Path(out))
