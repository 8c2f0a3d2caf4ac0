"""Harbour layouts as data (docs/model.md section 3, docs/harbours.md).

A harbour file (TOML) gives the water ``S_s`` (outside it is land; a simple polygon, possibly
non-convex), optional polygonal obstacles inside it (piers, moored ships, buoys), the speed zone ``S_h``
with its limit, one or more named berth poses and the berth rectangle ``S_be``. A polygon is given as
``vertices``, or, when convex, as half-spaces ``A``/``b`` (``A p <= b``, ``p = [x, y]`` in NED metres,
as the thesis's appendix A). See ``asvdock/data/harbours/trondheim.toml`` (the thesis's, convex) and
``basin.toml`` (non-convex, with a pier and a moored ship).

The file is checked in two steps: each table against its schema (:mod:`asvdock.model.harbour_file`),
then how the polygons lie relative to each other (:func:`harbour_from_table`); every error names the
file and the dotted field, e.g. ``basin.toml: obstacles[1].vertices: overlaps obstacles[0] ('pier')``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from asvdock.model.boundary import ring_segments
from asvdock.model.geometry import (
    all_inside,
    body_to_world,
    counter_clockwise,
    halfspaces_from_vertices,
    is_strictly_convex,
    normalise_halfspaces,
    polygon_area,
    vertices_from_halfspaces,
)
from asvdock.model.harbour_file import HarbourFile, RegionTable
from asvdock.model.vessel import VesselParams, load_vessel
from asvdock.util.config import closest_name, data_path, read_toml
from asvdock.util.schema import field_error, validated

ZONE_SLACK = 1.0
"""[m] How far the speed zone may reach beyond the water: Trondheim's restored zone line runs 0.7 m
beyond the quay at the zone's southern end (docs/model.md section 3), which the thesis's rounding left."""


@dataclass(frozen=True)
class Region:
    """A simple polygon: counter-clockwise vertices, and each edge's line as a unit half-space.

    For a convex region the edge lines bound it: it is the set ``A p <= b`` and ``b - A p`` is the
    signed distance to each edge line (positive inside). A non-convex region is only its outline: its
    edge lines cut through it, and :meth:`contains` tests points against the polygon itself.
    """

    A: np.ndarray
    """(m, 2): unit outward normals of the edge lines."""
    b: np.ndarray
    """(m,): offsets [m]; for a convex region ``b - A p`` is the signed distance to each edge line."""
    vertices: np.ndarray
    """(K, 2): vertices [m], counter-clockwise in (x, y)."""
    convex: bool = True
    """True if the region is the bounded convex set ``A p <= b``."""

    @property
    def area(self) -> float:
        """Area [m^2]."""
        return float(polygon_area(self.vertices))

    @property
    def polygon(self) -> shapely.Polygon:
        """The region as a shapely polygon."""
        return shapely.Polygon(self.vertices)

    @property
    def segments(self) -> np.ndarray:
        """(K, 4): the outline's edges ``[x0, y0, x1, y1]`` [m] in vertex order."""
        return ring_segments(self.vertices)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where every point of ``(..., K, 2)`` lies inside (boundary included; for a non-convex
        region this is about the points only, not the polygon they span)."""
        points = np.asarray(points, dtype=float)
        if self.convex:
            return all_inside(points, self.A, self.b)
        return np.all(shapely.covers(self.polygon, shapely.points(points)), axis=-1)


ConvexRegion = Region
"""The former name of :class:`Region` (every region was convex)."""


@dataclass(frozen=True)
class Obstacle:
    """A pier, moored ship or buoy: a polygon [m] inside the water, counter-clockwise."""

    name: str
    vertices: np.ndarray


@dataclass(frozen=True)
class Berth:
    """A berth: the pose ``eta_b = (x, y, psi)`` the vessel should reach [m, m, rad]."""

    name: str
    pose: np.ndarray


@dataclass(frozen=True)
class Harbour:
    """A harbour layout: the water with its obstacles, the speed-limit zone, berths and berth rectangle."""

    name: str
    docking_area: Region
    """S_s, the water: the vessel's safety hull must stay inside it and clear of the obstacles (``l = 0``)."""
    speed_zone: Region
    """S_h: inside it the surge speed limit applies (``h = 1``)."""
    speed_limit: float
    """Surge speed limit inside S_h [m/s] (2.5 m/s in Trondheim); ``inf`` where the harbour has none."""
    berths: tuple[Berth, ...]
    berth_length: float
    """Length of the berth rectangle S_be along the berth heading [m]."""
    berth_width: float
    """Width of S_be [m]."""
    obstacles: tuple[Obstacle, ...] = ()
    """Piers, moored ships and buoys inside the water."""
    entrance_heading: float | None = None
    """Heading [rad] of a ship coming in from sea through the entrance (None: not given)."""

    @property
    def water(self) -> Region:
        """S_s, the water (:attr:`docking_area`, the thesis's name)."""
        return self.docking_area

    @property
    def is_convex(self) -> bool:
        """True for the thesis's kind of harbour: convex water and zone, no obstacles. Such a harbour is
        measured by the thesis's definitions (docs/model.md section 4), any other by docs/harbours.md's."""
        return self.docking_area.convex and self.speed_zone.convex and not self.obstacles

    @property
    def has_speed_limit(self) -> bool:
        """True if a surge limit applies inside the speed zone."""
        return math.isfinite(self.speed_limit)

    @property
    def land_segments(self) -> np.ndarray:
        """(E, 4): every edge between water and land [m], the water's outline, then each obstacle's."""
        rings = [self.docking_area.vertices, *(obstacle.vertices for obstacle in self.obstacles)]
        return np.vstack([ring_segments(ring) for ring in rings])

    @property
    def berth(self) -> Berth:
        """The first (default) berth."""
        return self.berths[0]

    def berth_index(self, name: str | int) -> int:
        """The index of the berth named ``name`` (or an index, checked); ``ValueError`` naming the berths."""
        names = [berth.name for berth in self.berths]
        if isinstance(name, int | np.integer) and not isinstance(name, bool) and 0 <= name < len(names):
            return int(name)
        if name in names:
            return names.index(name)
        close = closest_name(str(name), names)
        hint = f"did you mean '{close}'? " if close else ""
        raise ValueError(f"harbour {self.name} has no berth {name!r}; {hint}its berths are {names}")

    def berth_rectangle(self, pose: np.ndarray | None = None) -> np.ndarray:
        """Vertices ``(4, 2)`` of S_be centred on ``pose`` (default: the first berth), CCW."""
        pose = self.berth.pose if pose is None else np.asarray(pose, float)
        half_length, half_width = self.berth_length / 2, self.berth_width / 2
        corners = np.array(
            [
                [half_length, half_width],
                [-half_length, half_width],
                [-half_length, -half_width],
                [half_length, -half_width],
            ]
        )
        return counter_clockwise(body_to_world(corners, pose[None])[0])

    def free_water(self) -> shapely.Polygon:
        """The water less the obstacles, as a shapely polygon with holes."""
        return shapely.Polygon(self.docking_area.vertices, [obstacle.vertices for obstacle in self.obstacles])

    def check_start(self, pose: np.ndarray, vessel: VesselParams) -> None:
        """``ValueError`` with a one-line reason unless the vessel at ``pose = (x, y, psi)`` [m, m, rad] has its
        safety hull in the free water: the origin outside the water (on land), inside an obstacle, or the
        hull reaching over land or into an obstacle."""
        x, y, _ = pose
        where = f"start ({x:g}, {y:g})"
        point = shapely.Point(x, y)
        water = self.docking_area.polygon
        if not water.covers(point):
            raise ValueError(
                f"{where} is on land, {water.exterior.distance(point):.0f} m outside the water of {self.name}"
            )
        for obstacle in self.obstacles:
            if shapely.Polygon(obstacle.vertices).covers(point):
                raise ValueError(f"{where} is inside obstacle '{obstacle.name}' of {self.name}")
        hull = shapely.Polygon(body_to_world(vessel.safety_hull, np.asarray(pose, float)[None])[0])
        if not self.free_water().covers(hull):
            raise ValueError(f"{where}: the safety hull at heading {np.rad2deg(pose[2]):.0f} deg reaches over land")


def load_harbour(path: str | Path | None = None, vessel: VesselParams | None = None) -> Harbour:
    """Read and validate a harbour file; ``None`` or a bundled name (``"trondheim"``) selects a bundled one.

    ``vessel`` (default: the bundled one) is the ship whose berthed safety hull must fit each berth.
    Raises :class:`~asvdock.util.config.ConfigError` naming the file and the field (docs/harbours.md, "Validation").
    """
    path = resolve_harbour_path(path)
    return harbour_from_table(read_toml(path), str(path), vessel)


def resolve_harbour_path(path: str | Path | None) -> Path:
    """A file path for a harbour given as ``None`` (default), a bundled name, or a path."""
    if path is None:
        return data_path("harbours", "trondheim.toml")
    bundled = data_path("harbours", f"{path}.toml")
    if isinstance(path, str) and not path.endswith(".toml") and bundled.exists():
        return bundled
    return Path(path)


def harbour_from_table(table: dict[str, Any], where: str, vessel: VesselParams | None = None) -> Harbour:
    """Build a validated :class:`Harbour` from a parsed TOML table (``where`` names it in errors)."""
    file = validated(HarbourFile, table, where)
    water = region_of(file.water_table)
    zone_table = file.speed_zone
    zone = water if zone_table is None else region_of(zone_table)
    limit = math.inf if zone_table is None or zone_table.speed_limit is None else zone_table.speed_limit
    harbour = Harbour(
        name=file.name if file.name is not None else Path(where).stem,
        docking_area=water,
        speed_zone=zone,
        speed_limit=float(limit),
        berths=tuple(
            Berth(berth.name if berth.name is not None else f"berth-{index}", np.array(berth.pose, dtype=float))
            for index, berth in enumerate(file.berths)
        ),
        berth_length=file.berth_rectangle.length,
        berth_width=file.berth_rectangle.width,
        obstacles=tuple(
            Obstacle(obstacle.name if obstacle.name is not None else f"obstacle-{index}", _ccw(obstacle.vertices))
            for index, obstacle in enumerate(file.obstacles)
        ),
        entrance_heading=None if file.entrance is None else file.entrance.heading,
    )
    _check_layout(harbour, file.water_key, where)
    _check_berths(harbour, vessel or load_vessel(), where)
    return harbour


def region_of(table: RegionTable) -> Region:
    """A :class:`Region` from a validated polygon table: convex (half-spaces) where it can be, else general."""
    if table.vertices is None:
        A, b = normalise_halfspaces(np.array(table.A, dtype=float), np.array(table.b, dtype=float))
        return Region(A, b, vertices_from_halfspaces(A, b))
    vertices = _ccw(table.vertices)
    if is_strictly_convex(vertices):
        A, b = halfspaces_from_vertices(vertices)
        return Region(A, b, vertices_from_halfspaces(A, b))
    A, b = halfspaces_from_vertices(vertices)
    return Region(A, b, vertices, convex=False)


def _ccw(vertices: list[tuple[float, float]]) -> np.ndarray:
    return counter_clockwise(np.array(vertices, dtype=float))


def _check_layout(harbour: Harbour, water_key: str, where: str) -> None:
    """Obstacles inside the water, clear of its outline and of each other; the zone within the water."""
    water = harbour.docking_area.polygon
    shapes = [shapely.Polygon(obstacle.vertices) for obstacle in harbour.obstacles]
    for index, shape in enumerate(shapes):
        if not water.contains(shape) or shape.intersects(water.exterior):
            raise field_error(
                where,
                ("obstacles", index, "vertices"),
                f"obstacle '{harbour.obstacles[index].name}' is not inside the {water_key} clear of its outline "
                "(a pier joined to the shore belongs in the outline)",
            )
        for other in range(index):
            if shape.intersects(shapes[other]):
                raise field_error(
                    where,
                    ("obstacles", index, "vertices"),
                    f"overlaps or touches obstacles[{other}] ('{harbour.obstacles[other].name}')",
                )
    if not water.buffer(ZONE_SLACK).covers(harbour.speed_zone.polygon):
        raise field_error(where, ("speed_zone",), f"reaches more than {ZONE_SLACK:g} m outside the {water_key}")


def _check_berths(harbour: Harbour, vessel: VesselParams, where: str) -> None:
    """Each berth in the free water, with the berthed safety hull in it (and in the zone, if it has a limit)."""
    free = harbour.free_water()
    for index, berth in enumerate(harbour.berths):
        loc = ("berths", index, "pose")
        x, y, _ = berth.pose
        if not free.covers(shapely.Point(x, y)):
            raise field_error(where, loc, f"berth '{berth.name}' at ({x:g}, {y:g}) is on land")
        hull = shapely.Polygon(body_to_world(vessel.safety_hull, berth.pose[None])[0])
        if not free.covers(hull):
            raise field_error(where, loc, f"the safety hull berthed at '{berth.name}' is not inside the water")
        if harbour.has_speed_limit and not harbour.speed_zone.polygon.buffer(1e-9).covers(hull):
            raise field_error(where, loc, f"the safety hull berthed at '{berth.name}' is not inside the speed zone")
