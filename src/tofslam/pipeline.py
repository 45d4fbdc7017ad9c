"""The whole job in one call: simulate -> emulate -> SLAM -> evaluate.

``run_pipeline`` is what ``tofslam pipeline`` runs: it answers the designer's question for one
design (a building, a flight, a sensor layout and mode) and leaves every intermediate result
in standard files, each stage in its own sub-folder that appears whole or not at all::

    OUT/recording/   dense recording (simulate)
    OUT/sparse/      sparse VL53L1X recording (emulate)
    OUT/run/         SLAM run folder, evaluated against the recording's ground truth
    OUT/pipeline.yaml  the effective configuration of all three stages
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pydantic import Field

from tofslam.config import StrictModel, atomic_write_text, model_to_yaml
from tofslam.emulate import EmulateConfig, EmulateResult
from tofslam.errors import ConfigError
from tofslam.io.output import check_output_path
from tofslam.sim import SimConfig
from tofslam.sim.app import SimResult
from tofslam.slam.app import SlamResult


def _realistic_array() -> EmulateConfig:
    # The thesis's realistic 2D array (section 4.2.4): 8 sensors, 3x3 zones at 33 ms (220 ms per
    # read-out cycle), 2.75 m: what a VL53L1X reports at a true 3 m.
    return EmulateConfig(layout="ring:8", mode="3x3-33ms-long", max_range_m=2.75)


class PipelineConfig(StrictModel):
    """Settings of the three stages (each exactly the stage's own config model).

    Attributes:
        simulate: the flight (world, mission, seed, noise, rates).
        emulate: the sensor array (layout, mode, max range, reading model, timing).
        slam: SLAM keys to change over the defaults of the sensor family (empty: defaults).
    """

    simulate: SimConfig = SimConfig()
    emulate: EmulateConfig = Field(default_factory=_realistic_array)
    slam: dict = Field(default_factory=dict)


@dataclass(frozen=True)
class PipelineResult:
    """The three stages' results (``slam.metrics`` holds the evaluation)."""

    out_dir: Path
    simulation: SimResult
    emulation: EmulateResult
    slam: SlamResult


Progress = Callable[[str, float, float], None]


def run_pipeline(config: PipelineConfig, out: Path, force: bool = False, progress: Progress | None = None) -> PipelineResult:
    """Simulate a flight, emulate the sensor array over it, run the SLAM and evaluate it.

    Args:
        config: the three stages' settings.
        out: folder to create; it receives ``recording/``, ``sparse/``, ``run/`` and ``pipeline.yaml``.
        force: replace ``out``'s stage folders if they exist.
        progress: ``progress(stage, done, total)``; stages are ``simulate:<sub-stage>``,
            ``emulate:<sub-stage>`` and ``slam`` (done as a share of 1).

    Raises:
        OutputExistsError: ``out`` exists and not ``force`` (checked before any work).
        TofslamError subclasses from the stages (bad world, mission, layout, mode, ...).
    """
    from tofslam.emulate import emulate
    from tofslam.sim import simulate
    from tofslam.slam import run_slam

    from tofslam.sensors.layout import load_layout
    from tofslam.slam.config import resolve_config

    out = Path(out)
    check_output_path(out, force)
    # Fail on a bad layout, mode or SLAM key before minutes of simulation, not after.
    load_layout(config.emulate.layout, config.emulate.mode)
    if config.slam:
        resolve_config(config.slam, "multizone", source="pipeline config key slam")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: output path is a file, expected a folder")
    created_out = not out.exists()
    out.mkdir(parents=True, exist_ok=True)

    def staged(prefix: str) -> Callable[[str, float, float], None] | None:
        if progress is None:
            return None
        return lambda stage, done, total: progress(f"{prefix}:{stage}", done, total)

    # Each stage's folder appears whole (the stages stage their own outputs). Staging all of
    # OUT at once would leave the run's recording.txt pointing at the temporary name, so a
    # failure instead removes what this call wrote, leaving OUT as it was.
    written: list[Path] = []
    try:
        atomic_write_text(out / "pipeline.yaml", model_to_yaml(config))
        written.append(out / "pipeline.yaml")
        sim = simulate(config.simulate, out / "recording", force=force, progress=staged("simulate"))
        written.append(out / "recording")
        emu = emulate(out / "recording", out / "sparse", config.emulate, force=force, progress=staged("emulate"))
        written.append(out / "sparse")
        slam_progress = None if progress is None else (lambda share: progress("slam", share, 1.0))
        slam = run_slam(out / "sparse", config=config.slam or None, out_dir=out / "run", force=force,
                        progress=slam_progress, compile_apart=True)
    except BaseException:
        if created_out:
            shutil.rmtree(out, ignore_errors=True)
        else:
            for path in written:
                if path.is_dir():
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    path.unlink(missing_ok=True)
        raise
    return PipelineResult(out, sim, emu, slam)
