"""Experiment matrices as data: a study YAML lists the rows to run and the thesis's figure for each.

A study file (``configs/studies/*.yaml``) holds:

- ``name``, ``description``, ``seed`` (seeds simulation, emulation and SLAM), ``quick_duration_s``
  (the flight length of ``--quick`` runs);
- ``simulation``: :class:`tofslam.sim.config.SimConfig` keys for every building's dense
  recording (``world``, ``seed`` and ``duration_s`` are set by the study);
- ``emulate``: :class:`tofslam.emulate.EmulateConfig` keys shared by every sparse row (the row
  itself gives ``layout``, ``mode``, ``cycle_ms`` and ``max_range_m``; the study gives ``seed``);
- ``slam``: :class:`tofslam.slam.config.SlamConfig` keys to change for every row, merged over
  each row's family defaults (``seed`` is the study's, ``family`` stays the row's): a sweep of one
  SLAM setting over all rows on the same recordings (runs whose settings changed are redone, the
  recordings and emulations are reused);
- ``rows``: one :class:`StudyRow` per setup, each with the thesis's own figures
  (:class:`ThesisFigures`) and where in the thesis they come from;
- ``targets``: :class:`TargetRule` entries (issue 5's targets), each naming the rows it applies to.

A file may start from another with ``base: NAME_OR_PATH``: its top-level keys replace the base's,
except ``simulation``, ``emulate`` and ``slam``, which are merged key by key (so a variant that
changes the sensor model, switches IMU noise on or changes one SLAM setting names only what
differs).
"""

from __future__ import annotations

import copy
import importlib.resources
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from tofslam.config import StrictModel, deep_merge, read_yaml, validate_model
from tofslam.errors import ConfigError, TofslamError

ROW_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]*$"
"""Row names become folder names (DIR/runs/<row>/)."""

SUM_TOLERANCE_CM = 0.1
"""The thesis rounds its per-axis figures: x + y may differ from its cumulated figure by this."""

ROW_EMULATE_KEYS = ("layout", "mode", "cycle_ms", "max_range_m", "seed")
"""EmulateConfig keys a row or the study sets; the study-wide ``emulate`` block may not give them."""

STUDY_SIM_KEYS = ("world", "seed", "duration_s")
"""SimConfig keys the study sets per building; the ``simulation`` block may not give them."""

MERGED_KEYS = ("simulation", "emulate", "slam")
"""Top-level keys of a derived study merged into its base's key by key (the others replace)."""

STUDY_SLAM_KEYS = ("seed", "family")
"""SlamConfig keys the study and each row's sensor family set; the ``slam`` block may not give them."""

WORLD_FILE_SUFFIXES = (".yaml", ".yml", ".obj", ".stl", ".ply")
"""A row world ending so is a file (a path relative to the study file), else a built-in name."""


class ThesisFigures(StrictModel):
    """What the thesis reported for a setup (shared/reference/thesis-results.md).

    Attributes:
        outcome: ``measured`` (it gives a cumulated RMS), ``failed`` (it could not tune or map
            the setup), ``lost`` (it mapped but lost track) or ``not run`` (a setup the thesis
            did not try: the default of a row without thesis figures, such as a new building's).
        rms_x_cm, rms_y_cm: per-axis RMS error (eq. 3.13), where the thesis gives them.
        cumulated_rms_cm: RMS x + RMS y (its "cumulated RMS error").
        source: table and section the figures come from.
        note: what else the thesis says about the row (grid size, misprints, the failure).
    """

    outcome: Literal["measured", "failed", "lost", "not run"] = "measured"
    rms_x_cm: float | None = Field(None, gt=0.0)
    rms_y_cm: float | None = Field(None, gt=0.0)
    cumulated_rms_cm: float | None = Field(None, gt=0.0)
    source: str = Field(min_length=1)
    note: str = ""

    @model_validator(mode="after")
    def _consistent(self) -> ThesisFigures:
        if self.outcome == "measured" and self.cumulated_rms_cm is None:
            raise ValueError("outcome 'measured' needs cumulated_rms_cm")
        if self.outcome != "measured" and any(v is not None for v in (self.rms_x_cm, self.rms_y_cm, self.cumulated_rms_cm)):
            raise ValueError(f"outcome '{self.outcome}' takes no RMS figures")
        if (self.rms_x_cm is None) != (self.rms_y_cm is None):
            raise ValueError("give both rms_x_cm and rms_y_cm or neither")
        if self.rms_x_cm is not None and self.cumulated_rms_cm is not None:
            total = self.rms_x_cm + self.rms_y_cm
            if abs(total - self.cumulated_rms_cm) > SUM_TOLERANCE_CM:
                raise ValueError(
                    f"rms_x_cm + rms_y_cm = {total:.2f} cm differs from cumulated_rms_cm {self.cumulated_rms_cm:g} cm "
                    f"by more than {SUM_TOLERANCE_CM} cm (the cumulated RMS error is their sum, section 3.6.3)"
                )
        return self

    def cell(self) -> str:
        """The thesis's cumulated figure as a table cell: ``18.60`` or ``failed`` / ``lost``."""
        return f"{self.cumulated_rms_cm:.2f}" if self.cumulated_rms_cm is not None else self.outcome


class StudyRow(StrictModel):
    """One setup of the matrix: a building, and either the dense recording or a sensor array.

    Attributes:
        name: row id, used as folder name (letters, digits, ``.``, ``_``, ``-``).
        label: what the setup is, in words ("13 sensors, 4x4, 30 Hz, 4 m").
        world: built-in world name or building/mesh path (relative to the study file).
        dense: run the SLAM on the dense recording itself (the thesis's "unfiltered" row).
        layout: sensor layout (``ring:N`` or a layout YAML) for a sparse row.
        mode: operating mode of every sensor (a preset name or ``NxN-<budget>ms-<preset>``).
        cycle_ms: sampling time: with thesis timing the update-rate filter's (section 3.4.1),
            with zone timing the read-out cycle; None = the mode's own.
        max_range_m: maximum distance of the emulation (the thesis's distance filter).
        thesis: the thesis's figures for this setup.
    """

    name: str = Field(pattern=ROW_NAME_PATTERN)
    label: str = Field(min_length=1)
    world: str = "thesis-a"
    dense: bool = False
    layout: str | None = None
    mode: str | None = None
    cycle_ms: float | None = Field(None, gt=0.0)
    max_range_m: float | None = Field(None, gt=0.0)
    thesis: ThesisFigures = Field(default_factory=lambda: ThesisFigures(outcome="not run", source="not in the thesis"))

    @model_validator(mode="after")
    def _dense_or_sparse(self) -> StudyRow:
        if self.dense:
            given = [k for k in ("layout", "mode", "cycle_ms", "max_range_m") if getattr(self, k) is not None]
            if given:
                raise ValueError(f"a dense row takes no {', '.join(given)} (it runs on the dense recording)")
        else:
            missing = [k for k in ("layout", "max_range_m") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"a sparse row needs {', '.join(missing)} (or dense: true)")
        return self


class TargetRule(StrictModel):
    """A target of issue 5 and the rows it applies to; a row meets it when every criterion holds.

    Attributes:
        name: the target in words (as the issue states it).
        rows: row names, or ``all``.
        max_ratio_to_thesis: our cumulated RMS / the thesis's at most this (rows where the
            thesis gives a figure; not applicable elsewhere).
        max_cumulated_rms_cm: our cumulated RMS at most this.
        not_lost: tracking health must not report the row lost.
        max_error_m: the thesis-compensated position error never above this (no slip larger).
    """

    name: str = Field(min_length=1)
    rows: list[str] | Literal["all"] = "all"
    max_ratio_to_thesis: float | None = Field(None, gt=0.0)
    max_cumulated_rms_cm: float | None = Field(None, gt=0.0)
    not_lost: bool = False
    max_error_m: float | None = Field(None, gt=0.0)

    @model_validator(mode="after")
    def _has_criterion(self) -> TargetRule:
        if (
            self.max_ratio_to_thesis is None
            and self.max_cumulated_rms_cm is None
            and not self.not_lost
            and self.max_error_m is None
        ):
            raise ValueError(
                f"target '{self.name}' has no criterion (give max_ratio_to_thesis, max_cumulated_rms_cm, "
                "not_lost or max_error_m)"
            )
        return self

    def applies_to(self, row_name: str) -> bool:
        return self.rows == "all" or row_name in self.rows


class StudySpec(StrictModel):
    """A study: the rows to run, how to record and emulate them, and the targets to judge them by."""

    name: str = Field(pattern=ROW_NAME_PATTERN)
    description: str = ""
    seed: int = Field(0, ge=0)
    quick_duration_s: float = Field(8.0, gt=0.0, description="flight length of --quick runs, seconds")
    simulation: dict[str, Any] = Field(default_factory=dict)
    emulate: dict[str, Any] = Field(default_factory=dict)
    slam: dict[str, Any] = Field(default_factory=dict)
    rows: list[StudyRow] = Field(min_length=1)
    targets: list[TargetRule] = Field(default_factory=list)

    @field_validator("simulation")
    @classmethod
    def _no_study_sim_keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        given = [k for k in STUDY_SIM_KEYS if k in value]
        if given:
            raise ValueError(f"{', '.join(given)} are set by the study (rows' world, --seed, --quick), not here")
        return value

    @field_validator("emulate")
    @classmethod
    def _no_row_keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        given = [k for k in ROW_EMULATE_KEYS if k in value]
        if given:
            raise ValueError(f"{', '.join(given)} are set per row (or by --seed), not for the whole study")
        return value

    @field_validator("slam")
    @classmethod
    def _no_study_slam_keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        given = [k for k in STUDY_SLAM_KEYS if k in value]
        if given:
            raise ValueError(f"{', '.join(given)} are set by the study (--seed) and each row's sensor family, not here")
        return value

    @model_validator(mode="after")
    def _names(self) -> StudySpec:
        names = [r.name for r in self.rows]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"duplicate row names: {', '.join(dupes)}")
        for rule in self.targets:
            if rule.rows != "all":
                unknown = [n for n in rule.rows if n not in names]
                if unknown:
                    raise ValueError(f"target '{rule.name}' names unknown rows {', '.join(unknown)}")
        return self

    def row(self, name: str) -> StudyRow:
        for r in self.rows:
            if r.name == name:
                return r
        raise ConfigError(f"study '{self.name}': no row '{name}' (rows: {', '.join(r.name for r in self.rows)})")

    def select(self, names: list[str] | None) -> list[StudyRow]:
        """The rows to run: all, or those named (in the study's order).

        Raises:
            ConfigError: a name that is not a row of the study (the message lists the rows).
        """
        if not names:
            return list(self.rows)
        wanted = [n.strip() for n in names if n.strip()]
        for n in wanted:
            self.row(n)
        return [r for r in self.rows if r.name in wanted]

    def worlds(self, rows: list[StudyRow] | None = None) -> list[str]:
        """The buildings the rows fly in, in first-use order."""
        return list(dict.fromkeys(r.world for r in (rows if rows is not None else self.rows)))

    def sim_config(self, world: str, seed: int | None = None, duration_s: float | None = None):
        """The SimConfig of a building's dense recording.

        Raises:
            ConfigError: the ``simulation`` block is not valid SimConfig.
        """
        from tofslam.sim.config import SimConfig

        data = copy.deepcopy(self.simulation)
        data.update(world=world, seed=self.seed if seed is None else seed, duration_s=duration_s)
        return validate_model(SimConfig, data, f"study '{self.name}': simulation")

    def emulate_config(self, row: StudyRow, seed: int | None = None):
        """The EmulateConfig of a sparse row (the study's ``emulate`` block plus the row's keys).

        Raises:
            ConfigError: invalid ``emulate`` block; ValueError for a dense row.
        """
        from tofslam.emulate import EmulateConfig

        if row.dense:
            raise ValueError(f"row '{row.name}' is dense: it has no emulation")
        data = copy.deepcopy(self.emulate)
        data.update(layout=row.layout, mode=row.mode, cycle_ms=row.cycle_ms, max_range_m=row.max_range_m)
        data["seed"] = self.seed if seed is None else seed
        return validate_model(EmulateConfig, data, f"study '{self.name}': row '{row.name}' emulate")

    def slam_config(self, seed: int | None = None) -> dict[str, Any]:
        """The SLAM keys every row's run changes over its family's defaults: the ``slam`` block and the seed."""
        data = copy.deepcopy(self.slam)
        data["seed"] = self.seed if seed is None else seed
        return data

    def check_slam(self, path: Path) -> None:
        """Validate the ``slam`` block against every family's defaults (before any work).

        Raises:
            ConfigError: unknown key or invalid value, naming the key.
        """
        from tofslam.slam.config import FAMILY_OVERRIDES, resolve_config

        for family in FAMILY_OVERRIDES:
            resolve_config(self.slam_config(), family, f"{path}: slam")

    def rules_for(self, row_name: str) -> list[TargetRule]:
        return [t for t in self.targets if t.applies_to(row_name)]


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


def builtin_study_dirs() -> list[Path]:
    """Folders searched for built-in study names: package data, then the checkout's configs/studies."""
    dirs: list[Path] = []
    try:
        data = Path(str(importlib.resources.files("tofslam") / "data" / "studies"))
        dirs.append(data)
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - namespace edge cases
        pass
    # src layout: <repo>/src/tofslam/study/spec.py -> <repo>/configs/studies
    dirs.append(Path(__file__).resolve().parents[3] / "configs" / "studies")
    return dirs


def list_builtin_studies() -> list[str]:
    """Names of the shipped studies."""
    names: set[str] = set()
    for d in builtin_study_dirs():
        if d.is_dir():
            names.update(p.stem for p in d.glob("*.yaml"))
    return sorted(names)


def study_path(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """The YAML file of a study name or path.

    Raises:
        ConfigError: neither an existing file nor a built-in name (the message lists the names).
    """
    text = str(name_or_path)
    candidates = [Path(text)]
    if relative_to is not None and not Path(text).is_absolute():
        candidates.insert(0, relative_to / text)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    if not text.endswith((".yaml", ".yml")) and "/" not in text:
        for d in builtin_study_dirs():
            p = d / f"{text}.yaml"
            if p.is_file():
                return p.resolve()
    raise ConfigError(
        f"study '{text}': not a study file or built-in study (built-in: {', '.join(list_builtin_studies()) or 'none'})"
    )


def _raw_study(path: Path, seen: tuple[Path, ...] = ()) -> tuple[dict, dict[tuple, int]]:
    """The study file's mapping with its ``base`` chain merged in (key -> line map of the file itself)."""
    if path in seen:
        chain = " -> ".join(str(p) for p in seen + (path,))
        raise ConfigError(f"{path}: 'base' chain loops ({chain})")
    data, lines = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping with 'name' and 'rows', got {type(data).__name__}")
    data = _absolute_row_paths(dict(data), path.parent)
    base = data.pop("base", None)
    if base is None:
        return data, lines
    if not isinstance(base, str):
        raise ConfigError(f"{path}: key 'base' (line {lines.get(('base',), '?')}): expected a study name or path")
    base_data, _ = _raw_study(study_path(base, path.parent), seen + (path,))
    merged = copy.deepcopy(base_data)
    for key, value in data.items():
        if key in MERGED_KEYS and isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    # Line numbers refer to this file only: keys inherited from the base have none.
    return merged, {k: v for k, v in lines.items() if not (k and k[0] == "base")}


def load_study(name_or_path: str | Path) -> tuple[StudySpec, Path]:
    """Load and check a study: the matrix, its ``simulation`` and ``emulate`` blocks, every row's
    world, layout and mode.

    Relative world and layout paths of a row, and a relative ``simulation.mission``, are taken
    relative to the file that gives them.

    Returns:
        (the study, its file).

    Raises:
        ConfigError: unknown study, malformed YAML, unknown or invalid key (naming key and line),
            an invalid simulation/emulate block, an unknown world, layout or mode (naming the row).
    """
    path = study_path(name_or_path)
    data, lines = _raw_study(path)
    spec = validate_model(StudySpec, data, str(path), lines)
    _check_stages(spec, path)
    return spec, path


def _absolute_row_paths(data: dict, folder: Path) -> dict:
    """Row worlds and layouts, and the simulation's mission, given as relative paths -> absolute,
    relative to the file naming them (so rows inherited through ``base`` keep pointing where their
    own file meant)."""
    from tofslam.sensors.layout import is_generator

    sim = data.get("simulation")
    if isinstance(sim, dict) and isinstance(sim.get("mission"), str) and not Path(sim["mission"]).is_absolute():
        data = {**data, "simulation": {**sim, "mission": str((folder / sim["mission"]).resolve())}}
    rows = data.get("rows")
    if not isinstance(rows, list):
        return data
    out = []
    for row in rows:
        if isinstance(row, dict):
            row = dict(row)
            world, layout = row.get("world"), row.get("layout")
            if isinstance(world, str) and world.endswith(WORLD_FILE_SUFFIXES) and not Path(world).is_absolute():
                row["world"] = str((folder / world).resolve())
            if isinstance(layout, str) and not is_generator(layout) and not Path(layout).is_absolute():
                row["layout"] = str((folder / layout).resolve())
        out.append(row)
    return {**data, "rows": out}


def _check_stages(spec: StudySpec, path: Path) -> None:
    """Fail before any work on what the stages would refuse: worlds, layouts, modes, config blocks."""
    from tofslam.sensors.layout import load_layout
    from tofslam.world import list_builtin_worlds

    builtins = list_builtin_worlds()
    for world in spec.worlds():
        if world not in builtins and not Path(world).is_file():
            raise ConfigError(f"{path}: world '{world}' is neither a built-in world ({', '.join(builtins)}) nor a file")
        spec.sim_config(world)
    spec.check_slam(path)
    for row in spec.rows:
        if row.dense:
            continue
        spec.emulate_config(row)
        try:
            load_layout(row.layout, row.mode)
        except TofslamError as exc:
            raise ConfigError(f"{path}: row '{row.name}': {exc}") from None

