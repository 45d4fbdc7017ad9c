"""``tofslam evaluate`` (one run vs ground truth) and ``tofslam compare`` (runs side by side)."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer


class DimChoice(str, Enum):
    auto = "auto"
    two_d = "2d"
    three_d = "3d"


def evaluate_command(
    run_dir: Annotated[Path, typer.Argument(help="Run folder holding trajectory.tum (written by 'tofslam slam').")],
    ground_truth: Annotated[
        Path | None,
        typer.Option(
            "--ground-truth",
            "-g",
            help="Recording folder, bag or TUM file with the true trajectory (default: the recording in RUN_DIR/recording.txt).",
        ),
    ] = None,
    dim: Annotated[DimChoice, typer.Option("--dim", help="2d (x+y summed), 3d (x+y+z), or auto (from the run's map / the estimate's z).")] = DimChoice.auto,
    config: Annotated[
        Path | None,
        typer.Option("--config", help="YAML with association_max_diff_s and health thresholds (stretch_error_m, tracked_error_m, lost_error_m, lost_duration_s, gap_factor)."),
    ] = None,
) -> None:
    """Evaluate a SLAM run: thesis RMS metric, ATE/RPE (evo), tracking health; writes metrics.json, plots, report.md."""
    from rich.console import Console
    from rich.table import Table

    from rich.markup import escape

    from tofslam.config import load_yaml_model
    from tofslam.evaluate import EvaluationConfig, evaluate, summary_rows

    console = Console()
    cfg = load_yaml_model(EvaluationConfig, config) if config is not None else None
    with console.status(f"evaluating {run_dir} ..."):
        result = evaluate(run_dir, ground_truth, dim=dim.value, config=cfg)
    d = result.to_dict()
    table = Table(title=f"{escape(result.label)} ({result.dim.upper()}, {result.n_poses_compared} poses)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for label, value in summary_rows(d):
        table.add_row(escape(label), value)
    console.print(table)
    console.print(f"[dim]{d['notes'][0]}[/dim]")
    if result.health.lost:
        console.print("[bold red]lost:[/bold red] " + "; ".join(
            f"{s.start_s:.1f}-{s.end_s:.1f} s, peak {s.peak_error_m:.2f} m" for s in result.health.lost_stretches
        ))
    console.print(f"wrote {run_dir / result.files['metrics']}, {run_dir / result.files['report']} and plots")


def compare_command(
    run_dirs: Annotated[list[Path], typer.Argument(help="Evaluated run folders (each holds metrics.json).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder for comparison.md / .csv / .png.")] = Path("comparison"),
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output folder.")] = False,
) -> None:
    """Put several evaluated runs side by side: one table (Markdown + CSV) and one overlay plot."""
    from rich.console import Console
    from rich.table import Table

    from rich.markup import escape

    from tofslam.evaluate.app import compare, comparison_rows

    console = Console()
    result = compare(run_dirs, out, force=force)
    table = Table(title=f"comparison of {len(result.names)} runs")
    table.add_column("metric")
    for name in result.names:
        table.add_column(escape(name), justify="right")
    for label, values in comparison_rows(result.metrics):
        table.add_row(escape(label), *values)
    console.print(table)
    console.print(f"wrote {', '.join(str(p) for p in result.files.values())}")


def register(app: typer.Typer) -> None:
    """Add the ``evaluate`` and ``compare`` commands to the root app."""
    app.command("evaluate")(evaluate_command)
    app.command("compare")(compare_command)
