"""The one-page run report (Markdown with the PNGs): setup, metrics, plots."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tofslam.evaluate.app import EvaluationResult

MAX_SETUP_LINES = 24


@dataclass(frozen=True)
class RunSetup:
    """What produced a run, as far as the run folder says.

    Attributes:
        recording: the recording path from recording.txt, or None.
        layout: layout.yaml content, or None.
        slam_config: config.yaml content, or None.
        recording_config: the recording folder's config.yaml (simulate / emulate settings, e.g.
            the sensor mode), or None.
        sources: file name -> path of what was read.
    """

    recording: str | None
    layout: Any
    slam_config: Any
    recording_config: Any = None
    sources: dict[str, str] = field(default_factory=dict)


def read_setup(run_dir: Path) -> RunSetup:
    """Read config.yaml, layout.yaml and recording.txt from a run folder when present.

    Raises:
        ConfigError: a present YAML file is malformed (names the file and line).
    """
    from tofslam.config import read_yaml

    run_dir = Path(run_dir)
    sources: dict[str, str] = {}
    values: dict[str, Any] = {}
    for name in ("layout.yaml", "config.yaml"):
        path = run_dir / name
        if path.is_file():
            values[name], _ = read_yaml(path)
            sources[name] = str(path)
        else:
            values[name] = None
    recording = None
    rec_txt = run_dir / "recording.txt"
    if rec_txt.is_file():
        lines = rec_txt.read_text(encoding="utf-8").strip().splitlines()
        recording = lines[0].strip() if lines else None
        sources["recording.txt"] = str(rec_txt)
    recording_config = None
    if recording and (Path(recording) / "config.yaml").is_file():
        recording_config, _ = read_yaml(Path(recording) / "config.yaml")
        sources["recording config.yaml"] = str(Path(recording) / "config.yaml")
    return RunSetup(
        recording=recording,
        layout=values["layout.yaml"],
        slam_config=values["config.yaml"],
        recording_config=recording_config,
        sources=sources,
    )


def _scalar(v: Any) -> str:
    text = str(v)
    return text if len(text) <= 60 else text[:57] + "..."


def flatten_setup(data: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Nested YAML data -> (dotted key, value) pairs; long lists summarised by their length."""
    out: list[tuple[str, str]] = []
    if isinstance(data, dict):
        for k, v in data.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if isinstance(v, (dict, list)):
                out.extend(flatten_setup(v, key))
            else:
                out.append((key, _scalar(v)))
    elif isinstance(data, list):
        if all(not isinstance(v, (dict, list)) for v in data) and len(data) <= 6:
            out.append((prefix or "(list)", _scalar(data)))
        else:
            out.append((prefix or "(list)", f"{len(data)} entries"))
    elif data is not None:
        out.append((prefix or "(value)", _scalar(data)))
    return out


def _setup_block(title: str, data: Any, source: str | None) -> list[str]:
    if data is None:
        return [f"- **{title}**: not in the run folder"]
    pairs = flatten_setup(data)
    shown = pairs[:MAX_SETUP_LINES]
    more = len(pairs) - len(shown)
    body = ", ".join(f"`{k}` = {v}" for k, v in shown)
    tail = f", ... ({more} more keys in `{Path(source).name}`)" if more > 0 and source else ""
    return [f"- **{title}** (`{Path(source).name if source else ''}`): {body}{tail}"]


def render_report(result: EvaluationResult, setup: RunSetup, has_map: bool) -> str:
    """The report.md text of an evaluated run."""
    from tofslam.evaluate.app import ERRORS_PLOT, MAP_PLOT, TRAJECTORY_PLOT, summary_rows

    d = result.to_dict()
    lines = [f"# Run report: {result.label}", ""]
    lines += [
        f"Estimate `{Path(result.estimate_source).name}` ({result.n_poses_estimate} poses, "
        f"{result.n_poses_compared} compared, {result.n_poses_outside_ground_truth} outside the ground truth's span, "
        f"{result.n_poses_in_ground_truth_gaps} in ground-truth gaps); "
        f"ground truth `{result.ground_truth_source}`; evaluated in **{result.dim.upper()}** ({result.dim_reason}).",
        "",
        "## Setup",
        f"- **Recording**: `{setup.recording}`" if setup.recording else "- **Recording**: not recorded in the run folder",
    ]
    lines += _setup_block("Layout", setup.layout, setup.sources.get("layout.yaml"))
    lines += _setup_block("SLAM config", setup.slam_config, setup.sources.get("config.yaml"))
    if setup.recording_config is not None:
        lines += _setup_block("Recording config", setup.recording_config, setup.sources.get("recording config.yaml"))
    lines += ["", "## Metrics", "", "| metric | value |", "|---|---|"]
    lines += [f"| {label} | {value} |" for label, value in summary_rows(d)]
    h = result.health
    if h.lost_stretches:
        spans = "; ".join(f"{s.start_s:.1f}-{s.end_s:.1f} s (peak {s.peak_error_m:.2f} m)" for s in h.lost_stretches)
        lines += ["", f"Lost stretches: {spans}."]
    lines += ["", "Notes:"] + [f"- {n}" for n in result.notes]
    lines += ["", "## Plots", "", f"![estimate over ground truth]({TRAJECTORY_PLOT})", "", f"![error over time]({ERRORS_PLOT})", ""]
    lines += [f"![map with trajectories]({MAP_PLOT})" if has_map else f"![trajectories in the SLAM frame (no map in the run folder)]({MAP_PLOT})", ""]
    return "\n".join(lines)
