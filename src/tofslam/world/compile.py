"""Compile a :class:`~tofslam.world.building.Building` into one triangle mesh.

Every element becomes one or more closed prisms (a 2D outline extruded between two heights,
outward-facing triangles). Openings are not cut with a boolean library: a wall segment is split
along its length into solid pieces around each door or window (full-height piers beside it, a
lintel above, a sill below), which gives exact holes for the price of a few more triangles.
Prisms may overlap at wall joints; the ray caster sees the first surface, and the free-space
test uses the 2D outlines kept in :class:`Solid`, not ray parity, so overlaps are harmless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mapbox_earcut
import numpy as np
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from tofslam.errors import WorldError
from tofslam.world.building import ArcWall, Building, FloorPlan, Wall

CHORD_TOLERANCE_M = 0.005  # default facet count keeps curved surfaces within 5 mm of the circle


@dataclass(frozen=True)
class Floor:
    """One storey of a world.

    Attributes:
        name: floor name.
        z_floor_m: height of the walkable floor surface, metres (map frame).
        height_m: clear height above it (to the ceiling's underside, or the open top), metres.
    """

    name: str
    z_floor_m: float
    height_m: float


@dataclass(frozen=True)
class Solid:
    """A vertical prism of the compiled building: 2D outline plus its height range."""

    kind: str  # "wall", "column", "arc", "stairs", "slab"
    outline: Polygon
    z_min_m: float
    z_max_m: float
    floor: int
    key: str  # YAML key path of the element it came from


@dataclass(frozen=True)
class Opening:
    """A door or window: the centre-line span it occupies and its height range."""

    kind: str  # "door" or "window"
    p0_xy: tuple[float, float]
    p1_xy: tuple[float, float]
    z_min_m: float
    z_max_m: float
    floor: int


@dataclass
class CompiledBuilding:
    """Mesh plus the 2D description that the free-space test and the plan drawing use."""

    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int32
    floors: list[Floor]
    solids: list[Solid]
    openings: list[Opening]
    footprint: Polygon
    z_min_m: float  # lowest floor surface
    z_max_m: float  # top of the air volume (top floor's ceiling underside or open top)
    stairs: list[tuple[int, list[Polygon]]] = field(default_factory=list)  # per flight: floor, step outlines


def facets_for(radius_m: float, sweep_deg: float, facets: int | None) -> int:
    """Facet count of a circular arc: given, or enough for CHORD_TOLERANCE_M sagitta."""
    if facets is not None:
        return facets
    half = math.acos(max(-1.0, 1.0 - CHORD_TOLERANCE_M / radius_m))
    return max(3, math.ceil(math.radians(sweep_deg) / (2.0 * half)))


def extrude(outline: Polygon, z_min: float, z_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate a prism over a polygon (holes allowed), normals pointing out of the solid.

    Caps are triangulated with earcut; each ring edge gives one side quad.

    Returns:
        vertices (V, 3) float64 and faces (F, 3) int64 (local indices).
    """
    outline = orient(outline, sign=1.0)  # exterior CCW, holes CW
    rings = [np.asarray(outline.exterior.coords)[:-1]] + [np.asarray(r.coords)[:-1] for r in outline.interiors]
    xy = np.concatenate(rings)
    n = len(xy)
    ends = np.cumsum([len(r) for r in rings]).astype(np.uint32)
    tri = np.asarray(mapbox_earcut.triangulate_float64(xy, ends), dtype=np.int64).reshape(-1, 3)
    if len(tri) != n + 2 * (len(rings) - 1) - 2:
        # earcut bridged a hole along a collinear edge and left a vertex on an edge (a T-junction:
        # no crack, but not a closed mesh); shapely's constrained Delaunay uses every vertex
        tri = _cdt_indices(outline, xy)
    if len(tri):
        a, b, c = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
        ccw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) > 0
        tri[~ccw] = tri[~ccw][:, ::-1]
    verts = np.concatenate([np.column_stack([xy, np.full(n, z_min)]), np.column_stack([xy, np.full(n, z_max)])])
    faces = [tri[:, ::-1], tri + n]  # bottom faces down, top faces up
    start = 0
    for ring in rings:
        m = len(ring)
        i = np.arange(start, start + m)
        j = np.roll(i, -1)
        # edge i->j on a CCW exterior (or CW hole) has the solid on its left: outward is right
        faces.append(np.column_stack([i, j, j + n]))
        faces.append(np.column_stack([i, j + n, i + n]))
        start += m
    return verts, np.concatenate(faces)


def _cdt_indices(outline: Polygon, xy: np.ndarray) -> np.ndarray:
    """Triangles of a constrained Delaunay triangulation as indices into ``xy``."""
    import shapely

    index = {tuple(p): i for i, p in enumerate(xy)}
    tris = shapely.constrained_delaunay_triangles(outline).geoms
    return np.array([[index[tuple(c)] for c in np.asarray(t.exterior.coords)[:3]] for t in tris], dtype=np.int64).reshape(-1, 3)


def _box(p0: np.ndarray, p1: np.ndarray, half_thickness: float) -> Polygon:
    """Rectangle of half-width ``half_thickness`` around the segment p0-p1."""
    d = p1 - p0
    u = d / np.linalg.norm(d)
    nrm = np.array([-u[1], u[0]]) * half_thickness
    return Polygon([p0 - nrm, p1 - nrm, p1 + nrm, p0 + nrm])


class _Builder:
    def __init__(self, building: Building, source: str, lines: dict[tuple, int] | None):
        self.building = building
        self.source = source
        self.lines = lines or {}
        self.solids: list[Solid] = []
        self.openings: list[Opening] = []
        self.stairs: list[tuple[int, list[Polygon]]] = []

    def error(self, key: tuple, message: str) -> WorldError:
        probe = key
        while probe and probe not in self.lines:
            probe = probe[:-1]
        line = self.lines.get(probe)
        where = f" (line {line})" if line is not None else ""
        dotted = ".".join(str(k) for k in key)
        return WorldError(f"{self.source}: key '{dotted}'{where}: {message}")

    def add(self, kind: str, outline: Polygon, z0: float, z1: float, floor: int, key: tuple) -> None:
        if z1 - z0 <= 1e-9 or outline.area <= 1e-12:
            return
        if not outline.is_valid:
            raise self.error(key, "outline is not a simple polygon (self-intersecting?)")
        self.solids.append(Solid(kind, outline, z0, z1, floor, ".".join(str(k) for k in key)))

    # -- floors -------------------------------------------------------------------------
    def clear_height(self, k: int) -> float:
        floors = self.building.floors
        f = floors[k]
        if k + 1 < len(floors):
            return f.storey_height_m - floors[k + 1].slab_thickness_m
        return f.storey_height_m - (f.slab_thickness_m if f.has_ceiling else 0.0)

    def polygon(self, pts, holes, key: tuple) -> Polygon:
        poly = Polygon(pts, holes)
        if not poly.is_valid or poly.area <= 0:
            raise self.error(key, "polygon must be simple with a positive area (holes inside it)")
        return poly

    def build(self) -> CompiledBuilding:
        b = self.building
        footprint = self.polygon(b.footprint_xy, [], ("footprint_xy",))
        self.check_stacking()
        floors: list[Floor] = []
        for k, f in enumerate(b.floors):
            clear = self.clear_height(k)
            if clear <= 0:
                raise self.error(("floors", k, "storey_height_m"), f"storey height leaves no room under the slab above ({clear:g} m)")
            floors.append(Floor(f.name, f.elevation_m, clear))
            key = ("floors", k)
            slab_pts = f.slab_xy if f.slab_xy is not None else b.footprint_xy
            slab = self.polygon(slab_pts, f.slab_holes_xy, key + ("slab_holes_xy" if f.slab_holes_xy else "slab_xy",))
            if f.has_slab:
                self.add("slab", slab, f.elevation_m - f.slab_thickness_m, f.elevation_m, k, key + ("slab_xy",))
            if f.has_ceiling and k + 1 == len(b.floors):
                top = f.elevation_m + f.storey_height_m
                roof = self.polygon(slab_pts, f.ceiling_holes_xy, key + ("ceiling_holes_xy",))
                self.add("slab", roof, top - f.slab_thickness_m, top, k, key + ("has_ceiling",))
            self.floor_elements(k, f, clear)
        top_floor = floors[-1]
        return self.mesh(footprint, floors, floors[0].z_floor_m, top_floor.z_floor_m + top_floor.height_m)

    def check_stacking(self) -> None:
        floors = self.building.floors
        seen: dict[str, int] = {}
        for k, f in enumerate(floors):
            if f.name in seen:
                raise self.error(("floors", k, "name"), f"floor name '{f.name}' is already used by floors.{seen[f.name]}")
            seen[f.name] = k
        for k in range(1, len(floors)):
            below, above = floors[k - 1], floors[k]
            expected = below.elevation_m + below.storey_height_m
            if not math.isclose(above.elevation_m, expected, abs_tol=1e-6):
                raise self.error(
                    ("floors", k, "elevation_m"),
                    f"elevation {above.elevation_m:g} m, expected {expected:g} m "
                    f"(floor '{below.name}' elevation_m + storey_height_m: floors are stacked)",
                )
            if not below.has_ceiling:
                raise self.error(
                    ("floors", k - 1, "has_ceiling"),
                    f"false, but floor '{above.name}' lies on top of it (its slab is the ceiling)",
                )

    def height(self, value: float | None, clear: float, key: tuple) -> float:
        if value is None:
            return clear
        if value > clear + 1e-9:
            raise self.error(key, f"height {value:g} m exceeds the floor's clear height {clear:g} m")
        return value

    def floor_elements(self, k: int, f: FloorPlan, clear: float) -> None:
        z0 = f.elevation_m
        key = ("floors", k)
        for i, wall in enumerate(f.walls):
            self.wall(k, z0, clear, wall, key + ("walls", i))
        for i, arc in enumerate(f.arc_walls):
            self.arc(k, z0, clear, arc, key + ("arc_walls", i))
        for i, col in enumerate(f.round_columns):
            ck = key + ("round_columns", i)
            n = facets_for(col.radius_m, 360.0, col.facets)
            ang = 2.0 * np.pi * np.arange(n) / n
            cx, cy = col.centre_xy
            outline = Polygon(np.column_stack([cx + col.radius_m * np.cos(ang), cy + col.radius_m * np.sin(ang)]))
            self.add("column", outline, z0, z0 + self.height(col.height_m, clear, ck + ("height_m",)), k, ck)
        for i, col in enumerate(f.square_columns):
            ck = key + ("square_columns", i)
            w, d = col.width_m / 2, (col.depth_m if col.depth_m is not None else col.width_m) / 2
            c, s = math.cos(math.radians(col.rotation_deg)), math.sin(math.radians(col.rotation_deg))
            corners = np.array([[-w, -d], [w, -d], [w, d], [-w, d]]) @ np.array([[c, s], [-s, c]]) + col.centre_xy
            self.add("column", Polygon(corners), z0, z0 + self.height(col.height_m, clear, ck + ("height_m",)), k, ck)
        for i, st in enumerate(f.stairs):
            sk = key + ("stairs", i)
            total = st.steps * st.rise_m
            if total > f.storey_height_m + 1e-9:
                raise self.error(sk + ("rise_m",), f"flight rises {total:g} m, more than the storey height {f.storey_height_m:g} m")
            u = np.array([math.cos(math.radians(st.direction_deg)), math.sin(math.radians(st.direction_deg))])
            start = np.asarray(st.start_xy, dtype=float)
            outlines = []
            for s in range(st.steps):
                a, b = start + u * s * st.run_m, start + u * (s + 1) * st.run_m
                outline = _box(a, b, st.width_m / 2)
                outlines.append(outline)
                self.add("stairs", outline, z0, z0 + (s + 1) * st.rise_m, k, sk)
            self.stairs.append((k, outlines))

    def wall(self, k: int, z0: float, clear: float, wall: Wall, key: tuple) -> None:
        height = self.height(wall.height_m, clear, key + ("height_m",))
        pts = np.asarray(wall.points_xy, dtype=float)
        if wall.closed:
            if len(pts) < 3:
                raise self.error(key + ("points_xy",), "a closed wall needs at least 3 points")
            pts = np.vstack([pts, pts[:1]])
        seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg_len <= 1e-9):
            bad = int(np.argmin(seg_len))
            raise self.error(key + ("points_xy", bad + 1), "two consecutive points coincide")
        cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        # openings per segment: (s0, s1, zlo, zhi, kind, key)
        per_seg: list[list[tuple[float, float, float, float, str, tuple]]] = [[] for _ in seg_len]
        spans = [(d.at_m, d.width_m, 0.0, d.height_m, "door", key + ("doors", j)) for j, d in enumerate(wall.doors)]
        spans += [(w.at_m, w.width_m, w.sill_m, w.head_m, "window", key + ("windows", j)) for j, w in enumerate(wall.windows)]
        for at, width, zlo, zhi, kind, okey in spans:
            lo, hi = at - width / 2, at + width / 2
            seg = int(np.searchsorted(cum, at, side="right") - 1)
            seg = min(max(seg, 0), len(seg_len) - 1)
            if lo < cum[seg] - 1e-9 or hi > cum[seg + 1] + 1e-9:
                raise self.error(
                    okey + ("at_m",),
                    f"{kind} from {lo:g} to {hi:g} m along the wall leaves its straight segment "
                    f"{seg} ({cum[seg]:g} to {cum[seg + 1]:g} m)",
                )
            if zhi > height + 1e-9:
                raise self.error(okey, f"{kind} top {zhi:g} m is above the wall height {height:g} m")
            per_seg[seg].append((lo - cum[seg], hi - cum[seg], zlo, zhi, kind, okey))
        half = wall.thickness_m / 2
        for s, length in enumerate(seg_len):
            a, b = pts[s], pts[s + 1]
            u = (b - a) / length
            ops = sorted(per_seg[s])
            for (_, hi0, *_r), (lo1, *_q, okey) in zip(ops, ops[1:]):
                if lo1 < hi0 - 1e-9:
                    raise self.error(okey + ("at_m",), "opening overlaps the previous one on this wall")
            cursor = -half  # segments extend by half the thickness at both ends (closed joints)
            skey = key + ("points_xy", s)
            for lo, hi, zlo, zhi, kind, _okey in ops:
                if lo > cursor + 1e-9:
                    self.add("wall", _box(a + u * cursor, a + u * lo, half), z0, z0 + height, k, skey)
                piece = _box(a + u * lo, a + u * hi, half)
                self.add("wall", piece, z0, z0 + zlo, k, skey)
                self.add("wall", piece, z0 + zhi, z0 + height, k, skey)
                p0, p1 = a + u * lo, a + u * hi
                self.openings.append(Opening(kind, tuple(p0), tuple(p1), z0 + zlo, z0 + zhi, k))
                cursor = hi
            if length + half > cursor + 1e-9:
                self.add("wall", _box(a + u * cursor, a + u * (length + half), half), z0, z0 + height, k, skey)

    def arc(self, k: int, z0: float, clear: float, arc: ArcWall, key: tuple) -> None:
        height = self.height(arc.height_m, clear, key + ("height_m",))
        sweep = arc.end_deg - arc.start_deg
        r_out, r_in = arc.radius_m + arc.thickness_m / 2, arc.radius_m - arc.thickness_m / 2
        n = facets_for(r_out, sweep, arc.facets)
        cx, cy = arc.centre_xy
        if sweep >= 360 - 1e-9:
            ang = np.radians(arc.start_deg) + 2 * np.pi * np.arange(n) / n
            outer = np.column_stack([cx + r_out * np.cos(ang), cy + r_out * np.sin(ang)])
            inner = np.column_stack([cx + r_in * np.cos(ang), cy + r_in * np.sin(ang)])
            outline = Polygon(outer, [inner])
        else:
            ang = np.radians(arc.start_deg + sweep * np.arange(n + 1) / n)
            outer = np.column_stack([cx + r_out * np.cos(ang), cy + r_out * np.sin(ang)])
            inner = np.column_stack([cx + r_in * np.cos(ang), cy + r_in * np.sin(ang)])
            outline = Polygon(np.vstack([outer, inner[::-1]]))
        self.add("arc", outline, z0, z0 + height, k, key)

    def mesh(self, footprint: Polygon, floors: list[Floor], z_min: float, z_max: float) -> CompiledBuilding:
        verts, faces, offset = [], [], 0
        for solid in self.solids:
            v, f = extrude(solid.outline, solid.z_min_m, solid.z_max_m)
            verts.append(v)
            faces.append(f + offset)
            offset += len(v)
        if not faces:
            raise WorldError(f"{self.source}: the building has no solid elements (no walls, slabs or columns)")
        return CompiledBuilding(
            vertices=np.ascontiguousarray(np.concatenate(verts), dtype=np.float64),
            faces=np.ascontiguousarray(np.concatenate(faces), dtype=np.int32),
            floors=floors,
            solids=self.solids,
            openings=self.openings,
            footprint=footprint,
            z_min_m=z_min,
            z_max_m=z_max,
            stairs=self.stairs,
        )


def compile_building(building: Building, source: str = "<building>", lines: dict[tuple, int] | None = None) -> CompiledBuilding:
    """Turn a validated building into a triangle mesh and its 2D solid outlines.

    Args:
        building: the validated description.
        source: file name used in error messages.
        lines: YAML key path -> line map (from :func:`tofslam.config.read_yaml`) for errors.

    Raises:
        WorldError: an opening outside its wall segment or overlapping another, an element
            taller than the floor's clear height, a degenerate polygon (key and line named).
    """
    return _Builder(building, source, lines).build()
