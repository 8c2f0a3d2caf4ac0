"""Seeded random harbours of a stated family (docs/harbours.md, "Generated harbours"): pure geometry.

A family is a set of ranges (:class:`HarbourFamily`, the ones asvdock ships in :data:`FAMILIES`): a basin
of 400-1500 m, a rectangle with cut corners turned to any heading, 1-3 berths on its long sides, and for
``piers`` tapered piers joined to the shore (a non-convex outline), for ``moored`` ships moored along the
quays (obstacles). :func:`generate_harbour` draws one harbour of a family from a numpy generator and
returns it as a harbour table (the TOML file's content, :func:`harbour_toml` writes it); the same generator
state gives the same table, to the bit.

Each berth sits as Trondheim's does: parallel to its quay edge, the quay on the port side, the pose
:data:`QUAY_OFFSET` from the quay line (the safety hull 0.87 m off it). A berth is kept only where a
straight-line approach fits (:func:`berth_is_open`): the classical controller's two approach points
(:data:`APPROACH_ALONG` along the quay either way, :data:`APPROACH_OFF` off it) lie at least
:data:`CLEAR_RADIUS` inside every edge line of the water, the quay is the edge line nearest the berth, and
no obstacle comes within :data:`CLEAR_RADIUS` of the berth's approach. Those three numbers are the
classical guidance's (``asvdock.control.gains.ControllerGains``; a test holds them equal).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from asvdock.model.geometry import counter_clockwise, halfspaces_from_vertices
from asvdock.model.harbour import Harbour
from asvdock.util.config import ConfigError

QUAY_OFFSET = 8.57
"""[m] From the quay line to the berth pose: Trondheim's berth (700, 529.5) lies 8.57 m off its quay line
``x + 8.57 y = 5163.85``, parallel to it, so that the safety hull (half-beam 7.7 m) is 0.87 m off the quay."""
APPROACH_ALONG = 120.0
"""[m] The classical guidance's approach point: this far behind or ahead of the berth along the quay."""
APPROACH_OFF = 60.0
"""[m] ... and this far off the berth, away from the quay."""
CLEAR_RADIUS = 47.0
"""[m] The guidance's straight legs keep the hull (radius 42.6 m) in the water between points this far inside
every edge line."""
HULL_REACH = 42.0
"""[m] Half the safety hull's length (1.1 x 38.1 m): the berthed hull's reach along the quay."""
QUAY_MARGIN = 5.0
"""[m] Every edge line other than the quay is at least this much farther from the berth than the quay."""
SHIP_GAP = 1.5
"""[m] A moored ship's side from its quay (as ``basin.toml``'s)."""
SPEED_LIMIT = 2.5
"""[m/s] The speed zone's surge limit (Trondheim's)."""
BERTH_RECTANGLE = (83.82, 15.4)
"""[m] The berth rectangle S_be (length, width): the bundled safety hull's bounding box, as Trondheim's."""
DECIMALS = 2
"""Vertices and berth positions are rounded to this many decimals of a metre."""


@dataclass(frozen=True)
class HarbourFamily:
    """The ranges a family's harbours are drawn from (each ``(low, high)``, uniform; counts inclusive).

    The one place these ranges are stated: a harbour outside them (:meth:`outside`) is not one the family
    would draw."""

    name: str
    length: tuple[float, float] = (400.0, 1500.0)
    """[m] The basin's longer side, its span (below about 2 x (120 + 47) m no berth fits the approach)."""
    aspect: tuple[float, float] = (0.45, 1.0)
    """The shorter side over the longer."""
    chamfer: tuple[float, float] = (0.0, 0.3)
    """Each corner is cut this share of the shorter side along both edges (under 10 m: not cut)."""
    berths: tuple[int, int] = (1, 3)
    """Berths, each on its own quay edge."""
    piers: tuple[int, int] = (0, 0)
    """Piers joined to the shore: trapezoids that make the outline non-convex."""
    pier_length: tuple[float, float] = (60.0, 200.0)
    """[m] From the shore to the pier head."""
    pier_head: tuple[float, float] = (15.0, 40.0)
    """[m] The pier head's width."""
    pier_flank_deg: tuple[float, float] = (30.0, 60.0)
    """[deg] Each flank's lean from the pier's axis (the pier widens towards the shore)."""
    moored_ships: tuple[int, int] = (0, 0)
    """Ships moored along the quays (obstacles, hull-shaped pentagons)."""
    ship_length: tuple[float, float] = (40.0, 140.0)
    """[m] A moored ship's length overall."""
    ship_beam: tuple[float, float] = (8.0, 22.0)
    """[m] A moored ship's beam."""
    zone_depth: tuple[float, float] = (150.0, 300.0)
    """[m] The speed zone reaches this far off the berths' quay edges (within the water)."""

    def outside(self, harbour: Harbour) -> list[str]:
        """What of ``harbour`` lies outside the family's ranges (:func:`harbour_measures`), one phrase each;
        empty if nothing does."""
        measures = harbour_measures(harbour)
        ranges = {"span_m": self.length, "berths": self.berths, "piers": self.piers, "obstacles": self.moored_ships}
        counted = {"piers": f" (the outline's {2 * measures['piers']:g} reflex corners, 2 per pier)"}
        return [
            f"{key} {measures[key]:g}{counted.get(key, '')} outside [{low:g}, {high:g}]"
            for key, (low, high) in ranges.items()
            if not low - 0.5 <= measures[key] <= high + 0.5
        ]


def harbour_measures(harbour: Harbour) -> dict[str, float]:
    """What a family's ranges speak of, measured on a harbour: ``span_m``, the longer side [m] of the water's
    smallest enclosing (turned) rectangle; ``width_m``, its shorter side; ``berths``; ``piers``, half the
    outline's reflex vertices (a pier joined to the shore makes two); ``obstacles``."""
    box = np.asarray(shapely.Polygon(harbour.docking_area.vertices).minimum_rotated_rectangle.exterior.coords)
    sides = sorted(np.linalg.norm(np.diff(box[:3], axis=0), axis=1))
    return {
        "span_m": round(float(sides[1]), 1),
        "width_m": round(float(sides[0]), 1),
        "berths": len(harbour.berths),
        "piers": _reflex_vertices(harbour.docking_area.vertices) // 2,
        "obstacles": len(harbour.obstacles),
    }


def _reflex_vertices(ring: np.ndarray) -> int:
    """Vertices of a CCW ring ``(K, 2)`` whose interior angle exceeds 180 degrees."""
    before, after = ring - np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0) - ring
    return int(np.sum(before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0] < -1e-9))


FAMILIES = {
    "convex": HarbourFamily("convex"),
    "piers": HarbourFamily("piers", piers=(1, 2)),
    "moored": HarbourFamily("moored", moored_ships=(1, 4)),
}
"""The shipped families by name: convex basins (the thesis's kind), basins with piers, basins with moored ships."""


class PlacementError(ValueError):
    """A draw in which the family's parts did not fit (the caller draws again)."""


def generate_harbour(family: HarbourFamily, rng: np.random.Generator, name: str, tries: int = 50) -> dict[str, Any]:
    """A harbour table of ``family`` drawn with ``rng``: water, obstacles, speed zone, berths, berth rectangle.

    A draw whose berths, piers or ships do not fit is drawn again, up to ``tries`` times; then
    :class:`PlacementError`. The table still has to pass ``asvdock.model.harbour.harbour_from_table``."""
    for _ in range(tries):
        try:
            return _draw(family, rng, name)
        except PlacementError:
            continue
    raise PlacementError(f"no {family.name} harbour fitted in {tries} draws")


def _draw(family: HarbourFamily, rng: np.random.Generator, name: str) -> dict[str, Any]:
    outline = _outline(family, rng)
    quays = _quay_edges(outline, int(rng.integers(family.berths[0], family.berths[1] + 1)), rng)
    poses = [_berth_on(outline[k], outline[(k + 1) % len(outline)], rng) for k in quays]
    water = shapely.Polygon(outline)
    for _ in range(int(rng.integers(family.piers[0], family.piers[1] + 1))):
        water = _add_pier(family, water, poses, rng)
    water_vertices = _rounded_ring(water)
    ships: list[list[list[float]]] = []
    for _ in range(int(rng.integers(family.moored_ships[0], family.moored_ships[1] + 1))):
        ships.append(_moored_ship(family, water_vertices, ships, poses, rng))
    for pose in poses:
        if not berth_is_open(water_vertices, ships, pose):
            raise PlacementError("a berth lost its approach")
    table: dict[str, Any] = {"name": name, "water": {"vertices": water_vertices}}
    if ships:
        table["obstacles"] = [{"name": f"moored ship {k}", "vertices": ship} for k, ship in enumerate(ships)]
    table["speed_zone"] = {"vertices": _zone(family, water, poses, rng), "speed_limit": SPEED_LIMIT}
    table["berths"] = [{"name": f"quay {k}", "pose": pose} for k, pose in enumerate(poses)]
    table["berth_rectangle"] = {"length": BERTH_RECTANGLE[0], "width": BERTH_RECTANGLE[1]}
    return table


def _outline(family: HarbourFamily, rng: np.random.Generator) -> np.ndarray:
    """A rectangle ``length x width`` [m] with cut corners, turned to a random heading; CCW, rounded."""
    length = rng.uniform(*family.length)
    width = length * rng.uniform(*family.aspect)
    cuts = rng.uniform(*family.chamfer, size=4) * min(length, width)
    corners = np.array([[0.0, 0.0], [length, 0.0], [length, width], [0.0, width]])
    ring = []
    for k, corner in enumerate(corners):
        before, after = corners[k - 1], corners[(k + 1) % 4]
        if cuts[k] < 10.0:
            ring.append(corner)
            continue
        ring.append(corner + cuts[k] * _unit(before - corner))
        ring.append(corner + cuts[k] * _unit(after - corner))
    turn = rng.uniform(0.0, 2 * math.pi)
    rotation = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    ring = np.array(ring) @ rotation.T
    ring -= ring.min(axis=0)
    return counter_clockwise(np.round(ring, DECIMALS))


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def _quay_edges(outline: np.ndarray, count: int, rng: np.random.Generator) -> list[int]:
    """``count`` distinct edges long enough for a berth's approach, drawn at random (sorted)."""
    lengths = np.linalg.norm(np.roll(outline, -1, axis=0) - outline, axis=1)
    long_enough = np.flatnonzero(lengths >= 2 * (APPROACH_ALONG + CLEAR_RADIUS))
    if len(long_enough) < count:
        raise PlacementError(f"{len(long_enough)} quay edges for {count} berths")
    return sorted(int(k) for k in rng.choice(long_enough, size=count, replace=False))


def _berth_on(start: np.ndarray, end: np.ndarray, rng: np.random.Generator) -> list[float]:
    """A berth on the quay edge ``start -> end`` at least the approach's reach from its ends."""
    reach = APPROACH_ALONG + CLEAR_RADIUS
    return berth_pose(start, end, rng.uniform(reach, np.linalg.norm(end - start) - reach))


def berth_pose(start: np.ndarray, end: np.ndarray, along: float) -> list[float]:
    """The berth pose ``[x, y, psi]`` [m, m, rad] at ``along`` metres from ``start`` on the quay edge
    ``start -> end`` of a CCW outline: parallel to the edge, the quay on the port side, :data:`QUAY_OFFSET`
    into the water (as Trondheim's berth sits); the position rounded to :data:`DECIMALS`."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    direction = _unit(end - start)
    inward = np.array([-direction[1], direction[0]])  # left of a CCW edge in (x, y) is inside
    x, y = np.round(start + along * direction + QUAY_OFFSET * inward, DECIMALS)
    heading = math.atan2(inward[1], inward[0]) - math.pi / 2  # port (psi - 90 deg) faces the quay
    return [float(x), float(y), math.remainder(heading, 2 * math.pi)]


def berth_is_open(water: list[list[float]] | np.ndarray, obstacles: list, pose: list[float]) -> bool:
    """True if a straight-line approach fits the berth ``pose`` [m, m, rad] in the water ``(K, 2)`` [m] with
    ``obstacles`` (vertex lists): its quay is the nearest edge line (every other one at least
    :data:`QUAY_MARGIN` farther, on the water side), both approach points lie :data:`CLEAR_RADIUS` inside
    every edge line, and no obstacle comes within :data:`CLEAR_RADIUS` of the approach (the hull of the
    berthed hull's corners and the approach points)."""
    A, b = halfspaces_from_vertices(np.asarray(water, dtype=float))
    x, y, psi = pose
    heading = np.array([math.cos(psi), math.sin(psi)])
    inward = np.array([-heading[1], heading[0]])  # psi + 90 deg: away from the quay
    berth = np.array([x, y])
    distances = np.sort(b - A @ berth)
    if abs(distances[0] - QUAY_OFFSET) > 0.05 or distances[1] < QUAY_OFFSET + QUAY_MARGIN:
        return False
    approaches = berth + APPROACH_OFF * inward + np.outer([1.0, -1.0], APPROACH_ALONG * heading)
    if np.any(b[None] - approaches @ A.T < CLEAR_RADIUS):
        return False
    corridor = shapely.MultiPoint([*approaches, berth + HULL_REACH * heading, berth - HULL_REACH * heading]).convex_hull
    return not any(corridor.distance(shapely.Polygon(obstacle)) < CLEAR_RADIUS for obstacle in obstacles)


def _add_pier(
    family: HarbourFamily, water: shapely.Polygon, poses: list[list[float]], rng: np.random.Generator
) -> shapely.Polygon:
    """``water`` less a tapered pier joined to a random edge of its outline; drawn again until the berths keep
    their approach (:class:`PlacementError` after 30 draws)."""
    ring = np.asarray(water.exterior.coords)[:-1]
    for _ in range(30):
        k = int(rng.integers(len(ring)))
        start, end = ring[k], ring[(k + 1) % len(ring)]
        length, head = rng.uniform(*family.pier_length), rng.uniform(*family.pier_head)
        half_base = head / 2 + length * math.tan(math.radians(rng.uniform(*family.pier_flank_deg)))
        edge = np.linalg.norm(end - start)
        if edge < 2 * half_base + 40.0:
            continue
        along = _unit(end - start)
        inward = np.array([-along[1], along[0]])
        root = start + rng.uniform(half_base + 20.0, edge - half_base - 20.0) * along - 5.0 * inward
        pier = shapely.Polygon(
            [
                root - half_base * along,
                root + half_base * along,
                root + (length + 5.0) * inward + head / 2 * along,
                root + (length + 5.0) * inward - head / 2 * along,
            ]
        )
        cut = water.difference(pier)
        if not isinstance(cut, shapely.Polygon) or cut.interiors:
            continue
        if all(berth_is_open(_rounded_ring(cut), [], pose) for pose in poses):
            return cut
    raise PlacementError("no pier fitted")


def _moored_ship(
    family: HarbourFamily,
    water: list[list[float]],
    ships: list[list[list[float]]],
    poses: list[list[float]],
    rng: np.random.Generator,
) -> list[list[float]]:
    """A hull-shaped pentagon (a ship moored :data:`SHIP_GAP` off a random quay edge, bow either way), clear of
    the outline, of the other ships by 10 m and of every berth's approach; 30 draws, then :class:`PlacementError`."""
    outline = np.asarray(water)
    polygon = shapely.Polygon(outline)
    for _ in range(30):
        k = int(rng.integers(len(outline)))
        start, end = outline[k], outline[(k + 1) % len(outline)]
        length, beam = rng.uniform(*family.ship_length), rng.uniform(*family.ship_beam)
        edge = np.linalg.norm(end - start)
        if edge < length + 20.0:
            continue
        along = _unit(end - start)
        inward = np.array([-along[1], along[0]])
        bow = along * rng.choice([-1.0, 1.0])
        centre = start + rng.uniform(length / 2 + 10.0, edge - length / 2 - 10.0) * along
        centre = centre + (SHIP_GAP + beam / 2) * inward
        body = [(-0.5, -0.5), (0.25, -0.5), (0.5, 0.0), (0.25, 0.5), (-0.5, 0.5)]
        ship = [np.round(centre + a * length * bow + c * beam * inward, DECIMALS).tolist() for a, c in body]
        shape = shapely.Polygon(ship)
        if not polygon.contains(shape) or shape.distance(polygon.exterior) < 1.0:
            continue
        if any(shape.distance(shapely.Polygon(other)) < 10.0 for other in ships):
            continue
        if all(berth_is_open(water, [*ships, ship], pose) for pose in poses):
            return ship
    raise PlacementError("no moored ship fitted")


def _zone(
    family: HarbourFamily, water: shapely.Polygon, poses: list[list[float]], rng: np.random.Generator
) -> list[list[float]]:
    """The speed zone: the water within the convex hull of the berths' surroundings (``zone_depth`` around each
    berth's quay stretch); the whole water where that is not one simple polygon."""
    depth = rng.uniform(*family.zone_depth)
    reach = []
    for x, y, psi in poses:
        heading = np.array([math.cos(psi), math.sin(psi)])
        ends = [np.array([x, y]) + sign * (APPROACH_ALONG + CLEAR_RADIUS) * heading for sign in (-1.0, 1.0)]
        reach.append(shapely.LineString(ends).buffer(depth))
    zone = water.intersection(shapely.union_all(reach).convex_hull)
    if not isinstance(zone, shapely.Polygon) or zone.interiors:
        zone = water
    return _rounded_ring(zone.simplify(0.5))


def _rounded_ring(polygon: shapely.Polygon) -> list[list[float]]:
    """The polygon's outline as CCW vertices [m] rounded to :data:`DECIMALS`, without the closing repeat."""
    ring = counter_clockwise(np.round(np.asarray(polygon.exterior.coords)[:-1], DECIMALS))
    return [[float(x), float(y)] for x, y in ring]


def harbour_toml(table: dict[str, Any], header: str = "") -> str:
    """A generated harbour table as harbour-file TOML (docs/harbours.md), ``header`` as leading comment lines.

    Floats are written by ``repr`` (the shortest text that reads back to the same float), so the same table
    gives the same bytes."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines.append(f"name = {json.dumps(table['name'])}")
    for key in ("water", "speed_zone", "berth_rectangle"):
        lines += ["", f"[{key}]", *(_toml_pair(k, v) for k, v in table[key].items())]
    for key in ("obstacles", "berths"):
        for entry in table.get(key, []):
            lines += ["", f"[[{key}]]", *(_toml_pair(k, v) for k, v in entry.items())]
    return "\n".join(lines) + "\n"


def _toml_pair(key: str, value: Any) -> str:
    if isinstance(value, str):
        return f"{key} = {json.dumps(value)}"
    if isinstance(value, list) and value and isinstance(value[0], list):
        rows = ",\n".join(f"    [{_number(x)}, {_number(y)}]" for x, y in value)
        return f"{key} = [\n{rows},\n]"
    if isinstance(value, list):
        return f"{key} = [{', '.join(_number(v) for v in value)}]"
    return f"{key} = {_number(value)}"


def _number(value: float) -> str:
    return repr(float(value))


INDEX_FILE = "index.csv"
"""The list of a harbour set's files, one row each, with the family of each (``asvdock harbour generate``)."""


def read_harbour_set(folder: str | Path) -> list[dict[str, str]]:
    """The rows of a harbour set's ``index.csv`` (at least ``file`` and ``family``); a :class:`ConfigError`
    naming the folder where it has none or a row names a missing file."""
    folder = Path(folder)
    index = folder / INDEX_FILE
    if not index.is_file():
        raise ConfigError(f"{folder}: no {INDEX_FILE} (a folder of `asvdock harbour generate`)")
    with index.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows or not {"file", "family"} <= set(rows[0]):
        raise ConfigError(f"{index}: needs the columns file and family, and at least one row")
    for row in rows:
        if not (folder / row["file"]).is_file():
            raise ConfigError(f"{index}: names {row['file']}, which is not in {folder}")
    return rows
