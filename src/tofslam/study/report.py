"""A study's outputs: results.md and results.csv (ours beside the thesis), results.png, study.json."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from tofslam.config import atomic_write_text
from tofslam.io.output import save_figure
from tofslam.study.runner import RowResult, StudyResult


def _cm(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value * 100.0:.{digits}f}"


def _num(value: float | None, digits: int = 2, scale: float = 1.0) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}"


def _yes_no(value: bool | None) -> str:
    return "-" if value is None else ("yes" if value else "no")


def table_rows(result: StudyResult) -> list[dict[str, str]]:
    """One dict per row with the formatted cells of the results table (Markdown and rich)."""
    out = []
    for r in result.rows:
        ok = r.ok
        out.append({
            "row": r.row.name,
            "setup": r.row.label,
            "RMS x [cm]": _cm(r.figure("rms_x_m")),
            "RMS y [cm]": _cm(r.figure("rms_y_m")),
            "cumulated [cm]": _cm(r.figure("cumulated_rms_m")) if ok else "failed",
            "ATE [cm]": _cm(r.figure("ate_se3_rmse_m")),
            "tracked [%]": _num(r.figure("tracked_share"), 1, 100.0),
            "lost": _yes_no(r.figure("lost")),
            "longest > 0.5 m [s]": _num(r.figure("longest_stretch_above_s"), 1),
            "off flagged [%]": _num(r.figure("off_flagged_share"), 0, 100.0),
            "thesis [cm]": r.row.thesis.cell(),
            "ours/thesis": _num(r.ratio_to_thesis, 2),
            "target": r.verdict.criteria_text,
            "met": r.verdict.met_text,
        })
    return out


TABLE_COLUMNS = (
    "row", "setup", "RMS x [cm]", "RMS y [cm]", "cumulated [cm]", "ATE [cm]", "tracked [%]", "lost",
    "longest > 0.5 m [s]", "off flagged [%]", "thesis [cm]", "ours/thesis", "target", "met",
)


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def render_markdown(result: StudyResult) -> str:
    """results.md: the table, the thesis's sources, failures and the settings."""
    spec = result.spec
    met, judged = result.n_targets_met
    lines = [
        f"# Study {spec.name}",
        "",
        spec.description or "",
        "",
        f"Rows: {len(result.rows)}, failed: {result.n_failed}, targets met: {met} of {judged} rows with a target. "
        f"Seed {result.seed}; flights: {'cut to %g s (--quick)' % result.quick_duration_s if result.quick_duration_s else 'full'}.",
        "",
        "Ours: thesis metric (section 3.6: first-pose offset compensation, RMS per axis, cumulated = x + y), "
        "ATE = RMSE after SE(3) Umeyama alignment (evo), tracked = share of the flight with error < 0.3 m, "
        "lost = error > 1 m for > 2 s, longest stretch with error > 0.5 m, off flagged = share of the poses more than "
        "0.5 m off that the SLAM flagged as low quality (quality.csv). Thesis: Cartographer, hand-tuned per setup.",
        "",
        "| " + " | ".join(TABLE_COLUMNS) + " |",
        "|" + "|".join("---" if c in ("row", "setup", "target") else "---:" for c in TABLE_COLUMNS) + "|",
    ]
    for cells in table_rows(result):
        lines.append("| " + " | ".join(_md_escape(cells[c]) for c in TABLE_COLUMNS) + " |")
    lines += ["", "## Thesis figures", "", "| row | thesis RMS x [cm] | thesis RMS y [cm] | thesis cumulated [cm] | source | note |",
              "|---|---:|---:|---:|---|---|"]
    for r in result.rows:
        t = r.row.thesis
        lines.append(f"| {r.row.name} | {_num(t.rms_x_cm)} | {_num(t.rms_y_cm)} | {t.cell()} | {_md_escape(t.source)} | {_md_escape(t.note)} |")
    lines += ["", "## Per row", "", "| row | world | SLAM family | real-time factor | plots |", "|---|---|---|---:|---|"]
    for r in result.rows:
        if r.ok:
            rel = Path(r.run.run_dir).relative_to(result.out_dir) if r.run.run_dir else None
            plots = f"[trajectory]({rel}/trajectory.png), [errors]({rel}/errors.png), [map]({rel}/map_trajectories.png)" if rel else "-"
            rtf = r.run.slam.get("realtime_factor")
            lines.append(f"| {r.row.name} | {r.row.world} | {r.run.slam.get('family', '-')} | {_num(rtf, 0)} | {plots}"
                         f"{' (reused)' if r.run.reused else ''} |")
        else:
            lines.append(f"| {r.row.name} | {r.row.world} | - | - | failed |")
    failed = [r for r in result.rows if not r.ok]
    if failed:
        lines += ["", "## Failures", ""]
        lines += [f"- {r.row.name}: {_md_escape(r.run.error or 'unknown error')}" for r in failed]
    lines += ["", "## Settings", "", f"- study file: {result.spec_path}"]
    lines.append(f"- simulation: {json.dumps(spec.simulation, sort_keys=True) if spec.simulation else 'SimConfig defaults'}")
    lines.append(f"- emulation: {json.dumps(spec.emulate, sort_keys=True) if spec.emulate else 'EmulateConfig defaults'}")
    if spec.slam:
        lines.append(f"- SLAM: the defaults of each row's sensor family (no per-row tuning), with {json.dumps(spec.slam, sort_keys=True)} for every row")
    else:
        lines.append("- SLAM: the defaults of each row's sensor family (no per-row tuning)")
    for w, info in result.recordings.items():
        state = f"failed: {info.error}" if info.error else ("reused" if info.reused else "simulated")
        dur = f", {info.duration_s:.1f} s of flight" if info.duration_s is not None else ""
        lines.append(f"- recording {w}: {Path(info.path).relative_to(result.out_dir)} ({state}{dur})")
    lines.append(f"- wall time {result.elapsed_s:.1f} s with {result.jobs} job(s)")
    return "\n".join(lines) + "\n"


CSV_COLUMNS = (
    "row", "world", "setup", "status", "error", "rms_x_cm", "rms_y_cm", "cumulated_rms_cm", "ate_se3_rmse_cm",
    "tracked_share_pct", "lost", "longest_stretch_above_0.5m_s", "max_error_m", "off_flagged_pct", "on_flagged_pct",
    "thesis_outcome", "thesis_rms_x_cm",
    "thesis_rms_y_cm", "thesis_cumulated_rms_cm", "ratio_to_thesis", "target", "target_met", "thesis_source",
    "slam_family", "realtime_factor", "run_dir",
)


def _csv_value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def csv_record(r: RowResult) -> dict[str, object]:
    """One CSV row (numbers unformatted beyond 6 significant digits; empty = not available)."""
    f = r.figure
    scale = lambda v, k: None if v is None else v * k  # noqa: E731
    t = r.row.thesis
    return {
        "row": r.row.name,
        "world": r.row.world,
        "setup": r.row.label,
        "status": "ok" if r.ok else "failed",
        "error": r.run.error or "",
        "rms_x_cm": scale(f("rms_x_m"), 100.0),
        "rms_y_cm": scale(f("rms_y_m"), 100.0),
        "cumulated_rms_cm": scale(f("cumulated_rms_m"), 100.0),
        "ate_se3_rmse_cm": scale(f("ate_se3_rmse_m"), 100.0),
        "tracked_share_pct": scale(f("tracked_share"), 100.0),
        "lost": f("lost"),
        "longest_stretch_above_0.5m_s": f("longest_stretch_above_s"),
        "max_error_m": f("max_error_m"),
        "off_flagged_pct": scale(f("off_flagged_share"), 100.0),
        "on_flagged_pct": scale(f("on_flagged_share"), 100.0),
        "thesis_outcome": t.outcome,
        "thesis_rms_x_cm": t.rms_x_cm,
        "thesis_rms_y_cm": t.rms_y_cm,
        "thesis_cumulated_rms_cm": t.cumulated_rms_cm,
        "ratio_to_thesis": r.ratio_to_thesis,
        "target": r.verdict.criteria_text if r.verdict.checks else "",
        "target_met": r.verdict.met,
        "thesis_source": t.source,
        "slam_family": r.run.slam.get("family") if r.ok else None,
        "realtime_factor": r.run.slam.get("realtime_factor") if r.ok else None,
        "run_dir": r.run.run_dir or "",
    }


def render_csv(result: StudyResult) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in result.rows:
        rec = csv_record(r)
        writer.writerow([_csv_value(rec[c]) for c in CSV_COLUMNS])
    return buf.getvalue()


def _cm_or_none(value_m: float | None) -> float | None:
    return None if value_m is None else value_m * 100.0


def plot_results(path: Path, result: StudyResult) -> None:
    """results.png: per row our cumulated RMS beside the thesis's, with the target's threshold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result.rows
    n = len(rows)
    fig, ax = plt.subplots(figsize=(10.0, 1.8 + 0.42 * n))
    ys = range(n)
    height = 0.38
    values_cm = [v for r in rows for v in (_cm_or_none(r.figure("cumulated_rms_m")), r.row.thesis.cumulated_rms_cm)
                 if v is not None and v > 0]
    lo_cm, hi_cm = min(values_cm, default=1.0), max(values_cm, default=10.0)
    # A diverged row (metres or more) would flatten every other bar: log axis when the range is wide.
    log = hi_cm / lo_cm > 30.0
    if log:
        left = 10.0 ** np.floor(np.log10(lo_cm / 1.5))
        x_max = hi_cm * 3.0
        ax.set_xscale("log")
    else:
        left, x_max = 0.0, hi_cm * 1.15

    def after(x: float) -> float:
        return x * 1.08 if log else x + x_max * 0.01

    for i, r in enumerate(rows):
        ours = _cm_or_none(r.figure("cumulated_rms_m"))
        thesis = r.row.thesis.cumulated_rms_cm
        y_ours, y_thesis = i - height / 2, i + height / 2
        if ours is not None:
            color = "#2a7ab9" if r.verdict.met is not False else "#d08a1f"
            ax.barh(y_ours, max(ours - left, 0.0), height, left=left, color=color)
            ax.text(after(max(ours, left)), y_ours, f"{ours:.1f}", va="center", fontsize=7)
        else:
            ax.text(after(left), y_ours, "ours: failed", va="center", fontsize=7, color="#b22222")
        if thesis is not None:
            ax.barh(y_thesis, thesis - left, height, left=left, color="#9a9a9a")
            ax.text(after(thesis), y_thesis, f"{thesis:.1f}", va="center", fontsize=7, color="#555555")
        else:
            ax.text(after(left), y_thesis, f"thesis: {r.row.thesis.outcome}", va="center", fontsize=7, color="#555555")
        limits = []
        for rule in result.spec.rules_for(r.row.name):
            if rule.max_ratio_to_thesis is not None and thesis is not None:
                limits.append(rule.max_ratio_to_thesis * thesis)
            if rule.max_cumulated_rms_cm is not None:
                limits.append(rule.max_cumulated_rms_cm)
        if limits:
            ax.plot([min(limits)] * 2, [i - 0.45, i + 0.45], color="black", lw=1.2)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(color="#2a7ab9", label="ours"),
        Patch(color="#d08a1f", label="ours, target missed"),
        Patch(color="#9a9a9a", label="thesis (Cartographer, hand-tuned)"),
        Line2D([0], [0], color="black", lw=1.2, label="target"),
    ]
    ax.set_yticks(list(ys), [r.row.label for r in rows], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(left if log else 0.0, x_max)
    ax.set_xlabel(f"cumulated RMS error (RMS x + RMS y), cm{', log scale' if log else ''}")
    quick = f", flights cut to {result.quick_duration_s:g} s" if result.quick_duration_s else ""
    ax.set_title(f"{result.spec.name}: ours vs thesis{quick}", fontsize=10, pad=22)
    ax.grid(axis="x", alpha=0.3)
    ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=4, fontsize=8, frameon=False)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def study_json(result: StudyResult) -> dict:
    """Everything of the run, machine-readable (failed rows with their traceback)."""
    return {
        "study": result.spec.name,
        "spec_path": str(result.spec_path),
        "seed": result.seed,
        "quick_duration_s": result.quick_duration_s,
        "jobs": result.jobs,
        "elapsed_s": result.elapsed_s,
        "recordings": {w: asdict(i) for w, i in result.recordings.items()},
        "rows": [
            {
                "row": r.row.model_dump(mode="json"),
                "run": asdict(r.run),
                "ratio_to_thesis": r.ratio_to_thesis,
                "targets": [asdict(c) for c in r.verdict.checks],
                "target_met": r.verdict.met,
            }
            for r in result.rows
        ],
    }


def write_outputs(result: StudyResult) -> StudyResult:
    """Write results.md, results.csv, results.png and study.json; return the result naming them."""
    out = result.out_dir
    files = {"md": out / "results.md", "csv": out / "results.csv", "png": out / "results.png", "json": out / "study.json"}
    atomic_write_text(files["json"], json.dumps(_finite(study_json(result)), indent=2, allow_nan=False) + "\n")
    atomic_write_text(files["csv"], render_csv(result))
    plot_results(files["png"], result)
    atomic_write_text(files["md"], render_markdown(result))
    return replace(result, files=files)


def _finite(value):
    """JSON-safe copy: non-finite floats (an infinite real-time factor) become null, paths strings."""
    import math

    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value
