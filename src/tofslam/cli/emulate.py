"""``tofslam emulate RECORDING ...``: a dense recording -> a sparse VL53L1X-array recording."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def emulate_command(
    recording: Annotated[Path, typer.Argument(help="Dense recording folder or bag, or a Gazebo/PX4 ROS 1 bag.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Sparse recording folder to create.")],
    layout: Annotated[
        str | None, typer.Option("--layout", help="ring:N, sphere-43, multiranger, tower, or a layout YAML file (default: ring:13).")
    ] = None,
    mode: Annotated[
        str | None,
        typer.Option("--mode", help="Operating mode for every sensor: a preset (see 'tofslam layout modes'), NxN-<budget>ms-<preset>, or a mode YAML."),
    ] = None,
    max_range: Annotated[
        float | None, typer.Option("--max-range", help="Max distance in metres (thesis: clamp; physical: status 4 beyond) (default: 4).")
    ] = None,
    model: Annotated[str | None, typer.Option("--model", help="Zone reading model: thesis or physical (default: physical).")] = None,
    timing: Annotated[
        str | None, typer.Option("--timing", help="zones (per-zone read-out times) or thesis (section 3.4.1) (default: zones).")
    ] = None,
    source: Annotated[
        str | None,
        typer.Option("--source", help="recording (dense rays), cast (world mesh), auto (cast when world.ply is present) (default: auto)."),
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of the physical model's range noise (default: 0).")] = None,
    cycle_ms: Annotated[float | None, typer.Option("--cycle-ms", help="Override every sensor's cycle / sampling time (ms).")] = None,
    config: Annotated[
        Path | None, typer.Option("--config", help="Emulate config YAML (keys of EmulateConfig); options given here win.")
    ] = None,
    bag_format: Annotated[
        str | None, typer.Option("--format", help="Output bag: ros2 (bag/ MCAP folder) or ros1 (recording.bag) (default: ros2).")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output folder.")] = False,
) -> None:
    """Emulate an array of VL53L1X sensors over a dense recording (thesis sections 3.4, 4.1)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from tofslam.config import load_yaml_model, validate_model
    from tofslam.emulate import STATUS_NAMES, EmulateConfig, emulate

    # Options left out (None) keep the config file's value, else EmulateConfig's default.
    given = {
        "layout": layout, "mode": mode, "max_range_m": max_range, "model": model, "timing": timing, "source": source,
        "seed": seed, "cycle_ms": cycle_ms, "bag_format": bag_format,
    }
    given = {k: v for k, v in given.items() if v is not None}
    base = load_yaml_model(EmulateConfig, config).model_dump() if config is not None else {}
    cfg = validate_model(EmulateConfig, {**base, **given}, "command line" if config is None else f"{config} + command line")

    console = Console(stderr=True)
    tasks: dict[str, int] = {}
    with Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console, transient=True
    ) as bar:

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done, total=total)

        result = emulate(recording, out, cfg, force=force, progress=progress)

    table = Table(title=f"emulated {escape(str(result.out_dir))}")
    table.add_column("item")
    table.add_column("value", justify="right")
    table.add_row("source / model / timing", f"{result.source} / {result.model} / {result.timing}")
    table.add_row("sensors / zones", f"{result.sensors} / {result.zones}")
    table.add_row("read-out cycles", str(result.cycles))
    table.add_row("zone readings (points)", str(result.readings))
    table.add_row("/tof/points messages", str(result.messages))
    table.add_row("time span", f"{result.duration_s:.2f} s")
    for code, count in sorted(result.status_counts.items()):
        share = 100.0 * count / max(1, result.readings)
        table.add_row(f"status {code} ({STATUS_NAMES.get(code, '?')})", f"{count} ({share:.1f} %)")
    table.add_row("wall time", f"{result.elapsed_s:.2f} s ({result.readings_per_s:,.0f} zone readings/s)")
    Console().print(table)
    for w in result.warnings:
        console.print(f"[yellow]warning:[/yellow] {escape(w)}")


def register(app: typer.Typer) -> None:
    """Add ``emulate`` to the root app."""
    app.command("emulate")(emulate_command)
