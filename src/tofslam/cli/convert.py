"""``tofslam convert gazebo BAG --out DIR``: a Gazebo/PX4 ROS 1 bag to a dense recording."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

convert_app = typer.Typer(
    name="convert",
    help="Convert other recordings into tofslam's recording format.",
    no_args_is_help=True,
)


@convert_app.command("gazebo")
def gazebo_command(
    bag: Annotated[Path, typer.Argument(help="ROS 1 bag recorded from Gazebo/PX4 (PointCloud lidars, MAVROS IMU, link states).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Recording folder to create (bag/, config.yaml, summary.json).")],
    config: Annotated[
        Path | None,
        typer.Option("--config", "-c", help="YAML with topic names, link_name, lidar mounts and cloud shapes (GazeboImportConfig)."),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output folder.")] = False,
) -> None:
    """Convert the thesis's kind of Gazebo bag into a dense recording (ROS 2 MCAP, our topics and frames)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from tofslam.config import load_yaml_model
    from tofslam.io.gazebo import GazeboImportConfig, convert_gazebo_bag
    from tofslam.io.output import check_output_path

    cfg = load_yaml_model(GazeboImportConfig, config) if config is not None else GazeboImportConfig()
    check_output_path(out, force)  # refuse before reading a possibly large bag
    console = Console()
    with Progress(
        TextColumn("converting"), BarColumn(), MofNCompleteColumn(), TextColumn("messages"), TimeElapsedColumn(),
        console=console, transient=True,
    ) as progress:
        task = progress.add_task("convert", total=None)

        def on_progress(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        result = convert_gazebo_bag(bag, out, cfg, force=force, progress=on_progress)

    table = Table(title=f"{escape(str(out))}: dense recording from {escape(bag.name)}")
    table.add_column("input topic")
    table.add_column("read", justify="right")
    table.add_column("output topic")
    table.add_column("written", justify="right")
    pairs = [
        (cfg.lidar_top.topic, "/lidar/top"),
        (cfg.lidar_bottom.topic, "/lidar/bottom"),
        (cfg.imu_topic, "/imu"),
        (cfg.link_states_topic, "/ground_truth/pose"),
        ("", "/tf_static"),
    ]
    for src, dst in pairs:
        table.add_row(escape(src) or "-", str(result.input_counts.get(src, "")) if src else "-", dst, str(result.counts[dst]))
    console.print(table)
    console.print(
        f"duration {result.duration_s:.1f} s, rays without return {100 * result.no_return_fraction:.1f} %"
        + (f", {result.duplicate_poses_dropped} duplicate link-state stamps dropped" if result.duplicate_poses_dropped else "")
    )


def register(app: typer.Typer) -> None:
    """Add the ``convert`` command group to the root app."""
    app.add_typer(convert_app, name="convert")
