"""``run_study``: run every row of a study (simulate -> emulate -> SLAM -> evaluate) over the cores.

Folder layout of a study output ``DIR``:

- ``DIR/study.yaml``: the effective study and the run settings (written first: marks DIR as a
  study folder, so a rerun into it resumes instead of refusing);
- ``DIR/recordings/<world>/``: the dense recording of each building, simulated once and reused
  while its config.yaml matches the study's simulation config;
- ``DIR/sparse/<row>/``: each sparse row's emulated recording;
- ``DIR/runs/<row>/``: each row's run folder (trajectory, map, metrics.json, plots);
- ``DIR/results.md``, ``results.csv``, ``results.png``, ``study.json``: the table, the chart and
  every row's outcome (failed rows with their error).

Reuse: a recording, a sparse recording or a run carries ``study-stamp.json`` (what produced it:
the input's identity, the stage's config and a fingerprint of the stage's code); it is reused
while the stamp matches, so an interrupted study resumes and a changed setting or a changed
stage recomputes only what it touches. ``force`` recomputes everything.

Parallelism: the standard library's ProcessPoolExecutor (spawned workers, so no lock or thread
state is inherited from the caller); the buildings are simulated first (in parallel), and each
building's rows are queued as soon as its recording exists. A row that raises is recorded as
failed with its message and the study goes on. ``jobs=1`` runs everything in this process.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tofslam.config import atomic_write_text
from tofslam.errors import ConfigError, OutputExistsError
from tofslam.study.spec import WORLD_FILE_SUFFIXES, StudyRow, StudySpec, load_study
from tofslam.study.targets import RowFigures, Verdict, judge, ratio_to_thesis

STAMP_FILE = "study-stamp.json"
STUDY_FILE = "study.yaml"

#: ``progress(rows_done, rows_total, message)``: called after each simulation and each row.
ProgressFn = Callable[[int, int, str], None]

# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RowRun:
    """What running one row produced (plain data: crosses the process boundary, goes to study.json).

    Attributes:
        name: the row.
        ok: the row ran through its evaluation.
        error: one-line error of a failed row (``ErrorType: message``).
        traceback: the failed row's traceback (study.json only).
        run_dir: the run folder; recording: the recording the SLAM ran on.
        figures: evaluation figures (SI units): rms_x_m, rms_y_m, cumulated_rms_m, ate_se3_rmse_m,
            tracked_share, lost, longest_stretch_above_s, max_error_m, yaw_error_rms_deg,
            n_poses_compared, off_flagged_share and on_flagged_share (:mod:`tofslam.evaluate.flags`).
        slam: family, realtime_factor, processing_s, nodes, low_quality_share, degenerate_share.
        emulation: readings, sensors, zones, model, timing, source (sparse rows).
        timings_s: wall time per stage.
        reused: the run was taken from an earlier study run (stamp matched).
    """

    name: str
    ok: bool
    error: str | None = None
    traceback: str | None = None
    run_dir: str | None = None
    recording: str | None = None
    figures: dict[str, Any] = field(default_factory=dict)
    slam: dict[str, Any] = field(default_factory=dict)
    emulation: dict[str, Any] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    reused: bool = False


@dataclass(frozen=True)
class RowResult:
    """A row of the study with its outcome and verdict."""

    row: StudyRow
    run: RowRun
    verdict: Verdict

    @property
    def ok(self) -> bool:
        return self.run.ok

    def figure(self, key: str) -> Any:
        return self.run.figures.get(key) if self.run.ok else None

    @property
    def ratio_to_thesis(self) -> float | None:
        return ratio_to_thesis(self.row, self.figure("cumulated_rms_m"))


@dataclass(frozen=True)
class RecordingInfo:
    """A building's dense recording: where, whether reused, how long, or why it failed."""

    world: str
    path: str
    reused: bool = False
    duration_s: float | None = None
    elapsed_s: float = 0.0
    error: str | None = None


@dataclass(frozen=True)
class StudyResult:
    """What ``run_study`` produced.

    Attributes:
        spec: the study; spec_path: its file.
        out_dir: the study folder.
        rows: one result per selected row, in the study's order.
        recordings: world -> its dense recording.
        seed, quick_duration_s, jobs: the run settings (quick_duration_s None = full flights).
        elapsed_s: wall time.
        files: kind -> path of results.md, results.csv, results.png, study.json.
    """

    spec: StudySpec
    spec_path: Path
    out_dir: Path
    rows: list[RowResult]
    recordings: dict[str, RecordingInfo]
    seed: int
    quick_duration_s: float | None
    jobs: int
    elapsed_s: float
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def n_failed(self) -> int:
        return sum(not r.ok for r in self.rows)

    @property
    def n_targets_met(self) -> tuple[int, int]:
        """(rows meeting their targets, rows with a target)."""
        judged = [r for r in self.rows if r.verdict.met is not None]
        return sum(bool(r.verdict.met) for r in judged), len(judged)


# --------------------------------------------------------------------------------------------
# Workers (module level: they run in spawned processes)
# --------------------------------------------------------------------------------------------


def _init_worker() -> None:
    """One BLAS/OpenMP thread per worker: the pool already uses every core (unless the user set it)."""
    from tofslam.threads import one_blas_thread

    one_blas_thread()


def _error_text(exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _file_key(*paths: Path) -> str:
    """Identity of a stage output: hash of its config and summary files."""
    h = hashlib.sha256()
    for p in paths:
        h.update(p.name.encode())
        h.update(p.read_bytes() if p.is_file() else b"<missing>")
    return h.hexdigest()[:16]


def recording_key(folder: Path) -> str:
    """Identity of a recording folder (its config.yaml and summary.json)."""
    return _file_key(folder / "config.yaml", folder / "summary.json")


def _read_stamp(folder: Path) -> dict | None:
    path = folder / STAMP_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _write_stamp(folder: Path, data: dict) -> None:
    atomic_write_text(folder / STAMP_FILE, json.dumps(data, indent=2, sort_keys=True) + "\n")


#: The code each stage's output depends on (package-relative paths): a changed file recomputes it.
STAGE_CODE: dict[str, tuple[str, ...]] = {
    "simulate": ("sim", "world", "io", "data", "geometry.py"),
    "emulate": ("emulate.py", "sensors", "io", "geometry.py"),
    "slam": ("slam", "evaluate", "io", "geometry.py"),
}


def code_fingerprint(stage: str) -> str:
    """Hash of the source and data files ``stage`` runs (so a resumed study never reuses stale output)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for part in STAGE_CODE[stage]:
        base = root / part
        files = [base] if base.is_file() else sorted(p for p in base.rglob("*") if p.is_file() and p.suffix in (".py", ".yaml", ".csv"))
        for f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def recording_matches(folder: Path, config, code: str | None = None) -> bool:
    """A finished dense recording made with exactly ``config`` (a SimConfig) is in ``folder``.

    With ``code`` given, it must also have been made by that simulator code (its stamp says so).
    """
    from tofslam.config import read_yaml
    from tofslam.sim.config import SimConfig

    if not (folder / "summary.json").is_file() or not (folder / "config.yaml").is_file():
        return False
    if code is not None and (_read_stamp(folder) or {}).get("code") != code:
        return False
    try:
        data, _ = read_yaml(folder / "config.yaml")
        stored = SimConfig.model_validate(data)
    except Exception:  # noqa: BLE001 - an unreadable cache entry is simply not reused
        return False
    return stored == config


def simulate_world(config_data: dict, out: str, force: bool) -> dict:
    """Worker: the dense recording of one building (reused when present with the same config).

    Returns a RecordingInfo as a dict (``error`` set if it failed).
    """
    from tofslam.sim.app import simulate
    from tofslam.sim.config import SimConfig

    config = SimConfig.model_validate(config_data)
    folder = Path(out)
    t0 = time.perf_counter()
    try:
        code = code_fingerprint("simulate")
        if not force and recording_matches(folder, config, code):
            summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
            return asdict(RecordingInfo(config.world, str(folder), True, summary.get("duration_s"), time.perf_counter() - t0))
        result = simulate(config, folder, force=True)
        _write_stamp(folder, {"code": code})
        return asdict(RecordingInfo(config.world, str(folder), False, result.duration_s, time.perf_counter() - t0))
    except Exception as exc:  # noqa: BLE001 - recorded; the building's rows fail with it
        return asdict(RecordingInfo(config.world, str(folder), False, None, time.perf_counter() - t0, _error_text(exc)))


def _figures(metrics) -> dict[str, Any]:
    th, h, std = metrics.thesis, metrics.health, metrics.standard
    return {
        "rms_x_m": th.rms_error_x_m,
        "rms_y_m": th.rms_error_y_m,
        "cumulated_rms_m": th.cumulated_rms_error_m,
        "ate_se3_rmse_m": std.ate_se3_m.rmse if std.ate_se3_m is not None else None,
        "tracked_share": h.tracked_share,
        "lost": bool(h.lost),
        "longest_stretch_above_s": h.longest_stretch_above_s,
        "max_error_m": h.max_error_m,
        "yaw_error_rms_deg": metrics.yaw_error.rms_deg,
        "n_poses_compared": metrics.n_poses_compared,
    }


def run_row(task: dict) -> dict:
    """Worker: emulate (sparse rows), SLAM with the family's defaults, evaluate. Never raises.

    ``task`` keys: row (StudyRow dict), emulate (EmulateConfig dict or None for a dense row),
    recording (dense recording folder), recording_key, sparse_dir, run_dir, slam_config (dict of
    keys merged over the family defaults), force.

    Returns a RowRun as a dict.
    """
    row = StudyRow.model_validate(task["row"])
    timings: dict[str, float] = {}
    run_dir = Path(task["run_dir"])
    try:
        from tofslam.emulate import EmulateConfig, emulate
        from tofslam.evaluate import evaluate
        from tofslam.evaluate.flags import flag_agreement
        from tofslam.slam.app import run_slam

        force = bool(task["force"])
        emulation: dict[str, Any] = {}
        if task["emulate"] is None:
            recording = Path(task["recording"])
            input_key = task["recording_key"]
        else:
            cfg = EmulateConfig.model_validate(task["emulate"])
            recording = Path(task["sparse_dir"])
            stamp = {"recording": task["recording_key"], "emulate": cfg.model_dump(mode="json"),
                     "code": code_fingerprint("emulate")}
            old = _read_stamp(recording)
            t = time.perf_counter()
            if force or old is None or old.get("input") != stamp or not (recording / "summary.json").is_file():
                res = emulate(Path(task["recording"]), recording, cfg, force=True)
                _write_stamp(recording, {"input": stamp, "result": {
                    "readings": res.readings, "sensors": res.sensors, "zones": res.zones, "source": res.source,
                }})
            timings["emulate_s"] = time.perf_counter() - t
            emulation = {"model": cfg.model, "timing": cfg.timing, **(_read_stamp(recording) or {}).get("result", {})}
            input_key = _file_key(recording / STAMP_FILE, recording / "summary.json")

        run_stamp = {"input": input_key, "slam_config": task["slam_config"], "code": code_fingerprint("slam")}
        old = _read_stamp(run_dir)
        if not force and old is not None and old.get("input") == run_stamp and (run_dir / "metrics.json").is_file():
            prev = old.get("result", {})
            return asdict(RowRun(row.name, True, run_dir=str(run_dir), recording=str(recording),
                                 figures=prev.get("figures", {}), slam=prev.get("slam", {}), emulation=emulation,
                                 timings_s=timings, reused=True))

        t = time.perf_counter()
        slam = run_slam(recording, config=task["slam_config"], out_dir=run_dir, force=True, evaluate_ground_truth=False)
        timings["slam_s"] = time.perf_counter() - t
        t = time.perf_counter()
        metrics = evaluate(run_dir, ground_truth=recording, dim="2d", label=row.name)
        timings["evaluate_s"] = time.perf_counter() - t
        slam_info = {
            "family": slam.family,
            "realtime_factor": slam.realtime_factor,
            "processing_s": slam.processing_s,
            "flight_s": slam.flight_duration_s,
            "nodes": len(slam.output.nodes),
            "low_quality_share": slam.low_quality_share,
            "degenerate_share": slam.degenerate_share,
        }
        figures = _figures(metrics)
        agreement = flag_agreement(run_dir)
        if agreement is not None:
            figures["off_flagged_share"] = agreement.off_flagged_share
            figures["on_flagged_share"] = agreement.on_flagged_share
        _write_stamp(run_dir, {"input": run_stamp, "result": {"figures": figures, "slam": slam_info}})
        return asdict(RowRun(row.name, True, run_dir=str(run_dir), recording=str(recording), figures=figures,
                             slam=slam_info, emulation=emulation, timings_s=timings))
    except Exception as exc:  # noqa: BLE001 - a failing row is recorded and the study goes on
        return asdict(RowRun(row.name, False, error=_error_text(exc), traceback=traceback.format_exc(),
                             run_dir=str(run_dir) if run_dir.is_dir() else None, timings_s=timings))


# --------------------------------------------------------------------------------------------
# Orchestration
# --------------------------------------------------------------------------------------------


class _InlineExecutor:
    """``submit`` that runs the call at once in this process (jobs=1): same loop, no pool."""

    def submit(self, fn, *args) -> cf.Future:
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future like the pool does
            fut.set_exception(exc)
        return fut

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        return None


def _prepare_out(out: Path, force: bool) -> None:
    """DIR may be new, empty, or an earlier study's folder; anything else needs ``force``."""
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / STUDY_FILE).is_file() and not force:
        raise OutputExistsError(
            f"{out}: folder exists, is not empty and holds no {STUDY_FILE} of an earlier study (use --force to write into it)"
        )
    out.mkdir(parents=True, exist_ok=True)


def _row_order(rows: list[StudyRow]) -> list[StudyRow]:
    """Longest first (dense, then the most readings per second), so the pool's tail is short."""

    def weight(r: StudyRow) -> float:
        if r.dense:
            return float("inf")
        from tofslam.sensors.layout import load_layout

        layout = load_layout(r.layout, r.mode)
        per_cycle = layout.zone_count
        cycle_ms = r.cycle_ms or min(s.mode.figures().cycle_ms for s in layout.sensors)
        return per_cycle / cycle_ms

    return sorted(rows, key=weight, reverse=True)


def run_study(
    name_or_path: str | Path,
    out: Path,
    *,
    jobs: int | None = None,
    force: bool = False,
    rows: list[str] | None = None,
    seed: int | None = None,
    quick: bool = False,
    quick_duration_s: float | None = None,
    progress: ProgressFn | None = None,
) -> StudyResult:
    """Run a study and write its tables, chart and per-row run folders into ``out``.

    Args:
        name_or_path: built-in study name (``thesis-2d``, ``thesis-2d-physical``) or study YAML.
        out: the study folder (created; an earlier study's folder is resumed).
        jobs: worker processes (default: the number of CPUs); 1 = everything in this process.
        force: recompute everything (recordings, emulations, runs) and write into a non-study folder.
        rows: names of the rows to run (default: all).
        seed: seed of simulation, emulation and SLAM (default: the study's).
        quick: cut every flight to the study's ``quick_duration_s``.
        quick_duration_s: cut every flight to this many seconds (implies quick).
        progress: ``progress(rows_done, rows_total, message)`` callback.

    Returns:
        The rows' outcomes and verdicts; files written: results.md/csv/png, study.json.

    Raises:
        ConfigError: unknown study or row, invalid study file, jobs < 1.
        OutputExistsError: ``out`` is a non-empty folder of something else and not ``force``.
    """
    t_start = time.perf_counter()
    spec, spec_path = load_study(name_or_path)
    selected = spec.select(rows)
    seed = spec.seed if seed is None else int(seed)
    if seed < 0:
        raise ConfigError(f"--seed {seed}: expected a non-negative integer")
    if quick_duration_s is not None and quick_duration_s <= 0:
        raise ConfigError(f"--quick-duration {quick_duration_s}: expected seconds > 0")
    duration = quick_duration_s if quick_duration_s is not None else (spec.quick_duration_s if quick else None)
    jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise ConfigError(f"--jobs {jobs}: expected at least 1")
    out = Path(out)
    _prepare_out(out, force)
    out = out.resolve()
    import yaml

    atomic_write_text(out / STUDY_FILE, yaml.safe_dump({
        "study": spec.model_dump(mode="json"),
        "source": str(spec_path),
        "run": {"rows": [r.name for r in selected], "seed": seed, "quick_duration_s": duration, "jobs": jobs},
    }, sort_keys=False))

    sim_configs = {w: spec.sim_config(w, seed, duration) for w in spec.worlds(selected)}
    rec_dirs = {w: out / "recordings" / _world_folder(w) for w in sim_configs}
    slam_config = spec.slam_config(seed)
    total = len(selected)
    done = 0
    runs: dict[str, RowRun] = {}
    recordings: dict[str, RecordingInfo] = {}

    def note(message: str) -> None:
        if progress is not None:
            progress(done, total, message)

    executor = _InlineExecutor() if jobs == 1 else cf.ProcessPoolExecutor(
        max_workers=jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
    )
    try:
        pending: dict[cf.Future, tuple[str, str]] = {}
        for w, cfg in sim_configs.items():
            note(f"simulating {w}")
            pending[executor.submit(simulate_world, cfg.model_dump(mode="json"), str(rec_dirs[w]), force)] = ("sim", w)
        while pending:
            finished, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                kind, name = pending.pop(fut)
                if kind == "sim":
                    info = _sim_info(fut, name, rec_dirs[name])
                    recordings[name] = info
                    world_rows = [r for r in selected if r.world == name]
                    if info.error is not None:
                        for r in world_rows:
                            runs[r.name] = RowRun(r.name, False, error=f"simulation of {name} failed: {info.error}")
                            done += 1
                        note(f"simulation of {name} failed: {info.error}")
                        continue
                    note(f"{name}: recording {'reused' if info.reused else 'simulated'}")
                    key = recording_key(Path(info.path))
                    for r in _row_order(world_rows):
                        task = {
                            "row": r.model_dump(mode="json"),
                            "emulate": None if r.dense else spec.emulate_config(r, seed).model_dump(mode="json"),
                            "recording": info.path,
                            "recording_key": key,
                            "sparse_dir": str(out / "sparse" / r.name),
                            "run_dir": str(out / "runs" / r.name),
                            "slam_config": slam_config,
                            "force": force,
                        }
                        pending[executor.submit(run_row, task)] = ("row", r.name)
                else:
                    runs[name] = _row_run(fut, name)
                    done += 1
                    run = runs[name]
                    status = "reused" if run.reused else ("done" if run.ok else f"failed: {run.error}")
                    note(f"{name} {status}")
    except BaseException:
        executor.shutdown(wait=False, cancel_futures=True)
        raise
    executor.shutdown(wait=True)

    results = [RowResult(r, runs[r.name], judge(r, _row_figures(runs[r.name]), spec.rules_for(r.name))) for r in selected]
    result = StudyResult(spec, spec_path, out, results, recordings, seed, duration, jobs, time.perf_counter() - t_start)
    from tofslam.study.report import write_outputs

    return write_outputs(result)


def _world_folder(world: str) -> str:
    """Folder name of a world's recording: the built-in name, or the file's stem."""
    return Path(world).stem if world.endswith(WORLD_FILE_SUFFIXES) else world


def _sim_info(fut: cf.Future, world: str, folder: Path) -> RecordingInfo:
    try:
        return RecordingInfo(**fut.result())
    except Exception as exc:  # noqa: BLE001 - a dead worker: the building's rows fail with its message
        return RecordingInfo(world, str(folder), error=_error_text(exc))


def _row_run(fut: cf.Future, name: str) -> RowRun:
    try:
        return RowRun(**fut.result())
    except Exception as exc:  # noqa: BLE001 - e.g. the worker process died (BrokenProcessPool)
        return RowRun(name, False, error=_error_text(exc))


def _row_figures(run: RowRun) -> RowFigures:
    if not run.ok:
        return RowFigures(ok=False)
    f = run.figures
    return RowFigures(ok=True, cumulated_rms_m=f.get("cumulated_rms_m"), lost=f.get("lost"), max_error_m=f.get("max_error_m"))

