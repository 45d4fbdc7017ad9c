"""``tofslam pipeline``: simulate, emulate, SLAM and evaluate one design in one command."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer


def pipeline_command(
    out: Annotated[Path, typer.Option("--out", help="Folder to create (recording/, sparse/, run/ inside).")],
    world: Annotated[Optional[str], typer.Option("--world", help="Built-in world, building YAML or mesh (default thesis-a).")] = None,
    mission: Annotated[Optional[Path], typer.Option("--mission", help="Waypoint CSV (default: the world's built-in flight).")] = None,
    layout: Annotated[Optional[str], typer.Option("--layout", help="ring:N, sphere-43, multiranger, tower or a layout YAML (default ring:8).")] = None,
    mode: Annotated[Optional[str], typer.Option("--mode", help="VL53L1X operating mode (default 3x3-33ms-long: 220 ms cycles).")] = None,
    max_range: Annotated[Optional[float], typer.Option("--max-range", help="Max distance in metres (default 2.75).")] = None,
    model: Annotated[Optional[str], typer.Option("--model", help="Zone reading model: physical (default) or thesis.")] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Seed of every random process (flight and sensors).")] = None,
    duration_s: Annotated[Optional[float], typer.Option("--duration-s", help="Cut the flight short after this many seconds.")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", help="PipelineConfig YAML (keys simulate, emulate, slam); options override it.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace the stage folders if they exist.")] = False,
) -> None:
    """Simulate a flight, emulate a VL53L1X array over it, run the 2D SLAM and evaluate it."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from tofslam.config import load_yaml_model, validate_model
    from tofslam.pipeline import PipelineConfig, run_pipeline

    data = (load_yaml_model(PipelineConfig, config) if config is not None else PipelineConfig()).model_dump()
    for stage, key, value in (
        ("simulate", "world", world), ("simulate", "mission", None if mission is None else str(mission)),
        ("simulate", "seed", seed), ("simulate", "duration_s", duration_s), ("emulate", "layout", layout),
        ("emulate", "mode", mode), ("emulate", "max_range_m", max_range), ("emulate", "model", model),
        ("emulate", "seed", seed),
    ):
        if value is not None:
            data[stage][key] = value
    cfg = validate_model(PipelineConfig, data, "command line" if config is None else f"{config} + command line")

    console = Console(stderr=True)
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                  TimeElapsedColumn(), console=console, transient=True) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: float, total: float) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=max(total, 1e-9))
            bar.update(tasks[stage], completed=done, total=max(total, 1e-9))

        result = run_pipeline(cfg, out, force=force, progress=progress)

    sim, emu, slam = result.simulation, result.emulation, result.slam
    table = Table(title=f"tofslam pipeline -> {out}")
    table.add_column("stage")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("simulate", "world / flight", f"{sim.world_name} / {sim.duration_s:.1f} s, {sim.distance_m:.1f} m, "
                  f"max {sim.max_speed_mps:.2f} m/s")
    table.add_row("emulate", "layout / mode", f"{cfg.emulate.layout} / {cfg.emulate.mode or 'layout default'}, "
                  f"{cfg.emulate.max_range_m:g} m, {emu.model}")
    table.add_row("emulate", "zone readings", f"{emu.readings} in {emu.cycles} cycles")
    table.add_row("slam", "processing", f"{slam.processing_s:.2f} s ({slam.realtime_factor:.0f}x real time)")
    if slam.metrics is not None:
        th = slam.metrics.thesis
        table.add_row("evaluate", "thesis cumulated RMS", f"{th.cumulated_rms_error_m * 100:.1f} cm "
                      f"(x {th.rms_error_x_m * 100:.1f}, y {th.rms_error_y_m * 100:.1f})")
        ate = slam.metrics.standard.ate_se3_m
        if ate is not None:
            table.add_row("evaluate", "ATE RMSE (SE(3) aligned)", f"{ate.rmse * 100:.1f} cm")
        health = slam.metrics.health
        table.add_row("evaluate", "tracked share / lost", f"{health.tracked_share * 100:.1f} % / {'yes' if health.lost else 'no'}")
    table.add_row("files", "report", str(out / "run" / "report.md"))
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add the ``pipeline`` command to the root app."""
    app.command("pipeline")(pipeline_command)
