"""``tofslam calibrate drag RECORDING``: the rotor-drag coefficient of a vehicle from one flight."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

LOW_EXPLAINED = 0.5
"""A fit explaining less than half of the variance is reported as doubtful."""

calibrate_app = typer.Typer(help="Calibrate what the SLAM needs to know about the vehicle.", no_args_is_help=True)


@calibrate_app.command("drag")
def drag_command(
    recording: Annotated[Path, typer.Argument(help="Recording folder (bag/ inside) or a bag, with /imu.")],
    trajectory: Annotated[Path | None, typer.Option(
        "--trajectory", "-t", help="TUM trajectory of the flight (default: the recording's /ground_truth).")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="vehicle.yaml to write (default: vehicle.yaml in the recording folder, where the SLAM "
                            "reads it).")] = None,
    window: Annotated[float, typer.Option("--window", help="Averaging window, seconds.")] = 1.0,
    plot: Annotated[Path | None, typer.Option("--plot", help="PNG of the fit (default: beside --out).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing vehicle.yaml.")] = False,
) -> None:
    """Fit the rotor-drag coefficient (horizontal specific force = -mu x body velocity) and write vehicle.yaml."""
    from rich.console import Console
    from rich.table import Table

    from tofslam.calibrate import (
        CalibrationError,
        calibrate_rotor_drag,
        check_window,
        plot_fit,
        vehicle_yaml_text,
    )
    from tofslam.config import atomic_write_text
    from tofslam.io.bag import open_recording
    from tofslam.io.output import check_output_path

    check_window(window)
    if out is None:
        folder = open_recording(recording).folder
        if folder is None:
            raise CalibrationError(f"{recording}: a bare bag, not a recording folder, so there is no place the SLAM "
                                   "reads vehicle.yaml from; give --out FILE.yaml (and pass it to the SLAM as "
                                   "imu.rotor_drag_per_s)")
        out = folder / "vehicle.yaml"
    check_output_path(out, force, ".yaml")
    png = plot if plot is not None else out.with_name(out.stem + "_drag_fit.png")
    check_output_path(png, True, ".png")
    fit = calibrate_rotor_drag(recording, trajectory, window)
    atomic_write_text(out, vehicle_yaml_text(fit))
    plot_fit(fit, png)
    table = Table(title=f"rotor drag -> {out}")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("rotor_drag_per_s", f"{fit.rotor_drag_per_s:.4f} ± {fit.standard_error_per_s:.4f} 1/s")
    table.add_row("per axis (x / y)", f"{fit.per_axis_per_s[0]:.4f} / {fit.per_axis_per_s[1]:.4f} 1/s")
    table.add_row("accelerometer bias (x / y)", f"{fit.bias_mps2[0]:.4f} / {fit.bias_mps2[1]:.4f} m/s^2")
    table.add_row("residual (wind, gusts)", f"{fit.residual_mps2:.4f} m/s^2")
    table.add_row("variance explained", f"{fit.explained * 100:.0f} %")
    table.add_row("windows", f"{fit.n_windows} x {fit.window_s:g} s (body speed std {fit.speed_std_mps:.2f} m/s)")
    table.add_row("plot", str(png))
    console = Console()
    console.print(table)
    if fit.explained < LOW_EXPLAINED:
        console.print(f"warning: the fit explains only {fit.explained * 100:.0f} % of the specific force's variance: the "
                      "trajectory may be off (a SLAM run that slipped), or the vehicle does not follow the model; check "
                      f"{png}")


def register(app: typer.Typer) -> None:
    """Add ``calibrate`` to the root app."""
    app.add_typer(calibrate_app, name="calibrate")
