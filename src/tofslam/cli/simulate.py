"""``tofslam simulate``: fly a mission through a world and record the dense bag."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command to the root app."""
    app.command("simulate")(simulate_command)


def simulate_command(
    world: Optional[str] = typer.Option(None, "--world", help="Built-in world name (thesis-a, thesis-b), building YAML or mesh (.obj/.stl/.ply); default: the config's (thesis-a)."),
    out: Path = typer.Option(..., "--out", help="Recording folder to create."),
    mission: Optional[Path] = typer.Option(None, "--mission", help="Waypoint CSV (x, y, z[, yaw_deg[, speed_mps]]); default: the world's built-in mission."),
    config: Optional[Path] = typer.Option(None, "--config", help="SimConfig YAML (see configs/sim/default.yaml); options below override it."),
    fmt: Optional[str] = typer.Option(None, "--format", help="Bag format: ros2 (MCAP, default) or ros1."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of every random process (disturbances, IMU noise)."),
    duration_s: Optional[float] = typer.Option(None, "--duration-s", help="Cut the flight short after this many seconds."),
    no_disturbances: bool = typer.Option(False, "--no-disturbances", help="No gusts, turbulence or rotor noise."),
    no_imu_noise: bool = typer.Option(False, "--no-imu-noise", help="Noise-free IMU."),
    force: bool = typer.Option(False, "--force", help="Replace the output folder if it exists."),
) -> None:
    """Simulate a quadcopter flight with IMU and dense LIDAR, written as a recording folder."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from tofslam.config import load_yaml_model, validate_model
    from tofslam.errors import ConfigError
    from tofslam.sim import SimConfig, simulate

    base = load_yaml_model(SimConfig, config) if config is not None else SimConfig()
    data = base.model_dump()
    if world is not None:
        data["world"] = world
    if mission is not None:
        data["mission"] = str(mission)
    if fmt is not None:
        if fmt not in ("ros2", "ros1"):
            raise ConfigError(f"--format '{fmt}': expected ros2 or ros1")
        data["format"] = fmt
    if seed is not None:
        data["seed"] = seed
    if duration_s is not None:
        data["duration_s"] = duration_s
    if no_disturbances:
        data["disturbances"]["enabled"] = False
    if no_imu_noise:
        data["imu"]["noise"] = False
    cfg = validate_model(SimConfig, data, "command line")

    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"), TimeElapsedColumn(),
        console=console, transient=True,
    ) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: float, total: float) -> None:
            label = {"fly": "flying (dynamics)", "lidar": "LIDAR + bag"}.get(stage, stage)
            if stage not in tasks:
                tasks[stage] = bar.add_task(label, total=max(total, 1))
            bar.update(tasks[stage], completed=done, total=max(total, 1))

        result = simulate(cfg, out, force=force, progress=progress)

    table = Table(title=f"simulated {result.world_name} -> {result.out_dir}", show_header=False)
    table.add_row("duration", f"{result.duration_s:.1f} s")
    table.add_row("distance flown", f"{result.distance_m:.1f} m")
    table.add_row("max speed", f"{result.max_speed_mps:.2f} m/s ({result.max_speed_mps * 3.6:.2f} km/h; limit {cfg.planner.max_speed_mps:g} m/s)")
    table.add_row("roll range", f"{result.roll_range_deg[0]:+.1f} .. {result.roll_range_deg[1]:+.1f} deg")
    table.add_row("pitch range", f"{result.pitch_range_deg[0]:+.1f} .. {result.pitch_range_deg[1]:+.1f} deg")
    table.add_row("min clearance", f"{result.min_clearance_m:.2f} m (planned {result.planned_min_clearance_m:.2f} m)")
    for topic, count in result.message_counts.items():
        table.add_row(topic, f"{count} messages")
    table.add_row("wall time", f"{result.timings_s.get('total_s', float('nan')):.1f} s")
    Console().print(table)
