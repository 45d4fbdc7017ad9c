"""Building description format: floors, walls with doors and windows, columns, arcs, stairs.

A building is described in YAML (see ``src/tofslam/data/worlds/thesis-a.yaml`` for a full
example) and validated by the strict models below, so a typo or a bad value names its key and
line. The thesis built its test houses with the Gazebo Building Editor (thesis section 3.3.3);
this format covers the same elements (walls with doors and windows, floors, stairs) plus the
columns and curved walls that section asks for.

Conventions (map frame, metres, z up):

* ``elevation_m`` of a floor is the top of its floor slab; the slab extends ``slab_thickness_m``
  below it. Floors are stacked: the next floor's elevation is this one's plus
  ``storey_height_m`` (floor to floor), and its slab is this floor's ceiling.
* ``has_ceiling`` on the top floor adds a roof slab whose top is at elevation + storey height.
  A floor below another floor always has a ceiling (the upper floor's slab).
* Walls are centre lines (polylines) with a thickness; every segment is extended by half its
  thickness at both ends so corners and T-joints close. Their default height is the floor's
  clear height (up to the underside of the ceiling, or the storey height under an open top).
* Doors and windows sit at ``at_m`` (their centre, metres along the wall's centre line from its
  first point) and must lie within one straight segment.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, field_validator, model_validator

from tofslam.config import StrictModel

XY = tuple[float, float]
Positive = Annotated[float, Field(gt=0)]


class Door(StrictModel):
    """An opening from the floor up to ``height_m`` in a wall."""

    at_m: float = Field(ge=0, description="centre of the door along the wall's centre line, metres from its first point")
    width_m: Positive = 1.0
    height_m: Positive = 2.1


class Window(StrictModel):
    """An opening between ``sill_m`` and ``head_m`` above the floor in a wall."""

    at_m: float = Field(ge=0, description="centre of the window along the wall's centre line")
    width_m: Positive
    sill_m: float = Field(ge=0)
    head_m: Positive

    @model_validator(mode="after")
    def _head_above_sill(self) -> Window:
        if self.head_m <= self.sill_m:
            raise ValueError(f"head_m ({self.head_m}) must be above sill_m ({self.sill_m})")
        return self


class Wall(StrictModel):
    """A straight wall or polyline of walls (centre line) with optional doors and windows."""

    points_xy: list[XY] = Field(min_length=2)
    closed: bool = False
    thickness_m: Positive = 0.15
    height_m: Positive | None = None
    doors: list[Door] = []
    windows: list[Window] = []


class ArcWall(StrictModel):
    """A curved wall: a circular arc of the centre line from ``start_deg`` to ``end_deg`` (CCW)."""

    centre_xy: XY
    radius_m: Positive
    start_deg: float
    end_deg: float
    thickness_m: Positive = 0.15
    height_m: Positive | None = None
    facets: int | None = Field(None, ge=1, le=720, description="flat facets; default from a 5 mm chord tolerance")

    @model_validator(mode="after")
    def _check(self) -> ArcWall:
        sweep = self.end_deg - self.start_deg
        if not 0 < sweep <= 360:
            raise ValueError(f"end_deg - start_deg must be in (0, 360], got {sweep:g}")
        if self.thickness_m >= 2 * self.radius_m:
            raise ValueError(f"thickness_m ({self.thickness_m}) must be below 2 * radius_m ({2 * self.radius_m})")
        return self


class RoundColumn(StrictModel):
    """A round column (a regular prism with ``facets`` sides, vertices on the radius)."""

    centre_xy: XY
    radius_m: Positive
    height_m: Positive | None = None
    facets: int | None = Field(None, ge=3, le=720)


class SquareColumn(StrictModel):
    """A rectangular column ``width_m`` (x before rotation) by ``depth_m`` (y)."""

    centre_xy: XY
    width_m: Positive
    depth_m: Positive | None = None
    rotation_deg: float = 0.0
    height_m: Positive | None = None


class Stairs(StrictModel):
    """A straight flight of solid steps rising from the floor.

    ``start_xy`` is the centre of the front edge of the first step; the flight climbs along
    ``direction_deg`` (0 = +x, 90 = +y); step k (0-based) covers
    ``[k * run_m, (k + 1) * run_m]`` along that direction and is ``(k + 1) * rise_m`` high.
    """

    start_xy: XY
    direction_deg: float
    width_m: Positive
    steps: int = Field(ge=1, le=200)
    rise_m: Positive
    run_m: Positive


Polygon = Annotated[list[XY], Field(min_length=3)]


class FloorPlan(StrictModel):
    """One storey: its level, slab, ceiling and everything standing on it."""

    name: str = Field(min_length=1)
    elevation_m: float
    storey_height_m: Positive = 3.0
    slab_thickness_m: Positive = 0.2
    has_ceiling: bool = True
    has_slab: bool = Field(True, description="false: no floor slab under this storey (e.g. a bare test wall)")
    slab_xy: Polygon | None = Field(None, description="floor slab outline; default the building footprint")
    slab_holes_xy: list[Polygon] = Field([], description="openings in this floor's slab (stairwells)")
    ceiling_holes_xy: list[Polygon] = Field([], description="openings in the roof slab of a top floor")
    walls: list[Wall] = []
    arc_walls: list[ArcWall] = []
    round_columns: list[RoundColumn] = []
    square_columns: list[SquareColumn] = []
    stairs: list[Stairs] = []


class Building(StrictModel):
    """A whole building: its outer footprint and its floors from the bottom up."""

    name: str = Field(min_length=1)
    description: str = ""
    footprint_xy: Polygon = Field(description="outline of the outer face of the outer walls")
    floors: list[FloorPlan] = Field(min_length=1, description="bottom up; stacking is checked when compiling")

    @field_validator("footprint_xy")
    @classmethod
    def _footprint_valid(cls, value: list[XY]) -> list[XY]:
        from shapely.geometry import Polygon as ShapelyPolygon

        poly = ShapelyPolygon(value)
        if not poly.is_valid or poly.area <= 0:
            raise ValueError("footprint polygon must be simple (no self-intersection) with a positive area")
        return value
