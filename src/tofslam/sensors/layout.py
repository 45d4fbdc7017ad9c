"""Sensor layouts: where the VL53L1X sensors sit on the drone and how each is set up.

A layout YAML lists per sensor a name, its position (m) and orientation (yaw, pitch, roll in
degrees, intrinsic z-y'-x'', REP 103: positive pitch tilts the optical axis *down*) in
base_link, and optionally its operating mode (a preset name or an inline mode); a top-level
``mode`` is the default. Sensor ``k`` (0-based, file order) gets the frame ``tof_kk``.

```yaml
name: my-drone
mode: 4x4-33ms-long
body: {radius_m: 0.3, z_min_m: -0.15, z_max_m: 0.15}   # optional body envelope
sensors:
  - {name: front, position_m: [0.05, 0, 0], yaw_deg: 0}
  - {name: up, position_m: [0, 0, 0.03], pitch_deg: -90, mode: 1x1-140ms-long}
```

Generators (thesis sections 2.3, 3.2): ``ring:N`` (N sensors evenly on the horizontal plane,
the first facing forward; 13 cover 97.5 % of 360 degrees), ``sphere-43`` (13 at 0 degrees
elevation, 9 at +-30, 5 at +-60, 1 at +-90, evenly in azimuth from yaw 0), ``multiranger``
(Bitcraze Crazyflie deck: front, back, left, right, up) and ``tower`` (TeraRanger Tower: 8
around). Generated sensors sit ``radius_m`` (5 cm) from base_link's origin along their own axis.

Checks: unique names, every sensor inside the body envelope (errors) and fields of view that
overlap (warnings: crosstalk risk, thesis section 3.2.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, ValidationError, model_validator

from tofslam.config import StrictModel, format_validation_error, line_suffix, read_yaml
from tofslam.errors import ConfigError, LayoutError, SensorError
from tofslam.geometry import quat_wxyz_from_ypr_deg, rotmat_from_wxyz
from tofslam.sensors.modes import OperatingMode, presets, resolve_mode
from tofslam.sensors.vl53l1x import FOV_DEG

DEFAULT_MODE = "4x4-33ms-long"
GENERATOR_RADIUS_M = 0.05
GENERATORS = ("ring:N", "sphere-43", "multiranger", "tower")
SPHERE_43_RINGS: tuple[tuple[float, int], ...] = ((0.0, 13), (30.0, 9), (-30.0, 9), (60.0, 5), (-60.0, 5), (90.0, 1), (-90.0, 1))
"""(elevation deg, count) of the thesis's 3D layout (section 3.2.2, 4.3)."""


class BodyEnvelope(StrictModel):
    """A vertical cylinder around base_link's z axis the sensors must lie within."""

    radius_m: float = Field(0.30, gt=0)
    z_min_m: float = -0.15
    z_max_m: float = 0.15

    @model_validator(mode="after")
    def _z_range_ordered(self) -> BodyEnvelope:
        if self.z_min_m >= self.z_max_m:
            raise ValueError(f"z_min_m ({self.z_min_m:g}) must be below z_max_m ({self.z_max_m:g})")
        return self


class SensorEntry(StrictModel):
    """One sensor as written in a layout YAML."""

    name: str = Field(min_length=1)
    position_m: tuple[float, float, float]
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    mode: str | OperatingMode | None = None


class LayoutFile(StrictModel):
    """A layout YAML file."""

    name: str = ""
    description: str = ""
    mode: str | OperatingMode = DEFAULT_MODE
    body: BodyEnvelope = BodyEnvelope()
    sensors: list[SensorEntry] = Field(min_length=1)


@dataclass(frozen=True)
class MountedSensor:
    """A sensor on the drone.

    Attributes:
        index: position in the layout (the ``sensor`` field of /tof/points).
        name: the layout's name for it.
        frame: its tf frame, ``tof_NN``.
        position_base: (3,) float64, metres, mount point in base_link.
        quat_wxyz: (4,) float64, rotation base_link <- sensor.
        mode: its operating mode.
    """

    index: int
    name: str
    frame: str
    position_base: np.ndarray
    quat_wxyz: np.ndarray
    mode: OperatingMode
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0

    @property
    def rotation_base_sensor(self) -> np.ndarray:
        """(3, 3) R_base_sensor."""
        return rotmat_from_wxyz(self.quat_wxyz)

    @property
    def axis_base(self) -> np.ndarray:
        """(3,) optical axis in base_link."""
        return self.rotation_base_sensor[:, 0]


@dataclass(frozen=True)
class Layout:
    """A checked layout.

    Attributes:
        name: layout name (generator spec or file stem unless the file names it).
        sensors: the sensors in index order.
        body: the envelope they were checked against.
        warnings: overlap warnings (crosstalk risk).
        source: the spec it was made from.
    """

    name: str
    sensors: list[MountedSensor]
    body: BodyEnvelope
    warnings: list[str] = field(default_factory=list)
    source: str = ""
    description: str = ""

    @property
    def zone_count(self) -> int:
        return sum(s.mode.zone_count for s in self.sensors)

    def to_yaml_dict(self) -> dict[str, Any]:
        """The layout as a YAML-ready dict (modes by preset name where they are presets)."""
        modes = [_mode_to_yaml(s.mode) for s in self.sensors]
        common = modes[0] if all(m == modes[0] for m in modes) else None
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        out["mode"] = common if common is not None else DEFAULT_MODE
        out["body"] = self.body.model_dump()
        out["sensors"] = []
        for s, m in zip(self.sensors, modes):
            entry: dict[str, Any] = {
                "name": s.name,
                "position_m": [round(float(v), 6) for v in s.position_base],
                "yaw_deg": round(float(s.yaw_deg), 6),
                "pitch_deg": round(float(s.pitch_deg), 6),
                "roll_deg": round(float(s.roll_deg), 6),
            }
            if common is None:
                entry["mode"] = m
            out["sensors"].append(entry)
        return out

    def to_yaml(self) -> str:
        import yaml

        return yaml.safe_dump(self.to_yaml_dict(), sort_keys=False, default_flow_style=None)

    def static_transforms(self, parent: str = "base_link") -> list:
        """base_link -> tof_NN transforms (x along the optical axis, y left, z up)."""
        from tofslam.io.bag import StaticTransform

        return [StaticTransform(parent, s.frame, s.position_base.copy(), s.quat_wxyz.copy()) for s in self.sensors]


def _mode_to_yaml(mode: OperatingMode) -> str | dict:
    if mode.name and presets().get(mode.name) == mode:
        return mode.name
    if mode.name and resolve_or_none(mode.name) == mode:
        return mode.name
    return mode.model_dump(mode="json", exclude_none=True)


def resolve_or_none(name: str) -> OperatingMode | None:
    try:
        return resolve_mode(name)
    except SensorError:
        return None


def frame_name(index: int) -> str:
    """The tf frame of sensor ``index``: tof_00, tof_01, ..."""
    return f"tof_{index:02d}"


# --------------------------------------------------------------------------------------------
# Generators
# --------------------------------------------------------------------------------------------


def _entry(name: str, yaw: float, elevation: float, radius: float) -> dict:
    a, e = np.radians(yaw), np.radians(elevation)
    axis = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    pos = radius * axis
    return {"name": name, "position_m": [float(v) for v in np.round(pos, 9)], "yaw_deg": float(yaw), "pitch_deg": -float(elevation) + 0.0, "roll_deg": 0.0}


def ring(count: int, radius_m: float = GENERATOR_RADIUS_M) -> list[dict]:
    """``count`` sensors evenly on the horizontal plane, sensor 0 facing forward (yaw 0)."""
    return [_entry(f"ring_{k:02d}", _wrap_deg(k * 360.0 / count), 0.0, radius_m) for k in range(count)]


def sphere_43(radius_m: float = GENERATOR_RADIUS_M) -> list[dict]:
    """The thesis's 3D layout: rings at 0, +-30, +-60, +-90 degrees elevation (section 3.2.2)."""
    out = []
    for elevation, count in SPHERE_43_RINGS:
        for k in range(count):
            tag = f"{'p' if elevation > 0 else 'm' if elevation < 0 else 'e'}{abs(int(elevation)):02d}"
            out.append(_entry(f"{tag}_{k:02d}", _wrap_deg(k * 360.0 / count), elevation, radius_m))
    return out


def multiranger() -> list[dict]:
    """Bitcraze Multi-ranger deck (section 2.3.2): front, back, left, right, up on a 92 mm frame."""
    r = 0.02
    return [
        _entry("front", 0.0, 0.0, r),
        _entry("back", 180.0, 0.0, r),
        _entry("left", 90.0, 0.0, r),
        _entry("right", -90.0, 0.0, r),
        _entry("up", 0.0, 90.0, 0.02),
    ]


def tower(radius_m: float = GENERATOR_RADIUS_M) -> list[dict]:
    """TeraRanger Tower arrangement (section 2.3.1): 8 sensors 45 degrees apart."""
    return [_entry(f"tower_{k}", _wrap_deg(k * 45.0), 0.0, radius_m) for k in range(8)]


def _wrap_deg(angle: float) -> float:
    """Angle in (-180, 180]."""
    a = (angle + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


def generate(spec: str) -> list[dict]:
    """Sensor entries for a generator spec.

    Raises:
        LayoutError: unknown generator or bad count.
    """
    s = spec.strip().lower()
    if s.startswith("ring:") or s.startswith("ring-"):
        text = s[5:]
        if not text.isdigit() or not 1 <= int(text) <= 64:
            raise LayoutError(f"layout '{spec}': ring count must be an integer 1..64, got '{text}'")
        return ring(int(text))
    if s == "sphere-43":
        return sphere_43()
    if s == "multiranger":
        return multiranger()
    if s == "tower":
        return tower()
    raise LayoutError(f"unknown layout '{spec}' (expected {', '.join(GENERATORS)} or a layout YAML file)")


# --------------------------------------------------------------------------------------------
# Loading and checks
# --------------------------------------------------------------------------------------------


def is_generator(spec: str) -> bool:
    s = spec.strip().lower()
    return s.startswith(("ring:", "ring-")) or s in ("sphere-43", "multiranger", "tower")


def load_layout(spec: str | Path, mode: str | OperatingMode | None = None) -> Layout:
    """A layout from a generator spec or a YAML file; ``mode`` (if given) overrides every sensor's.

    Raises:
        LayoutError: unknown generator, bad YAML (names the sensor and key), duplicate names,
            a sensor outside the body envelope, an unknown or invalid mode.
    """
    text = str(spec)
    if is_generator(text):
        entries = generate(text)
        data: dict[str, Any] = {"name": text.strip().lower(), "sensors": entries}
        lines: dict[tuple, int] = {}
        source = text
    else:
        path = Path(text)
        if path.suffix.lower() not in (".yaml", ".yml"):
            generate(text)  # raises the unknown-generator error
        if not path.is_file():
            raise LayoutError(f"layout file {path} not found")
        try:
            data, lines = read_yaml(path)
        except ConfigError as exc:
            raise LayoutError(str(exc)) from None
        if not isinstance(data, dict):
            raise LayoutError(f"{path}: expected a mapping with 'sensors', got {type(data).__name__}")
        data.setdefault("name", path.stem)
        source = str(path)
    return layout_from_dict(data, source, lines, mode)


def layout_from_dict(
    data: dict, source: str, lines: dict[tuple, int] | None = None, mode: str | OperatingMode | None = None
) -> Layout:
    """Validate and resolve layout data (see :func:`load_layout`)."""
    try:
        parsed = LayoutFile.model_validate(data)
    except ValidationError as exc:
        raise LayoutError(_layout_error(exc, data, source, lines)) from None
    override = None
    if mode is not None:
        override = resolve_mode(mode)
    try:
        default_mode = resolve_mode(parsed.mode) if override is None else override
    except SensorError as exc:
        raise LayoutError(f"{source}: key 'mode': {exc}") from None
    seen: dict[str, int] = {}
    sensors: list[MountedSensor] = []
    body = parsed.body
    for k, entry in enumerate(parsed.sensors):
        where = f"{source}: sensor '{entry.name}' (sensors[{k}])"
        if entry.name in seen:
            raise LayoutError(f"{where}: duplicate name (also sensors[{seen[entry.name]}]); names must be unique")
        seen[entry.name] = k
        values = (*entry.position_m, entry.yaw_deg, entry.pitch_deg, entry.roll_deg)
        if not all(np.isfinite(values)):
            raise LayoutError(f"{where}: position_m and angles must be finite numbers")
        if override is not None:
            sensor_mode = override
        elif entry.mode is not None:
            try:
                sensor_mode = resolve_mode(entry.mode)
            except SensorError as exc:
                raise LayoutError(f"{where}: key 'mode': {exc}") from None
        else:
            sensor_mode = default_mode
        pos = np.array(entry.position_m, dtype=np.float64)
        radial = float(np.hypot(pos[0], pos[1]))
        if radial > body.radius_m + 1e-9 or not body.z_min_m - 1e-9 <= pos[2] <= body.z_max_m + 1e-9:
            raise LayoutError(
                f"{where}: key 'position_m' {list(entry.position_m)} lies outside the body envelope "
                f"(radius {body.radius_m} m, z {body.z_min_m}..{body.z_max_m} m)"
            )
        sensors.append(
            MountedSensor(
                index=k,
                name=entry.name,
                frame=frame_name(k),
                position_base=pos,
                quat_wxyz=quat_wxyz_from_ypr_deg(entry.yaw_deg, entry.pitch_deg, entry.roll_deg),
                mode=sensor_mode,
                yaw_deg=entry.yaw_deg,
                pitch_deg=entry.pitch_deg,
                roll_deg=entry.roll_deg,
            )
        )
    if len(sensors) > 65535:
        raise LayoutError(f"{source}: {len(sensors)} sensors, at most 65535")
    return Layout(
        name=parsed.name or source,
        sensors=sensors,
        body=body,
        warnings=overlap_warnings(sensors),
        source=source,
        description=parsed.description,
    )


def _layout_error(exc: ValidationError, data: Any, source: str, lines: dict[tuple, int] | None) -> str:
    """One line naming the sensor (by name and index) and the key."""
    err = exc.errors()[0]
    loc = tuple(err["loc"])
    if len(loc) >= 2 and loc[0] == "sensors" and isinstance(loc[1], int):
        k = loc[1]
        name = None
        try:
            name = data["sensors"][k].get("name")
        except (KeyError, IndexError, TypeError, AttributeError):
            pass
        key = ".".join(str(p) for p in loc[2:]) or "(entry)"
        where = line_suffix(lines, loc)
        msg = {"extra_forbidden": "unknown key", "missing": "required key missing"}.get(err["type"], err["msg"])
        who = f"sensor '{name}' (sensors[{k}])" if name else f"sensors[{k}]"
        return f"{source}: {who}: key '{key}'{where}: {msg}"
    return format_validation_error(exc, source, lines)


def overlap_warnings(sensors: list[MountedSensor]) -> list[str]:
    """Warnings for pairs of sensors whose 27 degree fields of view overlap (section 3.2.1)."""
    if len(sensors) < 2:
        return []
    axes = np.array([s.axis_base for s in sensors])
    cosines = np.clip(axes @ axes.T, -1.0, 1.0)
    angles = np.degrees(np.arccos(cosines))
    out = []
    for a in range(len(sensors)):
        for b in range(a + 1, len(sensors)):
            if angles[a, b] < FOV_DEG - 1e-9:
                out.append(
                    f"{sensors[a].frame} '{sensors[a].name}' and {sensors[b].frame} '{sensors[b].name}': fields of view "
                    f"overlap (axes {angles[a, b]:.1f} deg apart, under {FOV_DEG:g}); crosstalk risk (thesis 3.2.1)"
                )
    return out
