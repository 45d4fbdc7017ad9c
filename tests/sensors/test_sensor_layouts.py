"""Layouts: the generators' exact angles, YAML loading and its errors, checks, drawing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tofslam.cli import main
from tofslam.errors import LayoutError
from tofslam.sensors.layout import load_layout

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "layouts"


def axes(layout) -> np.ndarray:
    return np.array([s.axis_base for s in layout.sensors])


@pytest.mark.parametrize("n", [13, 8, 7, 6])
def test_ring_is_evenly_spaced_on_the_horizontal_plane(n: int) -> None:
    layout = load_layout(f"ring:{n}")
    a = axes(layout)
    yaw = np.degrees(np.arctan2(a[:, 1], a[:, 0])) % 360.0
    expected = np.arange(n) * 360.0 / n  # sensor k at k * 360 / n, sensor 0 forward
    diff = (yaw - expected + 180.0) % 360.0 - 180.0
    assert np.allclose(diff, 0.0, atol=1e-9)
    assert np.allclose(a[:, 2], 0.0)
    assert [s.frame for s in layout.sensors] == [f"tof_{k:02d}" for k in range(n)]
    assert np.allclose(np.linalg.norm(layout.sensors[3].position_base), 0.05)


def test_ring_13_spacing_and_coverage() -> None:
    a = axes(load_layout("ring:13"))
    assert np.degrees(np.arccos(a[0] @ a[1])) == pytest.approx(360 / 13)  # 27.69 deg
    assert 13 * 27.0 / 360.0 == pytest.approx(0.975)  # the thesis's 97.5 %
    assert load_layout("ring:13").warnings == []
    assert len(load_layout("ring:14").warnings) == 14  # 25.7 deg apart: every neighbour pair overlaps


def test_sphere_43_rings() -> None:
    layout = load_layout("sphere-43")
    a = axes(layout)
    elevation = np.degrees(np.arcsin(a[:, 2]))
    values, counts = np.unique(np.round(elevation, 9), return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist())) == {-90.0: 1, -60.0: 5, -30.0: 9, 0.0: 13, 30.0: 9, 60.0: 5, 90.0: 1}
    for elev, count in ((0.0, 13), (30.0, 9), (-60.0, 5)):
        ring = a[np.isclose(elevation, elev)]
        yaw = np.sort(np.degrees(np.arctan2(ring[:, 1], ring[:, 0])) % 360.0)
        assert np.allclose(yaw, np.arange(count) * 360.0 / count, atol=1e-9)
    # pitch = -elevation (REP 103: positive pitch looks down)
    for s in layout.sensors:
        assert s.pitch_deg == pytest.approx(-np.degrees(np.arcsin(s.axis_base[2])))
    assert layout.warnings == []


def test_multiranger_and_tower() -> None:
    mr = load_layout("multiranger")
    assert [s.name for s in mr.sensors] == ["front", "back", "left", "right", "up"]
    assert np.allclose(axes(mr), [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], atol=1e-12)
    tw = axes(load_layout("tower"))
    assert np.allclose(np.degrees(np.arctan2(tw[:, 1], tw[:, 0])) % 360, np.arange(8) * 45.0)


def test_mode_override_and_frames() -> None:
    layout = load_layout("ring:3", "2x2-70ms-long")
    assert {s.mode.name for s in layout.sensors} == {"2x2-70ms-long"}
    assert layout.zone_count == 12
    tf = layout.static_transforms()
    assert [(t.parent, t.child) for t in tf] == [("base_link", "tof_00"), ("base_link", "tof_01"), ("base_link", "tof_02")]
    assert np.allclose(tf[1].translation_xyz, layout.sensors[1].position_base)


def test_yaml_round_trip_and_shipped_layouts(tmp_path: Path) -> None:
    layout = load_layout("sphere-43")
    path = tmp_path / "l.yaml"
    path.write_text(layout.to_yaml())
    again = load_layout(path)
    assert np.allclose(axes(again), axes(layout), atol=1e-6)
    shipped = {p.stem: load_layout(p) for p in sorted(CONFIGS.glob("*.yaml"))}
    assert {"ring-13", "ring-8", "ring-7", "ring-6", "sphere-43", "multiranger", "tower"} <= set(shipped)
    for name, gen in (("ring-13", "ring:13"), ("ring-6", "ring:6"), ("sphere-43", "sphere-43"), ("tower", "tower")):
        assert np.allclose(axes(shipped[name]), axes(load_layout(gen)), atol=1e-6)


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "layout.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("sensors:\n  - {name: front, position_m: [0.05, 0, 0], yaw: 10}\n", r"sensor 'front' \(sensors\[0\]\): key 'yaw' \(line 2\): unknown key"),
        ("sensors:\n  - {name: a, position_m: [0, 0, 0]}\n  - {name: b, position_m: [0, 0]}\n", r"sensor 'b' \(sensors\[1\]\): key 'position_m"),
        ("sensors:\n  - {name: a, position_m: [0, 0, 0], pitch_deg: up}\n", r"sensor 'a' \(sensors\[0\]\): key 'pitch_deg'"),
        ("sensors:\n  - {name: a, position_m: [0, 0, 0]}\n  - {name: a, position_m: [0, 0, 0]}\n", r"sensor 'a' \(sensors\[1\]\): duplicate name"),
        ("sensors:\n  - {name: far, position_m: [0.5, 0, 0]}\n", r"sensor 'far' \(sensors\[0\]\): key 'position_m' .* outside the body envelope"),
        ("sensors:\n  - {name: a, position_m: [0, 0, 0], mode: 5x5-33ms-long}\n", r"sensor 'a' \(sensors\[0\]\): key 'mode': unknown operating mode '5x5-33ms-long'"),
        ("mode: turbo\nsensors:\n  - {name: a, position_m: [0, 0, 0]}\n", r"key 'mode': unknown operating mode 'turbo'"),
        ("sensors: []\n", r"key 'sensors'"),
        ("sensors:\n  - {name: a, position_m: [0, 0, 0]\n", r"malformed YAML at line"),
    ],
)
def test_layout_yaml_errors_name_the_sensor_and_key(tmp_path: Path, text: str, pattern: str) -> None:
    with pytest.raises(LayoutError, match=pattern) as info:
        load_layout(write(tmp_path, text))
    assert "\n" not in str(info.value)


def test_unknown_generator_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(LayoutError, match=r"unknown layout 'hexagon' \(expected ring:N, sphere-43, multiranger, tower"):
        load_layout("hexagon")
    with pytest.raises(LayoutError, match="ring count must be an integer 1..64"):
        load_layout("ring:0")
    with pytest.raises(LayoutError, match="not found"):
        load_layout(tmp_path / "nope.yaml")


def test_overlap_warning_names_the_pair(tmp_path: Path) -> None:
    p = write(tmp_path, "sensors:\n  - {name: a, position_m: [0, 0, 0]}\n  - {name: b, position_m: [0, 0, 0], yaw_deg: 20}\n  - {name: c, position_m: [0, 0, 0], yaw_deg: 60}\n")
    w = load_layout(p).warnings
    assert len(w) == 1 and "tof_00 'a' and tof_01 'b'" in w[0] and "20.0 deg apart" in w[0]


def test_layout_show_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "l.png"
    assert main(["layout", "show", "ring:8", "--mode", "3x3-33ms-long", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["layout", "show", "ring:8", "--out", str(out)]) == 2  # exists, no --force
    assert main(["layout", "show", "nonsense", "--out", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.png").exists()


def test_layout_export_and_check(tmp_path: Path) -> None:
    out = tmp_path / "t.yaml"
    assert main(["layout", "export", "tower", "--out", str(out)]) == 0
    assert len(load_layout(out).sensors) == 8
    assert main(["layout", "check", str(out)]) == 0
    assert main(["layout", "modes"]) == 0


def test_inverted_body_envelope_is_refused() -> None:
    from tofslam.config import validate_model
    from tofslam.errors import ConfigError
    from tofslam.sensors.layout import BodyEnvelope

    with pytest.raises(ConfigError, match="z_min_m .* must be below z_max_m"):
        validate_model(BodyEnvelope, {"z_min_m": 0.15, "z_max_m": -0.15}, "layout")
