"""Harbour layouts as data (docs/model.md section 3).

A harbour file (TOML) gives the docking area ``S_s`` (outside it is land), the
speed-limit zone ``S_h`` with its limit, one or more berth poses and the berth
rectangle ``S_be``. Each polygon is given either as half-spaces ``A``/``b``
(``A p <= b``, ``p = [x, y]`` in NED metres, as the thesis's appendix A) or as
``vertices``. See ``asvdock/data/harbours/trondheim.toml`` for the default.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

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
from asvdock.util.config import ConfigError, as_array, as_float, data_path, read_toml, require


@dataclass(frozen=True)
class ConvexRegion:
    """A bounded convex polygon held both as unit half-spaces and as CCW vertices."""

    A: np.ndarray
    """(m, 2): unit outward normals."""
    b: np.ndarray
    """(m,): offsets [m]; ``b - A p`` is the signed distance to each edge line."""
    vertices: np.ndarray
    """(K, 2): vertices [m], counter-clockwise in (x, y)."""

    @property
    def area(self) -> float:
        """Area [m^2]."""
        return float(polygon_area(self.vertices))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where every point of ``(..., K, 2)`` lies inside (see :func:`geometry.all_inside`)."""
        return all_inside(points, self.A, self.b)


@dataclass(frozen=True)
class Berth:
    """A berth: the pose ``eta_b = (x, y, psi)`` the vessel should reach [m, m, rad]."""

    name: str
    pose: np.ndarray


@dataclass(frozen=True)
class Harbour:
    """A harbour layout: docking area, speed-limit zone, berths and berth rectangle."""

    name: str
    docking_area: ConvexRegion
    """S_s: the vessel's safety hull must stay inside it (``l = 0``)."""
    speed_zone: ConvexRegion
    """S_h: inside it the surge speed limit applies (``h = 1``)."""
    speed_limit: float
    """Surge speed limit inside S_h [m/s] (2.5 m/s in Trondheim)."""
    berths: tuple[Berth, ...]
    berth_length: float
    """Length of the berth rectangle S_be along the berth heading [m]."""
    berth_width: float
    """Width of S_be [m]."""

    @property
    def berth(self) -> Berth:
        """The first (default) berth."""
        return self.berths[0]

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


def load_harbour(path: str | Path | None = None) -> Harbour:
    """Read and validate a harbour file; ``None`` or a bundled name (``"trondheim"``) selects a bundled one.

    Raises :class:`ConfigError` naming the field for a missing field, wrong
    shape, NaN, unbounded or non-convex polygon, or a berth whose rectangle is
    not inside the docking area.
    """
    path = resolve_harbour_path(path)
    return harbour_from_table(read_toml(path), str(path))


def resolve_harbour_path(path: str | Path | None) -> Path:
    """A file path for a harbour given as ``None`` (default), a bundled name, or a path."""
    if path is None:
        return data_path("harbours", "trondheim.toml")
    bundled = data_path("harbours", f"{path}.toml")
    if isinstance(path, str) and not path.endswith(".toml") and bundled.exists():
        return bundled
    return Path(path)


def harbour_from_table(table: dict[str, Any], where: str) -> Harbour:
    """Build a validated :class:`Harbour` from a parsed TOML table."""
    area = _region(require(table, "docking_area", where), f"{where}: docking_area")
    zone_table = require(table, "speed_zone", where)
    zone = _region(zone_table, f"{where}: speed_zone")
    limit = as_float(
        require(zone_table, "speed_limit", f"{where}: speed_zone"), f"{where}: speed_zone.speed_limit", 0.0
    )
    if limit <= 0:
        raise ConfigError(f"{where}: speed_zone.speed_limit: must be positive, got {limit}")
    rectangle = require(table, "berth_rectangle", where)
    length = as_float(
        require(rectangle, "length", f"{where}: berth_rectangle"), f"{where}: berth_rectangle.length", 0.0
    )
    width = as_float(require(rectangle, "width", f"{where}: berth_rectangle"), f"{where}: berth_rectangle.width", 0.0)
    if length <= 0 or width <= 0:
        raise ConfigError(f"{where}: berth_rectangle: length and width must be positive")
    berth_tables = require(table, "berths", where)
    if not isinstance(berth_tables, list) or not berth_tables:
        raise ConfigError(f"{where}: berths: expected at least one [[berths]] table")
    berths = tuple(
        Berth(
            name=str(entry.get("name", f"berth-{index}")),
            pose=as_array(require(entry, "pose", f"{where}: berths[{index}]"), f"{where}: berths[{index}].pose", (3,)),
        )
        for index, entry in enumerate(berth_tables)
    )
    harbour = Harbour(str(table.get("name", Path(where).stem)), area, zone, limit, berths, length, width)
    for index, berth in enumerate(berths):
        if not area.contains(harbour.berth_rectangle(berth.pose)[None]).item():
            raise ConfigError(
                f"{where}: berths[{index}].pose: the berth rectangle at {berth.pose.tolist()} "
                "is not inside the docking area"
            )
    return harbour


def _region(table: dict[str, Any], field: str) -> ConvexRegion:
    """A convex region from ``A``/``b`` or ``vertices``, validated."""
    if "vertices" in table:
        vertices = as_array(table["vertices"], f"{field}.vertices", (None, 2))
        if not is_strictly_convex(vertices):
            raise ConfigError(f"{field}.vertices: the polygon is not convex (or has fewer than 3 vertices)")
        A, b = halfspaces_from_vertices(vertices)
        return ConvexRegion(A, b, vertices_from_halfspaces(A, b))
    A = as_array(require(table, "A", field), f"{field}.A", (None, 2))
    b = as_array(require(table, "b", field), f"{field}.b", (len(A),))
    if np.any(np.linalg.norm(A, axis=1) == 0):
        raise ConfigError(f"{field}.A: a row is all zeros")
    A, b = normalise_halfspaces(A, b)
    try:
        vertices = vertices_from_halfspaces(A, b)
    except ValueError as error:
        raise ConfigError(f"{field}: {error}") from error
    return ConvexRegion(A, b, vertices)
