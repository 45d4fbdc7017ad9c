"""``tofslam slam RECORDING --dim 2d --out RUN_DIR``: run the SLAM on a recording."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def slam(
    recording: Annotated[Path, typer.Argument(help="Recording folder (bag/ inside) or a bag.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Run folder to create.")],
    dim: Annotated[str, typer.Option("--dim", help="2d (3d is not implemented yet).")] = "2d",
    config: Annotated[Path | None, typer.Option("--config", "-c", help="YAML with the SLAM keys to change.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing run folder.")] = False,
    no_eval: Annotated[bool, typer.Option("--no-eval", help="Do not evaluate against ground truth.")] = False,
    live: Annotated[str | None, typer.Option(
        "--live", help="Stream the run to rerun: 'spawn' opens the viewer, FILE.rrd saves it, or a rerun+http:// viewer URL "
                       "(needs rerun-sdk: the package's 'live' extra).")] = None,
) -> None:
    """Localize the drone and map the floor from a sparse (or dense) recording."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from tofslam.errors import SlamError
    from tofslam.slam import run_slam

    if dim.lower() != "2d":
        raise SlamError(
            f"--dim {dim}: 3D SLAM is not implemented yet (use --dim 2d)" if dim.lower() == "3d"
            else f"--dim '{dim}': expected 2d or 3d")
    console = Console(stderr=True)
    with Progress(TextColumn("slam"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(),
                  console=console, transient=True) as bar:
        task = bar.add_task("slam", total=1.0)
        result = run_slam(recording, config=config, out_dir=out, force=force,
                          progress=lambda f: bar.update(task, completed=f), evaluate_ground_truth=not no_eval,
                          live=live, compile_apart=True)
    o = result.output
    table = Table(title=f"SLAM {result.family} -> {out}")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("nodes / submaps", f"{len(o.nodes)} / {o.n_submaps}")
    table.add_row("loop closures (searches)", f"{o.n_loop_closures} ({o.n_searches})")
    table.add_row("low-quality nodes", f"{result.low_quality_share * 100:.1f} %")
    table.add_row("degenerate (corridor) nodes", f"{result.degenerate_share * 100:.1f} %")
    table.add_row("flight / processing", f"{result.flight_duration_s:.1f} s / {result.processing_s:.2f} s "
                  f"({result.realtime_factor:.0f}x real time)")
    if result.metrics is not None:
        th = result.metrics.thesis
        table.add_row("thesis cumulated RMS", f"{th.cumulated_rms_error_m * 100:.1f} cm")
        ate = result.metrics.standard.ate_se3_m
        if ate is not None:
            table.add_row("ATE RMSE (SE3 aligned)", f"{ate.rmse * 100:.1f} cm")
    for w in result.report.warnings[:5]:
        table.add_row("warning", w)
    Console().print(table)


def register(app: typer.Typer) -> None:
    app.command("slam")(slam)
