"""``tofslam study NAME --out DIR``: run an experiment matrix and table it beside the thesis."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


# (header, key of tofslam.study.report.table_rows): the Markdown table without its wide columns.
RICH_COLUMNS = (
    ("row", "row"), ("x", "RMS x [cm]"), ("y", "RMS y [cm]"), ("cum.", "cumulated [cm]"), ("ATE", "ATE [cm]"),
    ("tracked %", "tracked [%]"), ("lost", "lost"), (">0.5 m s", "longest > 0.5 m [s]"), ("flagged %", "off flagged [%]"),
    ("thesis", "thesis [cm]"),
    ("ratio", "ours/thesis"), ("met", "met"),
)


def study(
    name: Annotated[str, typer.Argument(help="Built-in study (thesis-2d, thesis-2d-physical) or a study YAML.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Study folder (an earlier study's folder is resumed).")],
    jobs: Annotated[int | None, typer.Option("--jobs", "-j", help="Worker processes (default: the number of CPUs).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Recompute everything (recordings, emulations, runs).")] = False,
    rows: Annotated[str | None, typer.Option("--rows", help="Comma-separated row names to run (default: all).")] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of simulation, emulation and SLAM (default: the study's).")] = None,
    quick: Annotated[bool, typer.Option("--quick", help="Cut every flight to the study's quick_duration_s (smoke runs).")] = False,
    quick_duration: Annotated[
        float | None, typer.Option("--quick-duration", help="Cut every flight to this many seconds (implies --quick).")
    ] = None,
    seeds: Annotated[
        str | None,
        typer.Option("--seeds", help="Run the study at each of these seeds (0,1,2 or 0-4) into OUT/seed-N and table "
                                     "every row across them in OUT/seeds.md/csv."),
    ] = None,
) -> None:
    """Run every row of a study (simulate, emulate, SLAM, evaluate) and write results.md/csv/png."""
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from tofslam.study import run_study
    from tofslam.study.report import table_rows

    selected = [r for r in rows.split(",") if r.strip()] if rows else None
    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]{task.fields[study]}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TextColumn("{task.description}"), console=console, transient=True,
    ) as bar:
        task = bar.add_task("loading", total=None, study=name)

        def progress(done: int, total: int, message: str) -> None:
            bar.update(task, completed=done, total=total, description=escape(message))

        if seeds is not None:
            from tofslam.errors import ConfigError
            from tofslam.study.seeds import parse_seeds, run_seeds

            if seed is not None:
                raise ConfigError("--seed and --seeds: give one of them")
            many = run_seeds(name, out, parse_seeds(seeds), progress=progress, force=force, jobs=jobs, rows=selected,
                             quick=quick, quick_duration_s=quick_duration)
        else:
            result = run_study(name, out, jobs=jobs, force=force, rows=selected, seed=seed, quick=quick,
                               quick_duration_s=quick_duration, progress=progress)
    if seeds is not None:
        _print_seeds(many)
        return

    table = Table(title=f"{escape(result.spec.name)}: ours vs thesis", caption="cm unless stated; targets in results.md")
    width = max((len(r.row.name) for r in result.rows), default=3)
    for header, _key in RICH_COLUMNS:
        if header == "row":
            table.add_column(header, no_wrap=True, min_width=width)
        else:
            table.add_column(header, justify="right")
    for cells in table_rows(result):
        style = "red" if cells["cumulated [cm]"] == "failed" else ("yellow" if cells["met"] == "no" else None)
        table.add_row(*(escape(cells[key]) for _h, key in RICH_COLUMNS), style=style)
    screen = Console()
    if not screen.is_terminal:
        screen = Console(width=max(screen.width, 140))  # logs and pipes: the whole table, not 80 columns
    screen.print(table)
    met, judged = result.n_targets_met
    for r in result.rows:
        if not r.ok:
            console.print(f"[red]{escape(r.row.name)} failed:[/red] {escape(r.run.error or '')}")
    screen.print(f"targets met: {met} of {judged}; failed rows: {result.n_failed}; "
                    f"{result.elapsed_s:.0f} s with {result.jobs} job(s); wrote {escape(str(result.files['md']))}, "
                    f"results.csv, results.png")


def _print_seeds(result) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from tofslam.study.seeds import table_cells

    table = Table(title=f"{escape(result.studies[0].spec.name)} over seeds {', '.join(map(str, result.seeds))}",
                  caption="cumulated RMS in cm")
    for header in ["row", "thesis", *(f"seed {s}" for s in result.seeds), "median", "worst", "not lost", "met"]:
        table.add_column(header, justify="left" if header == "row" else "right", no_wrap=header == "row")
    for r in result.rows:
        style = "yellow" if r.n_judged and r.n_met < r.n_judged else None
        table.add_row(*(escape(c) for c in table_cells(r, result.seeds, of="/")), style=style)
    screen = Console()
    if not screen.is_terminal:
        screen = Console(width=max(screen.width, 140))
    screen.print(table)
    screen.print(f"wrote {escape(str(result.files['md']))}, seeds.csv; each seed's study in seed-N/")


def register(app: typer.Typer) -> None:
    app.command("study")(study)
