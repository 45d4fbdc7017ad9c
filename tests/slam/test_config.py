"""SLAM configs: shipped files load and equal the built-in family defaults; typos are errors."""

from pathlib import Path

import pytest

from tofslam.config import load_yaml_model
from tofslam.errors import ConfigError
from tofslam.slam.config import SlamConfig, family_defaults, load_user_config, resolve_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "slam"


@pytest.mark.parametrize("family", ["dense", "multizone", "sparse"])
def test_shipped_config_equals_family_defaults(family):
    cfg = load_yaml_model(SlamConfig, CONFIGS / f"{family}.yaml")
    assert cfg == family_defaults(family)


def test_every_shipped_config_loads():
    files = sorted(CONFIGS.glob("*.yaml"))
    assert len(files) >= 3
    for f in files:
        load_yaml_model(SlamConfig, f)


def test_partial_user_config_merges_over_the_family(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("grid:\n  resolution_m: 0.07\n")
    data, source, lines = load_user_config(p)
    cfg = resolve_config(data, "sparse", source, lines)
    assert cfg.grid.resolution_m == 0.07
    assert cfg.family == "sparse"
    assert cfg.scan.min_readings == family_defaults("sparse").scan.min_readings
    assert cfg.grid.hit_probability == family_defaults("sparse").grid.hit_probability


def test_unknown_key_names_key_and_line(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("grid:\n  resolution_m: 0.07\n  resolutoin: 3\n")
    data, source, lines = load_user_config(p)
    with pytest.raises(ConfigError, match=r"grid\.resolutoin.*line 3.*unknown key"):
        resolve_config(data, "multizone", source, lines)


def test_invalid_values_are_rejected():
    with pytest.raises(ConfigError, match="min_z_m"):
        resolve_config({"filter": {"min_z_m": 0.5, "max_z_m": 0.2}}, "multizone")
    with pytest.raises(ConfigError, match="family"):
        resolve_config({"family": "lidar"}, "multizone")
