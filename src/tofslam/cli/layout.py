"""``tofslam layout show|export|check|modes``: sensor layouts and VL53L1X operating modes."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

layout_app = typer.Typer(
    name="layout",
    help="VL53L1X sensor layouts: draw, export and check them; list the operating modes.",
    no_args_is_help=True,
)

SPEC_HELP = "ring:N, sphere-43, multiranger, tower, or a layout YAML file."
MODE_HELP = "Operating mode for every sensor (a preset, NxN-<budget>ms-<preset>, or a mode YAML); default: the layout's."


def _print_layout(layout) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"{escape(layout.name)}: {len(layout.sensors)} sensors, {layout.zone_count} zones")
    for col in ("frame", "name", "x y z [m]", "yaw pitch roll [deg]", "mode", "cycle [ms]", "reach [m]"):
        table.add_column(escape(col))
    for s in layout.sensors:
        fig = s.mode.figures()
        table.add_row(
            s.frame,
            escape(s.name),
            " ".join(f"{v:+.3f}" for v in s.position_base),
            f"{s.yaw_deg:+.1f} {s.pitch_deg:+.1f} {s.roll_deg:+.1f}",
            escape(s.mode.name or "custom"),
            f"{fig.cycle_ms:.1f}",
            f"{fig.reach_m:.2f}",
        )
    console = Console()
    console.print(table)
    for w in layout.warnings:
        Console(stderr=True).print(f"[yellow]warning:[/yellow] {escape(w)}")


@layout_app.command("show")
def show_command(
    spec: Annotated[str, typer.Argument(help=SPEC_HELP)],
    out: Annotated[Path, typer.Option("--out", "-o", help="PNG to write (top and 3D views with the field-of-view cones).")],
    mode: Annotated[str | None, typer.Option("--mode", help=MODE_HELP)] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing file.")] = False,
) -> None:
    """Draw a layout: top and 3D views with every sensor's 27 degree cone and its zone axes."""
    from tofslam.io.output import check_output_path
    from tofslam.sensors.layout import load_layout
    from tofslam.sensors.plot import draw_layout

    check_output_path(out, force, suffix=".png")
    layout = load_layout(spec, mode)
    draw_layout(layout, out)
    _print_layout(layout)
    typer.echo(f"wrote {out}")


@layout_app.command("export")
def export_command(
    spec: Annotated[str, typer.Argument(help=SPEC_HELP)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Layout YAML to write.")],
    mode: Annotated[str | None, typer.Option("--mode", help=MODE_HELP)] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing file.")] = False,
) -> None:
    """Write a layout (e.g. a generator's) as an editable YAML file."""
    from tofslam.config import atomic_write_text
    from tofslam.io.output import check_output_path
    from tofslam.sensors.layout import load_layout

    check_output_path(out, force)
    layout = load_layout(spec, mode)
    atomic_write_text(out, layout.to_yaml())
    typer.echo(f"wrote {out} ({len(layout.sensors)} sensors)")


@layout_app.command("check")
def check_command(
    spec: Annotated[str, typer.Argument(help=SPEC_HELP)],
    mode: Annotated[str | None, typer.Option("--mode", help=MODE_HELP)] = None,
) -> None:
    """Validate a layout (names, body envelope, modes) and list its sensors and overlap warnings."""
    from tofslam.sensors.layout import load_layout

    _print_layout(load_layout(spec, mode))


@layout_app.command("modes")
def modes_command() -> None:
    """List the operating-mode presets with their figures and thesis sections, and the rules."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from tofslam.sensors.modes import DATASHEET_REACH_M, bias_fit, cycle_fit, presets, reach_fit

    table = Table(title="VL53L1X operating modes (measured figures from thesis section 4.1; others by rule)")
    table.add_column("preset", no_wrap=True)
    for col in ("cycle [ms]", "reach [m]", "limit [m]", "measured", "thesis section"):
        table.add_column(escape(col), overflow="fold")
    notes = []
    for name, m in presets().items():
        f = m.figures()
        measured = ", ".join(x.split("_")[0] for x in f.measured) or "-"
        table.add_row(name, f"{f.cycle_ms:.1f}", f"{f.reach_m:.2f}", f"{f.limit_m:.2f}", measured, m.section or "-")
        notes.append(f"{name}: {m.note}")
    console = Console()
    console.print(table)
    for line in notes:
        console.print(escape(line))
    overhead, slope = cycle_fit()
    lines = [
        f"cycle rule: zones x ({overhead:.2f} ms + {slope:.3f} x budget), least squares over the measured cycles",
        "reach rule: reach_1x1 x (area x budget / budget_1x1) ^ gamma per preset: "
        + ", ".join(f"{p} gamma {reach_fit(p)[2]:.3f}" for p in ("long", "medium", "short")),
        f"beyond-reach bias: -{bias_fit():.3f} x (S_reach / S - 1) x r;  datasheet reach: "
        + ", ".join(f"{k} {v:g} m" for k, v in DATASHEET_REACH_M.items()),
        "any other mode: NxN-<budget>ms-<short|medium|long>, e.g. 3x3-50ms-long, or a mode YAML (configs/modes/)",
    ]
    for line in lines:
        console.print(escape(line))


def register(app: typer.Typer) -> None:
    """Add ``layout`` to the root app."""
    app.add_typer(layout_app)
