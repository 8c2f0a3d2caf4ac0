"""The harbour file's schema (docs/harbours.md): pydantic models of its tables, each polygon checked alone.

What one table can say about itself is checked here: the keys (unknown ones refused with the closest
valid name), finite numbers, a polygon's form (``vertices``, or the half-spaces ``A``/``b`` of a convex
one) and its validity (at least three vertices, no self-intersection, a closing repeat of the first
vertex dropped). How the polygons lie relative to each other (obstacles in the water, berths clear of
land, the zone) is checked by :func:`asvdock.model.harbour.harbour_from_table`, which builds on this.
"""

from __future__ import annotations

import numpy as np
import shapely
from pydantic import Field, PositiveFloat, field_validator, model_validator

from asvdock.model.geometry import normalise_halfspaces, vertices_from_halfspaces
from asvdock.util.schema import StrictModel

Point = tuple[float, float]


def simple_ring(vertices: list[Point]) -> list[Point]:
    """``vertices`` as a valid ring: a repeat of the first vertex at the end dropped; at least three
    vertices, none repeating the one before it, the outline not crossing or touching itself, some area.
    Raises ``ValueError`` naming what is wrong."""
    if len(vertices) >= 2 and vertices[0] == vertices[-1]:
        vertices = vertices[:-1]
    if len(vertices) < 3:
        raise ValueError(f"a polygon needs at least 3 vertices, got {len(vertices)}")
    for k in range(1, len(vertices)):
        if vertices[k] == vertices[k - 1]:
            raise ValueError(f"vertex {k} repeats vertex {k - 1}")
    if not shapely.LinearRing(vertices).is_simple:
        raise ValueError("self-intersecting polygon")
    if shapely.Polygon(vertices).area <= 0.0:
        raise ValueError("the polygon encloses no area")
    return vertices


class RegionTable(StrictModel):
    """A polygon: ``vertices`` (any simple polygon) or ``A``/``b`` (a bounded convex set ``A p <= b``)."""

    vertices: list[Point] | None = None
    A: list[Point] | None = None
    b: list[float] | None = None

    @field_validator("vertices")
    @classmethod
    def _valid_ring(cls, value: list[Point] | None) -> list[Point] | None:
        return value if value is None else simple_ring(value)

    @model_validator(mode="after")
    def _one_form(self) -> RegionTable:
        if self.vertices is not None:
            if self.A is not None or self.b is not None:
                raise ValueError("give vertices or A and b, not both")
            return self
        if self.A is None or self.b is None:
            raise ValueError("give vertices, or the half-spaces A and b")
        if len(self.A) != len(self.b):
            raise ValueError(f"A has {len(self.A)} rows but b has {len(self.b)} entries")
        A = np.array(self.A, dtype=float)
        if np.any(np.linalg.norm(A, axis=1) == 0):
            raise ValueError("A: a row is all zeros")
        vertices_from_halfspaces(*normalise_halfspaces(A, np.array(self.b, dtype=float)))
        return self


class ZoneTable(RegionTable):
    """The speed zone S_h: a polygon, and the surge limit [m/s] inside it (none if left out)."""

    speed_limit: PositiveFloat | None = None


class ObstacleTable(StrictModel):
    """A pier, moored ship or buoy: a simple polygon inside the water."""

    name: str | None = None
    vertices: list[Point]

    @field_validator("vertices")
    @classmethod
    def _valid_ring(cls, value: list[Point]) -> list[Point]:
        return simple_ring(value)


class BerthTable(StrictModel):
    """A berth pose ``(x, y, psi)`` [m, m, rad]."""

    name: str | None = None
    pose: tuple[float, float, float]


class RectangleTable(StrictModel):
    """The berth rectangle S_be [m]: along and across the berth heading."""

    length: PositiveFloat
    width: PositiveFloat


class EntranceTable(StrictModel):
    """The harbour entrance: the heading [rad] of a ship coming in from sea."""

    heading: float


class HarbourFile(StrictModel):
    """A harbour file (docs/harbours.md)."""

    name: str | None = None
    water: RegionTable | None = None
    docking_area: RegionTable | None = None
    """The former name of ``water`` (the thesis's S_s)."""
    obstacles: list[ObstacleTable] = []
    speed_zone: ZoneTable | None = None
    berths: list[BerthTable] = Field(min_length=1)
    berth_rectangle: RectangleTable
    entrance: EntranceTable | None = None

    @model_validator(mode="after")
    def _water_once_and_unique_names(self) -> HarbourFile:
        if self.water is None and self.docking_area is None:
            raise ValueError("missing field 'water' (or its former name 'docking_area')")
        if self.water is not None and self.docking_area is not None:
            raise ValueError("give [water] or its former name [docking_area], not both")
        for kind, names in (("berths", [b.name for b in self.berths]), ("obstacles", [o.name for o in self.obstacles])):
            named = [name for name in names if name is not None]
            if len(set(named)) != len(named):
                raise ValueError(f"{kind}: names must be unique, got {named}")
        return self

    @property
    def water_table(self) -> RegionTable:
        """The water polygon, under either of its names."""
        return self.water if self.water is not None else self.docking_area

    @property
    def water_key(self) -> str:
        """The name the file gives the water polygon (for messages)."""
        return "water" if self.water is not None else "docking_area"
