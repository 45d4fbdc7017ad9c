"""Worlds: a triangle mesh in the map frame plus what is known about its floors and free space.

A world comes from a built-in building (``thesis-a``, ``thesis-b``: YAML descriptions shipped in
``tofslam/data/worlds``), a user's building YAML, or any triangle mesh file (OBJ, STL, PLY;
metres, z up) loaded with trimesh.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tofslam.errors import WorldError
from tofslam.world.compile import CompiledBuilding, Floor, compile_building
from tofslam.world.raycast import RayCaster

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
WORLDS_DIR = DATA_DIR / "worlds"
MISSIONS_DIR = DATA_DIR / "missions"
BUILDING_SUFFIXES = (".yaml", ".yml")
MESH_SUFFIXES = (".obj", ".stl", ".ply")


def list_builtin_worlds() -> list[str]:
    """Names of the built-in buildings (sorted)."""
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


class World:
    """A world to fly in.

    Attributes:
        name: world name (built-in name, the building's ``name``, or the mesh file's stem).
        vertices: (V, 3) float64, metres, map frame (z up).
        faces: (F, 3) int32 vertex indices.
        floors: storeys, bottom up; one entry spanning the mesh's height for a bare mesh.
        bounds: (2, 3) min and max corner of the mesh, metres.
        source: where it came from ("builtin:thesis-a" or a file path).
        builtin_mission: CSV of the built-in thesis flight, None for user worlds.
        building: compiled building description (None for a bare mesh).
    """

    def __init__(
        self,
        name: str,
        vertices: np.ndarray,
        faces: np.ndarray,
        floors: list[Floor],
        source: str,
        builtin_mission: Path | None = None,
        building: CompiledBuilding | None = None,
    ):
        self.name = name
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int32)
        self.floors = list(floors)
        self.bounds = np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])
        self.source = source
        self.builtin_mission = builtin_mission
        self.building = building
        self._raycaster: RayCaster | None = None
        self._distance = None
        self._normals: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"World({self.name!r}, {len(self.faces)} triangles, {len(self.floors)} floor(s), source={self.source!r})"

    def raycaster(self) -> RayCaster:
        """The world's Embree ray caster (built on first use, then cached)."""
        if self._raycaster is None:
            self._raycaster = RayCaster(self.vertices, self.faces)
        return self._raycaster

    def clearance_m(self, points_xyz: np.ndarray) -> np.ndarray:
        """Exact distance from each point to the nearest surface of the mesh.

        Args:
            points_xyz: (N, 3) or (3,) points, metres, map frame.

        Returns:
            (N,) float64 distances, metres.
        """
        if self._distance is None:
            from tofslam.world.distance import SurfaceDistance

            self._distance = SurfaceDistance(self.vertices, self.faces)
        return self._distance(np.asarray(points_xyz, dtype=np.float64).reshape(-1, 3))

    def is_free(self, points_xyz: np.ndarray) -> np.ndarray:
        """Whether each point is in the building's air: inside, not in a wall, column or slab.

        For a building description this is exact in 2D per solid: the point must lie inside the
        outer footprint, between the lowest floor surface and the top of the air volume (the
        top floor's ceiling underside, or its open top), and outside every solid prism whose
        height range contains it (walls, columns, arcs, steps, slabs; stairwell holes in slabs
        are free). For a bare mesh it casts six axis rays: the point is free when the four
        horizontal rays and the downward ray hit a surface and every first hit (the upward one
        included, if any) is a front face, i.e. the point is enclosed and not inside a solid.
        That needs consistently outward-facing triangles, as exporters of closed solids write.

        Args:
            points_xyz: (N, 3) or (3,) points, metres.

        Returns:
            (N,) bool.
        """
        points = np.asarray(points_xyz, dtype=np.float64).reshape(-1, 3)
        if self.building is not None:
            return _free_in_building(self.building, points)
        return self._free_by_rays(points)

    def _free_by_rays(self, points: np.ndarray) -> np.ndarray:
        if self._normals is None:
            tri = self.vertices[self.faces]
            self._normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n = len(points)
        dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1]], dtype=np.float64)
        reach = float(np.linalg.norm(self.bounds[1] - self.bounds[0])) * 2.0 + 1.0
        origins = np.repeat(points, len(dirs), axis=0)
        directions = np.tile(dirs, (n, 1))
        _, prim = self.raycaster().hits(origins, directions, reach)
        prim = prim.reshape(n, len(dirs))
        hit = prim >= 0
        facing = np.einsum("nkj,kj->nk", self._normals[np.where(hit, prim, 0)], dirs)
        front = hit & (facing < 0)
        enclosed = hit[:, :5].all(axis=1)
        return enclosed & np.all(front | ~hit, axis=1)

    def export(self, path: Path) -> None:
        """Write the mesh as OBJ, STL or PLY (binary) by suffix, under a temporary name first.

        Raises:
            WorldError: unsupported suffix.
        """
        import trimesh

        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in MESH_SUFFIXES:
            raise WorldError(f"{path}: unsupported mesh format '{suffix}' (expected one of {', '.join(MESH_SUFFIXES)})")
        mesh = trimesh.Trimesh(self.vertices, self.faces, process=False)
        from tofslam.io.output import atomic_path

        with atomic_path(path) as tmp:
            mesh.export(tmp, file_type=suffix[1:])


def _free_in_building(b: CompiledBuilding, points: np.ndarray) -> np.ndarray:
    import shapely

    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    free = (z >= b.z_min_m) & (z <= b.z_max_m) & shapely.contains_xy(b.footprint, x, y)
    for solid in b.solids:
        in_z = free & (z >= solid.z_min_m) & (z <= solid.z_max_m)
        if not in_z.any():
            continue
        idx = np.flatnonzero(in_z)
        inside = shapely.intersects_xy(solid.outline, x[idx], y[idx])  # boundary counts as solid
        free[idx[inside]] = False
    return free


def world_from_building_file(path: Path, name: str | None = None, mission: Path | None = None, source: str | None = None) -> World:
    """Load and compile a building YAML into a :class:`World`."""
    from tofslam.config import read_yaml, validate_model
    from tofslam.world.building import Building

    path = Path(path)
    data, lines = read_yaml(path)
    building = validate_model(Building, data, str(path), lines)
    compiled = compile_building(building, str(path), lines)
    return World(
        name=name or building.name,
        vertices=compiled.vertices,
        faces=compiled.faces,
        floors=compiled.floors,
        source=source or str(path),
        builtin_mission=mission,
        building=compiled,
    )


def world_from_mesh_file(path: Path) -> World:
    """Load a triangle mesh file (OBJ/STL/PLY, metres, z up) as a world with one floor.

    Raises:
        WorldError: the file does not load, has no triangles, or has non-finite vertices.
    """
    import trimesh

    path = Path(path)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds; every one means "does not load"
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise WorldError(f"{path}: cannot load mesh ({msg})") from None
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    if len(faces) == 0:
        raise WorldError(f"{path}: mesh has no triangles (expected a triangle mesh in metres, z up)")
    if not np.isfinite(vertices).all():
        raise WorldError(f"{path}: mesh has non-finite vertex coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise WorldError(f"{path}: mesh faces index missing vertices")
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    floors = [Floor("mesh", float(lo[2]), float(hi[2] - lo[2]))]
    return World(path.stem, vertices, faces.astype(np.int32), floors, str(path))


def load_world(name_or_path: str | Path) -> World:
    """Load a built-in building by name, a building YAML, or a mesh file.

    Args:
        name_or_path: "thesis-a", "thesis-b", a ``.yaml``/``.yml`` building description, or an
            ``.obj``/``.stl``/``.ply`` mesh (metres, z up).

    Raises:
        WorldError: unknown name (the built-ins are listed), missing file, unsupported suffix,
            a mesh that does not load or has no triangles, or an invalid building.
        ConfigError: malformed building YAML or an invalid key (key and line named).
    """
    text = str(name_or_path)
    builtins = list_builtin_worlds()
    if not isinstance(name_or_path, Path) and text in builtins:
        mission = MISSIONS_DIR / f"{text}.csv"
        return world_from_building_file(
            WORLDS_DIR / f"{text}.yaml", name=text, mission=mission if mission.is_file() else None, source=f"builtin:{text}"
        )
    path = Path(name_or_path)
    suffix = path.suffix.lower()
    if suffix not in BUILDING_SUFFIXES + MESH_SUFFIXES:
        if not path.exists():
            raise WorldError(
                f"unknown world '{text}' (built-ins: {', '.join(builtins)}; or a building "
                f"{'/'.join(BUILDING_SUFFIXES)} or mesh {'/'.join(MESH_SUFFIXES)} file)"
            )
        raise WorldError(f"{path}: unsupported world file type '{suffix}' (expected {', '.join(BUILDING_SUFFIXES + MESH_SUFFIXES)})")
    if not path.is_file():
        raise WorldError(f"{path}: world file not found")
    if suffix in BUILDING_SUFFIXES:
        return world_from_building_file(path)
    return world_from_mesh_file(path)
