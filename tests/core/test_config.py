"""Strict config loading: unknown keys, bad values and malformed YAML name the key and line."""

from pathlib import Path

import pytest
from pydantic import Field

from tofslam.config import StrictModel, atomic_write_text, load_yaml_model, model_to_yaml, parse_yaml_text, validate_model
from tofslam.errors import ConfigError


class Inner(StrictModel):
    rate_hz: float = Field(50.0, gt=0)


class Outer(StrictModel):
    name: str
    inner: Inner = Inner()
    values: list[int] = []


def test_unknown_key_names_key_and_line(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("name: a\ninner:\n  rate_hz: 10\n  rat_hz: 5\n")
    with pytest.raises(ConfigError) as exc:
        load_yaml_model(Outer, p)
    msg = str(exc.value)
    assert "inner.rat_hz" in msg and "line 4" in msg and "unknown key" in msg and str(p) in msg
    assert "\n" not in msg


def test_invalid_value_names_key_and_line(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("name: a\nvalues: [1, 2, x]\ninner: {rate_hz: -1}\n")
    with pytest.raises(ConfigError) as exc:
        load_yaml_model(Outer, p)
    msg = str(exc.value)
    # the first problem in field order is reported, the rest counted
    assert "inner.rate_hz" in msg and "line 3" in msg and "greater than 0" in msg and "[+1 more problem]" in msg


def test_missing_required_key() -> None:
    with pytest.raises(ConfigError, match="key 'name'.*required key missing"):
        validate_model(Outer, {"values": []}, "x.yaml")


def test_malformed_yaml_reports_line() -> None:
    with pytest.raises(ConfigError, match=r"malformed YAML at line 3"):
        parse_yaml_text("a: 1\nb: [1, 2\nc: 3\n", "bad.yaml")


def test_valid_round_trip(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    atomic_write_text(p, model_to_yaml(Outer(name="x", inner=Inner(rate_hz=7.5), values=[3])))
    loaded = load_yaml_model(Outer, p)
    assert loaded.inner.rate_hz == 7.5 and loaded.values == [3]
    assert [f.name for f in tmp_path.iterdir()] == ["c.yaml"]


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match="cannot read file"):
        load_yaml_model(Outer, Path("/nonexistent/x.yaml"))


def test_non_utf8_yaml_is_a_one_line_error(tmp_path: Path) -> None:
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(ConfigError, match="not UTF-8 text"):
        load_yaml_model(Outer, p)
