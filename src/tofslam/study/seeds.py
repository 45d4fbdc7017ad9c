"""A study over several seeds: one study folder per seed, and a table of every row across them.

One seed is one flight, one set of sensor noise and one SLAM run; a figure from one seed can be
luck. ``tofslam study NAME --seeds 0-4 --out DIR`` runs the study at each seed into
``DIR/seed-N`` (each an ordinary study folder: resumed, reused, with its own results) and writes
``DIR/seeds.md``, ``seeds.csv`` and ``seeds.json``: per row, the cumulated RMS at each seed, the
median and the worst, at how many seeds the row was not lost, and at how many it met its
targets.
"""

from __future__ import annotations

import json
import re
import statistics
from dataclasses import dataclass
from pathlib import Path

from tofslam.errors import ConfigError, OutputExistsError
from tofslam.io.output import atomic_write_bytes
from tofslam.study.report import _finite
from tofslam.study.runner import ProgressFn, StudyResult, run_study

SEEDS_FILE = "seeds.json"
MAX_SEEDS = 1000


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"0,1,2"``, ``"0-4"`` or a mix (``"0-2,7"``), in the order given, without repeats.

    Raises:
        ConfigError: anything else, a descending range, or more than MAX_SEEDS seeds.
    """
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if m is None:
            raise ConfigError(f"--seeds '{text}': expected non-negative integers and ranges, e.g. 0,1,2 or 0-4")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise ConfigError(f"--seeds '{text}': range {part} runs backwards")
        if hi - lo + 1 > MAX_SEEDS:
            raise ConfigError(f"--seeds '{text}': more than {MAX_SEEDS} seeds")
        seeds.extend(s for s in range(lo, hi + 1) if s not in seeds)
    if len(seeds) > MAX_SEEDS:
        raise ConfigError(f"--seeds '{text}': more than {MAX_SEEDS} seeds")
    return seeds


@dataclass(frozen=True)
class SeedRow:
    """One row of the study across the seeds.

    Attributes:
        name, label: the row's.
        thesis: the thesis's cumulated figure as a cell (``18.60``, ``failed``, ...).
        cumulated_m: seed -> cumulated RMS, metres (None where the row failed).
        lost: seed -> lost (None where it failed); met: seed -> targets met (None: no target).
    """

    name: str
    label: str
    thesis: str
    cumulated_m: dict[int, float | None]
    lost: dict[int, bool | None]
    met: dict[int, bool | None]

    def _values(self) -> list[float]:
        return [v for v in self.cumulated_m.values() if v is not None]

    @property
    def median_m(self) -> float | None:
        v = self._values()
        return statistics.median(v) if v else None

    @property
    def worst_m(self) -> float | None:
        v = self._values()
        return max(v) if v else None

    @property
    def n_not_lost(self) -> int:
        return sum(v is False for v in self.lost.values())

    @property
    def n_met(self) -> int:
        return sum(v is True for v in self.met.values())

    @property
    def n_judged(self) -> int:
        return sum(v is not None for v in self.met.values())


@dataclass(frozen=True)
class SeedsResult:
    """What :func:`run_seeds` produced: each seed's study and the rows across them."""

    out_dir: Path
    seeds: list[int]
    studies: list[StudyResult]
    rows: list[SeedRow]
    files: dict[str, Path]


def seed_rows(studies: list[StudyResult]) -> list[SeedRow]:
    """The rows of the studies (one per seed, same rows) across the seeds."""
    out = []
    for k, first in enumerate(studies[0].rows):
        per = [(s.seed, s.rows[k]) for s in studies]
        out.append(SeedRow(
            name=first.row.name, label=first.row.label, thesis=first.row.thesis.cell(),
            cumulated_m={seed: r.figure("cumulated_rms_m") for seed, r in per},
            lost={seed: r.figure("lost") for seed, r in per},
            met={seed: r.verdict.met for seed, r in per},
        ))
    return out


def _cm(v: float | None) -> str:
    return "failed" if v is None else f"{v * 100:.2f}"


def _cm_csv(v: float | None) -> str:
    return "" if v is None else f"{v * 100:.6g}"


def table_cells(r: SeedRow, seeds: list[int], of: str = " of ") -> list[str]:
    """A row's formatted cells (row, thesis, each seed, median, worst, not lost, targets met), as
    seeds.md and the CLI's table show them; ``of`` joins counts (``3 of 5``, ``3/5``)."""
    met = "-" if r.n_judged == 0 else f"{r.n_met}{of}{r.n_judged}"
    return [r.name, r.thesis, *(_cm(r.cumulated_m[s]) for s in seeds),
            "-" if r.median_m is None else _cm(r.median_m), "-" if r.worst_m is None else _cm(r.worst_m),
            f"{r.n_not_lost}{of}{len(seeds)}", met]


def render_markdown(result: SeedsResult) -> str:
    spec = result.studies[0].spec
    seeds = result.seeds
    lines = [f"# Study {spec.name} over seeds {', '.join(map(str, seeds))}", "", spec.description, "",
             "Cumulated RMS (thesis metric) in cm at each seed; not lost and targets met count the seeds. "
             "Each seed's own table, plots and runs are in seed-N/.", ""]
    head = ["row", "thesis [cm]", *(f"seed {s}" for s in seeds), "median", "worst", "not lost", "targets met"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|---|" + "---:|" * (len(head) - 1))
    lines += ["| " + " | ".join(table_cells(r, seeds)) + " |" for r in result.rows]
    lines.append("")
    totals = [f"seed {s.seed}: {s.n_targets_met[0]} of {s.n_targets_met[1]}" for s in result.studies]
    lines.append(f"Rows meeting their targets: {'; '.join(totals)}.")
    return "\n".join(lines) + "\n"


def render_csv(result: SeedsResult) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    seeds = result.seeds
    w.writerow(["row", "thesis_cumulated_rms", *(f"cumulated_rms_cm_seed_{s}" for s in seeds), "median_cm", "worst_cm",
                "seeds_not_lost", "seeds_targets_met", "seeds_judged", "seeds"])
    for r in result.rows:
        w.writerow([r.name, r.thesis, *(_cm_csv(r.cumulated_m[s]) for s in seeds), _cm_csv(r.median_m),
                    _cm_csv(r.worst_m), r.n_not_lost, r.n_met, r.n_judged, len(seeds)])
    return buf.getvalue()


def _is_seed_study(out: Path) -> bool:
    """An earlier seed study: its seeds.json, or (interrupted before it was written) only seed-N study folders."""
    if (out / SEEDS_FILE).is_file():
        return True
    entries = list(out.iterdir())
    return all(re.fullmatch(r"seed-\d+", e.name) and (e / "study.json").is_file() for e in entries)


def _prepare(out: Path, force: bool, name: str, seeds: list[int]) -> None:
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not _is_seed_study(out) and not force:
        raise OutputExistsError(
            f"{out}: folder exists, is not empty and holds no {SEEDS_FILE} of an earlier seed study (use --force to write into it)"
        )
    out.mkdir(parents=True, exist_ok=True)
    if not (out / SEEDS_FILE).is_file():
        # Marks the folder as a seed study at once, so an interrupted run resumes; rewritten at the end.
        atomic_write_bytes(out / SEEDS_FILE, (json.dumps({"study": name, "seeds": seeds, "rows": None}) + "\n").encode())


def run_seeds(
    name_or_path: str | Path,
    out: Path,
    seeds: list[int],
    *,
    progress: ProgressFn | None = None,
    force: bool = False,
    **study_kwargs,
) -> SeedsResult:
    """Run a study at each of ``seeds`` into ``out/seed-N`` and table every row across them.

    ``study_kwargs`` go to :func:`tofslam.study.run_study` (jobs, rows, quick, quick_duration_s).

    Raises:
        ConfigError: no seeds, or what run_study raises for the study.
        OutputExistsError: ``out`` is a non-empty folder of something else and not ``force``.
    """
    if not seeds:
        raise ConfigError("--seeds: no seeds given")
    if len(set(seeds)) != len(seeds) or any(int(x) < 0 for x in seeds):
        raise ConfigError(f"--seeds {seeds}: expected distinct non-negative seeds")
    out = Path(out)
    from tofslam.study.spec import load_study

    spec, _ = load_study(name_or_path)  # a broken study fails before the folder is made
    _prepare(out, force, spec.name, list(seeds))
    studies = []
    for k, seed in enumerate(seeds):
        def step(done: int, total: int, message: str, k=k, seed=seed) -> None:
            if progress is not None:
                progress(k * total + done, len(seeds) * total, f"seed {seed}: {message}")
        studies.append(run_study(name_or_path, out / f"seed-{seed}", seed=seed, progress=step, force=force, **study_kwargs))
    rows = seed_rows(studies)
    files = {"md": out / "seeds.md", "csv": out / "seeds.csv", "json": out / SEEDS_FILE}
    result = SeedsResult(out, list(seeds), studies, rows, files)
    data = {
        "study": studies[0].spec.name,
        "seeds": list(seeds),
        "rows": [{"row": r.name, "cumulated_rms_m": {str(s): v for s, v in r.cumulated_m.items()},
                  "lost": {str(s): v for s, v in r.lost.items()}, "target_met": {str(s): v for s, v in r.met.items()},
                  "median_m": r.median_m, "worst_m": r.worst_m} for r in rows],
    }
    atomic_write_bytes(files["csv"], render_csv(result).encode())
    atomic_write_bytes(files["md"], render_markdown(result).encode())
    atomic_write_bytes(files["json"], (json.dumps(_finite(data), indent=2, allow_nan=False) + "\n").encode())
    return result
