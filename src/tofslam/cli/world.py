"""``tofslam world list|export|show``: the built-in buildings, mesh export and plan drawings."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

world_app = typer.Typer(
    name="world",
    help="Buildings to fly in: list the built-ins, export a world's mesh, draw its plan.",
    no_args_is_help=True,
)

NAME_HELP = "Built-in world name (see 'tofslam world list'), a building .yaml, or a mesh .obj/.stl/.ply."


def _summary(world) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"{escape(world.name)} ({escape(world.source)})")
    for col in ("floor", "z floor [m]", "clear height [m]"):
        table.add_column(escape(col), justify="right" if "[" in col else "left")
    for f in world.floors:
        table.add_row(escape(f.name), f"{f.z_floor_m:.2f}", f"{f.height_m:.2f}")
    lo, hi = world.bounds
    table.caption = (
        f"{len(world.faces)} triangles, bounds x {lo[0]:.2f}..{hi[0]:.2f}, y {lo[1]:.2f}..{hi[1]:.2f}, "
        f"z {lo[2]:.2f}..{hi[2]:.2f} m"
    )
    Console().print(table)


@world_app.command("list")
def list_command() -> None:
    """List the built-in worlds with their size and floors."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from tofslam.world import list_builtin_worlds, load_world

    table = Table(title="built-in worlds")
    for col in ("name", "floors", "size x * y [m]", "triangles", "built-in mission"):
        table.add_column(escape(col))
    for name in list_builtin_worlds():
        w = load_world(name)
        lo, hi = w.bounds
        table.add_row(
            name,
            ", ".join(f.name for f in w.floors),
            f"{hi[0] - lo[0]:.1f} * {hi[1] - lo[1]:.1f}",
            str(len(w.faces)),
            w.builtin_mission.name if w.builtin_mission else "-",
        )
    Console().print(table)


@world_app.command("export")
def export_command(
    name: Annotated[str, typer.Argument(help=NAME_HELP)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Mesh file to write (.obj, .stl or .ply by suffix).")],
    force: Annotated[bool, typer.Option("--force", help="Replace an existing file.")] = False,
) -> None:
    """Write a world's triangle mesh (metres, z up)."""
    from tofslam.io.output import check_output_path
    from tofslam.world import load_world

    check_output_path(out, force)
    world = load_world(name)
    world.export(out)
    _summary(world)
    typer.echo(f"wrote {out}")


@world_app.command("show")
def show_command(
    name: Annotated[str, typer.Argument(help=NAME_HELP)],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="PNG to write; default <name>-plan.png here.")] = None,
    height_m: Annotated[float, typer.Option("--height-m", help="Section height above each floor, metres.", min=0.0)] = 1.2,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing file.")] = False,
) -> None:
    """Draw a top-down plan per floor (a horizontal section at flight height) into a PNG."""
    from tofslam.io.output import check_output_path
    from tofslam.world import load_world
    from tofslam.world.plan import draw_plan

    world = load_world(name)
    out = out if out is not None else Path(f"{world.name}-plan.png")
    check_output_path(out, force, suffix=".png")
    draw_plan(world, out, height_m=height_m)
    _summary(world)
    typer.echo(f"wrote {out}")


def register(app: typer.Typer) -> None:
    """Add the ``world`` command group to the root app."""
    app.add_typer(world_app, name="world")
